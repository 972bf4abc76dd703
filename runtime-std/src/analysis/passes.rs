//! The two streamed passes over the input video (it is never held whole):
//! the median background, then the occlusion statistics and every track's
//! window crops.

use crate::analysis::crop::Crop;
use crate::analysis::exposure::ExposureMeter;
use crate::analysis::median::{MedianBuilder, MedianMode};
use crate::analysis::occlusion::OcclusionBuilder;
use crate::analysis::repeat::RepeatDetector;
use crate::analysis::track::{Track, WindowCrop};
use crate::analysis::{AnalyzeError, AnalyzeOptions, Progress};
use crate::io::{self as video, Frame, OpenOptions, VideoError, VideoInfo};
use crate::limits::MAX_VIDEO_FRAMES;
use std::path::Path;

/// Pixels around a window its crop holds: the registration's largest
/// correction ([`crate::analysis::register::RegParams::max_shift`]) plus the
/// bicubic kernel's reach and one to spare.
pub const CROP_MARGIN: f64 = 6.0;

/// What the first pass learnt.
pub struct Background {
    /// The median of every plane.
    pub frame: Frame,
    /// The input's geometry and rate.
    pub info: VideoInfo,
    /// Frames read.
    pub frames: usize,
    /// Bytes the median held (its stated bound).
    pub median_bytes: usize,
    /// Per frame: whether it repeats the previous one ([`crate::analysis::repeat`]).
    pub repeats: Vec<bool>,
}

/// What the second pass learnt besides the crops (stored in the tracks).
pub struct WindowPass {
    /// Each frame's exposure gain against the background (empty when not
    /// measured, [`AnalyzeOptions::exposure`]).
    pub exposure: Vec<f64>,
    /// Static pixels by the occlusion rule, over the whole frame.
    pub occlusion: Vec<bool>,
    /// Noise threshold the rule used (grey levels), when it estimated one.
    pub threshold: Option<f64>,
}

/// `Err(Interrupted)` once a termination signal has asked us to stop
/// (checked once per frame of each pass).
pub(crate) fn stop_requested() -> Result<(), AnalyzeError> {
    match crate::interrupt::requested() {
        Some(_) => Err(AnalyzeError::Interrupted),
        None => Ok(()),
    }
}

/// Pass 1: the per-pixel temporal median of every plane of `input`.
pub fn median_pass(
    input: &Path,
    open: &OpenOptions,
    progress: &mut dyn Progress,
) -> Result<Background, AnalyzeError> {
    let mut src = video::open_with(input, open)?;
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
    crate::limits::check_fps(info.fps)
        .map_err(|e| AnalyzeError::Video(VideoError::malformed(input, e.to_string())))?;
    progress.start("background (median)", info.frames.map(|n| n as u64));
    let mut medians: Vec<MedianBuilder> = (0..layout.planes())
        .map(|p| {
            let (pw, ph) = layout.plane_size(p, w, h);
            MedianBuilder::try_with_mode(pw, ph, MedianMode::for_video(pw, ph, info.frames))
        })
        .collect::<Result<_, _>>()
        .map_err(AnalyzeError::from)?;
    let median_bytes: usize = (0..layout.planes())
        .map(|p| {
            let (pw, ph) = layout.plane_size(p, w, h);
            MedianMode::for_video(pw, ph, info.frames).memory_bound(pw, ph)
        })
        .sum();
    // The pass's memory, asked for before it starts: the median's bound and
    // the frame buffer (reused for every frame).
    let frame_bytes = layout.frame_bytes(w, h);
    crate::memory::probe(
        median_bytes.saturating_add(2 * frame_bytes),
        "the median background",
    )?;
    let mut f = Frame::empty(&info);
    let mut frames = 0usize;
    let mut repeats = RepeatDetector::default();
    while src.read_into(&mut f)? {
        stop_requested()?;
        repeats.push(&f.planes[0]);
        for (m, plane) in medians.iter_mut().zip(&f.planes) {
            m.push(plane).map_err(|e| match e {
                crate::analysis::median::MedianError::OutOfMemory(m) => AnalyzeError::from(m),
                e => AnalyzeError::Video(VideoError::malformed(input, e.to_string())),
            })?;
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
    let frame = Frame {
        layout,
        width: w,
        height: h,
        planes: medians.into_iter().map(|m| m.finish()).collect(),
    };
    Ok(Background {
        frame,
        info,
        frames,
        median_bytes,
        repeats: repeats.repeats,
    })
}

/// Pass 2: the occlusion statistics over every frame, and the crop of each
/// track's window in every frame of its path (pushed into `tracks`).
pub fn window_pass(
    input: &Path,
    open: &OpenOptions,
    bg: &Background,
    tracks: &mut [Track],
    opts: &AnalyzeOptions,
    progress: &mut dyn Progress,
) -> Result<WindowPass, AnalyzeError> {
    let (layout, w, h) = (bg.info.layout, bg.info.width, bg.info.height);
    let mut src = video::open_with(input, open)?;
    progress.start("occlusion map and vehicle windows", Some(bg.frames as u64));
    let mut occ =
        OcclusionBuilder::new(&bg.frame.planes[0], w, h, opts.occlusion).map_err(|e| match e {
            crate::analysis::occlusion::OcclusionError::OutOfMemory(m) => AnalyzeError::from(m),
            e => AnalyzeError::Video(VideoError::malformed(input, e.to_string())),
        })?;
    // Every track's crops, at most one per frame of its path: the memory of
    // this pass, asked for before it starts.
    let crops: usize = tracks
        .iter()
        .map(|t| t.crop_bytes_bound(layout, w, h))
        .fold(0, usize::saturating_add);
    crate::memory::probe(
        crops.saturating_add(2 * layout.frame_bytes(w, h)),
        "the vehicle window crops",
    )?;
    let mut meter = ExposureMeter::new()?;
    let mut f = 0i64;
    let mut exposure = Vec::new();
    let mut frame = Frame::empty(&bg.info);
    while src.read_into(&mut frame)? {
        stop_requested()?;
        if frame.width != w || frame.height != h || frame.layout != layout {
            return Err(AnalyzeError::Video(VideoError::malformed(
                input,
                format!("frame {f} changes geometry"),
            )));
        }
        occ.push(&frame.planes[0]).ok();
        let gain = if opts.exposure {
            let g = meter.gain(&frame.planes[0], &bg.frame.planes[0], w);
            exposure.push(g);
            g
        } else {
            1.0
        };
        for t in tracks.iter_mut() {
            if f < t.path.0 || f > t.path.1 {
                continue;
            }
            if let Some(win) = t.fit.window(f as f64) {
                let planes = (0..layout.planes())
                    .map(|p| {
                        let s = (1u32 << layout.shift(p)) as f64;
                        let (pw, ph) = layout.plane_size(p, w, h);
                        let pwin = [win[0] / s, win[1] / s, win[2] / s, win[3] / s];
                        Crop::take(&frame.planes[p], pw, ph, pwin, CROP_MARGIN)
                    })
                    .collect();
                t.crops.push(WindowCrop {
                    frame: f,
                    window: win,
                    planes,
                    exposure: gain,
                });
            }
        }
        f += 1;
        progress.advance(1);
    }
    progress.finish();
    let threshold = occ.threshold();
    Ok(WindowPass {
        exposure,
        occlusion: occ.finish()?,
        threshold,
    })
}
