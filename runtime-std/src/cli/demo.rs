//! `lanesprite demo`: the four example scenarios rendered from a scene pack
//! built into the binary, each as `<name>.y4m`, `<name>-labels.csv` and
//! `<name>-contact.png` (eight frames tiled, RGB).

use crate::cli::error::CliError;
use crate::cli::render::progress;
use crate::io::{self as video, yuv420_to_rgb, Frame, Layout, VideoInfo};
use crate::runtime::{run_job, Job, LabelFile, Pace, DEFAULT_STILL_MIB};
use crate::scenario;
use clap::Args;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scene pack built into the binary: the one place to switch it.
pub fn demo_pack_bytes() -> &'static [u8] {
    include_bytes!("../../../fixtures/demo/demo.lspk")
}

/// The example scenarios, `(name, TOML)`, as shipped in `fixtures/scenarios/`.
pub const SCENARIOS: [(&str, &str); 4] = [
    (
        "normal",
        include_str!("../../../fixtures/scenarios/normal.toml"),
    ),
    ("jam", include_str!("../../../fixtures/scenarios/jam.toml")),
    (
        "stopped",
        include_str!("../../../fixtures/scenarios/stopped.toml"),
    ),
    (
        "wrong-way",
        include_str!("../../../fixtures/scenarios/wrong-way.toml"),
    ),
];

/// Frames on a contact sheet.
const SHEET_FRAMES: u64 = 8;
/// Columns of a contact sheet.
const SHEET_COLUMNS: usize = 4;

/// Arguments of `demo`.
#[derive(Args, Debug)]
#[command(after_help = "\
Examples:
  lanesprite demo
  lanesprite demo --output /tmp/demo && ffplay /tmp/demo/jam.y4m

Writes normal, jam, stopped and wrong-way as <name>.y4m, <name>-labels.csv
and <name>-contact.png, from the scene pack built into the binary.")]
pub struct DemoArgs {
    /// Folder to write into (created if missing).
    #[arg(long, short, default_value = "lanesprite-demo")]
    pub output: PathBuf,
    /// No progress bars.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Tiles `frames` (same size) into one RGB picture, `zoom`× nearest.
fn contact_sheet(frames: &[Frame], zoom: usize) -> Option<Frame> {
    let first = frames.first()?;
    let (w, h) = (first.width * zoom, first.height * zoom);
    let cols = SHEET_COLUMNS.min(frames.len());
    let rows = frames.len().div_ceil(cols);
    let gap = 2;
    let (sw, sh) = (cols * w + (cols - 1) * gap, rows * h + (rows - 1) * gap);
    let mut sheet = Frame::filled(Layout::Rgb, sw, sh, [255, 255, 255]);
    for (k, f) in frames.iter().enumerate() {
        let rgb = match f.layout {
            Layout::Yuv420 => yuv420_to_rgb(f),
            Layout::Rgb => f.clone(),
            Layout::Mono => video::convert(f, Layout::Rgb),
        };
        let (ox, oy) = ((k % cols) * (w + gap), (k / cols) * (h + gap));
        for p in 0..3 {
            for y in 0..h {
                for x in 0..w {
                    sheet.planes[p][(oy + y) * sw + ox + x] =
                        rgb.planes[p][(y / zoom) * rgb.width + x / zoom];
                }
            }
        }
    }
    Some(sheet)
}

/// Run `demo`.
pub fn run(args: DemoArgs) -> Result<(), CliError> {
    let t0 = Instant::now();
    let pack = ScenePack::parse(demo_pack_bytes())
        .map_err(|e| CliError::failure(format!("built-in scene pack: {e}")))?;
    crate::cli::inspect::output_folder(&args.output)?;
    let zoom = (640 / pack.width()).clamp(1, 4);
    let mut wrote = Vec::new();
    for (name, text) in SCENARIOS {
        let sc = scenario::parse(text, &pack).map_err(|e| {
            CliError::failure(format!("built-in {}", e.message(&format!("{name}.toml"))))
        })?;
        let fps = sc.fps.unwrap_or(pack.fps());
        let info = VideoInfo {
            layout: pack.layout(),
            width: pack.width(),
            height: pack.height(),
            fps,
            frames: Some(sc.frames as usize),
        };
        let y4m = args.output.join(format!("{name}.y4m"));
        let csv = args.output.join(format!("{name}-labels.csv"));
        let png = args.output.join(format!("{name}-contact.png"));
        let sink = video::open_sink(&y4m.to_string_lossy(), &info)?;
        let labels = LabelFile::create_for(&csv, pack.road().is_some())?;
        let bar = progress(Some(sc.frames), args.quiet, name);
        let picks: Vec<u64> = (0..SHEET_FRAMES)
            .map(|k| (2 * k + 1) * sc.frames / (2 * SHEET_FRAMES))
            .collect();
        let mut shots = Vec::new();
        let job = Job {
            scenario: &sc,
            opts: RenderOptions::default(),
            band: pack.height(),
            threads: 1,
            start: 0,
            count: Some(sc.frames),
            looping: false,
            fps,
            pace: Pace::Free,
            trigger: None,
            base: None,
            report_timing: false,
            still_bytes: DEFAULT_STILL_MIB << 20,
        };
        let s = run_job(&pack, job, sink, Some(labels), |i, f| {
            bar.inc(1);
            if picks.contains(&i) {
                shots.push(f.clone());
            }
        })?;
        bar.finish_and_clear();
        if let Some(sheet) = contact_sheet(&shots, zoom) {
            video::write_png(&png, &sheet)?;
        }
        wrote.push((name, s.frames, y4m, csv, png));
    }
    let shown = |p: &Path| p.display().to_string();
    crate::say!(
        "lanesprite demo: {} scenarios from the built-in {}x{} scene pack in {:.2} s:",
        wrote.len(),
        pack.width(),
        pack.height(),
        t0.elapsed().as_secs_f64()
    );
    for (name, frames, y4m, csv, png) in &wrote {
        crate::say!(
            "  {name:<10} {frames} frames  {}  {}  {}",
            shown(y4m),
            shown(csv),
            shown(png)
        );
    }
    if let Some((_, _, y4m, _, _)) = wrote.first() {
        crate::say!("play: ffplay {}   (or mpv, or vlc)", shown(y4m));
    }
    Ok(())
}
