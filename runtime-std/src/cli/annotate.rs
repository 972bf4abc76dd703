//! `lanesprite annotate`: key windows and masks proposed from the video
//! alone, written as the annotation TOML (and LabelMe JSON for review).

use super::progress::Bars;
use crate::analysis::detect::compare::{compare, direct_mask_iou, Comparison};
use crate::analysis::detect::keys::to_toml_with_comments;
use crate::analysis::detect::lanes::Quota;
use crate::analysis::detect::{detect, DetectError, DetectOptions, Detection};
use crate::annotation;
use crate::cli::error::CliError;
use crate::io::{
    atomic_write, check_distinct, convert, grab_frames, write_png, Layout, Named, OpenOptions,
};
use clap::Args;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Arguments of `annotate`.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  lanesprite annotate -i highway.avi -o keys.toml
  lanesprite annotate -i highway.avi -o keys.toml --labelme review/ --per-lane 3
  lanesprite annotate -i highway.avi -o keys.toml --score-against fixtures/annotations/cdnet-highway.toml

Then check the proposals (lanesprite inspect --keys keys.toml -i highway.avi -o check/)
and analyse: lanesprite analyze -i highway.avi -a keys.toml -o scene.lspk")]
pub struct AnnotateArgs {
    /// Input video: .y4m, a folder of numbered PNG/PGM frames, or anything ffmpeg reads.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Annotation TOML to write (atomically).
    #[arg(long, short)]
    pub output: PathBuf,
    /// Also write LabelMe JSON and the key frames as PNG into this folder, for review.
    #[arg(long)]
    pub labelme: Option<PathBuf>,
    /// Model at most this many vehicles (chosen to cover every lane first).
    #[arg(long)]
    pub max_vehicles: Option<usize>,
    /// Least frames in a row a vehicle must be seen whole and on its own.
    #[arg(long, default_value_t = 15)]
    pub min_frames: usize,
    /// At most this many vehicles per lane and kind.
    #[arg(long)]
    pub per_lane: Option<usize>,
    /// Frame rate to use when the video's header is wrong (only reported).
    #[arg(long)]
    pub fps: Option<String>,
    /// Compare the proposals with hand annotations of the same clip and report recall and mask IoU.
    #[arg(long)]
    pub score_against: Option<PathBuf>,
    /// Pictures of what the detector sees, `DIR:FROM:TO` (frames FROM..=TO).
    #[arg(long, hide = true)]
    pub pictures: Option<String>,
    /// With --score-against: also write the proposals at the hand keys' frames (hand names) here.
    #[arg(long, hide = true, requires = "score_against")]
    pub write_matched: Option<PathBuf>,
    /// Detector parameters for tuning, `name=value,...` (see `DetectOptions::set`).
    #[arg(long, hide = true, value_delimiter = ',')]
    pub set: Vec<String>,
}

fn detect_error(e: DetectError) -> CliError {
    let code = if e.is_bad_input() { 2 } else { 1 };
    CliError {
        code,
        message: e
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" "),
        signal: None,
    }
}

/// The detector options these arguments ask for.
pub fn options(
    min_frames: usize,
    max_vehicles: Option<usize>,
    per_lane: Option<usize>,
    fps: &Option<String>,
) -> Result<DetectOptions, CliError> {
    let mut o = DetectOptions::default();
    if min_frames < 3 {
        return Err(CliError::usage("--min-frames must be at least 3"));
    }
    if max_vehicles == Some(0) || per_lane == Some(0) {
        return Err(CliError::usage(
            "--max-vehicles and --per-lane must be at least 1",
        ));
    }
    o.select.min_frames = min_frames;
    o.quota = Quota {
        max_vehicles,
        per_lane,
    };
    if let Some(s) = fps {
        o.fps = Some(
            super::analyze::parse_fps(s)
                .ok_or_else(|| CliError::usage(format!("--fps {s}: expected N or N/D")))?,
        );
    }
    Ok(o)
}

/// Peak resident memory of this process (Linux `VmHWM`), bytes.
pub fn peak_rss() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// The file's header lines.
fn header(input: &Path, d: &Detection) -> Vec<String> {
    vec![
        format!(
            "Keys proposed by `lanesprite annotate` from {} ({}x{}, {} frames).",
            input.display(),
            d.width,
            d.height,
            d.frames
        ),
        "Windows hold the vehicle and its cast shadow; masks the body only.".into(),
        "Review them (lanesprite inspect --keys THIS -i CLIP -o DIR) before analysing;".into(),
        "the README's \"Automatic keys\" says what to look for.".into(),
    ]
}

/// The annotation TOML of a detection: a header, then per vehicle its
/// `# score` comment and keys.
pub fn keys_toml(input: &Path, d: &Detection) -> String {
    let vehicles: Vec<_> = d
        .annotations
        .vehicles
        .iter()
        .cloned()
        .zip(d.proposals.iter().map(|p| p.comments()))
        .collect();
    to_toml_with_comments(&header(input, d), &vehicles)
}

/// Run `annotate`.
pub fn run(args: AnnotateArgs) -> Result<(), CliError> {
    // Before any work: no output may be an input or another output (the
    // proposals written over the footage or the hand file were exit 0).
    let input = args.input.to_string_lossy();
    let output = args.output.to_string_lossy();
    let score = args.score_against.as_ref().map(|p| p.to_string_lossy());
    let labelme = args.labelme.as_ref().map(|p| p.to_string_lossy());
    let matched = args.write_matched.as_ref().map(|p| p.to_string_lossy());
    let mut inputs = vec![Named::new("--input", &input)];
    if let Some(s) = &score {
        inputs.push(Named::new("--score-against", s));
    }
    let mut outputs = vec![Named::new("--output", &output)];
    if let Some(l) = &labelme {
        outputs.push(Named::new("--labelme", l));
    }
    if let Some(m) = &matched {
        outputs.push(Named::new("--write-matched", m));
    }
    check_distinct(&inputs, &outputs)?;
    let mut opts = options(args.min_frames, args.max_vehicles, args.per_lane, &args.fps)?;
    for kv in &args.set {
        let (k, v) = kv
            .split_once('=')
            .ok_or_else(|| CliError::usage(format!("--set {kv}: expected name=value")))?;
        let v: f64 = v
            .parse()
            .map_err(|_| CliError::usage(format!("--set {kv}: not a number")))?;
        opts.set(k, v).map_err(CliError::usage)?;
    }
    if let Some(p) = &args.pictures {
        let mut it = p.rsplitn(3, ':');
        let (to, from, dir) = (it.next(), it.next(), it.next());
        let parse = |s: Option<&str>| s.and_then(|s| s.parse::<u32>().ok());
        match (dir, parse(from), parse(to)) {
            (Some(d), Some(a), Some(b)) => opts.pictures = Some((PathBuf::from(d), a, b)),
            _ => {
                return Err(CliError::usage(format!(
                    "--pictures {p}: expected DIR:FROM:TO"
                )))
            }
        }
    }
    // Read the hand file first: a broken one should not cost a detection.
    let hand = match &args.score_against {
        Some(p) => Some(annotation::load(p)?),
        None => None,
    };
    let started = Instant::now();
    let mut bars = Bars::default();
    let d = detect(&args.input, &opts, &mut bars).map_err(detect_error)?;
    let elapsed = started.elapsed().as_secs_f64();
    report(&args.input, &d);
    if d.annotations.vehicles.is_empty() {
        return Err(CliError::bad_input(
            &args.input,
            format!(
                "no vehicle worth modelling was found ({} tracks rejected; try a smaller --min-frames)",
                d.rejected.len()
            ),
        ));
    }
    let text = keys_toml(&args.input, &d);
    // What we write must load with the annotation reader, against the video.
    annotation::from_toml_str(&text, &args.output)
        .and_then(|a| a.check_against_video(d.frames, d.width, d.height))
        .map_err(|e| CliError::failure(format!("internal: proposed keys do not load: {e}")))?;
    atomic_write(&args.output, |w: &mut dyn Write| {
        w.write_all(text.as_bytes())
    })?;
    if let Some(dir) = &args.labelme {
        write_labelme(&args.input, &opts, &d, dir)?;
    }
    crate::say!(
        "wrote {} ({} vehicles, {} keys){}",
        args.output.display(),
        d.annotations.vehicles.len(),
        d.annotations
            .vehicles
            .iter()
            .map(|v| v.keys.len())
            .sum::<usize>(),
        args.labelme
            .as_ref()
            .map(|p| format!(" and LabelMe files in {}", p.display()))
            .unwrap_or_default()
    );
    crate::say!(
        "time {:.2} s for {} frames ({:.0} frames/s; background {:.2} s, detection {:.2} s of which decoding {:.2} s, selection {:.2} s); detector state {:.1} MB, peak memory {}",
        elapsed,
        d.frames,
        d.frames as f64 / elapsed.max(1e-9),
        d.timing.background,
        d.timing.detect,
        d.timing.decode,
        d.timing.select,
        d.state_bytes as f64 / 1e6,
        peak_rss()
            .map(|b| format!("{:.1} MB", b as f64 / 1e6))
            .unwrap_or_else(|| "unknown".into())
    );
    if let (Some(hand), Some(path)) = (&hand, &args.score_against) {
        let cmp = compare(&d.annotations, hand);
        print_comparison(path, &cmp, hand.vehicles.len());
        if let Some(out) = &args.write_matched {
            let matched = annotation::Annotations {
                vehicles: cmp
                    .matches
                    .iter()
                    .filter(|m| !m.proposed.is_empty())
                    .map(|m| annotation::VehicleAnnotation {
                        name: m.hand.clone(),
                        keys: m.proposed.clone(),
                    })
                    .collect(),
                road: hand.road,
            };
            atomic_write(out, |w: &mut dyn Write| {
                w.write_all(matched.to_toml_string().as_bytes())
            })?;
        }
        let direct = direct_mask_iou(&d.tracks, d.bin, hand);
        let all: Vec<f64> = direct.iter().flatten().flatten().copied().collect();
        crate::say!(
            "detector bodies at the hand keys (no key interpolation): mean mask IoU {:.3} over {} keys: {}",
            all.iter().sum::<f64>() / all.len().max(1) as f64,
            all.len(),
            all.iter().map(|v| format!("{v:.2}")).collect::<Vec<_>>().join(" ")
        );
    }
    Ok(())
}

/// The per-vehicle and rejection report.
pub fn report(input: &Path, d: &Detection) {
    crate::say!(
        "{}: {}x{}, {} frames (detection at 1/{}), {} tracks: {} kept, {} proposed, {} rejected, {} short-lived",
        input.display(),
        d.width,
        d.height,
        d.frames,
        d.bin,
        d.tracks.len(),
        d.proposals.len() + d.unused.len(),
        d.proposals.len(),
        d.rejected.len(),
        d.short_lived
    );
    crate::say!(
        "{:<16} {:>5} {:>6} {:>11} {:>5} {:>6} {:>6}  key frames",
        "vehicle",
        "lane",
        "kind",
        "frames",
        "score",
        "fit %",
        "stab."
    );
    for (p, v) in d.proposals.iter().zip(&d.annotations.vehicles) {
        let c = &p.candidate;
        let frames: Vec<String> = v.keys.iter().map(|k| k.frame.to_string()).collect();
        crate::say!(
            "{:<16} {:>5} {:>6} {:>11} {:>5.2} {:>6.1} {:>6.2}  {}",
            p.name,
            p.lane,
            p.kind.name(),
            format!("{}-{}", c.first, c.last),
            c.score,
            100.0 * c.fit_error,
            c.stability,
            frames.join(" ")
        );
    }
    for p in &d.unused {
        crate::say!(
            "not proposed (quota): track {} lane {} {} frames {}-{} score {:.2}",
            p.track,
            p.lane,
            p.kind.name(),
            p.candidate.first,
            p.candidate.last,
            p.candidate.score
        );
    }
    for r in &d.rejected {
        crate::say!(
            "rejected: track {} frames {}-{}: {}",
            d.tracks[r.track].id,
            r.frames.0,
            r.frames.1,
            r.reason
        );
    }
}

/// The comparison with hand keys.
pub fn print_comparison(path: &Path, c: &Comparison, hand: usize) {
    crate::say!("against {}:", path.display());
    for m in &c.matches {
        let keys: Vec<String> = m
            .keys
            .iter()
            .map(|k| match k.2 {
                Some(mi) => format!("{}: window {:.2} mask {:.2}", k.0, k.1, mi),
                None => format!("{}: window {:.2}", k.0, k.1),
            })
            .collect();
        crate::say!(
            "  {:<10} {:<6} {:<16} {}",
            m.hand,
            if m.found() { "found" } else { "MISSED" },
            m.auto.as_deref().unwrap_or("-"),
            keys.join(", ")
        );
    }
    crate::say!(
        "recall {}/{} ({:.0} %), mean mask IoU {}, vehicles proposed {} (hand {})",
        c.found(),
        hand,
        100.0 * c.recall(),
        c.mean_mask_iou()
            .map(|v| format!("{v:.3}"))
            .unwrap_or_else(|| "-".into()),
        c.proposed,
        hand
    );
}

/// LabelMe JSON per key frame plus the frame as PNG (the JSON's imagePath).
fn write_labelme(
    input: &Path,
    opts: &DetectOptions,
    d: &Detection,
    dir: &Path,
) -> Result<(), CliError> {
    d.annotations
        .write_labelme(dir, d.width, d.height)
        .map_err(|e| CliError::failure(e.to_string()))?;
    let frames: Vec<u32> = d
        .annotations
        .vehicles
        .iter()
        .flat_map(|v| v.keys.iter().map(|k| k.frame))
        .collect();
    let open = OpenOptions {
        fps_override: opts.fps,
        ..OpenOptions::default()
    };
    grab_frames(input, &open, &frames, |f, frame| {
        write_png(
            &dir.join(format!("{f:06}.png")),
            &convert(frame, Layout::Rgb),
        )
    })?
    .map(|_| ())
    .map_err(CliError::from)
}
