//! Integer colour conversions between the frame layouts.
//!
//! YUV here is BT.601 *limited range* (Y in 16..=235, Cb/Cr in 16..=240
//! centred on 128), the usual meaning of 8-bit Y4M from ffmpeg's `yuv420p`.
//! All arithmetic is integer with 8 fractional bits and rounds to nearest
//! (half up), so results are the same on every platform:
//!
//! - RGB → YUV: `Y = 16 + (66R + 129G + 25B + 128) >> 8`,
//!   `Cb = 128 + (-38R - 74G + 112B) / 256`, `Cr = 128 + (112R - 94G - 18B) / 256`;
//!   for 4:2:0 the chroma numerators of each 2×2 block (fewer at odd edges)
//!   are summed before the single rounding division.
//! - YUV → RGB: `C = Y - 16, D = Cb - 128, E = Cr - 128`,
//!   `R = (298C + 409E + 128) >> 8`, `G = (298C - 100D - 208E + 128) >> 8`,
//!   `B = (298C + 516D + 128) >> 8`, saturated to 0..=255; chroma is
//!   upsampled by nearest neighbour (each sample covers its 2×2 block).

use super::{Frame, Layout};

fn sat(v: i32) -> u8 {
    v.clamp(0, 255) as u8
}

/// Rounds `num / den` to nearest (half up) for `den > 0`, any sign of `num`.
fn div_round(num: i32, den: i32) -> i32 {
    (num + den / 2).div_euclid(den)
}

/// Converts a `Yuv420` frame to `Rgb` (BT.601 limited range, integer,
/// nearest chroma upsampling); other layouts are returned as RGB too (Mono
/// is replicated to three planes, Rgb is cloned).
pub fn yuv420_to_rgb(frame: &Frame) -> Frame {
    let (w, h) = (frame.width, frame.height);
    match frame.layout {
        Layout::Rgb => frame.clone(),
        Layout::Mono => Frame {
            layout: Layout::Rgb,
            width: w,
            height: h,
            planes: vec![
                frame.planes[0].clone(),
                frame.planes[0].clone(),
                frame.planes[0].clone(),
            ],
        },
        Layout::Yuv420 => {
            let (cw, _) = frame.plane_size(1);
            let mut out = Frame::filled(Layout::Rgb, w, h, [0, 0, 0]);
            let (yp, up, vp) = (&frame.planes[0], &frame.planes[1], &frame.planes[2]);
            let [r, g, b] = &mut out.planes[..] else {
                return out;
            };
            for y in 0..h {
                for x in 0..w {
                    let i = y * w + x;
                    let ci = (y / 2) * cw + x / 2;
                    let c = 298 * (i32::from(yp[i]) - 16);
                    let d = i32::from(up[ci]) - 128;
                    let e = i32::from(vp[ci]) - 128;
                    r[i] = sat((c + 409 * e + 128) >> 8);
                    g[i] = sat((c - 100 * d - 208 * e + 128) >> 8);
                    b[i] = sat((c + 516 * d + 128) >> 8);
                }
            }
            out
        }
    }
}

/// Converts an `Rgb` frame to `Yuv420` (BT.601 limited range, integer, chroma
/// averaged over each 2×2 block before rounding); Mono gets neutral chroma,
/// Yuv420 is cloned.
pub fn rgb_to_yuv420(frame: &Frame) -> Frame {
    let (w, h) = (frame.width, frame.height);
    match frame.layout {
        Layout::Yuv420 => frame.clone(),
        Layout::Mono => {
            let mut out = Frame::filled(Layout::Yuv420, w, h, [0, 128, 128]);
            out.planes[0].clone_from(&frame.planes[0]);
            out
        }
        Layout::Rgb => {
            let mut out = Frame::filled(Layout::Yuv420, w, h, [0, 128, 128]);
            let (cw, ch) = out.plane_size(1);
            let (rp, gp, bp) = (&frame.planes[0], &frame.planes[1], &frame.planes[2]);
            for i in 0..w * h {
                let (r, g, b) = (i32::from(rp[i]), i32::from(gp[i]), i32::from(bp[i]));
                out.planes[0][i] = sat(16 + ((66 * r + 129 * g + 25 * b + 128) >> 8));
            }
            for cy in 0..ch {
                for cx in 0..cw {
                    let (mut su, mut sv, mut n) = (0i32, 0i32, 0i32);
                    for y in 2 * cy..(2 * cy + 2).min(h) {
                        for x in 2 * cx..(2 * cx + 2).min(w) {
                            let i = y * w + x;
                            let (r, g, b) = (i32::from(rp[i]), i32::from(gp[i]), i32::from(bp[i]));
                            su += -38 * r - 74 * g + 112 * b;
                            sv += 112 * r - 94 * g - 18 * b;
                            n += 1;
                        }
                    }
                    out.planes[1][cy * cw + cx] = sat(128 + div_round(su, 256 * n));
                    out.planes[2][cy * cw + cx] = sat(128 + div_round(sv, 256 * n));
                }
            }
            out
        }
    }
}

/// Averages each 2×2 block of a full-resolution `w × h` chroma plane into a
/// `ceil(w/2) × ceil(h/2)` plane in `out` (cleared first; no allocation when
/// its capacity suffices), rounding to nearest (half up); edge blocks of odd
/// sizes average the 1 or 2 samples they have. Used for 4:4:4 input.
pub(crate) fn subsample_2x2_into(plane: &[u8], w: usize, h: usize, out: &mut Vec<u8>) {
    let (cw, ch) = (w.div_ceil(2), h.div_ceil(2));
    out.clear();
    out.reserve(cw * ch);
    for cy in 0..ch {
        for cx in 0..cw {
            let (mut sum, mut n) = (0u32, 0u32);
            for y in 2 * cy..(2 * cy + 2).min(h) {
                for x in 2 * cx..(2 * cx + 2).min(w) {
                    sum += u32::from(plane[y * w + x]);
                    n += 1;
                }
            }
            out.push(((sum + n / 2) / n) as u8);
        }
    }
}

/// Returns `frame` converted to `layout`: Yuv420/Rgb by the BT.601 helpers
/// above; to Mono keeps luma (Y plane, or BT.601 Y of RGB); from Mono to
/// Yuv420 adds neutral chroma.
pub fn convert(frame: &Frame, layout: Layout) -> Frame {
    match (frame.layout, layout) {
        (a, b) if a == b => frame.clone(),
        (_, Layout::Rgb) => yuv420_to_rgb(frame),
        (_, Layout::Yuv420) => rgb_to_yuv420(frame),
        (Layout::Yuv420, Layout::Mono) => Frame {
            layout: Layout::Mono,
            width: frame.width,
            height: frame.height,
            planes: vec![frame.planes[0].clone()],
        },
        (_, Layout::Mono) => {
            let mut yuv = rgb_to_yuv420(frame);
            yuv.planes.truncate(1);
            yuv.layout = Layout::Mono;
            yuv
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rgb(w: usize, h: usize, px: impl Fn(usize, usize) -> [u8; 3]) -> Frame {
        let mut f = Frame::filled(Layout::Rgb, w, h, [0; 3]);
        for y in 0..h {
            for x in 0..w {
                let c = px(x, y);
                for (p, v) in c.iter().enumerate() {
                    f.planes[p][y * w + x] = *v;
                }
            }
        }
        f
    }

    #[test]
    fn known_colours() {
        let f = rgb(2, 2, |_, _| [255, 255, 255]);
        let y = rgb_to_yuv420(&f);
        assert_eq!(
            (y.planes[0][0], y.planes[1][0], y.planes[2][0]),
            (235, 128, 128)
        );
        let f = rgb(2, 2, |_, _| [0, 0, 0]);
        let y = rgb_to_yuv420(&f);
        assert_eq!(
            (y.planes[0][0], y.planes[1][0], y.planes[2][0]),
            (16, 128, 128)
        );
        let back = yuv420_to_rgb(&y);
        assert_eq!(back.planes[0][0], 0);
        let red = rgb_to_yuv420(&rgb(2, 2, |_, _| [255, 0, 0]));
        assert_eq!(
            (red.planes[0][0], red.planes[1][0], red.planes[2][0]),
            (82, 90, 240)
        );
    }

    #[test]
    fn round_trip_flat_colours_is_close() {
        for c in [
            [10u8, 200, 30],
            [128, 128, 128],
            [250, 5, 120],
            [60, 60, 200],
        ] {
            let f = rgb(3, 3, |_, _| c);
            let back = yuv420_to_rgb(&rgb_to_yuv420(&f));
            for p in 0..3 {
                for &v in &back.planes[p] {
                    assert!(
                        (i32::from(v) - i32::from(c[p])).abs() <= 2,
                        "{c:?} -> {v} in plane {p}"
                    );
                }
            }
        }
    }

    #[test]
    fn subsample_rounds_and_handles_odd_edges() {
        // 3x3: blocks (0,0) 2x2, (1,0) 1x2, (0,1) 2x1, (1,1) 1x1.
        let plane = [1, 2, 10, 3, 5, 11, 7, 8, 9];
        let mut out = vec![99; 17];
        subsample_2x2_into(&plane, 3, 3, &mut out);
        assert_eq!(out, vec![3, 11, 8, 9], "cleared first, then filled");
    }

    #[test]
    fn convert_to_mono_keeps_luma() {
        let f = rgb(2, 1, |x, _| [x as u8 * 255; 3]);
        let m = convert(&f, Layout::Mono);
        assert_eq!(m.planes, vec![vec![16, 235]]);
        let y = convert(&m, Layout::Yuv420);
        assert_eq!(convert(&y, Layout::Mono), m);
    }
}
