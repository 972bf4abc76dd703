//! `lanesprite render`: a scenario rendered from a scene pack into a file,
//! stdout, a PNG folder or a V4L2 device, paced free, in real time or per
//! trigger, with ground-truth labels.
//!
//! The per-frame path reuses one band buffer, one scratch slice and one
//! output [`Frame`]: nothing is allocated per frame while rendering.
//! When the reader of a stream output goes away (EPIPE), the run stops
//! cleanly: one line on stderr, exit status 0, labels of the frames sent kept.

use crate::cli::error::CliError;
use crate::io::{self as video, Named, Output, VideoError, VideoInfo};
use crate::limits::{MAX_ENGINE_START, MAX_SCENARIO_FRAMES};
use crate::runtime::pacing::Trigger;
use crate::runtime::{open_base, run_job, Job, LabelFile, Pace, DEFAULT_STILL_MIB, MAX_THREADS};
use lanesprite_core::lod::Lod;

use crate::scenario;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use std::io::{BufReader, IsTerminal};
use std::path::PathBuf;

pub use super::analyze::ResampleArg;

/// How frames are paced ([`Pace`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PaceArg {
    /// As fast as the output takes them.
    Free,
    /// At the scene's frame rate against a monotonic clock; late frames are counted, never dropped.
    Realtime,
    /// One frame per line read from --trigger; end of file ends the run.
    Trigger,
}

impl From<PaceArg> for Pace {
    fn from(p: PaceArg) -> Pace {
        match p {
            PaceArg::Free => Pace::Free,
            PaceArg::Realtime => Pace::Realtime,
            PaceArg::Trigger => Pace::Trigger,
        }
    }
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
    /// Level of detail, in grey levels: per vehicle and frame, drop the
    /// trailing PCA components that together change its luma by less than
    /// this RMS per pixel (e.g. 1.5; changes bytes; default off).
    #[arg(long, value_name = "GREY", allow_hyphen_values = true)]
    pub lod: Option<String>,
    /// Draw every vehicle from its full-size model even when the pack
    /// stores a mip pyramid (`analyze --pyramid`; used by default).
    #[arg(long)]
    pub no_pyramid: bool,
    /// Draw a pyramid level only while it is at least this many times the
    /// window in both axes (1 to 16; default 1.5). 1 draws the smallest
    /// level not smaller than the window: fewer instructions, a little
    /// blur (docs/performance.md "Mip pyramid").
    #[arg(long, conflicts_with = "no_pyramid")]
    pub pyramid_margin: Option<f32>,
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
    #[arg(long, value_enum, default_value_t = PaceArg::Free)]
    pub pace: PaceArg,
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
    /// Threads rendering each frame in parallel, in stripes of rows cut to
    /// about equal work (same bytes for any number).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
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

/// A `--pyramid-margin` value in 1/16 (the pack view's unit): 1 to 16.
pub fn margin_q4(m: f32) -> Result<u16, CliError> {
    if (1.0..=16.0).contains(&m) {
        Ok((m * 16.0).round() as u16)
    } else {
        Err(CliError::usage(format!(
            "--pyramid-margin {m}: must be within 1 to 16"
        )))
    }
}

/// A `--lod` value: a finite number of grey levels above 0 (as typed in
/// the error, so that `1e-50`, which is 0 as an `f32`, is named as given).
pub fn parse_lod(s: &str) -> Result<Lod, CliError> {
    s.trim()
        .parse::<f32>()
        .ok()
        .and_then(Lod::new)
        .ok_or_else(|| {
            CliError::usage(format!(
                "--lod {s}: expected a finite number of grey levels above 0"
            ))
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
    // Before anything is read: no output may be an input or another output,
    // and the output must be one we write.
    let scene = args.scene.to_string_lossy();
    let labels_spec = args.labels.as_ref().map(|p| p.to_string_lossy());
    let trigger_spec = args.trigger.as_ref().map(|p| p.to_string_lossy());
    let mut inputs = vec![
        Named::new("--scene", &scene),
        Named::new("--scenario", &args.scenario),
    ];
    if let Some(b) = &args.base {
        inputs.push(Named::new("--base", b));
    }
    if let Some(t) = &trigger_spec {
        inputs.push(Named::new("--trigger", t));
    }
    let mut outputs = vec![Named::new("--output", &args.output)];
    if let Some(l) = &labels_spec {
        outputs.push(Named::new("--labels", l));
    }
    video::check_distinct(&inputs, &outputs)?;
    let output = Output::parse(&args.output)?;

    // Option values first: a bad one is named before any file is read.
    let lod = args.lod.as_deref().map(parse_lod).transpose()?;
    let margin_q4 = args.pyramid_margin.map(margin_q4).transpose()?;

    let bytes = video::read_pack(&args.scene)?;
    let pack = ScenePack::parse(&bytes)
        .map_err(|e| CliError::bad_input(&args.scene, format!("bad scene pack: {e}")))?;
    let pack = match (args.no_pyramid, margin_q4) {
        (true, _) => pack.without_pyramid(),
        (false, Some(q4)) => pack.with_pyramid_margin(q4),
        (false, None) => pack,
    };
    let sc = scenario::load(&args.scenario, &pack)?;
    let fps = sc.fps.unwrap_or(pack.fps());
    if !args.looping && args.start >= sc.frames {
        return Err(CliError::usage(format!(
            "--start {} is past the scenario's {} frames",
            args.start, sc.frames
        )));
    }
    // The traffic engine reaches the first frame only by stepping through
    // every one before it: bounded up front.
    let first = if args.looping {
        args.start % sc.frames.max(1)
    } else {
        args.start
    };
    if sc.traffic.is_some() && first > MAX_ENGINE_START {
        return Err(CliError::usage(format!(
            "--start {}: at most {MAX_ENGINE_START} on a scenario the traffic engine drives \
             (MAX_ENGINE_START: the engine steps through every frame before the first)",
            args.start
        )));
    }
    if args.threads == 0 || args.threads > MAX_THREADS {
        return Err(CliError::usage(format!(
            "--threads must be 1 to {MAX_THREADS}"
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
    let pace = Pace::from(args.pace);
    let trigger = match (pace, &args.trigger) {
        (Pace::Trigger, Some(p)) => {
            let f = std::fs::File::open(p).map_err(|e| CliError::bad_input(p, e))?;
            let r: Box<dyn std::io::BufRead> = Box::new(BufReader::new(f));
            Some((p.clone(), Trigger::new(r)))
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
            // A clip shorter than the run would end it early: say so now.
            if let (Some(have), Some(need), false) = (src.info().frames, count, args.looping) {
                if (have as u64) < need {
                    return Err(CliError::bad_input(
                        spec,
                        format!(
                            "the base has {have} frames, the run needs {need}: \
                             render fewer with --frames, or --loop to repeat the base"
                        ),
                    ));
                }
            }
            let reopen = (spec != "-").then(|| spec.clone());
            Some((src, reopen))
        }
        None => None,
    };
    let opts = RenderOptions {
        levels: args.levels.unwrap_or(usize::MAX),
        resample: args.resample.into(),
        fill_background: base.is_none(),
        lod,
        ..RenderOptions::default()
    };
    let info = VideoInfo {
        layout: pack.layout(),
        width: pack.width(),
        height: pack.height(),
        fps,
        frames: count.map(|c| c as usize),
    };
    check_room(&output, &info, count, &args.output)?;
    let sink = match video::open_output(&output, &info) {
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
    // Beside a stream the labels are streamed too (flushed per frame);
    // beside a file or folder they commit with it.
    let labels = match &args.labels {
        Some(p) if output.is_stream() => Some(LabelFile::streamed(p, pack.road().is_some())?),
        Some(p) => Some(LabelFile::create_for(p, pack.road().is_some())?),
        None => None,
    };
    let bar = progress(count, args.quiet, "render");
    let job = Job {
        scenario: &sc,
        opts,
        band: args.band.unwrap_or(pack.height()),
        threads: args.threads,
        start: args.start,
        count,
        looping: args.looping,
        fps,
        pace,
        trigger,
        base,
        report_timing: args.report_timing,
        still_bytes: args.still_cache_mib << 20,
    };
    let s = run_job(&pack, job, sink, labels, |_, _| bar.inc(1))?;
    bar.finish_and_clear();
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
    // Arrivals the lanes could not take: the flow drawn is less than the
    // rate asked for (a jam's by design; a free-flow scenario's a sign the
    // rate is above the road's capacity at its speeds).
    if let Some(d) = s.demand.filter(|d| d.dropped > 0 && !args.quiet) {
        eprintln!(
            "traffic: {} of {} arrivals ({:.0} %) found their lane's entry full and were not let in: \
             the rate asked for is above what the lanes carry at these speeds",
            d.dropped,
            d.arrivals,
            100.0 * d.dropped as f64 / d.arrivals.max(1) as f64
        );
    }
    // Vehicles asked for and none ever in the picture: an instance's
    // start, t0 or offset, or a run too short for its path, keeps every
    // frame background only (and its labels empty).
    if s.frames > 0 && s.drawn_frames == 0 && (!sc.is_empty() || sc.traffic.is_some()) {
        eprintln!(
            "lanesprite: warning: {}: no vehicle is in the picture in any of the {} frames \
             rendered (check the instances' start, t0 and offset, and the run's length)",
            crate::text::shown(&args.scenario),
            s.frames
        );
    }
    if let (true, Some(base), Some(n)) = (s.base_ended, &args.base, count) {
        let base = if base == "-" { "stdin" } else { base };
        eprintln!(
            "lanesprite: {base}: the base ended after {} of {n} frames; the output is that long",
            s.frames
        );
    }
    if let Some(sig) = s.interrupted {
        let labels = args
            .labels
            .as_ref()
            .map(|p| format!(" with their labels in {}", p.display()))
            .unwrap_or_default();
        let what = if s.kept {
            format!(" after {} frames written to {out}{labels}", s.frames)
        } else {
            format!(
                " after {} frames; {out} not written (a file output is complete or absent)",
                s.frames
            )
        };
        return Err(CliError::interrupted(sig, what));
    }
    if !args.quiet {
        let late = if pace == Pace::Realtime {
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

/// Refuses, before the first frame, a run whose output cannot fit: more
/// frames than a file or folder output may hold
/// ([`MAX_SCENARIO_FRAMES`]), or more bytes than the target's file system
/// has free.
fn check_room(
    output: &Output,
    info: &VideoInfo,
    count: Option<u64>,
    spec: &str,
) -> Result<(), CliError> {
    if output.is_stream() {
        return Ok(());
    }
    let Some(frames) = count else {
        return Err(CliError::usage(format!(
            "{spec}: --loop without --frames never ends; a file or folder output needs --frames"
        )));
    };
    if frames > MAX_SCENARIO_FRAMES {
        return Err(CliError::usage(format!(
            "{spec}: {frames} frames is over the {MAX_SCENARIO_FRAMES} a file or folder output \
             holds (MAX_SCENARIO_FRAMES)"
        )));
    }
    if let (Some(need), Some(dir)) = (output.least_bytes(info, frames), output.folder()) {
        if let Some(free) = video::free_bytes(&dir) {
            if need > free {
                return Err(CliError::bad_input(
                    spec,
                    format!(
                        "{frames} frames need at least {need} bytes, {} has {free} free",
                        dir.display()
                    ),
                ));
            }
        }
    }
    Ok(())
}
