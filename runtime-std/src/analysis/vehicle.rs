//! One vehicle's model from its track, step by step (METHOD.md "Masks",
//! "Shadow map", "Sprite", "PCA", "Frames that are cut off"):
//!
//! 1. the common sprite size from the key windows;
//! 2. the key polygons (drawn, or proposed from the background difference),
//!    put into correspondence and timed;
//! 3. the usable frames: inside the picture, clear of occluders, near the
//!    keys;
//! 4. each usable frame's appearance vector, and whether the vehicle casts a
//!    shadow;
//! 5. the weighted PCA and the number of components kept;
//! 6. the coefficient track over the whole path: fitted, interpolated
//!    between fitted frames, extrapolated outside.

use crate::analysis::appearance::appearance_vector;
use crate::analysis::ar::{extrapolate_backward, extrapolate_with, ArMethod};
use crate::analysis::coverage::usable;
use crate::analysis::crop::{fit_to_window, to_grid, Crop};
use crate::analysis::drawn_fit::{drawn_coefficients, fill_undrawn, DrawnBlocks};
use crate::analysis::mask::propose_mask;
use crate::analysis::mask::rasterize_soft;
use crate::analysis::morph::dilate;
use crate::analysis::pca::{choose_k, pca_weighted, Pca};
use crate::analysis::polygon::{correspond, interpolate, normalize};
use crate::analysis::register::{register, RegFrame, RegParams};
use crate::analysis::track::Track;
use crate::analysis::{AnalyzeError, AnalyzeOptions, VehicleReport};
use crate::io::{Frame, Layout};
use crate::scene::model::VehicleModel;
use lanesprite_core::resample::Resample;
use std::path::Path;

/// Key polygons, window-normalised, in correspondence, at their frames.
pub type TimedPolygons = Vec<(f64, Vec<[f64; 2]>)>;

/// One frame's appearance as it went into the PCA, kept for measurement
/// ([`AnalyzeOptions::keep_samples`]).
#[derive(Clone, Debug)]
pub struct FrameSample {
    /// Input frame.
    pub frame: i64,
    /// The window it was taken from.
    pub window: [f64; 4],
    /// The appearance vector (the model's layout: polygon, sprite planes,
    /// shadow map when modelled), real units.
    pub vector: Vec<f32>,
    /// The luma of the window on the common grid (at exposure 1, fitted as
    /// the sprite is), before the mask's fill.
    pub luma: Vec<f32>,
}

/// The model of the vehicle of track `t` and its report.
pub fn model_vehicle(
    t: &Track,
    background: &Frame,
    occlusion: &[bool],
    repeats: &[bool],
    opts: &AnalyzeOptions,
    origin: &Path,
) -> Result<(VehicleModel, VehicleReport, Vec<FrameSample>), AnalyzeError> {
    let fault = |fault: String| AnalyzeError::Fit {
        file: origin.to_path_buf(),
        vehicle: t.name.clone(),
        fault,
    };
    let (cw, ch) = common_size(t, background.layout, opts.max_common);
    let timed = key_polygons(t, background);
    let nv = timed.first().map_or(4, |p| p.1.len()).max(3);

    let usable_frames = usable_frames(t, &timed, background, occlusion, repeats, opts);
    if usable_frames.is_empty() {
        return Err(AnalyzeError::NoUsableFrames {
            file: origin.to_path_buf(),
            vehicle: t.name.clone(),
        });
    }
    let path = plausible_path(t, &usable_frames);
    let n_hold = ((usable_frames.len() as f64) * opts.holdout).floor() as usize;
    let n_hold = n_hold.min(usable_frames.len().saturating_sub(1));
    let (fit_frames, held) = usable_frames.split_at(usable_frames.len() - n_hold);

    // Each PCA frame's window, registered against its neighbours'.
    let reg = if opts.registration {
        register_windows(t, fit_frames, &timed, (cw, ch))
    } else {
        vec![[0.0; 4]; fit_frames.len()]
    };
    let windows: Vec<[f64; 4]> = fit_frames
        .iter()
        .zip(&reg)
        .map(|(&i, d)| std::array::from_fn(|c| t.crops[i].window[c] + d[c]))
        .collect();
    let (samples, has_shadow) =
        appearance_samples(t, fit_frames, &windows, background, &timed, (cw, ch), opts);
    let kept_samples = if opts.keep_samples {
        fit_frames
            .iter()
            .zip(&samples)
            .zip(&windows)
            .map(|((&i, v), &win)| {
                let c = &t.crops[i];
                let l = &c.planes[0];
                let g = 1.0 / c.exposure.max(1e-3);
                let mut luma: Vec<f32> = to_grid(l, win, cw, ch, opts.resample)
                    .iter()
                    .map(|&x| (x as f64 * g) as f32)
                    .collect();
                if let Some(eps) = opts.grid_fit {
                    let target = |x: usize, y: usize| g * l.at(x as i64, y as i64);
                    let plane = (l.pw, l.ph);
                    fit_to_window(&mut luma, cw, ch, win, plane, opts.resample, eps, target);
                }
                FrameSample {
                    frame: c.frame,
                    window: win,
                    vector: v.clone(),
                    luma,
                }
            })
            .collect()
    } else {
        Vec::new()
    };
    let weights = pca_weights(
        &samples,
        &windows,
        background,
        nv,
        (cw, ch),
        has_shadow,
        opts,
    );
    // A frame counts by its window's area: its errors show on that many pixels.
    let area: Vec<f64> = windows
        .iter()
        .map(|w| ((w[2] - w[0]) * (w[3] - w[1]) / (cw * ch) as f64).max(1e-3))
        .collect();
    let pca = |samples: &[Vec<f32>]| {
        pca_weighted(samples, &weights, Some(&area), opts.levels.max(1) * 4)
            .map_err(|e| fault(format!("PCA: {e}")))
    };
    let mut p = pca(&samples)?;
    let mut k = choose_k(&p.eigenvalues, opts.energy, opts.levels).min(p.basis.len());
    // What each window draws of the luma sprite and the shadow map.
    let blocks = DrawnBlocks {
        luma: 2 * nv,
        shadow: has_shadow.then(|| samples[0].len() - cw * ch),
        grid: (cw, ch),
    };
    let plane = (background.width, background.height);
    // A model that keeps every component reproduces each sample already:
    // the drawn fit and the fill only matter (and cost K renders a frame)
    // when it is truncated.
    let truncated = |p: &Pca, k: usize| k < p.eigenvalues.len();
    let drawn = |p: &Pca, k: usize, j: usize, s: &[f32], win: [f64; 4]| {
        let c = (opts.drawn_coefficients && truncated(p, k)).then(|| {
            drawn_coefficients(
                s,
                &p.mean,
                &p.basis,
                &weights,
                k,
                blocks,
                win,
                plane,
                opts.resample,
            )
        });
        c.flatten().unwrap_or_else(|| p.coeffs[j][..k].to_vec())
    };
    let mut samples = samples;
    for _ in 0..opts.fill_rounds {
        if !truncated(&p, k) {
            break;
        }
        for (j, (s, win)) in samples.iter_mut().zip(&windows).enumerate() {
            let recon = p.reconstruct(&drawn(&p, k, j, s, *win));
            fill_undrawn(s, &recon, blocks, *win, plane, opts.resample, FILL_EPS);
        }
        p = pca(&samples)?;
        k = choose_k(&p.eigenvalues, opts.energy, opts.levels).min(p.basis.len());
    }
    for (j, (s, win)) in samples.iter().zip(&windows).enumerate() {
        let c = drawn(&p, k, j, s, *win);
        p.coeffs[j][..k].copy_from_slice(&c);
    }
    let kept: f64 = p.eigenvalues[..k].iter().sum();
    let energy = if p.total_energy > 0.0 {
        kept / p.total_energy
    } else {
        1.0
    };
    let coeffs = coefficient_track(t, path, fit_frames, &p, k, opts);

    let traj = std::array::from_fn(|c| [t.fit.coords[c].p, t.fit.coords[c].q, t.fit.coords[c].r]);
    let observed = (
        t.crops[usable_frames[0]].frame,
        t.crops[*usable_frames.last().unwrap_or(&0)].frame,
    );
    let len = coeffs.len();
    let vm = VehicleModel {
        name: t.name.clone(),
        common: (cw, ch),
        vertices: nv,
        has_shadow,
        t_ref: t.fit.t_ref.round() as i64,
        traj,
        path,
        observed,
        track_first: path.0,
        mean: p.mean,
        basis: p.basis[..k].to_vec(),
        eigenvalues: p.eigenvalues[..k].to_vec(),
        coeffs,
        corrections: correction_track(
            &fit_frames
                .iter()
                .map(|&i| t.crops[i].frame)
                .collect::<Vec<_>>(),
            &reg,
            path.0,
            len,
            opts.extrapolation,
        ),
    };
    // The fit's t_ref may be fractional; re-express the rationals about an integer t_ref.
    let vm = rebase(vm, t.fit.t_ref);
    let rep = VehicleReport {
        name: t.name.clone(),
        used: fit_frames.len(),
        extrapolated: len - fit_frames.len(),
        held_back: held.iter().map(|&i| t.crops[i].frame).collect(),
        usable: usable_frames.iter().map(|&i| t.crops[i].frame).collect(),
        repeated: t
            .crops
            .iter()
            .filter(|c| {
                let (k0, k1) = t.key_span();
                c.frame >= k0 && c.frame <= k1 && repeats.get(c.frame as usize) == Some(&true)
            })
            .count(),
        k,
        energy,
        fit_rms: t.fit.rms_residual,
        fit: t.fit_kind,
        worst_key: t.worst_key,
        fits_tried: t.fits_tried.clone(),
        shadow: has_shadow,
    };
    Ok((vm, rep, kept_samples))
}

/// The common sprite size: the largest key window, capped at `max_common`,
/// at least 4, even for 4:2:0.
fn common_size(t: &Track, layout: Layout, max_common: usize) -> (usize, usize) {
    let mut cw = 0f64;
    let mut ch = 0f64;
    for k in &t.keys {
        cw = cw.max(k.window[2] - k.window[0]);
        ch = ch.max(k.window[3] - k.window[1]);
    }
    let scale = (max_common as f64 / cw.max(ch)).min(1.0);
    let even = |v: f64| -> usize {
        let v = (v * scale).round().max(4.0) as usize;
        if layout == Layout::Yuv420 {
            v + (v & 1)
        } else {
            v
        }
    };
    (even(cw), even(ch))
}

/// The key polygons, drawn or proposed from the background difference (a
/// box when nothing stands out), in Kent correspondence, at their frames.
fn key_polygons(t: &Track, background: &Frame) -> TimedPolygons {
    let (w, h) = (background.width, background.height);
    let mut key_polys = Vec::new();
    for k in &t.keys {
        let poly = match &k.mask {
            Some(m) => normalize(m, k.window),
            None => {
                let proposed = t.crop_at(k.frame as i64).and_then(|c| {
                    let win = c.window;
                    let n = (win[2] - win[0]).round().max(1.0) as usize;
                    let m = (win[3] - win[1]).round().max(1.0) as usize;
                    let img: Vec<u8> = to_grid(&c.planes[0], win, n, m, Resample::Bilinear)
                        .iter()
                        .map(|&v| v.round() as u8)
                        .collect();
                    let bgc = Crop::take(&background.planes[0], w, h, win, 3.0);
                    let bg: Vec<u8> = to_grid(&bgc, win, n, m, Resample::Bilinear)
                        .iter()
                        .map(|&v| v.round() as u8)
                        .collect();
                    propose_mask(&img, &bg, n, m).map(|p| {
                        p.iter()
                            .map(|q| [q[0] / n as f64, q[1] / m as f64])
                            .collect::<Vec<_>>()
                    })
                });
                proposed
                    .unwrap_or_else(|| vec![[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95]])
            }
        };
        key_polys.push(poly);
    }
    t.keys
        .iter()
        .zip(correspond(&key_polys))
        .map(|(k, p)| (k.frame as f64, p))
        .collect()
}

/// Indices into `t.crops` of the usable frames: inside the picture, clear of
/// occluders, near the keys (the fit is only trusted a little beyond them),
/// and new pictures (`repeats`: per input frame, whether it repeats the
/// previous one; those are interpolated instead).
fn usable_frames(
    t: &Track,
    timed: &TimedPolygons,
    background: &Frame,
    occlusion: &[bool],
    repeats: &[bool],
    opts: &AnalyzeOptions,
) -> Vec<usize> {
    let frames = repeats.len();
    let (w, h) = (background.width, background.height);
    let (k0, k1) = t.key_span();
    let margin = ((k1 - k0) as f64 * opts.key_margin).round() as i64;
    t.crops
        .iter()
        .enumerate()
        .filter(|(_, c)| c.frame >= k0 - margin && c.frame <= k1 + margin)
        .filter(|(_, c)| {
            c.frame >= 0
                && (c.frame as usize) < frames
                && !repeats[c.frame as usize]
                && usable(
                    c.window,
                    &interpolate(timed, c.frame as f64),
                    occlusion,
                    (w, h),
                    opts.window_margin,
                )
        })
        .map(|(i, _)| i)
        .collect()
}

/// The appearance vectors of the frames `fit` (indices into `t.crops`) at
/// their (registered) `windows`, and whether the vehicle casts a shadow
/// (most frames show one); without one the shadow part is dropped from
/// every vector.
fn appearance_samples(
    t: &Track,
    fit: &[usize],
    windows: &[[f64; 4]],
    background: &Frame,
    timed: &TimedPolygons,
    (cw, ch): (usize, usize),
    opts: &AnalyzeOptions,
) -> (Vec<Vec<f32>>, bool) {
    let mut samples = Vec::new();
    let mut shadow_votes = 0usize;
    for (&i, &win) in fit.iter().zip(windows) {
        let c = &t.crops[i];
        let (s, dark) = appearance_vector(
            c.frame as f64,
            win,
            &c.planes,
            c.exposure,
            background,
            timed,
            (cw, ch),
            opts,
            true,
        );
        shadow_votes += dark as usize;
        samples.push(s);
    }
    let has_shadow = opts.shadows && shadow_votes * 2 > fit.len();
    if !has_shadow {
        let shadow_len = cw * ch;
        for s in samples.iter_mut() {
            s.truncate(s.len() - shadow_len);
        }
    }
    (samples, has_shadow)
}

/// PCA weight per element: how much an error in it shows in the drawn
/// frame, in grey levels. Polygon coordinates `polygon_weight · max(W, H)`
/// (a normalised unit is the window). A sprite sample is seen where the
/// polygon covers a pixel it is read for, a shadow ratio where the frame
/// shows through, scaled by the background it multiplies: per frame the
/// coverage `α` (and `1 − α`, times the background) grown by one sample
/// (what the renderer's taps read from an edge pixel), root mean square
/// over the frames. Samples never seen (the sprite's fill far outside the
/// body, the shadow map under it) weigh nothing, and so cost no component.
#[allow(clippy::too_many_arguments)]
fn pca_weights(
    samples: &[Vec<f32>],
    windows: &[[f64; 4]],
    background: &Frame,
    nv: usize,
    (cw, ch): (usize, usize),
    has_shadow: bool,
    opts: &AnalyzeOptions,
) -> Vec<f32> {
    let layout = background.layout;
    let (w, h) = (background.width, background.height);
    let v_len = samples[0].len();
    let mut acc = vec![0f64; v_len];
    for (s, &win) in samples.iter().zip(windows) {
        let poly: Vec<[f64; 2]> = s[..2 * nv]
            .chunks_exact(2)
            .map(|q| [q[0] as f64, q[1] as f64])
            .collect();
        let mut off = 2 * nv;
        for p in 0..layout.planes() {
            let (sw, sh) = layout.plane_size(p, cw, ch);
            let grid: Vec<[f64; 2]> = poly
                .iter()
                .map(|q| [q[0] * sw as f64, q[1] * sh as f64])
                .collect();
            let alpha = rasterize_soft(&grid, sw, sh);
            for (a, v) in acc[off..off + sw * sh]
                .iter_mut()
                .zip(max_filter(&alpha, sw, sh, 1))
            {
                *a += f64::from(v).powi(2);
            }
            off += sw * sh;
            if p == 0 && has_shadow {
                let through: Vec<f32> = alpha.iter().map(|a| 1.0 - a).collect();
                let bgc = Crop::take(&background.planes[0], w, h, win, 3.0);
                let bg = to_grid(&bgc, win, cw, ch, opts.resample);
                let start = v_len - cw * ch;
                for ((a, v), b) in acc[start..]
                    .iter_mut()
                    .zip(max_filter(&through, cw, ch, 1))
                    .zip(bg)
                {
                    *a += (f64::from(v) * f64::from(b)).powi(2);
                }
            }
        }
    }
    let mut weights: Vec<f32> = acc
        .iter()
        .map(|a| (a / samples.len() as f64).sqrt() as f32)
        .collect();
    for x in weights.iter_mut().take(2 * nv) {
        *x = (opts.polygon_weight * cw.max(ch) as f64) as f32;
    }
    weights
}

/// The registration's corrections ([`register`]) of the frames `fit`
/// (indices into `t.crops`): each frame's luma against its neighbours', over
/// the body (the polygon grown by two grid samples, where the edges are), on
/// the common grid or, when that is large, one of at most [`REG_GRID`]
/// samples a side (a few thousand samples pin four edges down as well).
fn register_windows(
    t: &Track,
    fit: &[usize],
    timed: &TimedPolygons,
    (cw, ch): (usize, usize),
) -> Vec<[f64; 4]> {
    let s = (REG_GRID as f64 / cw.max(ch) as f64).min(1.0);
    let (cw, ch) = (
        ((cw as f64 * s).round() as usize).max(4),
        ((ch as f64 * s).round() as usize).max(4),
    );
    let lumas: Vec<Box<dyn Fn(f64, f64) -> f64 + '_>> = fit
        .iter()
        .map(|&i| {
            let c = &t.crops[i].planes[0];
            Box::new(move |x: f64, y: f64| c.sample(x - 0.5, y - 0.5, Resample::Bicubic))
                as Box<dyn Fn(f64, f64) -> f64 + '_>
        })
        .collect();
    let frames: Vec<RegFrame<'_>> = fit
        .iter()
        .zip(&lumas)
        .map(|(&i, luma)| {
            let c = &t.crops[i];
            let grid: Vec<[f64; 2]> = interpolate(timed, c.frame as f64)
                .iter()
                .map(|q| [q[0] * cw as f64, q[1] * ch as f64])
                .collect();
            let body: Vec<bool> = rasterize_soft(&grid, cw, ch)
                .iter()
                .map(|&a| a > 0.0)
                .collect();
            RegFrame {
                luma: luma.as_ref(),
                window: c.window,
                weight: dilate(&body, cw, ch, 2)
                    .iter()
                    .map(|&b| if b { 1.0 } else { 0.0 })
                    .collect(),
            }
        })
        .collect();
    register(
        &frames,
        RegParams {
            grid: (cw, ch),
            ..RegParams::default()
        },
    )
}

/// Ridge of the resampling's inverse when [`fill_undrawn`] splits a grid
/// into what its window draws and what it does not: small, so that what
/// the pixels pin down stays the frame's.
const FILL_EPS: f64 = 0.01;

/// Largest side of the grid [`register_windows`] aligns on.
const REG_GRID: usize = 64;

/// The corrections over the whole track (`len` frames from `first`): as
/// registered on the PCA frames `frames` (ascending), linear between them,
/// extrapolated beyond the first and last by `method`, as the coefficients
/// are (the correction is part of the sprite's appearance: it places the
/// sprite's content in the window, and it drifts as the vehicle grows).
/// Empty when every correction is zero.
fn correction_track(
    frames: &[i64],
    reg: &[[f64; 4]],
    first: i64,
    len: usize,
    method: ArMethod,
) -> Vec<[f32; 4]> {
    if frames.is_empty() || reg.iter().all(|d| d.iter().all(|&x| x == 0.0)) {
        return Vec::new();
    }
    let inside = |f: i64| -> [f64; 4] {
        let i = frames.partition_point(|&g| g < f);
        if frames[i] == f {
            return reg[i];
        }
        let (a, b) = (frames[i - 1], frames[i]);
        let u = (f - a) as f64 / (b - a) as f64;
        std::array::from_fn(|c| reg[i - 1][c] * (1.0 - u) + reg[i][c] * u)
    };
    let (f0, f1) = (frames[0], frames[frames.len() - 1]);
    let seq: Vec<Vec<f32>> = (f0..=f1)
        .map(|f| inside(f).iter().map(|&x| x as f32).collect())
        .collect();
    let before = (f0 - first).clamp(0, len as i64) as usize;
    let after = (first + len as i64 - 1 - f1).clamp(0, len as i64) as usize;
    // The drift may well leave the range it was measured in: a wide clamp.
    let method = correction_method(method);
    let mut out: Vec<[f32; 4]> = extrapolate_backward(&seq, before, method, 1.0)
        .into_iter()
        .map(|c| std::array::from_fn(|k| c[k]))
        .collect();
    let lo = first.max(f0);
    let hi = (first + len as i64 - 1).min(f1);
    out.extend((lo..=hi).map(|f| inside(f).map(|x| x as f32)));
    out.extend(
        extrapolate_with(&seq, after, method, 1.0)
            .into_iter()
            .map(|c| std::array::from_fn(|k| c[k])),
    );
    out
}

/// How the corrections are extrapolated under the coefficients' `method`:
/// [`ArMethod::Validated`] continues the line through the last registration
/// radius of frames, the ones registered against neighbours on one side only,
/// where the vehicle's growth away from them shows as a steady drift (and a
/// validation over the last quarter would mostly look at two-sided frames);
/// every other method as it is.
fn correction_method(method: ArMethod) -> ArMethod {
    match method {
        ArMethod::Validated => ArMethod::Trend {
            window: RegParams::default().radius,
            damping: 1.0,
        },
        m => m,
    }
}

/// The largest value of `a` (`w × h`) in each `(2r+1)²` square (inside the map).
fn max_filter(a: &[f32], w: usize, h: usize, r: usize) -> Vec<f32> {
    let mut tmp = vec![0f32; a.len()];
    for y in 0..h {
        for x in 0..w {
            let (x0, x1) = (x.saturating_sub(r), (x + r + 1).min(w));
            tmp[y * w + x] = a[y * w + x0..y * w + x1]
                .iter()
                .fold(0f32, |m, &v| m.max(v));
        }
    }
    let mut out = vec![0f32; a.len()];
    for y in 0..h {
        let (y0, y1) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            out[y * w + x] = (y0..y1).fold(0f32, |m, yy| m.max(tmp[yy * w + x]));
        }
    }
    out
}

/// How far beyond the scales a vehicle was observed at (its usable frames
/// and its keys) its path goes on: a factor on the window's size, the same
/// as the traffic engine's ([`crate::scenario::traffic::SCALE_EXTENSION`]).
pub const PATH_SCALE_EXTENSION: f64 = crate::scenario::traffic::SCALE_EXTENSION;

/// The part of `t`'s drawable path where the vehicle is drawn: from its
/// keys and usable frames (`usable`, indices into `t.crops`) outward for as
/// long as the window's size (the root of its area) stays within
/// [`PATH_SCALE_EXTENSION`] of the observed sizes. The fitted path runs on
/// to the picture's edge, where a receding car shrinks to a few pixels
/// (uk-motorway-cctv's car-1 to 8×5 px, 13 times smaller than its keys)
/// or its straight line leaves a bending road.
pub fn plausible_path(t: &Track, usable: &[usize]) -> (i64, i64) {
    let size = |w: [f64; 4]| ((w[2] - w[0]).max(0.0) * (w[3] - w[1]).max(0.0)).sqrt();
    let (k0, k1) = t.key_span();
    let mut lo = k0;
    let mut hi = k1;
    let (mut smin, mut smax) = (f64::INFINITY, 0f64);
    for k in &t.keys {
        let s = size(k.window);
        (smin, smax) = (smin.min(s), smax.max(s));
    }
    for &i in usable {
        let c = &t.crops[i];
        let s = size(c.window);
        (smin, smax) = (smin.min(s), smax.max(s));
        (lo, hi) = (lo.min(c.frame), hi.max(c.frame));
    }
    let (lo_s, hi_s) = (smin / PATH_SCALE_EXTENSION, smax * PATH_SCALE_EXTENSION);
    let plausible = |f: i64| {
        t.fit
            .window(f as f64)
            .is_some_and(|w| (lo_s..=hi_s).contains(&size(w)))
    };
    let (lo, hi) = (lo.max(t.path.0), hi.min(t.path.1));
    let (mut p0, mut p1) = (lo, hi);
    while p0 > t.path.0 && plausible(p0 - 1) {
        p0 -= 1;
    }
    while p1 < t.path.1 && plausible(p1 + 1) {
        p1 += 1;
    }
    (p0, p1)
}

/// The first `k` coefficients over `path`: the PCA's where fitted, linear
/// between fitted frames, extrapolated by the AR model outside.
fn coefficient_track(
    t: &Track,
    path: (i64, i64),
    fit: &[usize],
    p: &Pca,
    k: usize,
    opts: &AnalyzeOptions,
) -> Vec<Vec<f32>> {
    let (p0, p1) = path;
    let len = (p1 - p0 + 1) as usize;
    let mut track: Vec<Option<Vec<f32>>> = vec![None; len];
    for (j, &i) in fit.iter().enumerate() {
        let f = t.crops[i].frame;
        track[(f - p0) as usize] = Some(p.coeffs[j][..k].to_vec());
    }
    let known: Vec<usize> = (0..len).filter(|&i| track[i].is_some()).collect();
    let (first, last) = (known[0], known[known.len() - 1]);
    for pair in known.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        for i in a + 1..b {
            let f = (i - a) as f32 / (b - a) as f32;
            let (ca, cb) = (
                track[a].clone().unwrap_or_default(),
                track[b].clone().unwrap_or_default(),
            );
            track[i] = Some(
                ca.iter()
                    .zip(&cb)
                    .map(|(x, y)| x * (1.0 - f) + y * f)
                    .collect(),
            );
        }
    }
    let seq: Vec<Vec<f32>> = (first..=last).filter_map(|i| track[i].clone()).collect();
    if last + 1 < len {
        let fwd = extrapolate_with(&seq, len - 1 - last, opts.extrapolation, 0.1);
        for (j, c) in fwd.into_iter().enumerate() {
            track[last + 1 + j] = Some(c);
        }
    }
    if first > 0 {
        let bwd = extrapolate_backward(&seq, first, opts.extrapolation, 0.1);
        for (j, c) in bwd.into_iter().enumerate() {
            track[j] = Some(c);
        }
    }
    track
        .into_iter()
        .map(|c| c.unwrap_or_else(|| vec![0.0; k]))
        .collect()
}

/// Move the time origin of the rationals from `t_ref` (fractional) to the
/// model's integer `t_ref`: with `t = t' + d`, `(p t + q)/(1 + r t)` =
/// `(p t' + (q + p d)) / ((1 + r d) + r t')`, divided through by `1 + r d`.
fn rebase(mut vm: VehicleModel, fit_ref: f64) -> VehicleModel {
    let d = vm.t_ref as f64 - fit_ref;
    for c in vm.traj.iter_mut() {
        let [p, q, r] = *c;
        let den = 1.0 + r * d;
        *c = [p / den, (q + p * d) / den, r / den];
    }
    vm
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn correction_track_interpolates_and_extrapolates() {
        let reg = [[1.0, 0.0, 0.0, -2.0], [3.0, 0.0, 0.0, 2.0]];
        let hold = correction_track(&[12, 14], &reg, 10, 7, ArMethod::RepeatLast);
        assert_eq!(hold.len(), 7);
        // Frames 10..=16: held before 12, exact at 12 and 14, linear between, held after.
        assert_eq!(hold[0], [1.0, 0.0, 0.0, -2.0]);
        assert_eq!(hold[2], [1.0, 0.0, 0.0, -2.0]);
        assert_eq!(hold[3], [2.0, 0.0, 0.0, 0.0]);
        assert_eq!(hold[4], [3.0, 0.0, 0.0, 2.0]);
        assert_eq!(hold[6], [3.0, 0.0, 0.0, 2.0]);
        let mean = correction_track(&[12, 14], &reg, 10, 7, ArMethod::Mean);
        assert_eq!(mean[0], [2.0, 0.0, 0.0, 0.0]);
        assert_eq!(mean[6], [2.0, 0.0, 0.0, 0.0]);
        // A track shorter than the registered span is cut to it.
        assert_eq!(
            correction_track(&[12, 14], &reg, 13, 1, ArMethod::Mean).len(),
            1
        );
        let none = [[0.0; 4]; 2];
        assert!(correction_track(&[12, 14], &none, 10, 7, ArMethod::Mean).is_empty());
        assert!(correction_track(&[], &[], 10, 7, ArMethod::Mean).is_empty());
    }
}
