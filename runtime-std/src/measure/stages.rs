//! The loss of a replay stage by stage: where, between the real frame and
//! the pack rendered by the core, the accuracy goes (issue 11's table).
//!
//! Each vehicle is drawn alone over the median background and scored in the
//! windows of its keys' exact per-coordinate fit, each coordinate rounded to
//! a whole pixel, every frame from the first to the last key: the windows
//! the shared scorer (`../shared/reference/replay_psnr.py`) uses, computed
//! here from the keys alone, independently of the analysis' own fit.

use crate::analysis::trajectory_fit::{fit_independent, TimedWindow};
use crate::analysis::Analysis;
use crate::io::{self as video, Layout, OpenOptions, VideoError};
use crate::measure::eval::{score_box, Score};
use crate::measure::reference;
use crate::scene::model::VehicleModel;
use lanesprite_core::exposure::expose_band;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{render_frame, scratch_words, Band, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;
use std::path::Path;

/// One stage of the analysis and render chain, scored on its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// The median background alone.
    Background,
    /// The frame's luma taken to the common grid and drawn back into its
    /// window with no mask and no shadow: the resampling round trip, and
    /// where the window lies against the keys' box.
    RoundTrip,
    /// The frame's own appearance vector (mask, filled sprite, shadow map)
    /// drawn without the PCA: what the representation can reach.
    Sample,
    /// The f64 model at `K` levels (`usize::MAX` = all).
    Model(usize),
    /// The pack through the fixed-point core at `K` levels.
    Pack(usize),
}

/// The windows of an annotated vehicle by the keys alone: the paper's
/// per-coordinate rational fit (exact for three keys), each coordinate
/// rounded to a whole pixel and clipped to the `w × h` frame, for every
/// frame from the first to the last key; boxes under 2 px wide or high are
/// left out.
pub fn key_boxes(keys: &[crate::annotation::Key], w: usize, h: usize) -> Vec<(i64, [usize; 4])> {
    let (Some(first), Some(last)) = (keys.first(), keys.last()) else {
        return Vec::new();
    };
    let timed: Vec<TimedWindow> = keys
        .iter()
        .map(|k| TimedWindow {
            t: k.frame as f64,
            window: k.window,
        })
        .collect();
    let (k0, k1) = (first.frame as i64, last.frame as i64);
    let Ok(fit) = fit_independent(&timed, (k0 as f64, k1 as f64)) else {
        return Vec::new();
    };
    (k0..=k1)
        .filter_map(|f| {
            let win = fit.window(f as f64)?;
            let c = |v: f64, hi: usize| (v.round().max(0.0) as usize).min(hi);
            let b = [c(win[0], w), c(win[1], h), c(win[2], w), c(win[3], h)];
            (b[2] >= b[0] + 2 && b[3] >= b[1] + 2).then_some((f, b))
        })
        .collect()
}

/// Scores `[stage][vehicle]` of `analysis` (run with
/// [`crate::analysis::AnalyzeOptions::keep_samples`] for the sample stages)
/// against `input`, `pack` being its model quantised. A frame without a
/// sample (not usable) has nothing drawn in the sample stages.
pub fn stage_scores(
    analysis: &Analysis,
    pack: &[u8],
    input: &Path,
    fps: Option<(u32, u32)>,
    stages: &[Stage],
) -> Result<Vec<Vec<Score>>, VideoError> {
    let model = &analysis.model;
    let pack =
        ScenePack::parse(pack).map_err(|e| VideoError::malformed(input, format!("pack: {e}")))?;
    let (w, h) = (model.width, model.height);
    let n = model.vehicles.len();
    let boxes: Vec<Vec<(i64, [usize; 4])>> = model
        .vehicles
        .iter()
        .map(|vm| {
            analysis
                .keys
                .vehicle(&vm.name)
                .map_or_else(Vec::new, |a| key_boxes(&a.keys, w, h))
        })
        .collect();
    let mut src = video::open_with(
        input,
        &OpenOptions {
            fps_override: fps,
            ..OpenOptions::default()
        },
    )?;
    let mut scores = vec![vec![Score::default(); n]; stages.len()];
    let mut buf = vec![0u8; pack.layout().frame_bytes(w, h)];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    let bg = &model.background;
    let mut f = 0i64;
    while let Some(frame) = src.next_frame()? {
        let real = &frame.planes[0];
        for v in 0..n {
            let Ok(bi) = boxes[v].binary_search_by_key(&f, |b| b.0) else {
                continue;
            };
            let bx = boxes[v][bi].1;
            let vm = &model.vehicles[v];
            let sample = analysis
                .samples
                .get(v)
                .and_then(|s| s.iter().find(|s| s.frame == f));
            let inst = [Instance::replay(v as u16, 0, 0)];
            // A replay is drawn at its source frame's exposure.
            let gain = model.exposure.get(f as usize).map_or(1.0, |&g| g as f64);
            for (s, stage) in stages.iter().enumerate() {
                let drawn: Vec<u8> = match *stage {
                    Stage::Background => bg.planes[0].clone(),
                    Stage::RoundTrip | Stage::Sample => {
                        let mut out = bg.clone();
                        if let Some(smp) = sample {
                            let rec: Vec<f64> = if *stage == Stage::Sample {
                                smp.vector.iter().map(|&x| x as f64).collect()
                            } else {
                                round_trip_vector(vm, model.layout, &smp.luma)
                            };
                            reference::draw_vector(
                                model,
                                vm,
                                &rec,
                                smp.window,
                                Resample::Bicubic,
                                &mut out,
                            );
                        }
                        reference::expose(&mut out, gain);
                        out.planes.swap_remove(0)
                    }
                    Stage::Model(k) => {
                        let mut out =
                            reference::render(model, &inst, f as u64, k, Resample::Bicubic);
                        reference::expose(&mut out, gain);
                        out.planes.swap_remove(0)
                    }
                    Stage::Pack(k) => {
                        let opts = RenderOptions {
                            levels: k,
                            resample: Resample::Bicubic,
                            fill_background: true,
                            lod: None,
                            ..RenderOptions::default()
                        };
                        if render_frame(&pack, &inst, f as u64, &opts, &mut buf, &mut scratch)
                            .is_err()
                        {
                            continue;
                        }
                        if let Some(g) = pack.exposure(f as u64) {
                            let data = &mut buf[..];
                            expose_band(&pack, Band { y0: 0, y1: h, data }, i32::from(g));
                        }
                        buf[..w * h].to_vec()
                    }
                };
                scores[s][v].add(&score_box(&drawn, real, w, bx));
            }
        }
        f += 1;
    }
    Ok(scores)
}

/// An appearance vector that draws `luma` (the common grid) over the whole
/// window: a polygon well beyond it, chroma neutral, no shadow.
fn round_trip_vector(vm: &VehicleModel, layout: Layout, luma: &[f32]) -> Vec<f64> {
    let mut rec = vec![0.0; vm.elements(layout)];
    let corners = [[-1.0, -1.0], [2.0, -1.0], [2.0, 2.0], [-1.0, 2.0]];
    for j in 0..vm.vertices {
        let c = corners[j.min(3)];
        rec[2 * j] = c[0];
        rec[2 * j + 1] = c[1];
    }
    for (o, &l) in rec[vm.plane_range(layout, 0)].iter_mut().zip(luma) {
        *o = l as f64;
    }
    for p in 1..layout.planes() {
        rec[vm.plane_range(layout, p)]
            .iter_mut()
            .for_each(|x| *x = 128.0);
    }
    if let Some(r) = vm.shadow_range(layout) {
        rec[r].iter_mut().for_each(|x| *x = 1.0);
    }
    rec
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::annotation::Key;

    #[test]
    fn key_boxes_pass_through_the_keys_and_clip() {
        let key = |frame: u32, window: [f64; 4]| Key {
            frame,
            window,
            mask: None,
        };
        let keys = [
            key(10, [100.2, 20.0, 120.4, 30.0]),
            key(20, [80.0, 40.0, 110.0, 60.0]),
            key(30, [-20.0, 90.0, 40.0, 150.0]),
        ];
        let b = key_boxes(&keys, 320, 120);
        assert_eq!(b.len(), 21);
        assert_eq!(b[0], (10, [100, 20, 120, 30]));
        assert_eq!(b[10], (20, [80, 40, 110, 60]));
        assert_eq!(b[20], (30, [0, 90, 40, 120]));
        assert!(key_boxes(&[], 320, 240).is_empty());
    }
}
