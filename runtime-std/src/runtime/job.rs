//! A run: a compiled scenario streamed frame by frame from a pack into a
//! sink, composited onto base frames or the pack's background, paced free,
//! in real time or per trigger, with labels. Stops cleanly when the reader
//! of a stream output goes away (EPIPE), keeping the labels of the frames
//! sent.

use crate::io::{self as video, Frame, FrameSink, FrameSource, VideoError};
use crate::runtime::engine::Renderer;
use crate::runtime::labels::{Described, Label, LabelFile, Labeller};
use crate::runtime::pacing::{Clock, MonotonicClock, Realtime, Timing, Trigger};
use crate::runtime::RuntimeError;
use crate::scenario::Scenario;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::scenario::Instance;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// How frames are paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Pace {
    /// As fast as the output takes them.
    Free,
    /// At the scene's frame rate against a monotonic clock; late frames are
    /// counted, never dropped.
    Realtime,
    /// One frame per line read from the trigger input; its end ends the run.
    Trigger,
}

/// Opens base frames `spec` (a clip, `-` for Y4M on stdin, or
/// `v4l2:/dev/videoN`) and checks they match the pack's geometry.
pub fn open_base(spec: &str, pack: &ScenePack<'_>) -> Result<Box<dyn FrameSource>, RuntimeError> {
    let src = video::open_spec(spec, (pack.width(), pack.height(), pack.fps()))?;
    let i = src.info();
    if (i.width, i.height, i.layout) != (pack.width(), pack.height(), pack.layout()) {
        return Err(RuntimeError::BaseMismatch {
            spec: if spec == "-" { "stdin" } else { spec }.to_string(),
            fault: format!(
                "base is {}x{} {:?}, the scene pack is {}x{} {:?}: they must match",
                i.width,
                i.height,
                i.layout,
                pack.width(),
                pack.height(),
                pack.layout()
            ),
        });
    }
    Ok(src)
}

/// What a finished run did.
#[derive(Debug, Default)]
pub struct Summary {
    /// Frames sent.
    pub frames: u64,
    /// Wall time.
    pub seconds: f64,
    /// Frames late against the real-time schedule.
    pub late: u64,
    /// The reader of a stream output went away.
    pub reader_closed: bool,
    /// The termination signal that stopped the run early, if one did; the
    /// output then holds the frames written if it keeps partial results
    /// ([`FrameSink::keeps_partial`]), else nothing.
    pub interrupted: Option<i32>,
    /// Whether the output (and labels) were kept after an interruption.
    pub kept: bool,
    /// The base frames ran out before the frames asked for (a stream whose
    /// length was not known up front).
    pub base_ended: bool,
    /// The timing report, when asked for.
    pub timing: Option<String>,
    /// Frames in which at least one vehicle was drawn (a run with
    /// vehicles whose every frame is background only is warned about).
    pub drawn_frames: u64,
    /// The traffic engine's arrivals in the output frames, when it drives
    /// the scenario.
    pub demand: Option<crate::scenario::traffic::Demand>,
}

/// Everything a run needs besides the pack.
pub struct Job<'a> {
    /// The compiled scenario.
    pub scenario: &'a Scenario,
    /// Rendering options.
    pub opts: RenderOptions,
    /// Band rows.
    pub band: usize,
    /// Threads rendering stripes of each frame in parallel (same bytes).
    pub threads: usize,
    /// First scenario frame.
    pub start: u64,
    /// Frames to send (`None`: until the end of input, triggers or reader).
    pub count: Option<u64>,
    /// Restart at the scenario's (and base's) end.
    pub looping: bool,
    /// Output frame rate.
    pub fps: (u32, u32),
    /// Pacing.
    pub pace: Pace,
    /// Trigger input for [`Pace::Trigger`], and its file for messages.
    pub trigger: Option<(PathBuf, Trigger<Box<dyn std::io::BufRead>>)>,
    /// Base frames to composite onto, and how to reopen them for `--loop`.
    pub base: Option<(Box<dyn FrameSource>, Option<String>)>,
    /// Record send times.
    pub report_timing: bool,
    /// Bytes of still cache.
    pub still_bytes: usize,
}

/// Runs `job` on `pack` into `sink`; labels into `labels`; each sent frame
/// also goes to `each` (contact sheets, progress).
pub fn run_job(
    pack: &ScenePack<'_>,
    mut job: Job<'_>,
    mut sink: Box<dyn FrameSink>,
    mut labels: Option<LabelFile>,
    mut each: impl FnMut(u64, &Frame),
) -> Result<Summary, RuntimeError> {
    let sc = job.scenario;
    let mut timeline = sc.timeline();
    // A replay over the pack's background is drawn at each input frame's
    // exposure; over base frames the base carries its own.
    let mut r = Renderer::new(*pack, job.opts, job.band, job.threads, job.still_bytes)
        .at_source_exposure(sc.source_exposure && job.base.is_none());
    let mut labeller = labels
        .as_ref()
        .map(|_| Labeller::new(pack, job.opts.levels).with_lod(job.opts.lod));
    let mut rows: Vec<Label> = Vec::new();
    // Engine traffic: stepped once per output frame, placed with the
    // scenario's own instances in front of the list.
    let mut traffic = sc.traffic.as_ref().map(|t| t.run());
    let engine = traffic.is_some();
    let mut all: Vec<Instance> = Vec::new();
    let clock = MonotonicClock::default();
    let mut realtime = Realtime::new(MonotonicClock::default(), job.fps);
    let period = Duration::from_nanos(
        (job.fps.1.max(1) as u128 * 1_000_000_000 / job.fps.0.max(1) as u128) as u64,
    );
    let mut timing = Timing::with_period(period);
    let t0 = Instant::now();
    let mut sent = 0u64;
    // Base frames are read into this one buffer (no allocation per frame).
    let mut base_frame = Frame::filled(pack.layout(), pack.width(), pack.height(), [0; 3]);
    let mut reader_closed = false;
    let total = sc.frames.max(1);
    let mut interrupted = None;
    let mut base_ended = false;
    let mut drawn_frames = 0u64;
    crate::interrupt::frames_written(0);
    loop {
        if job.count.is_some_and(|c| sent >= c) {
            break;
        }
        // A termination signal: stop between frames (see crate::interrupt).
        if let Some(sig) = crate::interrupt::requested() {
            interrupted = Some(sig);
            break;
        }
        let f = if job.looping {
            (job.start + sent) % total
        } else {
            job.start + sent
        };
        if !job.looping && f >= total && job.count.is_none() {
            break;
        }
        if let Some((src, reopen)) = job.base.as_mut() {
            let mut more = src.read_into(&mut base_frame)?;
            if !more && job.looping {
                if let Some(spec) = reopen.as_deref() {
                    *src = open_base(spec, pack)?;
                    more = src.read_into(&mut base_frame)?;
                }
            }
            if !more {
                base_ended = true;
                break;
            }
            for (dst, s) in r.frame_mut().planes.iter_mut().zip(&base_frame.planes) {
                if dst.len() != s.len() {
                    return Err(RuntimeError::BaseMismatch {
                        spec: "base".into(),
                        fault: "a base frame's size differs from the first frame's".into(),
                    });
                }
                dst.copy_from_slice(s);
            }
        }
        // The scenario's instances on their paths, then (on a pack with a
        // road) the engine's vehicles, stepped once per output frame.
        let view = timeline.frame(f);
        let road_labels = match traffic.as_mut() {
            Some(run) => {
                let (inst, labels) = run.frame(f);
                all.clear();
                all.extend_from_slice(view.instances);
                all.extend_from_slice(inst);
                Some(labels)
            }
            None => pack.road().map(|_| &[][..]),
        };
        let instances: &[Instance] = if engine { &all } else { view.instances };
        r.render(instances, f)?;
        if !r.plan().is_empty() {
            drawn_frames += 1;
        }
        let frame = r.frame();
        match job.pace {
            Pace::Free => {}
            Pace::Realtime => {
                realtime.wait();
            }
            Pace::Trigger => {
                let more = match job.trigger.as_mut() {
                    Some((path, t)) => t.wait().map_err(|source| RuntimeError::Trigger {
                        path: path.clone(),
                        source,
                    })?,
                    None => false,
                };
                if !more {
                    break;
                }
            }
        }
        match sink.write_frame(frame) {
            Ok(()) => {}
            Err(VideoError::ReaderClosed { .. }) => {
                reader_closed = true;
                break;
            }
            Err(e) => return Err(e.into()),
        }
        if job.report_timing {
            timing.record(clock.now());
        }
        each(sent, frame);
        if let (Some(lf), Some(lab)) = (labels.as_mut(), labeller.as_mut()) {
            rows.clear();
            let what = Described {
                instances,
                ids: view.ids,
                queued: view.queued,
                engine_ids_from: sc.len(),
                road: road_labels,
            };
            lab.frame(pack, r.plan(), what, sent + 1, &mut rows);
            lf.write(&rows)?;
            lf.end_frame()?;
        }
        sent += 1;
        crate::interrupt::frames_written(sent);
    }
    let kept = interrupted.is_none() || sink.keeps_partial();
    if kept {
        // The labels first: a full disk or an I/O error on them shows
        // before the video is committed (the outputs commit all or none).
        if let Some(lf) = labels.as_mut() {
            lf.sync()?;
        }
        if !reader_closed {
            match sink.finish() {
                Ok(()) => {}
                Err(VideoError::ReaderClosed { .. }) => reader_closed = true,
                Err(e) => return Err(e.into()),
            }
        }
        if let Some(lf) = labels.take() {
            lf.commit()?;
        }
    } else {
        // A file output stopped early: complete or absent, so absent.
        drop(sink);
        drop(labels.take());
    }
    Ok(Summary {
        frames: sent,
        seconds: t0.elapsed().as_secs_f64(),
        late: realtime.late(),
        reader_closed,
        interrupted,
        kept,
        base_ended: base_ended && job.count.is_some_and(|c| sent < c),
        timing: job.report_timing.then(|| timing.report()),
        drawn_frames,
        demand: traffic.as_ref().map(|t| t.demand()),
    })
}
