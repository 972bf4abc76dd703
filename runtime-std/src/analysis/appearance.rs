//! One frame's appearance vector on the vehicle's common grid (METHOD.md
//! "PCA"): the window-normalised polygon, the sprite planes with the old
//! background blurred out, and the multiplicative shadow map.

use crate::analysis::crop::{blur_out, to_grid, Crop};
use crate::analysis::mask::rasterize_soft;
use crate::analysis::polygon::interpolate;
use crate::analysis::AnalyzeOptions;
use crate::io::{Frame, Layout};

/// The appearance vector of one frame (with the shadow part always
/// present; the caller drops it when the vehicle casts none), and whether
/// the shadow map shows a cast shadow.
#[allow(clippy::too_many_arguments)]
pub fn appearance_vector(
    f: f64,
    win: [f64; 4],
    crops: &[Crop],
    background: &Frame,
    timed: &[(f64, Vec<[f64; 2]>)],
    common: (usize, usize),
    opts: &AnalyzeOptions,
    blur: bool,
) -> (Vec<f32>, bool) {
    let layout = background.layout;
    let (w, h) = (background.width, background.height);
    let (cw, ch) = common;
    let poly = interpolate(timed, f);
    let mut v: Vec<f32> = poly
        .iter()
        .flat_map(|q| [q[0] as f32, q[1] as f32])
        .collect();
    let mut luma_alpha = Vec::new();
    let mut luma = Vec::new();
    for p in 0..layout.planes() {
        let s = (1u32 << layout.shift(p)) as f64;
        let (sw, sh) = layout.plane_size(p, cw, ch);
        let pwin = [win[0] / s, win[1] / s, win[2] / s, win[3] / s];
        let mut img = to_grid(&crops[p], pwin, sw, sh, opts.resample);
        let grid: Vec<[f64; 2]> = poly
            .iter()
            .map(|q| [q[0] * sw as f64, q[1] * sh as f64])
            .collect();
        let alpha = rasterize_soft(&grid, sw, sh);
        if p == 0 {
            luma = img.clone();
            luma_alpha = alpha.clone();
        } else if layout == Layout::Rgb {
            // RGB: the shadow is measured on the channel mean (it then
            // multiplies every channel).
            for (l, &x) in luma.iter_mut().zip(&img) {
                *l += x;
            }
        }
        if blur {
            blur_out(&mut img, &alpha, sw, sh);
        }
        v.extend(img);
    }
    // Shadow map on the luma (on the channel mean for RGB).
    let bgc = Crop::take(&background.planes[0], w, h, win, 3.0);
    let mut bg = to_grid(&bgc, win, cw, ch, opts.resample);
    if layout == Layout::Rgb {
        for p in 1..3 {
            let c = Crop::take(&background.planes[p], w, h, win, 3.0);
            for (b, x) in bg.iter_mut().zip(to_grid(&c, win, cw, ch, opts.resample)) {
                *b += x;
            }
        }
        bg.iter_mut().for_each(|b| *b /= 3.0);
        luma.iter_mut().for_each(|l| *l /= 3.0);
    }
    let mut dark = 0usize;
    let mut outside = 0usize;
    for i in 0..cw * ch {
        let b = bg[i] as f64;
        let ratio = if (8.0..=250.0).contains(&b) {
            (luma[i] as f64 / b).clamp(0.2, 1.5)
        } else {
            1.0
        };
        let a = luma_alpha[i] as f64;
        let mut r = a + (1.0 - a) * ratio;
        if opts.feather > 0.0 {
            let (x, y) = ((i % cw) as f64 + 0.5, (i / cw) as f64 + 0.5);
            let d = (x.min(cw as f64 - x) / cw as f64).min(y.min(ch as f64 - y) / ch as f64);
            let g = (d / opts.feather).min(1.0);
            r = 1.0 + (r - 1.0) * g;
        }
        if a < 0.01 {
            outside += 1;
            dark += (r < 0.8) as usize;
        }
        v.push(r as f32);
    }
    (v, outside > 0 && dark * 50 >= outside)
}

#[cfg(test)]
mod tests {
    use super::*;
    use lanesprite_core::resample::Resample;

    /// A flat 8×8 window whose background is black on the left half and
    /// saturated on the right: the shadow ratio is meaningless there and
    /// must come out as exactly 1, never a division by zero or a wild ratio.
    #[test]
    fn shadow_guard_on_black_and_saturated_background() {
        let (w, h) = (8, 8);
        let bgv: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 4 { 0 } else { 255 })
            .collect();
        let background = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![bgv],
        };
        let img: Vec<u8> = vec![120; w * h];
        let win = [0.0, 0.0, w as f64, h as f64];
        let crops = vec![Crop::take(&img, w, h, win, 3.0)];
        // A tiny polygon in a corner: almost everything is shadow.
        let timed = vec![(
            0.0,
            vec![[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]],
        )];
        let opts = AnalyzeOptions {
            resample: Resample::Nearest,
            ..AnalyzeOptions::default()
        };
        let (v, _) = appearance_vector(0.0, win, &crops, &background, &timed, (w, h), &opts, false);
        let shadow = &v[v.len() - w * h..];
        assert!(shadow.iter().all(|&r| r == 1.0), "{shadow:?}");
        // A mid-grey background darkened to 10 clamps at 0.2, brightened to 250 at 1.5.
        let bg = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![vec![100; w * h]],
        };
        for (value, want) in [(10u8, 0.2f32), (250, 1.5)] {
            let img = vec![value; w * h];
            let crops = vec![Crop::take(&img, w, h, win, 3.0)];
            let (v, _) = appearance_vector(0.0, win, &crops, &bg, &timed, (w, h), &opts, false);
            assert!(
                v[v.len() - w * h + 40..]
                    .iter()
                    .all(|&r| (r - want).abs() < 1e-6),
                "{value}"
            );
        }
    }
}
