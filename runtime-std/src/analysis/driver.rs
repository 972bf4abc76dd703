//! The offline analysis: a video plus keys → a [`SceneModel`] (then a pack),
//! METHOD.md step by step.
//!
//! 1. Pass 1 over the video ([`passes::median_pass`]): per-pixel temporal
//!    median of every plane.
//! 2. The keys, from a [`KeySource`] (an annotation file today), checked
//!    against the video.
//! 3. Trajectories ([`Track::fit`]): the rational fit of each vehicle's key
//!    windows (joint fit with a shared denominator by default), its drawable
//!    path.
//! 4. Pass 2 ([`passes::window_pass`]): the occlusion map, and a crop of
//!    every vehicle's window in every frame of its path (a few MB per
//!    vehicle: the video is streamed, never held whole).
//! 5. Per vehicle ([`vehicle::model_vehicle`]): masks, sprites, shadow maps,
//!    PCA, the coefficient track.
//! 6. The occlusion map kept only where a vehicle body passes.

use crate::analysis::coverage::sweep;
use crate::analysis::keys::{AnnotationFile, KeySource, VideoFacts};
use crate::analysis::passes::{self, Background};
use crate::analysis::track::Track;
use crate::analysis::vehicle::{model_vehicle, FrameSample};
use crate::analysis::{AnalyzeError, AnalyzeOptions};
use crate::annotation::Annotations;
use crate::io::{self as video, OpenOptions};
use crate::scene::model::SceneModel;
use std::path::Path;

/// Per-vehicle facts for the summary and the accuracy reports.
#[derive(Clone, Debug)]
pub struct VehicleReport {
    /// Name.
    pub name: String,
    /// Frames used in the PCA.
    pub used: usize,
    /// Frames of the track extrapolated or interpolated instead.
    pub extrapolated: usize,
    /// Frames held back (see [`AnalyzeOptions::holdout`]).
    pub held_back: Vec<i64>,
    /// Usable frames (window inside, clear of occluders, not repeats), in order.
    pub usable: Vec<i64>,
    /// Frames between its first and last key that repeat the previous one
    /// (left out of the PCA, the trajectory fit and the registration).
    pub repeated: usize,
    /// Components kept.
    pub k: usize,
    /// Fraction of the energy they retain.
    pub energy: f64,
    /// RMS residual of the trajectory fit at the keys, pixels.
    pub fit_rms: f64,
    /// The trajectory fit used (joint or independent).
    pub fit: crate::analysis::FitKind,
    /// The key the fitted window passes farthest from (`t` is its frame).
    pub worst_key: crate::analysis::trajectory_fit::KeyResidual,
    /// Every fit tried, in the order tried: its worst key, or why a fit
    /// that exists was not kept.
    pub fits_tried: Vec<(
        crate::analysis::FitKind,
        Result<
            crate::analysis::trajectory_fit::KeyResidual,
            crate::analysis::trajectory_fit::FitError,
        >,
    )>,
    /// Whether a shadow map was modelled.
    pub shadow: bool,
}

/// The result of an analysis.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The scene model (quantise it with `scene::writer`).
    pub model: SceneModel,
    /// How the lanes and ground plane were found (`None`: the paths gave
    /// no vanishing point, and the pack has no road).
    pub road: Option<crate::analysis::road::RoadReport>,
    /// Per vehicle.
    pub vehicles: Vec<VehicleReport>,
    /// The computed (or given) occlusion map over the whole frame, whether or
    /// not it is stored.
    pub occlusion: Vec<bool>,
    /// Pixels some vehicle body covers (over half) in some frame: the
    /// region where the occlusion map has an effect.
    pub swept: Vec<bool>,
    /// Noise sigma and threshold the occlusion rule used (grey levels).
    pub occlusion_threshold: Option<f64>,
    /// Frames in the input.
    pub frames: usize,
    /// Input frames that repeat the previous one ([`crate::analysis::repeat`]).
    pub repeated: Vec<usize>,
    /// Bytes the median held.
    pub median_bytes: usize,
    /// The keys the models were built from, as the key source gave them.
    pub keys: Annotations,
    /// Per vehicle, its PCA frames' appearance vectors (empty unless
    /// [`AnalyzeOptions::keep_samples`]).
    pub samples: Vec<Vec<FrameSample>>,
}

/// Progress reporting hooks (the CLI shows bars; tests pass `()`).
pub trait Progress {
    /// A step with `len` units begins.
    fn start(&mut self, _step: &str, _len: Option<u64>) {}
    /// `n` units done.
    fn advance(&mut self, _n: u64) {}
    /// The step is done.
    fn finish(&mut self) {}
}

impl Progress for () {}

/// Read a hand-edited occlusion map: a grey (or RGB) PNG of the frame size,
/// ≥ 128 = static.
pub fn read_occlusion_png(file: &Path, w: usize, h: usize) -> Result<Vec<bool>, AnalyzeError> {
    let err = |fault: String| AnalyzeError::OcclusionMap {
        file: file.to_path_buf(),
        fault,
    };
    let f = video::read_png(file).map_err(|e| err(e.to_string()))?;
    if f.width != w || f.height != h {
        return Err(err(format!(
            "occlusion map is {}x{}, the video is {w}x{h}",
            f.width, f.height
        )));
    }
    Ok(f.planes[0].iter().map(|&v| v >= 128).collect())
}

/// Run the analysis of `input` with the keys of the annotation file
/// `annotations` (read and validated before the first pass).
pub fn analyze(
    input: &Path,
    annotations: &Path,
    opts: &AnalyzeOptions,
    progress: &mut dyn Progress,
) -> Result<Analysis, AnalyzeError> {
    let mut keys = AnnotationFile::open(annotations)?;
    analyze_with(input, &mut keys, opts, progress)
}

/// Run the analysis of `input` with keys from `keys`.
pub fn analyze_with(
    input: &Path,
    keys: &mut dyn KeySource,
    opts: &AnalyzeOptions,
    progress: &mut dyn Progress,
) -> Result<Analysis, AnalyzeError> {
    let open = OpenOptions {
        fps_override: opts.fps,
        ..OpenOptions::default()
    };
    let bg = passes::median_pass(input, &open, progress)?;
    let (w, h) = (bg.info.width, bg.info.height);
    let ann = keys.keys(&VideoFacts {
        input,
        open: &open,
        info: &bg.info,
        frames: bg.frames,
        background: &bg.frame,
    })?;
    let drawn = grow_windows(&ann, opts.window_margin);
    let mut tracks = drawn
        .vehicles
        .iter()
        .map(|v| Track::fit(v, keys.origin(), opts, w, h, &bg.repeats))
        .collect::<Result<Vec<_>, _>>()?;
    let pass = passes::window_pass(input, &open, &bg, &mut tracks, opts, progress)?;
    let occlusion = match &opts.occlusion_map {
        Some(file) => read_occlusion_png(file, w, h)?,
        None => pass.occlusion,
    };
    let (vehicles, reports, swept, samples) =
        model_vehicles(&tracks, &bg, &occlusion, opts, keys.origin(), progress)?;
    let stored = stored_occlusion(&occlusion, &swept, opts, w, h);
    let luma = crate::analysis::road::luma_of(&bg.frame);
    let (road, road_report) =
        match crate::analysis::road::find_road_on(&vehicles, Some(&luma), w, h, ann.road) {
            Some((r, rep)) => (Some(r), Some(rep)),
            None => (None, None),
        };
    let model = SceneModel {
        layout: bg.info.layout,
        width: w,
        height: h,
        fps: bg.info.fps,
        source_frames: bg.frames as u32,
        background: bg.frame,
        occlusion: stored,
        vehicles,
        road,
        exposure: pass.exposure.iter().map(|&g| g as f32).collect(),
    };
    Ok(Analysis {
        model,
        road: road_report,
        vehicles: reports,
        occlusion,
        swept,
        occlusion_threshold: pass.threshold,
        frames: bg.frames,
        repeated: (0..bg.frames).filter(|&f| bg.repeats[f]).collect(),
        median_bytes: bg.median_bytes,
        keys: ann,
        samples,
    })
}

/// The keys with every window grown by `margin` pixels on each side: the
/// window the replay draws. A vehicle changes the picture a few pixels past
/// a hand-drawn window (its soft shadow and blur, the codec's ringing around
/// it), so the drawn window reaches past it and its shadow map fades to 1
/// over the margin ([`crate::analysis::appearance`]) where the road is back
/// to the background. Masks stay as drawn (a key without one has its mask
/// proposed inside the grown window). A window on the frame's edge grows
/// past it; its frames stay usable ([`crate::analysis::coverage`]).
pub fn grow_windows(ann: &Annotations, margin: f64) -> Annotations {
    let mut out = ann.clone();
    if margin <= 0.0 {
        return out;
    }
    for v in &mut out.vehicles {
        for k in &mut v.keys {
            let [x0, y0, x1, y1] = k.window;
            k.window = [x0 - margin, y0 - margin, x1 + margin, y1 + margin];
        }
    }
    out
}

/// Every track's model and report, the pixels their bodies sweep, and the
/// samples kept for measurement.
#[allow(clippy::type_complexity)]
fn model_vehicles(
    tracks: &[Track],
    bg: &Background,
    occlusion: &[bool],
    opts: &AnalyzeOptions,
    origin: &Path,
    progress: &mut dyn Progress,
) -> Result<
    (
        Vec<crate::scene::model::VehicleModel>,
        Vec<VehicleReport>,
        Vec<bool>,
        Vec<Vec<FrameSample>>,
    ),
    AnalyzeError,
> {
    let (w, h, frames) = (bg.info.width, bg.info.height, bg.frames);
    progress.start(
        "vehicle models (masks, shadows, PCA)",
        Some(tracks.len() as u64),
    );
    let mut vehicles = Vec::new();
    let mut reports = Vec::new();
    let mut swept = vec![false; w * h];
    let mut kept = Vec::new();
    for t in tracks {
        let (vm, rep, samples) = model_vehicle(t, &bg.frame, occlusion, &bg.repeats, opts, origin)?;
        kept.push(samples);
        for f in vm.path.0.max(0)..=vm.path.1.min(frames as i64 - 1) {
            if let Some(win) = vm.window(f as f64) {
                let c = vm.coeffs_at(f as f64, 0);
                let rec = vm.reconstruct(&c);
                let poly: Vec<[f64; 2]> = (0..vm.vertices)
                    .map(|j| [rec[2 * j], rec[2 * j + 1]])
                    .collect();
                sweep(&mut swept, w, h, win, &poly);
            }
        }
        vehicles.push(vm);
        reports.push(rep);
        progress.advance(1);
    }
    progress.finish();
    Ok((vehicles, reports, swept, kept))
}

/// The occlusion map as stored: only static pixels where a vehicle body
/// passes matter (elsewhere drawing the background on top changes nothing);
/// a computed map is opened to drop the thin static slivers along path
/// edges where a dark body part over dark road never departed from the
/// background (a hand-edited map is kept as given). No map at all when
/// nothing is left.
fn stored_occlusion(
    occlusion: &[bool],
    swept: &[bool],
    opts: &AnalyzeOptions,
    w: usize,
    h: usize,
) -> Option<Vec<bool>> {
    let stored: Vec<bool> = occlusion.iter().zip(swept).map(|(&s, &u)| s && u).collect();
    let stored = match opts.occlusion_map {
        Some(_) => stored,
        None => crate::analysis::morph::open(&stored, w, h, 1),
    };
    stored.iter().any(|&s| s).then_some(stored)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::annotation::{Key, VehicleAnnotation};

    #[test]
    fn grown_windows_keep_their_masks() {
        let mask = vec![[12.0, 22.0], [18.0, 22.0], [18.0, 28.0]];
        let ann = Annotations {
            vehicles: vec![VehicleAnnotation {
                name: "car".into(),
                keys: vec![Key {
                    frame: 3,
                    window: [10.0, 20.0, 30.0, 35.0],
                    mask: Some(mask.clone()),
                }],
            }],
            road: Default::default(),
        };
        let g = grow_windows(&ann, 2.0);
        assert_eq!(g.vehicles[0].keys[0].window, [8.0, 18.0, 32.0, 37.0]);
        assert_eq!(g.vehicles[0].keys[0].mask, Some(mask));
        assert_eq!(grow_windows(&ann, 0.0), ann);
    }
}
