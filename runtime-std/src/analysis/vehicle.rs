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
use crate::analysis::ar::{extrapolate_backward, extrapolate_with};
use crate::analysis::coverage::usable;
use crate::analysis::crop::{to_grid, Crop};
use crate::analysis::mask::propose_mask;
use crate::analysis::pca::{choose_k, pca, Pca};
use crate::analysis::polygon::{correspond, interpolate, normalize};
use crate::analysis::track::Track;
use crate::analysis::{AnalyzeError, AnalyzeOptions, VehicleReport};
use crate::io::{Frame, Layout};
use crate::scene::model::VehicleModel;
use lanesprite_core::resample::Resample;
use std::path::Path;

/// Key polygons, window-normalised, in correspondence, at their frames.
pub type TimedPolygons = Vec<(f64, Vec<[f64; 2]>)>;

/// The model of the vehicle of track `t` and its report.
pub fn model_vehicle(
    t: &Track,
    background: &Frame,
    occlusion: &[bool],
    frames: usize,
    opts: &AnalyzeOptions,
    origin: &Path,
) -> Result<(VehicleModel, VehicleReport), AnalyzeError> {
    let fault = |fault: String| AnalyzeError::Fit {
        file: origin.to_path_buf(),
        vehicle: t.name.clone(),
        fault,
    };
    let (cw, ch) = common_size(t, background.layout, opts.max_common);
    let timed = key_polygons(t, background);
    let nv = timed.first().map_or(4, |p| p.1.len()).max(3);

    let usable_frames = usable_frames(t, &timed, background, occlusion, frames, opts);
    if usable_frames.is_empty() {
        return Err(AnalyzeError::NoUsableFrames {
            file: origin.to_path_buf(),
            vehicle: t.name.clone(),
        });
    }
    let n_hold = ((usable_frames.len() as f64) * opts.holdout).floor() as usize;
    let n_hold = n_hold.min(usable_frames.len().saturating_sub(1));
    let (fit_frames, held) = usable_frames.split_at(usable_frames.len() - n_hold);

    let (samples, has_shadow) =
        appearance_samples(t, fit_frames, background, &timed, (cw, ch), opts);
    let weights = pca_weights(samples[0].len(), nv, (cw, ch), has_shadow, opts);
    let p =
        pca(&samples, &weights, opts.levels.max(1) * 4).map_err(|e| fault(format!("PCA: {e}")))?;
    let k = choose_k(&p.eigenvalues, opts.energy, opts.levels).min(p.basis.len());
    let kept: f64 = p.eigenvalues[..k].iter().sum();
    let energy = if p.total_energy > 0.0 {
        kept / p.total_energy
    } else {
        1.0
    };
    let coeffs = coefficient_track(t, fit_frames, &p, k, opts);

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
        path: t.path,
        observed,
        track_first: t.path.0,
        mean: p.mean,
        basis: p.basis[..k].to_vec(),
        eigenvalues: p.eigenvalues[..k].to_vec(),
        coeffs,
    };
    // The fit's t_ref may be fractional; re-express the rationals about an integer t_ref.
    let vm = rebase(vm, t.fit.t_ref);
    let rep = VehicleReport {
        name: t.name.clone(),
        used: fit_frames.len(),
        extrapolated: len - fit_frames.len(),
        held_back: held.iter().map(|&i| t.crops[i].frame).collect(),
        usable: usable_frames.iter().map(|&i| t.crops[i].frame).collect(),
        k,
        energy,
        fit_rms: t.fit.rms_residual,
        shadow: has_shadow,
    };
    Ok((vm, rep))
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
/// occluders, and near the keys (the fit is only trusted a little beyond
/// them).
fn usable_frames(
    t: &Track,
    timed: &TimedPolygons,
    background: &Frame,
    occlusion: &[bool],
    frames: usize,
    opts: &AnalyzeOptions,
) -> Vec<usize> {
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
                && usable(
                    c.window,
                    &interpolate(timed, c.frame as f64),
                    occlusion,
                    w,
                    h,
                )
        })
        .map(|(i, _)| i)
        .collect()
}

/// The appearance vectors of the frames `fit` (indices into `t.crops`), and
/// whether the vehicle casts a shadow (most frames show one); without one
/// the shadow part is dropped from every vector.
fn appearance_samples(
    t: &Track,
    fit: &[usize],
    background: &Frame,
    timed: &TimedPolygons,
    (cw, ch): (usize, usize),
    opts: &AnalyzeOptions,
) -> (Vec<Vec<f32>>, bool) {
    let mut samples = Vec::new();
    let mut shadow_votes = 0usize;
    for &i in fit {
        let c = &t.crops[i];
        let (s, dark) = appearance_vector(
            c.frame as f64,
            c.window,
            &c.planes,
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

/// PCA weight per element of a `v_len` vector: polygon coordinates
/// `polygon_weight · max(W, H)` (a normalised unit is the window), pixels 1,
/// shadow ratios `shadow_weight`.
fn pca_weights(
    v_len: usize,
    nv: usize,
    (cw, ch): (usize, usize),
    has_shadow: bool,
    opts: &AnalyzeOptions,
) -> Vec<f32> {
    let mut weights = vec![1.0f32; v_len];
    for x in weights.iter_mut().take(2 * nv) {
        *x = (opts.polygon_weight * cw.max(ch) as f64) as f32;
    }
    if has_shadow {
        for x in weights.iter_mut().skip(v_len - cw * ch) {
            *x = opts.shadow_weight as f32;
        }
    }
    weights
}

/// The first `k` coefficients over the whole path: the PCA's where fitted,
/// linear between fitted frames, extrapolated by the AR model outside.
fn coefficient_track(
    t: &Track,
    fit: &[usize],
    p: &Pca,
    k: usize,
    opts: &AnalyzeOptions,
) -> Vec<Vec<f32>> {
    let (p0, p1) = t.path;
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
