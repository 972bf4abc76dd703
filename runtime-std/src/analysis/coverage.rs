//! Where a vehicle's body lies in the frame: the exact soft coverage of its
//! window-normalised polygon, the pixels it sweeps over its path, and whether
//! a frame shows it whole (inside the picture, clear of occluders).

use crate::analysis::mask::rasterize_soft;

/// The pixel box of `win` clipped to the `w × h` frame, `(x0, y0, bw, bh)`,
/// and the exact coverage of the window-normalised polygon `poly` on it.
pub(crate) fn window_cover(
    win: [f64; 4],
    poly: &[[f64; 2]],
    w: usize,
    h: usize,
) -> Option<(usize, usize, usize, usize, Vec<f32>)> {
    let x0 = win[0].floor().max(0.0) as usize;
    let y0 = win[1].floor().max(0.0) as usize;
    let x1 = (win[2].ceil().max(0.0) as usize).min(w);
    let y1 = (win[3].ceil().max(0.0) as usize).min(h);
    if x1 <= x0 || y1 <= y0 {
        return None;
    }
    let (bw, bh) = (x1 - x0, y1 - y0);
    let local: Vec<[f64; 2]> = poly
        .iter()
        .map(|q| {
            [
                win[0] - x0 as f64 + q[0] * (win[2] - win[0]),
                win[1] - y0 as f64 + q[1] * (win[3] - win[1]),
            ]
        })
        .collect();
    Some((x0, y0, bw, bh, rasterize_soft(&local, bw, bh)))
}

/// Mark the pixels the polygon `poly` (window-normalised) covers in `win`.
pub(crate) fn sweep(mask: &mut [bool], w: usize, h: usize, win: [f64; 4], poly: &[[f64; 2]]) {
    let Some((x0, y0, bw, bh, cover)) = window_cover(win, poly, w, h) else {
        return;
    };
    for y in 0..bh {
        for x in 0..bw {
            if cover[y * bw + x] > 0.5 {
                mask[(y0 + y) * w + x0 + x] = true;
            }
        }
    }
}

/// The frame's window inside the picture (up to the drawn window's
/// `margin`: a key window on the frame's edge, grown by the margin, is whole
/// there; its crop repeats the edge pixels over the margin, where the shadow
/// map fades to 1) and no static pixel of the occlusion map under more than
/// 1 % of the vehicle's polygon (`poly`, window-normalised).
pub(crate) fn usable(
    win: [f64; 4],
    poly: &[[f64; 2]],
    occlusion: &[bool],
    (w, h): (usize, usize),
    margin: f64,
) -> bool {
    let m = margin.max(0.0) + 1e-9;
    if win[0] < -m || win[1] < -m || win[2] > w as f64 + m || win[3] > h as f64 + m {
        return false;
    }
    let Some((x0, y0, bw, bh, cover)) = window_cover(win, poly, w, h) else {
        return false;
    };
    let (mut hidden, mut area) = (0f64, 0f64);
    for y in 0..bh {
        for x in 0..bw {
            let c = cover[y * bw + x] as f64;
            area += c;
            if occlusion[(y0 + y) * w + x0 + x] {
                hidden += c;
            }
        }
    }
    hidden <= 0.01 * area
}
