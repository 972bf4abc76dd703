//! `lanesprite render`: a scenario rendered from a scene pack into a file,
//! stdout, a PNG folder or a V4L2 device, paced free, in real time or per
//! trigger, with ground-truth labels.
//!
//! The per-frame path reuses one band buffer, one scratch slice and one
//! output [`Frame`]: nothing is allocated per frame while rendering.
//! When the reader of a stream output goes away (EPIPE), the run stops
//! cleanly: one line on stderr, exit status 0, labels of the frames sent kept.

use crate::cli::error::CliError;
use crate::io::v4l2;
use crate::io::{self as video, Frame, FrameSink, FrameSource, TempFile, VideoError, VideoInfo};
use crate::runtime::labels::{Label, Labeller, HEADER, HEADER_ROAD};
use crate::runtime::pacing::{Clock, MonotonicClock, Realtime, Timing, Trigger};
use crate::scenario::{self, Scenario};
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{
    band_bytes, place, plane_rows, render_band_with, scratch_words, Band, RenderOptions,
    MAX_INSTANCES,
};
use lanesprite_core::scenario::Instance;
use lanesprite_core::still::StillCache;
use std::io::{BufReader, BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

pub use super::analyze::ResampleArg;

/// How frames are paced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Pace {
    /// As fast as the output takes them.
    Free,
    /// At the scene's frame rate against a monotonic clock; late frames are counted, never dropped.
    Realtime,
    /// One frame per line read from --trigger; end of file ends the run.
    Trigger,
}

/// Arguments of `render`.
#[derive(Args, Debug, Clone)]
#[command(after_help = "\
Examples:
  lanesprite render --scene scene.lspk --scenario jam.toml --output jam.y4m --labels jam.csv
  lanesprite render --scene scene.lspk --scenario replay --output frames/
  lanesprite render --scene scene.lspk --scenario normal.toml -o - | ffplay -
  lanesprite render --scene scene.lspk --scenario normal.toml -o v4l2:/dev/video10 --pace realtime --loop
  lanesprite render --scene scene.lspk --scenario stopped.toml --base camera.y4m -o out.y4m
  mkfifo /tmp/tick; lanesprite render ... --pace trigger --trigger /tmp/tick -o out.y4m & echo > /tmp/tick

OUT is a .y4m file (written atomically: complete or absent), `-` (Y4M on
stdout, flushed per frame), a folder (numbered PNGs) or v4l2:/dev/videoN
(needs the `v4l2` feature). If the reader of stdout goes away, the run stops
with one line on stderr and exit status 0. Exit status 2: bad input or usage
(one line naming the file), 1: anything else.

Scenario files (instances, generators, traffic-engine events, km/h and
metres, label columns): docs/scenarios.md in the lanesprite repository.")]
pub struct RenderArgs {
    /// Scene pack to render from.
    #[arg(long, short)]
    pub scene: PathBuf,
    /// Scenario TOML file, or `replay` (every vehicle at its original times).
    #[arg(long)]
    pub scenario: String,
    /// Output: file.y4m, `-` (stdout), a folder (PNG) or v4l2:/dev/videoN.
    #[arg(long, short)]
    pub output: String,
    /// PCA levels used per vehicle (default: all stored).
    #[arg(long)]
    pub levels: Option<usize>,
    /// Frames to render (default: the scenario's, from --start; endless with --loop).
    #[arg(long)]
    pub frames: Option<u64>,
    /// First scenario frame to render.
    #[arg(long, default_value_t = 0)]
    pub start: u64,
    /// Restart the scenario (and the base clip) when it ends.
    #[arg(long = "loop")]
    pub looping: bool,
    /// Resampling kernel.
    #[arg(long, value_enum, default_value_t = ResampleArg::Bicubic)]
    pub resample: ResampleArg,
    /// Pacing of the output.
    #[arg(long, value_enum, default_value_t = Pace::Free)]
    pub pace: Pace,
    /// Trigger file or FIFO for --pace trigger: one frame per line.
    #[arg(long)]
    pub trigger: Option<PathBuf>,
    /// Write ground-truth labels (MOT-style CSV) here, atomically.
    #[arg(long)]
    pub labels: Option<PathBuf>,
    /// Composite onto incoming frames: a clip, `-` (Y4M on stdin) or v4l2:/dev/videoN.
    #[arg(long)]
    pub base: Option<String>,
    /// Render in bands of this many rows (same bytes as whole frames).
    #[arg(long)]
    pub band: Option<usize>,
    /// MiB of memory for the still cache (stopped vehicles are composited
    /// from it instead of being rebuilt each frame; same bytes). 0: off.
    #[arg(long, default_value_t = DEFAULT_STILL_MIB)]
    pub still_cache_mib: usize,
    /// Print send-interval statistics (mean, p99 jitter) at the end.
    #[arg(long)]
    pub report_timing: bool,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Default memory of the still cache, MiB.
pub const DEFAULT_STILL_MIB: usize = 64;

/// The reusable per-frame state: band buffer, scratch, still cache and
/// output frame.
pub struct Renderer<'p> {
    pack: ScenePack<'p>,
    opts: RenderOptions,
    band_rows: usize,
    band: Vec<u8>,
    scratch: Vec<i32>,
    /// The still cache and its arena (zeroed lazily by the OS: only slots
    /// in use take memory).
    still: Option<(Box<StillCache>, Vec<i16>)>,
    frame: Frame,
    /// The instances on screen this frame (the core draws at most
    /// `MAX_INSTANCES`; a long scenario has more in all).
    active: Vec<Instance>,
}

impl<'p> Renderer<'p> {
    /// A renderer for `pack` in bands of `band_rows` rows, with up to
    /// `still_bytes` of still cache (0: none).
    pub fn new(
        pack: ScenePack<'p>,
        opts: RenderOptions,
        band_rows: usize,
        still_bytes: usize,
    ) -> Renderer<'p> {
        let (l, w, h) = (pack.layout(), pack.width(), pack.height());
        let band_rows = band_rows.clamp(1, h);
        let most = (0..h)
            .step_by(band_rows)
            .map(|y0| band_bytes(l, w, h, y0, (y0 + band_rows).min(h)))
            .max()
            .unwrap_or(0);
        Renderer {
            pack,
            opts,
            band_rows,
            band: vec![0; most],
            scratch: vec![0; scratch_words(&pack)],
            still: still_cache(&pack, still_bytes),
            frame: Frame::filled(l, w, h, [0; 3]),
            active: Vec::new(),
        }
    }

    /// The frame buffer: load a base frame into it before [`Renderer::render`]
    /// when not filling the background.
    pub fn frame_mut(&mut self) -> &mut Frame {
        &mut self.frame
    }

    /// Renders scenario frame `f` of `instances` into the frame buffer.
    pub fn render(&mut self, instances: &[Instance], f: u64) -> Result<&Frame, CliError> {
        let (l, w, h) = (self.pack.layout(), self.pack.width(), self.pack.height());
        // Only those on screen, in order (the draw order's ties stay the
        // same); `Instance` is heapless, so once `active` has grown to its
        // largest this allocates nothing.
        self.active.clear();
        for inst in instances {
            if place(&self.pack, inst, f).is_some() {
                self.active.push(inst.clone());
            }
        }
        let mut y0 = 0;
        while y0 < h {
            let y1 = (y0 + self.band_rows).min(h);
            let n = band_bytes(l, w, h, y0, y1);
            let band = &mut self.band[..n];
            if !self.opts.fill_background {
                rows_to_band(&self.frame, y0, y1, band);
            }
            render_band_with(
                &self.pack,
                &self.active,
                f,
                &self.opts,
                Band {
                    y0,
                    y1,
                    data: &mut *band,
                },
                &mut self.scratch,
                self.still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
            )
            .map_err(|e| CliError::failure(format!("render: {e}")))?;
            band_to_rows(&mut self.frame, y0, y1, band);
            y0 = y1;
        }
        Ok(&self.frame)
    }
}

/// A still cache of at most `bytes` for `pack`: slots for windows up to 1.5×
/// the largest common size, as many as fit (at most the core's limit).
fn still_cache(pack: &ScenePack<'_>, bytes: usize) -> Option<(Box<StillCache>, Vec<i16>)> {
    let (mut w, mut h) = (1, 1);
    for v in 0..pack.vehicle_count() {
        if let Some(m) = pack.vehicle(v) {
            let (cw, ch) = m.common_size();
            w = w.max(cw);
            h = h.max(ch);
        }
    }
    let slot = StillCache::slot_words_for(pack, w * 3 / 2, h * 3 / 2);
    let slots = (bytes / 2 / slot).min(MAX_INSTANCES);
    if slots == 0 {
        return None;
    }
    let cache = Box::new(StillCache::new(slot, slots));
    let words = cache.words();
    Some((cache, vec![0; words]))
}

/// Copies luma rows `[y0, y1)` of every plane of `frame` into a packed band.
fn rows_to_band(frame: &Frame, y0: usize, y1: usize, band: &mut [u8]) {
    let mut off = 0;
    for (p, plane) in frame.planes.iter().enumerate() {
        let (r0, r1) = plane_rows(frame.layout, p, frame.height, y0, y1);
        let pw = frame.plane_size(p).0;
        let n = pw * (r1 - r0);
        band[off..off + n].copy_from_slice(&plane[r0 * pw..r1 * pw]);
        off += n;
    }
}

/// Copies a packed band back into luma rows `[y0, y1)` of `frame`.
fn band_to_rows(frame: &mut Frame, y0: usize, y1: usize, band: &[u8]) {
    let (layout, height) = (frame.layout, frame.height);
    let mut off = 0;
    for p in 0..frame.planes.len() {
        let (r0, r1) = plane_rows(layout, p, height, y0, y1);
        let pw = frame.plane_size(p).0;
        let n = pw * (r1 - r0);
        frame.planes[p][r0 * pw..r1 * pw].copy_from_slice(&band[off..off + n]);
        off += n;
    }
}

/// Reads and validates a scene pack file: exit 2 naming the file on failure.
pub fn read_pack(path: &Path) -> Result<Vec<u8>, CliError> {
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            CliError::bad_input(path, "not found")
        } else {
            CliError::bad_input(path, e)
        }
    })?;
    ScenePack::parse(&bytes)
        .map_err(|e| CliError::bad_input(path, format!("bad scene pack: {e}")))?;
    Ok(bytes)
}

/// Labels streamed to a temporary file beside the target, renamed into place
/// at the end (complete or absent).
pub struct LabelFile {
    temp: TempFile,
    out: BufWriter<std::fs::File>,
    path: PathBuf,
}

impl LabelFile {
    /// Starts `path` with the CSV header.
    pub fn create(path: &Path) -> Result<LabelFile, CliError> {
        LabelFile::create_for(path, false)
    }

    /// Starts `path` with the CSV header, with the road columns
    /// (`lane,distance_m,speed_kmh`) when the pack has a road.
    pub fn create_for(path: &Path, road: bool) -> Result<LabelFile, CliError> {
        let temp = TempFile::create(path)?;
        let file = temp.try_clone().map_err(|e| VideoError::io(path, e))?;
        let mut out = BufWriter::new(file);
        let header = if road { HEADER_ROAD } else { HEADER };
        writeln!(out, "{header}").map_err(|e| VideoError::io(path, e))?;
        Ok(LabelFile {
            temp,
            out,
            path: path.to_path_buf(),
        })
    }

    /// Appends rows.
    pub fn write(&mut self, rows: &[Label]) -> Result<(), CliError> {
        for r in rows {
            r.write(&mut self.out)
                .map_err(|e| VideoError::io(&self.path, e))?;
        }
        Ok(())
    }

    /// Flushes and renames into place.
    pub fn commit(self) -> Result<(), CliError> {
        let LabelFile {
            temp,
            mut out,
            path,
        } = self;
        out.flush().map_err(|e| VideoError::io(&path, e))?;
        drop(out);
        Ok(temp.commit()?)
    }
}

/// Opens an output spec, V4L2 included.
pub fn open_output(spec: &str, info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
    match v4l2::device_of(spec) {
        Some(dev) => v4l2::open_sink(dev, info),
        None => video::open_sink(spec, info),
    }
}

fn open_base(spec: &str, pack: &ScenePack<'_>) -> Result<Box<dyn FrameSource>, CliError> {
    let src = match v4l2::device_of(spec) {
        Some(dev) => v4l2::open_source(dev, pack.width(), pack.height(), pack.fps())?,
        None => video::open(Path::new(spec))?,
    };
    let i = src.info();
    if (i.width, i.height, i.layout) != (pack.width(), pack.height(), pack.layout()) {
        return Err(CliError::bad_input(
            if spec == "-" { "stdin" } else { spec },
            format!(
                "base is {}x{} {:?}, the scene pack is {}x{} {:?}: they must match",
                i.width,
                i.height,
                i.layout,
                pack.width(),
                pack.height(),
                pack.layout()
            ),
        ));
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
    /// The timing report, when asked for.
    pub timing: Option<String>,
}

/// Everything a run needs besides the pack.
pub struct Job<'a> {
    /// The compiled scenario.
    pub scenario: &'a Scenario,
    /// Rendering options.
    pub opts: RenderOptions,
    /// Band rows.
    pub band: usize,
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
    /// Trigger input for [`Pace::Trigger`].
    pub trigger: Option<Trigger<Box<dyn std::io::BufRead>>>,
    /// Base frames to composite onto, and how to reopen them for `--loop`.
    pub base: Option<(Box<dyn FrameSource>, Option<String>)>,
    /// Record send times.
    pub report_timing: bool,
    /// Bytes of still cache.
    pub still_bytes: usize,
}

/// Runs `job` on `pack` into `sink`; labels into `labels`, each sent frame
/// also to `each` (contact sheets), progress on `bar`.
pub fn run_job(
    pack: &ScenePack<'_>,
    mut job: Job<'_>,
    mut sink: Box<dyn FrameSink>,
    mut labels: Option<LabelFile>,
    mut each: impl FnMut(u64, &Frame),
    bar: &ProgressBar,
) -> Result<Summary, CliError> {
    let sc = job.scenario;
    let mut r = Renderer::new(*pack, job.opts, job.band, job.still_bytes);
    let mut labeller = labels
        .as_ref()
        .map(|_| Labeller::new(pack, job.opts.levels));
    let mut rows: Vec<Label> = Vec::new();
    // Engine traffic: stepped once per output frame, placed with the
    // scenario's own instances in front of the list.
    let mut traffic = sc.traffic.as_ref().map(|t| t.run());
    let engine = traffic.is_some();
    let mut all: Vec<Instance> = Vec::new();
    let clock = MonotonicClock::default();
    let mut realtime = Realtime::new(MonotonicClock::default(), job.fps);
    let mut timing = Timing::default();
    let t0 = Instant::now();
    let mut sent = 0u64;
    // Base frames are read into this one buffer (no allocation per frame).
    let mut base_frame = Frame::filled(pack.layout(), pack.width(), pack.height(), [0; 3]);
    let mut reader_closed = false;
    let total = sc.frames.max(1);
    loop {
        if job.count.is_some_and(|c| sent >= c) {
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
                break;
            }
            for (dst, s) in r.frame_mut().planes.iter_mut().zip(&base_frame.planes) {
                if dst.len() != s.len() {
                    return Err(CliError::bad_input(
                        "base",
                        "a base frame's size differs from the first frame's",
                    ));
                }
                dst.copy_from_slice(s);
            }
        }
        let road_labels = match traffic.as_mut() {
            Some(run) => {
                let (inst, labels) = run.frame(f);
                all.clear();
                all.extend_from_slice(&sc.instances);
                all.extend_from_slice(inst);
                Some(labels)
            }
            None => pack.road().map(|_| &[][..]),
        };
        let instances: &[Instance] = if engine { &all } else { &sc.instances };
        let frame = r.render(instances, f)?;
        match job.pace {
            Pace::Free => {}
            Pace::Realtime => {
                realtime.wait();
            }
            Pace::Trigger => {
                let more = match job.trigger.as_mut() {
                    Some(t) => t
                        .wait()
                        .map_err(|e| CliError::failure(format!("trigger: {e}")))?,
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
            lab.frame(
                pack,
                instances,
                &sc.info,
                road_labels,
                f,
                sent + 1,
                &mut rows,
            );
            lf.write(&rows)?;
        }
        sent += 1;
        bar.inc(1);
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
    bar.finish_and_clear();
    let period = Duration::from_nanos(
        (job.fps.1.max(1) as u128 * 1_000_000_000 / job.fps.0.max(1) as u128) as u64,
    );
    Ok(Summary {
        frames: sent,
        seconds: t0.elapsed().as_secs_f64(),
        late: realtime.late(),
        reader_closed,
        timing: job.report_timing.then(|| timing.report(period)),
    })
}

/// A progress bar on stderr when it is a terminal (hidden otherwise).
pub fn progress(len: Option<u64>, quiet: bool, prefix: &str) -> ProgressBar {
    if quiet || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::with_draw_target(len, ProgressDrawTarget::stderr());
    let style = if len.is_some() {
        "{prefix:>12} [{bar:30}] {pos}/{len} frames {per_sec} eta {eta}"
    } else {
        "{prefix:>12} {pos} frames {per_sec}"
    };
    if let Ok(s) = ProgressStyle::with_template(style) {
        bar.set_style(s.progress_chars("=> "));
    }
    bar.set_prefix(prefix.to_string());
    bar
}

/// Run `render`.
pub fn run(args: RenderArgs) -> Result<(), CliError> {
    let bytes = read_pack(&args.scene)?;
    let pack = ScenePack::parse(&bytes)
        .map_err(|e| CliError::bad_input(&args.scene, format!("bad scene pack: {e}")))?;
    let sc = scenario::load(&args.scenario, &pack)?;
    let fps = sc.fps.unwrap_or(pack.fps());
    if !args.looping && args.start >= sc.frames {
        return Err(CliError::usage(format!(
            "--start {} is past the scenario's {} frames",
            args.start, sc.frames
        )));
    }
    if args.band == Some(0) {
        return Err(CliError::usage("--band must be at least 1 row"));
    }
    let count = match (args.frames, args.looping) {
        (Some(n), _) => Some(n),
        (None, false) => Some(sc.frames - args.start),
        (None, true) => None,
    };
    let trigger = match (args.pace, &args.trigger) {
        (Pace::Trigger, Some(p)) => {
            let f = std::fs::File::open(p).map_err(|e| CliError::bad_input(p, e))?;
            let r: Box<dyn std::io::BufRead> = Box::new(BufReader::new(f));
            Some(Trigger::new(r))
        }
        (Pace::Trigger, None) => {
            return Err(CliError::usage("--pace trigger needs --trigger FILE"))
        }
        (_, Some(_)) => {
            return Err(CliError::usage(
                "--trigger is only used with --pace trigger",
            ))
        }
        (_, None) => None,
    };
    let base = match &args.base {
        Some(spec) => {
            let src = open_base(spec, &pack)?;
            let reopen = (spec != "-").then(|| spec.clone());
            Some((src, reopen))
        }
        None => None,
    };
    let opts = RenderOptions {
        levels: args.levels.unwrap_or(usize::MAX),
        resample: args.resample.into(),
        fill_background: base.is_none(),
    };
    let info = VideoInfo {
        layout: pack.layout(),
        width: pack.width(),
        height: pack.height(),
        fps,
        frames: count.map(|c| c as usize),
    };
    let sink = match open_output(&args.output, &info) {
        Ok(s) => s,
        Err(VideoError::ReaderClosed { path }) => {
            eprintln!(
                "lanesprite: {}: reader closed the pipe before the first frame; stopped",
                path.display()
            );
            return Ok(());
        }
        Err(e) => return Err(e.into()),
    };
    let labels = match &args.labels {
        Some(p) => Some(LabelFile::create_for(p, pack.road().is_some())?),
        None => None,
    };
    let bar = progress(count, args.quiet, "render");
    let job = Job {
        scenario: &sc,
        opts,
        band: args.band.unwrap_or(pack.height()),
        start: args.start,
        count,
        looping: args.looping,
        fps,
        pace: args.pace,
        trigger,
        base,
        report_timing: args.report_timing,
        still_bytes: args.still_cache_mib << 20,
    };
    let s = run_job(&pack, job, sink, labels, |_, _| {}, &bar)?;
    let out = if args.output == "-" {
        "stdout"
    } else {
        &args.output
    };
    if s.reader_closed {
        eprintln!(
            "lanesprite: {out}: reader closed the pipe after {} frames; stopped",
            s.frames
        );
    }
    if let Some(t) = &s.timing {
        eprintln!("{t}");
    }
    if !args.quiet {
        let late = if args.pace == Pace::Realtime {
            format!(", {} late", s.late)
        } else {
            String::new()
        };
        eprintln!(
            "rendered {} frames in {:.2} s ({:.1} fps{late}) to {out}",
            s.frames,
            s.seconds,
            s.frames as f64 / s.seconds.max(1e-9)
        );
    }
    Ok(())
}
