//! Automatic key annotation: vehicles found, tracked, keyed and masked
//! from the video alone (what a user would otherwise draw by hand).
//!
//! Two passes over the video at working size ([`planes`]: binned to at
//! most 480 pixels across):
//!
//! 1. the per-pixel median background of luma and chroma (every frame
//!    offered, at most [`BACKGROUND_FRAMES`] kept, evenly spread);
//! 2. per frame: foreground minus cast shadow ([`foreground`]), cleaned
//!    (3x3 closing and opening), grouped into objects (connected parts of
//!    the foreground closed by 5x5, [`components`]), each object's box and
//!    body polygon ([`body`]); tracking with merges and splits
//!    ([`tracker`]); the occlusion map (static pixels) on the side.
//!
//! Then: frames whose body lies over static pixels, or whose box touches
//! an occluder (static pixels inside the region vehicles sweep, see
//! [`occluders`]), are marked occluded;
//! each track's longest clean stretch is kept or rejected with a reason
//! ([`select`]); lanes and kinds, quotas ([`lanes`]); keys, windows and
//! masks ([`keys`]). Windows include the cast shadow; masks do not.
//! [`source::DetectedKeys`] offers the result to the analysis as its
//! [`KeySource`](crate::analysis::KeySource).

pub mod background;
pub mod binary;
pub mod body;
pub mod compare;
pub mod components;
pub mod foreground;
pub mod keys;
pub mod lanes;
pub mod picture;
pub mod planes;
pub mod select;
pub mod source;
pub mod tracker;

use crate::analysis::mask::rasterize_soft;
use crate::analysis::occlusion::{OcclusionBuilder, OcclusionError, OcclusionParams};
use crate::analysis::trajectory_fit::{fit_joint, TimedWindow, TrajectoryFit};
use crate::analysis::Progress;
use crate::annotation::{Annotations, VehicleAnnotation};
use crate::io::{Frame, OpenOptions, VideoError};
use std::fmt;
use std::path::{Path, PathBuf};
use std::time::Instant;

use body::{BodyRule, BodyScratch};
use components::Labeller;
use foreground::{Background, ForegroundRule};
use keys::KeyRule;
use lanes::{Kind, Quota};
use planes::WorkPlanes;
use select::{Candidate, Rejected, SelectRule};
use tracker::{Track, TrackRule, Tracker, OCCLUDED};

/// Most frames the background median keeps.
pub const BACKGROUND_FRAMES: usize = 128;

/// Everything the detector can be told.
#[derive(Clone, Debug)]
pub struct DetectOptions {
    /// Foreground thresholds.
    pub foreground: ForegroundRule,
    /// Body (shadow removal) rule.
    pub body: BodyRule,
    /// Tracking.
    pub track: TrackRule,
    /// Which tracks are kept.
    pub select: SelectRule,
    /// Keys.
    pub keys: KeyRule,
    /// How many vehicles.
    pub quota: Quota,
    /// Objects smaller than this many working pixels are ignored.
    pub min_object_pixels: u32,
    /// Static-pixel rule (the occluder test).
    pub occlusion: OcclusionParams,
    /// Most fraction of a body over static pixels.
    pub max_occluded: f64,
    /// Frame-rate override (only reported).
    pub fps: Option<(u32, u32)>,
    /// Write a picture of what the detector sees ([`picture`]) for frames
    /// `from..=to` into this folder.
    pub pictures: Option<(PathBuf, u32, u32)>,
}

impl Default for DetectOptions {
    fn default() -> Self {
        DetectOptions {
            foreground: ForegroundRule::default(),
            body: BodyRule::default(),
            track: TrackRule::default(),
            select: SelectRule::default(),
            keys: KeyRule::default(),
            quota: Quota::default(),
            min_object_pixels: 24,
            occlusion: OcclusionParams {
                frac: 0.002,
                ..OcclusionParams::default()
            },
            max_occluded: 0.01,
            fps: None,
            pictures: None,
        }
    }
}

impl DetectOptions {
    /// Sets one numeric parameter by name (`shadow.r_max`, `fg.k_pixel`,
    /// ...; [`DetectOptions::PARAMETERS`] lists them), for tuning runs.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), String> {
        let u = |v: f64| v.max(0.0).round() as usize;
        match key {
            "fg.t_min" => self.foreground.t_min = value,
            "fg.k" => self.foreground.k = value,
            "fg.k_pixel" => self.foreground.k_pixel = value,
            "fg.tc_min" => self.foreground.tc_min = value,
            "fg.k_chroma" => self.foreground.k_chroma = value,
            "shadow.r_min" => self.body.shadow.r_min = value,
            "shadow.r_max" => self.body.shadow.r_max = value,
            "shadow.chroma_min" => self.body.shadow.chroma_min = value,
            "shadow.k_chroma" => self.body.shadow.k_chroma = value,
            "shadow.grad_slack" => self.body.shadow.grad_slack = value,
            "shadow.grad_knee" => self.body.shadow.grad_knee = value,
            "body.open" => self.body.open = u(value),
            "body.close" => self.body.close = u(value),
            "body.max_vertices" => self.body.max_vertices = u(value),
            "body.fill_box" => self.body.fill_box = value != 0.0,
            "body.fill_box_min" => self.body.fill_box_min = value,
            "keys.fuse" => self.keys.fuse = u(value) as u32,
            "keys.max_keys" => self.keys.max_keys = u(value),
            "keys.frames_per_key" => self.keys.frames_per_key = u(value),
            "keys.max_vertices" => self.keys.max_vertices = u(value),
            "keys.shrink" => self.keys.shrink = value as f32,
            "select.max_fit_error" => self.select.max_fit_error = value,
            "select.min_size" => self.select.min_size = value as f32,
            "select.margin" => {
                self.select.margin = value as f32;
                self.track.margin = value as f32;
            }
            "min_object_pixels" => self.min_object_pixels = u(value) as u32,
            _ => {
                return Err(format!(
                    "unknown parameter {key} (known: {})",
                    Self::PARAMETERS.join(", ")
                ))
            }
        }
        Ok(())
    }

    /// The names [`DetectOptions::set`] knows.
    pub const PARAMETERS: &'static [&'static str] = &[
        "fg.t_min",
        "fg.k",
        "fg.k_pixel",
        "fg.tc_min",
        "fg.k_chroma",
        "shadow.r_min",
        "shadow.r_max",
        "shadow.chroma_min",
        "shadow.k_chroma",
        "shadow.grad_slack",
        "shadow.grad_knee",
        "body.open",
        "body.close",
        "body.max_vertices",
        "body.fill_box",
        "body.fill_box_min",
        "keys.fuse",
        "keys.max_keys",
        "keys.frames_per_key",
        "keys.max_vertices",
        "keys.shrink",
        "select.max_fit_error",
        "select.min_size",
        "select.margin",
        "min_object_pixels",
    ];
}

/// Why detection failed. Every variant names its file.
#[derive(Debug)]
pub enum DetectError {
    /// The video could not be read.
    Video(VideoError),
    /// The video has no frames.
    EmptyVideo(PathBuf),
    /// A buffer of the detection could not be allocated (exit status 1).
    OutOfMemory(crate::memory::OutOfMemory),
}

impl fmt::Display for DetectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DetectError::Video(e) => write!(f, "{e}"),
            DetectError::EmptyVideo(p) => write!(f, "{}: the video has no frames", p.display()),
            DetectError::OutOfMemory(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for DetectError {}

impl DetectError {
    /// Whether it is the input's fault (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        match self {
            DetectError::Video(e) => e.is_bad_input(),
            DetectError::EmptyVideo(_) => true,
            DetectError::OutOfMemory(_) => false,
        }
    }
}

impl From<VideoError> for DetectError {
    fn from(e: VideoError) -> Self {
        DetectError::Video(e)
    }
}

/// One proposed vehicle.
#[derive(Clone, Debug)]
pub struct Proposal {
    /// Its name in the annotations.
    pub name: String,
    /// Lane (1-based, left to right).
    pub lane: usize,
    /// Kind within its lane.
    pub kind: Kind,
    /// The stretch and its quality (working coordinates).
    pub candidate: Candidate,
    /// Track number.
    pub track: u32,
}

impl Proposal {
    /// The `# score` comment lines written before the vehicle.
    pub fn comments(&self) -> Vec<String> {
        let c = &self.candidate;
        vec![format!(
            "{}: score {:.2} (lane {}, {}; clean frames {}-{}, {} of the track's frames; trajectory fit error {:.1} %; mask stability {:.2})",
            self.name,
            c.score,
            self.lane,
            self.kind.name(),
            c.first,
            c.last,
            format_args!("{:.0} %", 100.0 * c.clean),
            100.0 * c.fit_error,
            c.stability
        )]
    }
}

/// Stage times and sizes.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    /// Pass 1 (background), seconds.
    pub background: f64,
    /// Pass 2 (detection and tracking), seconds.
    pub detect: f64,
    /// Selection and keys, seconds.
    pub select: f64,
    /// Of pass 2, seconds spent waiting for decoded frames.
    pub decode: f64,
}

/// The detector's result.
#[derive(Clone, Debug)]
pub struct Detection {
    /// The proposed keys (frame pixels), best per lane first.
    pub annotations: Annotations,
    /// Per vehicle of `annotations`, same order.
    pub proposals: Vec<Proposal>,
    /// Kept tracks left out by the quotas.
    pub unused: Vec<Proposal>,
    /// Tracks not kept, and why.
    pub rejected: Vec<Rejected>,
    /// Tracks too short-lived to report one by one.
    pub short_lived: usize,
    /// All tracks (working coordinates).
    pub tracks: Vec<Track>,
    /// Frames, frame size, bin factor.
    pub frames: usize,
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Working pixels per frame pixel (the bin factor).
    pub bin: usize,
    /// Stage times.
    pub timing: Timing,
    /// Bytes of the largest buffers (median, occlusion, tracks).
    pub state_bytes: usize,
}

/// Run the detector on `input`.
pub fn detect(
    input: &Path,
    opts: &DetectOptions,
    progress: &mut dyn Progress,
) -> Result<Detection, DetectError> {
    let open_opts = OpenOptions {
        fps_override: opts.fps,
        ..OpenOptions::default()
    };
    let t0 = Instant::now();
    // Pass 1: background.
    let mut src = crate::io::open_with(input, &open_opts)?;
    let info = src.info();
    let bin = planes::bin_factor(info.width);
    progress.start("background (median)", info.frames.map(|n| n as u64));
    let mut frame = Frame::empty(&info);
    let mut work = WorkPlanes::default();
    let mut builder = background::BackgroundBuilder::new(BACKGROUND_FRAMES);
    let mut frames = 0usize;
    let mut median_bytes = 0usize;
    let malformed = |e: String| DetectError::Video(VideoError::malformed(input, e));
    while src.read_into(&mut frame)? {
        if builder.wants_next() {
            work.load(&frame, bin);
            if !builder.push(&work) {
                return Err(malformed(format!("frame {frames} changes size")));
            }
            median_bytes = builder.memory_bound(&work);
        } else {
            builder.push(&WorkPlanes {
                w: work.w,
                h: work.h,
                cw: work.cw,
                ch: work.ch,
                ..WorkPlanes::default()
            });
        }
        frames += 1;
        progress.advance(1);
    }
    progress.finish();
    drop(src);
    let Some(bgp) = builder.finish() else {
        return Err(DetectError::EmptyVideo(input.to_path_buf()));
    };
    let bg_planes = bgp.planes;
    let (w, h) = (bg_planes.w, bg_planes.h);
    let bg = Background::new(bg_planes, &bgp.spread, &opts.foreground);
    let t1 = Instant::now();

    // Pass 2: detect and track.
    let mut src = crate::io::open_with(input, &open_opts)?;
    progress.start("vehicles (detect and track)", Some(frames as u64));
    let mut occ =
        OcclusionBuilder::new(&bg.planes.y, w, h, opts.occlusion).map_err(|e| match e {
            OcclusionError::OutOfMemory(m) => DetectError::OutOfMemory(m),
            e => malformed(e.to_string()),
        })?;
    let mut tracker = Tracker::new(opts.track, w, h);
    let mut fg = Vec::new();
    let mut groups_mask = Vec::new();
    let mut morph = binary::Scratch::default();
    let mut labeller = Labeller::default();
    let mut body_scratch = BodyScratch::default();
    let mut f = 0u32;
    let mut decode = 0.0f64;
    loop {
        let td = Instant::now();
        let more = src.read_into(&mut frame)?;
        decode += td.elapsed().as_secs_f64();
        if !more {
            break;
        }
        work.load(&frame, bin);
        if work.w != w || work.h != h {
            return Err(malformed(format!("frame {f} changes size")));
        }
        occ.push(&work.y).map_err(|e| malformed(e.to_string()))?;
        let noise = foreground::frame_noise(&work, &bg.planes);
        foreground::foreground(&work, &bg, &noise, &opts.foreground, &mut fg);
        binary::close(&mut fg, w, h, 1, &mut morph);
        binary::open(&mut fg, w, h, 1, &mut morph);
        groups_mask.clear();
        groups_mask.extend_from_slice(&fg);
        binary::close(&mut groups_mask, w, h, 2, &mut morph);
        let comps = labeller.label(&groups_mask, w, h);
        let objects = comps
            .iter()
            .filter(|c| c.pixels >= opts.min_object_pixels)
            .map(|c| {
                body::object(
                    &work,
                    &bg,
                    &noise,
                    &fg,
                    &labeller,
                    c,
                    &opts.body,
                    &mut body_scratch,
                )
            })
            .filter(|o| o.pixels >= opts.min_object_pixels)
            .collect();
        tracker.push(f, objects);
        if let Some((dir, from, to)) = &opts.pictures {
            if (*from..=*to).contains(&f) {
                let dets: Vec<(u32, &tracker::Det)> =
                    tracker.latest().filter(|d| d.1.frame == f).collect();
                std::fs::create_dir_all(dir).map_err(|e| VideoError::io(dir, e))?;
                picture::write(
                    &dir.join(format!("{f:06}.png")),
                    &work,
                    &bg,
                    &noise,
                    &opts.body.shadow,
                    &fg,
                    &dets,
                )?;
            }
        }
        f += 1;
        progress.advance(1);
    }
    progress.finish();
    drop(src);
    let occ_bytes = 4 * w * h + opts.occlusion.calib_frames * w * h;
    let statics = occluder_candidates(&occ.finish().map_err(DetectError::OutOfMemory)?, w, h);
    let mut tracks = tracker.finish();
    mark_occluded(&mut tracks, &statics, w, h, opts.max_occluded);
    let tracks = tracker::stitch(tracks, opts.track.stitch_gap);
    let t2 = Instant::now();

    // Selection, lanes, quotas, keys.
    let (cands, rejected, short_lived) = select::select(&tracks, &opts.select);
    let lane_kind = lanes::lanes(&cands);
    let chosen = lanes::choose(&cands, &lane_kind, &opts.quota);
    let mut counters: std::collections::HashMap<(usize, Kind), usize> = Default::default();
    let mut proposals = Vec::new();
    let mut order: Vec<usize> = chosen.clone();
    order.sort_by_key(|&i| (lane_kind[i].0, cands[i].first));
    for &i in &order {
        let (lane, kind) = lane_kind[i];
        let n = counters.entry((lane, kind)).or_insert(0);
        *n += 1;
        proposals.push(Proposal {
            name: format!("lane{lane}-{}{}", kind.name(), n),
            lane,
            kind,
            candidate: cands[i].clone(),
            track: tracks[cands[i].track].id,
        });
    }
    let unused = (0..cands.len())
        .filter(|i| !chosen.contains(i))
        .map(|i| Proposal {
            name: String::new(),
            lane: lane_kind[i].0,
            kind: lane_kind[i].1,
            candidate: cands[i].clone(),
            track: tracks[cands[i].track].id,
        })
        .collect();
    let vehicles: Vec<VehicleAnnotation> = proposals
        .iter()
        .map(|p| VehicleAnnotation {
            name: p.name.clone(),
            keys: keys::keys(&p.candidate, &tracks[p.candidate.track], bin, &opts.keys),
        })
        .collect();
    let annotations = Annotations {
        vehicles,
        road: Default::default(),
    };
    let track_bytes: usize = tracks
        .iter()
        .map(|t| {
            t.dets
                .iter()
                .map(|d| std::mem::size_of_val(d) + 8 * d.object.body.len())
                .sum::<usize>()
        })
        .sum();
    let t3 = Instant::now();
    Ok(Detection {
        annotations,
        proposals,
        unused,
        rejected,
        short_lived,
        tracks,
        frames,
        width: info.width,
        height: info.height,
        bin,
        timing: Timing {
            background: (t1 - t0).as_secs_f64(),
            detect: (t2 - t1).as_secs_f64(),
            select: (t3 - t2).as_secs_f64(),
            decode,
        },
        state_bytes: median_bytes + occ_bytes + track_bytes,
    })
}

/// Marks the frames where the vehicle is partly hidden by a static
/// occluder: its body polygon lies over static pixels (more than `max` of
/// its area), or the middle of its window as its track's trajectory fit
/// predicts it ([`middle`]) holds occluder pixels ([`occluder_map`]), more
/// than `max` of its area (one pixel at a corner of the middle, in and out
/// as the window's edges round, hides nothing). A vehicle behind a
/// pole or a gantry shows only the part in front, whose own body need not
/// touch the occluder; the trajectory knows where the rest is.
fn mark_occluded(tracks: &mut [Track], statics: &[bool], w: usize, h: usize, max: f64) {
    let fits: Vec<Option<TrajectoryFit>> = tracks.iter().map(track_fit).collect();
    let occluder = occluder_map(tracks, &fits, statics, w, h);
    for (t, fit) in tracks.iter_mut().zip(&fits) {
        mark_body_over_static(t, statics, w, h, max);
        let Some(fit) = fit else { continue };
        for d in t.dets.iter_mut() {
            if let Some(r) = fit.window(f64::from(d.frame)).and_then(|p| middle(p, w, h)) {
                let hidden = pixels(r, w).filter(|&i| occluder[i]).count();
                if hidden as f64 > max * ((r[2] - r[0]) * (r[3] - r[1])) as f64 {
                    d.flags |= OCCLUDED;
                }
            }
        }
    }
}

/// The static pixels that may hide a vehicle: static parts at least
/// `2 * OCCLUDER_OPEN + 1` working pixels wide (an opening). A thinner
/// static line is a lane marking that a vehicle of the same colour passed
/// over without departing from the background, not something in front.
fn occluder_candidates(statics: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut m: Vec<u8> = statics.iter().map(|&s| u8::from(s)).collect();
    binary::open(&mut m, w, h, OCCLUDER_OPEN, &mut binary::Scratch::default());
    m.into_iter().map(|v| v != 0).collect()
}

/// Radius of the opening in [`occluder_candidates`].
pub const OCCLUDER_OPEN: usize = 1;

/// The trajectory fit (METHOD.md "Trajectory") of a track's boxes over its
/// frames seen whole and alone, when there are at least [`FIT_FRAMES`] and
/// the fit is good (RMS residual at most 5 % of the box size) once the
/// boxes it fits worst are dropped (a tenth at a time, at most three
/// times: a vehicle going behind an occluder shrinks on screen): where the
/// track says the vehicle is, occluded or not.
fn track_fit(t: &Track) -> Option<TrajectoryFit> {
    let mut keys: Vec<TimedWindow> = t
        .dets
        .iter()
        .filter(|d| d.flags & (tracker::EDGE | tracker::MERGED) == 0 && d.object.body.len() >= 3)
        .map(|d| TimedWindow {
            t: f64::from(d.frame),
            window: d.object.bbox.map(f64::from),
        })
        .collect();
    let (a, b) = (
        f64::from(t.dets.first()?.frame),
        f64::from(t.dets.last()?.frame),
    );
    for round in 0..4 {
        if keys.len() < FIT_FRAMES {
            return None;
        }
        let fit = fit_joint(&keys, (a, b), 3).ok()?;
        let size = keys
            .iter()
            .map(|k| 0.5 * (k.window[2] - k.window[0] + k.window[3] - k.window[1]))
            .sum::<f64>()
            / keys.len() as f64;
        if fit.rms_residual <= 0.05 * size {
            return Some(fit);
        }
        if round == 3 {
            break;
        }
        let err = |k: &TimedWindow| {
            fit.window(k.t).map_or(f64::INFINITY, |p| {
                (0..4).map(|c| (p[c] - k.window[c]).powi(2)).sum()
            })
        };
        let mut errs: Vec<f64> = keys.iter().map(err).collect();
        errs.sort_by(f64::total_cmp);
        let cut = errs[errs.len() - 1 - errs.len() / 10];
        keys.retain(|k| err(k) < cut);
    }
    None
}

/// Least frames a track's trajectory fit needs for the occluder test.
pub const FIT_FRAMES: usize = 8;

/// Of a window, the part [`middle`] keeps: all but this fraction of its
/// width and height at each side (the corners and margins a vehicle and
/// its shadow do not fill).
pub const INSET: f64 = 0.15;

/// The middle of a window (less [`INSET`] of its size at each side) as a
/// pixel range `[x0, y0, x1, y1]` inside the picture, if not empty.
fn middle(p: [f64; 4], w: usize, h: usize) -> Option<[usize; 4]> {
    let (bw, bh) = (p[2] - p[0], p[3] - p[1]);
    let r = [
        (p[0] + INSET * bw).max(0.0) as usize,
        (p[1] + INSET * bh).max(0.0) as usize,
        ((p[2] - INSET * bw).max(0.0) as usize).min(w),
        ((p[3] - INSET * bh).max(0.0) as usize).min(h),
    ];
    (r[2] > r[0] && r[3] > r[1]).then_some(r)
}

/// The pixel indices of a range.
fn pixels(r: [usize; 4], w: usize) -> impl Iterator<Item = usize> {
    (r[1]..r[3]).flat_map(move |y| (r[0]..r[2]).map(move |x| y * w + x))
}

/// Occluder pixels: static pixels (never departing from the background)
/// in the middle of some well-fitted track's predicted window at some
/// frame of the track. Only a vehicle's own trajectory says a static pixel
/// is in front of it; a static pixel no vehicle's middle ever passes over
/// (a verge, an unvisited lane) is not an occluder.
fn occluder_map(
    tracks: &[Track],
    fits: &[Option<TrajectoryFit>],
    statics: &[bool],
    w: usize,
    h: usize,
) -> Vec<bool> {
    let mut occ = vec![false; w * h];
    for (t, fit) in tracks.iter().zip(fits) {
        let Some(fit) = fit else { continue };
        for d in &t.dets {
            if let Some(r) = fit.window(f64::from(d.frame)).and_then(|p| middle(p, w, h)) {
                for i in pixels(r, w) {
                    occ[i] |= statics[i];
                }
            }
        }
    }
    occ
}

/// Marks the frames whose body polygon lies over static pixels (more than
/// `max` of its area).
fn mark_body_over_static(t: &mut Track, statics: &[bool], w: usize, h: usize, max: f64) {
    for d in t.dets.iter_mut() {
        if d.object.body.len() >= 3
            && static_fraction(&d.object.body, d.object.bbox, statics, w, h) > max
        {
            d.flags |= OCCLUDED;
        }
    }
}

/// The fraction of polygon `poly`'s inner part (working pixels, inside
/// `bbox`; the pixels at least half covered, less a [`BODY_RIM`]-pixel
/// rim) that lies over static pixels. The rim is left out: a body outline
/// is good to a pixel, and the road next to a small car is static.
fn static_fraction(poly: &[[f32; 2]], bbox: [f32; 4], statics: &[bool], w: usize, h: usize) -> f64 {
    let b = bbox;
    let (x0, y0) = (
        b[0].floor().max(0.0) as usize,
        b[1].floor().max(0.0) as usize,
    );
    let (x1, y1) = (
        (b[2].ceil().max(0.0) as usize).min(w),
        (b[3].ceil().max(0.0) as usize).min(h),
    );
    if x1 <= x0 || y1 <= y0 || poly.len() < 3 {
        return 0.0;
    }
    let (bw, bh) = (x1 - x0, y1 - y0);
    let local: Vec<[f64; 2]> = poly
        .iter()
        .map(|p| [f64::from(p[0]) - x0 as f64, f64::from(p[1]) - y0 as f64])
        .collect();
    let mut inner: Vec<u8> = rasterize_soft(&local, bw, bh)
        .iter()
        .map(|&c| u8::from(c >= 0.5))
        .collect();
    binary::erode(
        &mut inner,
        bw,
        bh,
        BODY_RIM,
        &mut binary::Scratch::default(),
    );
    let (mut hidden, mut area) = (0usize, 0usize);
    for y in 0..bh {
        for x in 0..bw {
            if inner[y * bw + x] != 0 {
                area += 1;
                hidden += usize::from(statics[(y0 + y) * w + x0 + x]);
            }
        }
    }
    if area > 0 {
        hidden as f64 / area as f64
    } else {
        0.0
    }
}

/// Width (working pixels) of the body rim [`static_fraction`] leaves out.
pub const BODY_RIM: usize = 1;
