//! One frame's appearance vector on the vehicle's common grid (METHOD.md
//! "PCA"): the window-normalised polygon, the sprite planes with the old
//! background blurred out, and the multiplicative shadow map.
//!
//! The renderer draws `α · sprite + (1 − α) · background · shadow`, `α` the
//! polygon's coverage of the output pixel, each of sprite and shadow
//! resampled from the grid. Where `0 < α < 1` (the mask's soft edge) both are
//! seen, so each holds the real picture there: the sprite the frame itself
//! wherever `α > 0` and as far around as the renderer's taps reach from such
//! a pixel ([`reach`]); the shadow map the ratio frame / background wherever
//! `α < 1`, equally far. Only beyond that reach is either replaced by a
//! smooth fill (the sprite's old background is not carried along; under the
//! body the shadow map has no meaning). With both exact across the edge, the
//! composite gives back the frame whatever `α` is there: no outline.

use crate::analysis::crop::{blur_out, fit_to_window, to_grid, Crop};
use crate::analysis::mask::rasterize_soft;
use crate::analysis::morph::dilate;
use crate::analysis::polygon::interpolate;
use crate::analysis::AnalyzeOptions;
use crate::io::{Frame, Layout};

/// Largest shadow ratio a pack holds (Q2.13 `i16`), as the core clamps it.
pub const SHADOW_MAX: f64 = 32767.0 / 8192.0;

/// Grid samples around a pixel the renderer reads, for a window `len`
/// pixels long over `n` grid samples: the kernel's two samples each side,
/// plus how far a pixel whose square touches the polygon can lie beyond it
/// on the grid (one pixel, `n / len` samples).
pub fn reach(n: usize, len: f64) -> usize {
    (2.0 + (n as f64 / len.max(1e-9)).max(1.0)).ceil() as usize
}

/// `keep` as 0/1 weights: the set pixels of `mask` grown by `r`.
fn grown(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<f32> {
    dilate(mask, w, h, r)
        .iter()
        .map(|&k| if k { 1.0 } else { 0.0 })
        .collect()
}

/// The appearance vector of one frame (with the shadow part always
/// present; the caller drops it when the vehicle casts none), and whether
/// the shadow map shows a cast shadow ([`SHADOW_RMS`]). `exposure` is the frame's gain
/// ([`crate::analysis::exposure`]): the vehicle is modelled at exposure 1,
/// its brightness planes (luma, or every RGB channel) divided by it.
#[allow(clippy::too_many_arguments)]
pub fn appearance_vector(
    f: f64,
    win: [f64; 4],
    crops: &[Crop],
    exposure: f64,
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
    let gain = |p: usize| {
        if p == 0 || layout == Layout::Rgb {
            1.0 / exposure.max(1e-3)
        } else {
            1.0
        }
    };
    for p in 0..layout.planes() {
        let s = (1u32 << layout.shift(p)) as f64;
        let (sw, sh) = layout.plane_size(p, cw, ch);
        let pwin = [win[0] / s, win[1] / s, win[2] / s, win[3] / s];
        let g = gain(p);
        let mut img: Vec<f32> = to_grid(&crops[p], pwin, sw, sh, opts.resample)
            .iter()
            .map(|&x| (x as f64 * g) as f32)
            .collect();
        if let Some(eps) = opts.grid_fit {
            let c = &crops[p];
            fit_to_window(
                &mut img,
                sw,
                sh,
                pwin,
                (c.pw, c.ph),
                opts.resample,
                eps,
                |x, y| g * c.at(x as i64, y as i64),
            );
        }
        let r = reach(sw, pwin[2] - pwin[0]).max(reach(sh, pwin[3] - pwin[1]));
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
            let seen: Vec<bool> = alpha.iter().map(|&a| a > 0.0).collect();
            blur_out(&mut img, &grown(&seen, sw, sh, r), sw, sh);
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
    // The ratio wherever the frame shows through and as far as the
    // renderer reads from there; a black background pixel has none (1).
    let mut ratio: Vec<f32> = (0..cw * ch)
        .map(|i| {
            let b = bg[i] as f64;
            if b >= 1.0 {
                (luma[i] as f64 / b).clamp(0.0, SHADOW_MAX) as f32
            } else {
                1.0
            }
        })
        .collect();
    if let Some(eps) = opts.grid_fit {
        // Against the ratio of the pixels themselves, as the renderer
        // multiplies the background's pixels.
        let planes = if layout == Layout::Rgb { 3 } else { 1 };
        fit_to_window(
            &mut ratio,
            cw,
            ch,
            win,
            (w, h),
            opts.resample,
            eps,
            |x, y| {
                let (mut a, mut b) = (0.0, 0.0);
                for p in 0..planes {
                    a += gain(p) * crops[p].at(x as i64, y as i64);
                    b += background.planes[p][y * w + x] as f64;
                }
                if b >= planes as f64 {
                    (a / b).clamp(0.0, SHADOW_MAX)
                } else {
                    1.0
                }
            },
        );
    }
    if let Some(tau) = opts.shadow_smooth {
        let seen: Vec<bool> = luma_alpha.iter().map(|&a| a > 0.0).collect();
        let r = reach(cw, win[2] - win[0]).max(reach(ch, win[3] - win[1]));
        let near = dilate(&seen, cw, ch, r);
        let px =
            (cw as f64 / (win[2] - win[0]).max(1.0)).max(ch as f64 / (win[3] - win[1]).max(1.0));
        smooth_shadow(&mut ratio, &near, cw, ch, (2.0 * px).ceil() as usize, tau);
    }
    if blur {
        let through: Vec<bool> = luma_alpha.iter().map(|&a| a < 1.0).collect();
        let r = reach(cw, win[2] - win[0]).max(reach(ch, win[3] - win[1]));
        blur_out(&mut ratio, &grown(&through, cw, ch, r), cw, ch);
    }
    // Sum of (1 - r)^2 outside the body (at most cw * ch * SHADOW_MAX^2).
    let mut dark = 0.0f64;
    let mut outside = 0usize;
    for i in 0..cw * ch {
        let a = luma_alpha[i] as f64;
        let mut r = ratio[i] as f64;
        let (x, y) = ((i % cw) as f64 + 0.5, (i / cw) as f64 + 0.5);
        if opts.feather > 0.0 {
            let d = (x.min(cw as f64 - x) / cw as f64).min(y.min(ch as f64 - y) / ch as f64);
            let g = (d / opts.feather).min(1.0);
            r = 1.0 + (r - 1.0) * g;
        }
        // Over the drawn window's margin the ratio fades to exactly 1 at its
        // border, where the replay meets the background: the road a key
        // window left out is the background again by then.
        let g = margin_fade(i, (cw, ch), win, opts.window_margin);
        let in_margin = g < 1.0;
        r = 1.0 + (r - 1.0) * g;
        if a < 0.01 && !in_margin {
            outside += 1;
            dark += (1.0 - r) * (1.0 - r);
        }
        v.push(r as f32);
    }
    (
        v,
        outside > 0 && dark >= SHADOW_RMS * SHADOW_RMS * outside as f64,
    )
}

/// A frame shows a cast shadow when the shadow map darkens the window
/// outside the body (the drawn margin left out) by at least this RMS
/// ratio: 2 % is about 2.5 grey levels on a mid-grey road, what dropping
/// the map would leave as error, near the footage's compression noise.
/// (The vote was "2 % of those pixels below 0.8", which an overcast soft
/// shadow fails: on uk-motorway-cctv an automatic key set with the dark
/// underside inside its masks had 0.2-0.5 % of its pixels below 0.8 but
/// 30 % below 0.95, RMS 0.05-0.06; without its map that car replayed at
/// 31.6 dB instead of 38.8. Anything the old vote passed has RMS >= 0.028.)
pub const SHADOW_RMS: f64 = 0.02;

/// How much of the shadow ratio grid sample `i` of a `cw × ch` grid over
/// `win` keeps: its distance (window pixels) from the window's border over
/// `margin`, up to 1; 1 everywhere without a margin.
pub fn margin_fade(i: usize, (cw, ch): (usize, usize), win: [f64; 4], margin: f64) -> f64 {
    if margin <= 0.0 {
        return 1.0;
    }
    let (ww, wh) = ((win[2] - win[0]).max(1e-9), (win[3] - win[1]).max(1e-9));
    let (x, y) = ((i % cw) as f64 + 0.5, (i / cw) as f64 + 0.5);
    let d = (x.min(cw as f64 - x) * ww / cw as f64).min(y.min(ch as f64 - y) * wh / ch as f64);
    (d / margin).min(1.0)
}

/// Keep only the shadow in a shadow map: away from the mask (`near` false)
/// the ratio is averaged over a `(2r+1)²` square (a cast shadow is smooth;
/// compression noise and texture the median lacks are not) and pulled
/// towards 1 by `tau` (a ratio within `tau` of 1 is no shadow: exactly 1,
/// the road the replay draws outside the window). Near the mask the ratio
/// stays exact: there it makes the soft edge give back the frame.
pub fn smooth_shadow(ratio: &mut [f32], near: &[bool], w: usize, h: usize, r: usize, tau: f64) {
    let v: Vec<f64> = ratio.iter().map(|&x| x as f64).collect();
    let sum = crate::analysis::crop::box_blur(&v, w, h, r);
    let n = crate::analysis::crop::box_blur(&vec![1.0; w * h], w, h, r);
    for i in 0..w * h {
        if near[i] || n[i] <= 0.0 {
            continue;
        }
        let d = sum[i] / n[i] - 1.0;
        let d = d.signum() * (d.abs() - tau).max(0.0);
        ratio[i] = (1.0 + d) as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use lanesprite_core::resample::Resample;

    /// A flat 8×8 window whose background is black on the left half and
    /// saturated on the right: over black the ratio is meaningless and must
    /// come out as exactly 1, never a division by zero or a wild ratio; over
    /// white it is what the frame shows (a shadow darkens white road too).
    /// The shadow vote on a flat 16×16 window over a 100 road, body in the
    /// top-left quarter: the frame as the background is no shadow, a soft
    /// shadow (ratio 0.94, nothing below 0.8) over the rest is one, and so
    /// is a hard one (0.5) over a tenth of it.
    #[test]
    fn shadow_vote_counts_soft_shadows() {
        let (w, h) = (16, 16);
        let background = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![vec![100; w * h]],
        };
        let win = [0.0, 0.0, w as f64, h as f64];
        let timed = vec![(0.0, vec![[0.0, 0.0], [0.5, 0.0], [0.5, 0.5], [0.0, 0.5]])];
        let opts = AnalyzeOptions {
            resample: Resample::Nearest,
            window_margin: 0.0,
            ..AnalyzeOptions::default()
        };
        let vote = |img: &[u8]| {
            let crops = vec![Crop::take(img, w, h, win, 3.0)];
            appearance_vector(
                0.0,
                win,
                &crops,
                1.0,
                &background,
                &timed,
                (w, h),
                &opts,
                false,
            )
            .1
        };
        let plain = vec![100u8; w * h];
        assert!(!vote(&plain));
        let soft: Vec<u8> = (0..w * h)
            .map(|i| if i % w < 8 && i / w < 8 { 100 } else { 94 })
            .collect();
        assert!(vote(&soft));
        let hard: Vec<u8> = (0..w * h)
            .map(|i| if i / w >= 14 && i % w < 10 { 50 } else { 100 })
            .collect();
        assert!(vote(&hard));
        // A speck (one pixel at 0.8): no shadow.
        let mut speck = plain.clone();
        speck[15 * w + 15] = 80;
        assert!(!vote(&speck));
    }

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
            // The ratio itself up to the border.
            window_margin: 0.0,
            ..AnalyzeOptions::default()
        };
        let (v, _) = appearance_vector(
            0.0,
            win,
            &crops,
            1.0,
            &background,
            &timed,
            (w, h),
            &opts,
            false,
        );
        let shadow = &v[v.len() - w * h..];
        for (i, &r) in shadow.iter().enumerate() {
            let want = if i % w < 4 { 1.0 } else { 120.0 / 255.0 };
            assert!((r - want).abs() < 1e-6, "{i}: {r}");
        }
        // A mid-grey background darkened to 10 gives 0.1, brightened to 250
        // 2.5 (the frame as it is); over 50, 255 would be 5.1: clamped to
        // the largest ratio a pack holds.
        let bg = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![vec![100; w * h]],
        };
        for (value, want) in [(10u8, 0.1f32), (250, 2.5), (255, 2.55)] {
            let img = vec![value; w * h];
            let crops = vec![Crop::take(&img, w, h, win, 3.0)];
            let (v, _) =
                appearance_vector(0.0, win, &crops, 1.0, &bg, &timed, (w, h), &opts, false);
            assert!(
                v[v.len() - w * h + 40..]
                    .iter()
                    .all(|&r| (r - want).abs() < 1e-6),
                "{value}"
            );
        }
        let dim = Frame {
            planes: vec![vec![50; w * h]],
            ..bg
        };
        let crops = vec![Crop::take(&[255; 64], w, h, win, 3.0)];
        let (v, _) = appearance_vector(0.0, win, &crops, 1.0, &dim, &timed, (w, h), &opts, false);
        assert!(v[v.len() - 20..]
            .iter()
            .all(|&r| (r as f64 - SHADOW_MAX).abs() < 1e-6));
    }

    /// A bright square polygon over a dark frame whose pixels are all
    /// different: wherever the polygon's edge is seen (0 < α < 1) the sprite
    /// and the shadow map both hold the frame itself, so the composite
    /// there is the frame whatever α is; the fill starts only beyond the
    /// renderer's reach.
    #[test]
    fn sprite_and_shadow_are_exact_across_the_mask_edge() {
        let (w, h) = (24, 24);
        let img: Vec<u8> = (0..w * h).map(|i| (60 + (i * 37) % 150) as u8).collect();
        let background = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![vec![90; w * h]],
        };
        let win = [0.0, 0.0, w as f64, h as f64];
        let crops = vec![Crop::take(&img, w, h, win, 3.0)];
        let poly = [[0.3, 0.3], [0.7, 0.3], [0.7, 0.7], [0.3, 0.7]];
        let timed = vec![(
            0.0,
            poly.iter().map(|&[x, y]| [x + 0.01, y + 0.02]).collect(),
        )];
        let opts = AnalyzeOptions {
            resample: Resample::Nearest,
            ..AnalyzeOptions::default()
        };
        let (v, _) = appearance_vector(
            0.0,
            win,
            &crops,
            1.0,
            &background,
            &timed,
            (w, h),
            &opts,
            true,
        );
        let sprite = &v[8..8 + w * h];
        let shadow = &v[8 + w * h..];
        let grid: Vec<[f64; 2]> = timed[0]
            .1
            .iter()
            .map(|q| [q[0] * w as f64, q[1] * h as f64])
            .collect();
        let alpha = rasterize_soft(&grid, w, h);
        let mut edge = 0;
        for i in 0..w * h {
            if alpha[i] > 0.0 && alpha[i] < 1.0 {
                edge += 1;
                assert_eq!(sprite[i], img[i] as f32, "sprite at {i}");
                assert!(
                    (shadow[i] * 90.0 - img[i] as f32).abs() < 1e-3,
                    "shadow at {i}"
                );
            }
        }
        assert!(edge > 20, "{edge} edge pixels");
        // Far outside the polygon the sprite is the smooth fill, not the
        // frame; far inside the shadow map is the fill.
        assert_ne!(sprite[0], img[0] as f32);
        let mid = (h / 2) * w + w / 2;
        assert_ne!(shadow[mid] * 90.0, img[mid] as f32);
    }

    /// A road 10 % brighter than the background all over a 20×16 window
    /// (what a codec's ringing or a soft shadow does past a tight key
    /// window): with a 4 px margin the shadow map fades to 1 at the border
    /// (the half-pixel sample keeps 1/8 of the ratio, the next 3/8) and is
    /// the frame's ratio from 4 px in; without one it is the ratio up to the
    /// border, the box the replay would show.
    #[test]
    fn the_shadow_map_fades_to_one_over_the_margin() {
        let (w, h) = (20, 16);
        let background = Frame {
            layout: Layout::Mono,
            width: w,
            height: h,
            planes: vec![vec![100; w * h]],
        };
        let img = vec![110u8; w * h];
        let win = [0.0, 0.0, w as f64, h as f64];
        let crops = vec![Crop::take(&img, w, h, win, 3.0)];
        let timed = vec![(0.0, vec![[0.4, 0.4], [0.6, 0.4], [0.6, 0.6], [0.4, 0.6]])];
        let shadow_of = |margin: f64| {
            let opts = AnalyzeOptions {
                resample: Resample::Nearest,
                window_margin: margin,
                grid_fit: None,
                ..AnalyzeOptions::default()
            };
            let (v, _) = appearance_vector(
                0.0,
                win,
                &crops,
                1.0,
                &background,
                &timed,
                (w, h),
                &opts,
                false,
            );
            v[v.len() - w * h..].to_vec()
        };
        let faded = shadow_of(4.0);
        let row = h / 2;
        for (x, want) in [(0, 1.0125), (1, 1.0375), (3, 1.0875), (4, 1.1), (10, 1.1)] {
            let r = faded[row * w + x] as f64;
            assert!((r - want).abs() < 1e-5, "x {x}: {r}, want {want}");
            let r = faded[row * w + w - 1 - x] as f64;
            assert!((r - want).abs() < 1e-5, "x {}: {r}, want {want}", w - 1 - x);
        }
        assert!((faded[w / 2] as f64 - 1.0125).abs() < 1e-5, "top row");
        let raw = shadow_of(0.0);
        assert!((raw[row * w] as f64 - 1.1).abs() < 1e-5);
    }

    #[test]
    fn smooth_shadow_keeps_the_shadow_and_drops_the_noise() {
        let (w, h) = (40, 20);
        // Left half: a cast shadow (0.6); right half: road with +-4 % noise.
        let mut ratio: Vec<f32> = (0..w * h)
            .map(|i| {
                if i % w < 20 {
                    0.6
                } else if (i * 7919) % 3 == 0 {
                    1.04
                } else {
                    0.98
                }
            })
            .collect();
        let raw = ratio.clone();
        let near: Vec<bool> = (0..w * h).map(|i| i / w < 3).collect();
        smooth_shadow(&mut ratio, &near, w, h, 2, 0.03);
        for y in 0..h {
            for x in 0..w {
                let (i, r) = (y * w + x, ratio[y * w + x]);
                if near[i] {
                    assert_eq!(r, raw[i]);
                } else if x < 17 {
                    assert!((r - 0.63).abs() < 1e-5, "shadow at {x},{y}: {r}");
                } else if x > 22 {
                    assert_eq!(r, 1.0, "road at {x},{y}");
                }
            }
        }
    }
}
