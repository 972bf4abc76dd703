//! The offline analysis: a video plus key-frame annotations → a [`SceneModel`]
//! (then a pack), METHOD.md step by step.
//!
//! 1. Pass 1 over the video: per-pixel temporal median of every plane.
//! 2. Trajectories: the rational fit of each vehicle's key windows (joint
//!    fit with a shared denominator by default), its drawable path.
//! 3. Pass 2: the occlusion map, and a crop of every vehicle's window in
//!    every frame of its path (a few MB per vehicle: the video is streamed,
//!    never held whole).
//! 4. Per vehicle: key polygons put into correspondence (Kent) and
//!    interpolated in time (proposed from the background difference where a
//!    key has none); per usable frame (window inside the frame, clear of
//!    occluders) the polygon, the sprite with its surroundings blurred out,
//!    and the shadow map, all on the common grid; PCA; coefficients of the
//!    cut-off frames extrapolated by a stable AR model.

use crate::analysis::ar::{extrapolate_backward, extrapolate_with, ArMethod};
use crate::analysis::crop::{blur_out, to_grid, Crop};
use crate::analysis::mask::{propose_mask, rasterize_soft};
use crate::analysis::median::{MedianBuilder, MedianMode};
use crate::analysis::occlusion::{OcclusionBuilder, OcclusionParams};
use crate::analysis::pca::{choose_k, pca};
use crate::analysis::polygon::{correspond, interpolate, normalize};
use crate::analysis::trajectory_fit::{fit_independent, fit_joint, Key, TrajectoryFit};
use crate::annotation::{self, Annotations};
use crate::io::{self as video, Frame, Layout, OpenOptions, VideoError};
use crate::limits::MAX_VIDEO_FRAMES;
use crate::scene::model::{SceneModel, VehicleModel};
use lanesprite_core::resample::Resample;
use std::fmt;
use std::path::{Path, PathBuf};

/// Which trajectory fit to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FitKind {
    /// One denominator for the four coordinates (a point moving uniformly
    /// in 3-D seen by a pinhole camera): the physically right model.
    #[default]
    Joint,
    /// The paper's independent fit per coordinate.
    Independent,
}

/// Everything `analyze` can be told.
#[derive(Clone, Debug)]
pub struct AnalyzeOptions {
    /// Most PCA levels kept per vehicle.
    pub levels: usize,
    /// Retained-energy fraction that chooses K (then capped by `levels`).
    pub energy: f64,
    /// Trajectory fit.
    pub fit: FitKind,
    /// Resampler from window to common grid.
    pub resample: Resample,
    /// Coefficient extrapolation for cut-off frames.
    pub extrapolation: ArMethod,
    /// Occlusion-map rule.
    pub occlusion: OcclusionParams,
    /// A hand-edited occlusion map (PNG, ≥ 128 = static) instead of the computed one.
    pub occlusion_map: Option<PathBuf>,
    /// Frame-rate override for inputs whose header is wrong.
    pub fps: Option<(u32, u32)>,
    /// Largest common sprite width or height.
    pub max_common: usize,
    /// Model shadows (shadow maps) where a vehicle casts one.
    pub shadows: bool,
    /// Blend the shadow map to 1 over this fraction of the window at its
    /// border (0 = off): hides the seam where the road outside the window
    /// differs from the median.
    pub feather: f64,
    /// PCA weight of one polygon coordinate, in common-grid pixels (a 1 px
    /// vertex error weighs as much as this many grey levels).
    pub polygon_weight: f64,
    /// PCA weight of a shadow ratio (1.0 = no change) in grey levels.
    pub shadow_weight: f64,
    /// How far beyond the first and last key (as a fraction of their span)
    /// frames are used for the PCA; further out the extrapolated trajectory
    /// is not trusted to find the vehicle, and coefficients are extrapolated.
    pub key_margin: f64,
    /// Hold back the last fraction of each vehicle's usable frames from the
    /// PCA and extrapolate them instead (for measuring extrapolation).
    pub holdout: f64,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            levels: 20,
            energy: 0.9999,
            fit: FitKind::Joint,
            resample: Resample::Bicubic,
            extrapolation: ArMethod::BurgDiff {
                order: 3,
                damping: 0.9,
            },
            occlusion: OcclusionParams {
                frac: 0.002,
                ..OcclusionParams::default()
            },
            occlusion_map: None,
            fps: None,
            max_common: 192,
            shadows: true,
            feather: 0.0,
            polygon_weight: 4.0,
            shadow_weight: 64.0,
            key_margin: 0.1,
            holdout: 0.0,
        }
    }
}

/// Why an analysis failed. Every variant names its file.
#[derive(Debug)]
pub enum AnalyzeError {
    /// The video could not be read.
    Video(VideoError),
    /// The annotations are broken or do not fit the video.
    Annotation(annotation::AnnotationError),
    /// A vehicle's trajectory could not be fitted.
    Fit {
        /// Annotation file.
        file: PathBuf,
        /// Vehicle.
        vehicle: String,
        /// What went wrong.
        fault: String,
    },
    /// A vehicle has no frame to build a model from.
    NoUsableFrames {
        /// Annotation file.
        file: PathBuf,
        /// Vehicle.
        vehicle: String,
    },
    /// The hand-edited occlusion map is unreadable or of the wrong size.
    OcclusionMap {
        /// The map file.
        file: PathBuf,
        /// What went wrong.
        fault: String,
    },
    /// The video is empty.
    EmptyVideo(PathBuf),
}

impl fmt::Display for AnalyzeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalyzeError::Video(e) => write!(f, "{e}"),
            AnalyzeError::Annotation(e) => write!(f, "{e}"),
            AnalyzeError::Fit { file, vehicle, fault } => {
                write!(f, "{}: vehicle \"{vehicle}\": trajectory fit failed: {fault}", file.display())
            }
            AnalyzeError::NoUsableFrames { file, vehicle } => write!(
                f,
                "{}: vehicle \"{vehicle}\": no frame where its window is inside the picture and clear of occluders",
                file.display()
            ),
            AnalyzeError::OcclusionMap { file, fault } => write!(f, "{}: {fault}", file.display()),
            AnalyzeError::EmptyVideo(p) => write!(f, "{}: the video has no frames", p.display()),
        }
    }
}

impl std::error::Error for AnalyzeError {}

impl AnalyzeError {
    /// Whether it is the input's fault (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        match self {
            AnalyzeError::Video(e) => e.is_bad_input(),
            _ => true,
        }
    }
}

impl From<VideoError> for AnalyzeError {
    fn from(e: VideoError) -> Self {
        AnalyzeError::Video(e)
    }
}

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
    /// Usable frames (window inside, clear of occluders), in order.
    pub usable: Vec<i64>,
    /// Components kept.
    pub k: usize,
    /// Fraction of the energy they retain.
    pub energy: f64,
    /// RMS residual of the trajectory fit at the keys, pixels.
    pub fit_rms: f64,
    /// Whether a shadow map was modelled.
    pub shadow: bool,
}

/// The result of an analysis.
#[derive(Clone, Debug)]
pub struct Analysis {
    /// The scene model (quantise it with `pack_writer`).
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
    /// Bytes the median held.
    pub median_bytes: usize,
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

struct Track {
    name: String,
    fit: TrajectoryFit,
    path: (i64, i64),
    keys: Vec<annotation::Key>,
    crops: Vec<(i64, [f64; 4], Vec<Crop>)>,
}

/// Run the analysis of `input` with `annotations`.
pub fn analyze(
    input: &Path,
    annotations: &Path,
    opts: &AnalyzeOptions,
    progress: &mut dyn Progress,
) -> Result<Analysis, AnalyzeError> {
    let open_opts = OpenOptions {
        fps_override: opts.fps,
        ..OpenOptions::default()
    };
    // Fail fast on broken annotations, before a pass over the video.
    annotation::load(annotations).map_err(AnalyzeError::Annotation)?;

    // Pass 1: the median background.
    let mut src = video::open_with(input, &open_opts)?;
    let info = src.info();
    let (layout, w, h) = (info.layout, info.width, info.height);
    let too_many = |n: usize| {
        crate::limits::check(
            "video frames",
            n as u64,
            MAX_VIDEO_FRAMES as u64,
            "MAX_VIDEO_FRAMES",
        )
        .map_err(|e| AnalyzeError::Video(VideoError::malformed(input, e.to_string())))
    };
    // Refused from the declared length before the first pass when known.
    too_many(info.frames.unwrap_or(0))?;
    progress.start("background (median)", info.frames.map(|n| n as u64));
    let mut medians: Vec<MedianBuilder> = (0..layout.planes())
        .map(|p| {
            let (pw, ph) = layout.plane_size(p, w, h);
            MedianBuilder::with_mode(pw, ph, MedianMode::default_for(pw, ph))
        })
        .collect();
    let median_bytes = (0..layout.planes())
        .map(|p| {
            let (pw, ph) = layout.plane_size(p, w, h);
            MedianMode::default_for(pw, ph).memory_bound(pw, ph)
        })
        .sum();
    let mut frames = 0usize;
    while let Some(f) = src.next_frame()? {
        for (m, plane) in medians.iter_mut().zip(&f.planes) {
            m.push(plane)
                .map_err(|e| AnalyzeError::Video(VideoError::malformed(input, e.to_string())))?;
        }
        frames += 1;
        too_many(frames)?;
        progress.advance(1);
    }
    progress.finish();
    drop(src);
    if frames == 0 {
        return Err(AnalyzeError::EmptyVideo(input.to_path_buf()));
    }
    let background = Frame {
        layout,
        width: w,
        height: h,
        planes: medians.into_iter().map(|m| m.finish()).collect(),
    };

    // Annotations, checked against the video.
    let ann: Annotations =
        annotation::load_for_video(annotations, frames, w, h).map_err(AnalyzeError::Annotation)?;

    // Trajectories and paths.
    let mut tracks = Vec::new();
    for v in &ann.vehicles {
        let keys: Vec<Key> = v
            .keys
            .iter()
            .map(|k| Key {
                t: k.frame as f64,
                window: k.window,
            })
            .collect();
        let (k0, k1) = (
            v.keys[0].frame as i64,
            v.keys[v.keys.len() - 1].frame as i64,
        );
        let fit_err = |fault: String| AnalyzeError::Fit {
            file: annotations.to_path_buf(),
            vehicle: v.name.clone(),
            fault,
        };
        let fit = match opts.fit {
            FitKind::Joint => fit_joint(&keys, (k0 as f64, k1 as f64), 5),
            FitKind::Independent => fit_independent(&keys, (k0 as f64, k1 as f64)),
        }
        .map_err(|e| fit_err(e.to_string()))?;
        let (mut p0, mut p1) = fit
            .extent_range(w as f64, h as f64, k0, k1, 1500)
            .ok_or_else(|| fit_err("the fitted window is not drawable between the keys".into()))?;
        // Trim the ends where the window has shrunk below 2 px: invisible,
        // and their coefficients would be guesses.
        let big = |f: i64| {
            fit.window(f as f64)
                .is_some_and(|q| q[2] - q[0] >= 2.0 && q[3] - q[1] >= 2.0)
        };
        while p0 < k0 && !big(p0) {
            p0 += 1;
        }
        while p1 > k1 && !big(p1) {
            p1 -= 1;
        }
        tracks.push(Track {
            name: v.name.clone(),
            fit,
            path: (p0, p1),
            keys: v.keys.clone(),
            crops: Vec::new(),
        });
    }

    // Pass 2: occlusion statistics and crops.
    let mut src = video::open_with(input, &open_opts)?;
    progress.start("occlusion map and vehicle windows", Some(frames as u64));
    let mut occ = OcclusionBuilder::new(&background.planes[0], w, h, opts.occlusion)
        .map_err(|e| AnalyzeError::Video(VideoError::malformed(input, e.to_string())))?;
    let mut f = 0i64;
    while let Some(frame) = src.next_frame()? {
        if frame.width != w || frame.height != h || frame.layout != layout {
            return Err(AnalyzeError::Video(VideoError::malformed(
                input,
                format!("frame {f} changes geometry"),
            )));
        }
        occ.push(&frame.planes[0]).ok();
        for t in tracks.iter_mut() {
            if f < t.path.0 || f > t.path.1 {
                continue;
            }
            if let Some(win) = t.fit.window(f as f64) {
                let crops = (0..layout.planes())
                    .map(|p| {
                        let s = (1u32 << layout.shift(p)) as f64;
                        let (pw, ph) = layout.plane_size(p, w, h);
                        let pwin = [win[0] / s, win[1] / s, win[2] / s, win[3] / s];
                        Crop::take(&frame.planes[p], pw, ph, pwin, 3.0)
                    })
                    .collect();
                t.crops.push((f, win, crops));
            }
        }
        f += 1;
        progress.advance(1);
    }
    progress.finish();
    let occ_threshold = occ.threshold();
    let computed = occ.finish();
    let occlusion = match &opts.occlusion_map {
        Some(file) => read_occlusion_png(file, w, h)?,
        None => computed,
    };

    // Per-vehicle models.
    progress.start(
        "vehicle models (masks, shadows, PCA)",
        Some(tracks.len() as u64),
    );
    let mut vehicles = Vec::new();
    let mut reports = Vec::new();
    let mut union = vec![false; w * h];
    for t in &tracks {
        let (vm, rep) = model_vehicle(t, &background, &occlusion, frames, opts, annotations)?;
        for f in vm.path.0.max(0)..=vm.path.1.min(frames as i64 - 1) {
            if let Some(win) = vm.window(f as f64) {
                let c = vm.coeffs_at(f as f64, 0);
                let rec = vm.reconstruct(&c);
                let poly: Vec<[f64; 2]> = (0..vm.vertices)
                    .map(|j| [rec[2 * j], rec[2 * j + 1]])
                    .collect();
                sweep(&mut union, w, h, win, &poly);
            }
        }
        vehicles.push(vm);
        reports.push(rep);
        progress.advance(1);
    }
    progress.finish();

    // Only static pixels where a vehicle body passes matter (elsewhere
    // drawing the background on top changes nothing): keep those (a hand
    // edited map as given), and no
    // map at all when there are none.
    let swept = union;
    let stored: Vec<bool> = occlusion
        .iter()
        .zip(&swept)
        .map(|(&s, &u)| s && u)
        .collect();
    // An opening drops the thin static slivers along path edges where a
    // dark body part over dark road never departed from the background.
    let stored = match opts.occlusion_map {
        Some(_) => stored,
        None => crate::analysis::morph::open(&stored, w, h, 1),
    };
    let needed = stored.iter().any(|&s| s);
    let found = crate::analysis::road::find_road(&vehicles, w, h, ann.road);
    let (road, road_report) = match found {
        Some((r, rep)) => (Some(r), Some(rep)),
        None => (None, None),
    };
    let model = SceneModel {
        layout,
        width: w,
        height: h,
        fps: info.fps,
        source_frames: frames as u32,
        background,
        occlusion: needed.then_some(stored),
        vehicles,
        road,
    };
    Ok(Analysis {
        model,
        road: road_report,
        vehicles: reports,
        occlusion,
        swept,
        occlusion_threshold: occ_threshold,
        frames,
        median_bytes,
    })
}

/// The pixel box of `win` clipped to the `w × h` frame, `(x0, y0, bw, bh)`,
/// and the exact coverage of the window-normalised polygon `poly` on it.
fn window_cover(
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
fn sweep(mask: &mut [bool], w: usize, h: usize, win: [f64; 4], poly: &[[f64; 2]]) {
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

/// The frame's window fully inside the picture and no static pixel of the
/// occlusion map under more than 1 % of the vehicle's polygon (`poly`,
/// window-normalised).
fn usable(win: [f64; 4], poly: &[[f64; 2]], occlusion: &[bool], w: usize, h: usize) -> bool {
    if win[0] < 0.0 || win[1] < 0.0 || win[2] > w as f64 || win[3] > h as f64 {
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

fn model_vehicle(
    t: &Track,
    background: &Frame,
    occlusion: &[bool],
    frames: usize,
    opts: &AnalyzeOptions,
    ann_file: &Path,
) -> Result<(VehicleModel, VehicleReport), AnalyzeError> {
    let layout = background.layout;
    let (w, h) = (background.width, background.height);

    // Common size: the largest key window, capped, even for 4:2:0.
    let mut cw = 0f64;
    let mut ch = 0f64;
    for k in &t.keys {
        cw = cw.max(k.window[2] - k.window[0]);
        ch = ch.max(k.window[3] - k.window[1]);
    }
    let scale = (opts.max_common as f64 / cw.max(ch)).min(1.0);
    let even = |v: f64| -> usize {
        let v = (v * scale).round().max(4.0) as usize;
        if layout == Layout::Yuv420 {
            v + (v & 1)
        } else {
            v
        }
    };
    let (cw, ch) = (even(cw), even(ch));

    // Key polygons: drawn, or proposed from the background difference.
    let mut key_polys = Vec::new();
    for k in &t.keys {
        let poly = match &k.mask {
            Some(m) => normalize(m, k.window),
            None => {
                let crop = t.crops.iter().find(|c| c.0 == k.frame as i64);
                let proposed = crop.and_then(|(_, win, crops)| {
                    let n = (win[2] - win[0]).round().max(1.0) as usize;
                    let m = (win[3] - win[1]).round().max(1.0) as usize;
                    let img: Vec<u8> = to_grid(&crops[0], *win, n, m, Resample::Bilinear)
                        .iter()
                        .map(|&v| v.round() as u8)
                        .collect();
                    let bgc = Crop::take(&background.planes[0], w, h, *win, 3.0);
                    let bg: Vec<u8> = to_grid(&bgc, *win, n, m, Resample::Bilinear)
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
    let corr = correspond(&key_polys);
    let nv = corr.first().map_or(4, |p| p.len()).max(3);
    let timed: Vec<(f64, Vec<[f64; 2]>)> = t
        .keys
        .iter()
        .zip(corr)
        .map(|(k, p)| (k.frame as f64, p))
        .collect();

    // Samples of the usable frames: inside the picture, clear of occluders,
    // and near the keys (the fit is only trusted a little beyond them).
    let (k0, k1) = (
        t.keys[0].frame as i64,
        t.keys[t.keys.len() - 1].frame as i64,
    );
    let margin = ((k1 - k0) as f64 * opts.key_margin).round() as i64;
    let usable_frames: Vec<usize> = t
        .crops
        .iter()
        .enumerate()
        .filter(|(_, (f, _, _))| *f >= k0 - margin && *f <= k1 + margin)
        .filter(|(_, (f, win, _))| {
            *f >= 0
                && (*f as usize) < frames
                && usable(*win, &interpolate(&timed, *f as f64), occlusion, w, h)
        })
        .map(|(i, _)| i)
        .collect();
    if usable_frames.is_empty() {
        return Err(AnalyzeError::NoUsableFrames {
            file: ann_file.to_path_buf(),
            vehicle: t.name.clone(),
        });
    }
    let n_hold = ((usable_frames.len() as f64) * opts.holdout).floor() as usize;
    let n_hold = n_hold.min(usable_frames.len().saturating_sub(1));
    let (fit_frames, held) = usable_frames.split_at(usable_frames.len() - n_hold);

    let mut samples = Vec::new();
    let mut shadow_votes = 0usize;
    for &i in fit_frames {
        let (f, win, crops) = &t.crops[i];
        let (s, dark) = sample_vector(
            *f as f64,
            *win,
            crops,
            background,
            &timed,
            (cw, ch),
            opts,
            true,
        );
        shadow_votes += dark as usize;
        samples.push(s);
    }
    let has_shadow = opts.shadows && shadow_votes * 2 > fit_frames.len();
    if !has_shadow {
        let shadow_len = cw * ch;
        for s in samples.iter_mut() {
            s.truncate(s.len() - shadow_len);
        }
    }
    let v_len = samples[0].len();
    let mut weights = vec![1.0f32; v_len];
    for x in weights.iter_mut().take(2 * nv) {
        *x = (opts.polygon_weight * cw.max(ch) as f64) as f32;
    }
    if has_shadow {
        for x in weights.iter_mut().skip(v_len - cw * ch) {
            *x = opts.shadow_weight as f32;
        }
    }
    let p = pca(&samples, &weights, opts.levels.max(1) * 4).map_err(|e| AnalyzeError::Fit {
        file: ann_file.to_path_buf(),
        vehicle: t.name.clone(),
        fault: format!("PCA: {e}"),
    })?;
    let k = choose_k(&p.eigenvalues, opts.energy, opts.levels).min(p.basis.len());
    let kept: f64 = p.eigenvalues[..k].iter().sum();
    let energy = if p.total_energy > 0.0 {
        kept / p.total_energy
    } else {
        1.0
    };

    // The coefficient track over the whole path: PCA coefficients where
    // fitted, linear between fitted frames, AR outside.
    let (p0, p1) = t.path;
    let len = (p1 - p0 + 1) as usize;
    let mut track: Vec<Option<Vec<f32>>> = vec![None; len];
    for (j, &i) in fit_frames.iter().enumerate() {
        let f = t.crops[i].0;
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
    let coeffs: Vec<Vec<f32>> = track
        .into_iter()
        .map(|c| c.unwrap_or_else(|| vec![0.0; k]))
        .collect();

    let traj = std::array::from_fn(|c| [t.fit.coords[c].p, t.fit.coords[c].q, t.fit.coords[c].r]);
    let observed = (
        t.crops[usable_frames[0]].0,
        t.crops[*usable_frames.last().unwrap_or(&0)].0,
    );
    let vm = VehicleModel {
        name: t.name.clone(),
        common: (cw, ch),
        vertices: nv,
        has_shadow,
        t_ref: t.fit.t_ref.round() as i64,
        traj,
        path: t.path,
        observed,
        track_first: p0,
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
        held_back: held.iter().map(|&i| t.crops[i].0).collect(),
        usable: usable_frames.iter().map(|&i| t.crops[i].0).collect(),
        k,
        energy,
        fit_rms: t.fit.rms_residual,
        shadow: has_shadow,
    };
    Ok((vm, rep))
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

/// The appearance vector of one frame (with the shadow part always
/// present; the caller drops it when the vehicle casts none), and whether
/// the shadow map shows a cast shadow.
#[allow(clippy::too_many_arguments)]
pub fn sample_vector(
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
        let (v, _) = sample_vector(0.0, win, &crops, &background, &timed, (w, h), &opts, false);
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
            let (v, _) = sample_vector(0.0, win, &crops, &bg, &timed, (w, h), &opts, false);
            assert!(
                v[v.len() - w * h + 40..]
                    .iter()
                    .all(|&r| (r - want).abs() < 1e-6),
                "{value}"
            );
        }
    }
}
