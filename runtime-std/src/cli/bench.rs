//! `lanesprite bench`: the speed/accuracy trade on a real clip. Analyses it
//! once, then replays it at every setting (PCA levels, basis precision,
//! resampler) and writes one CSV row per setting — frames/s, instructions
//! per frame (callgrind, optional), pack and scratch bytes, PSNR/SSIM in the
//! vehicle windows against the real frames, PSNR against the f64 reference
//! renderer — and an SVG plot of PSNR against frames/s with the Pareto front.
//! `--lod T,…` adds rows at the largest K with level of detail on, so the
//! table shows what each threshold saves and costs.

use super::analyze::parse_fps;
use super::progress::Bars;
use crate::analysis::{analyze, AnalyzeOptions};
use crate::cli::error::CliError;
use crate::io::{check_distinct, Named, Outputs, Scratch};
use crate::measure::eval::{evaluate, Score, Setting};
use crate::scene::writer::{pack_bytes_with, Precision};
use clap::Args;
use lanesprite_core::lod::Lod;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `bench`.
#[derive(Args, Debug)]
#[command(
    after_help = "Example (the committed docs/trade.csv and docs/trade.svg):
  lanesprite bench -i ../shared/footage/cdnet-highway.avi -a fixtures/annotations/cdnet-highway.toml \\
      --fps 30 --callgrind --csv docs/trade.csv --svg docs/trade.svg"
)]
pub struct BenchArgs {
    /// Input video.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Key-frame annotations.
    #[arg(long, short)]
    pub annotations: PathBuf,
    /// Frame rate override.
    #[arg(long)]
    pub fps: Option<String>,
    /// Count instructions per frame with valgrind --tool=callgrind (slow).
    #[arg(long)]
    pub callgrind: bool,
    /// CSV table to write.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// SVG plot to write.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Level-of-detail thresholds (comma-separated, grey levels RMS, see
    /// `render --lod`): extra rows at K = 20 with `--lod T` on.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "GREY",
        allow_hyphen_values = true
    )]
    pub lod: Vec<String>,
    /// Resamplers to run (comma-separated; default all three).
    #[arg(long, value_delimiter = ',', value_parser = parse_kernel)]
    pub kernels: Vec<Resample>,
    /// Basis precisions to run (comma-separated `i16`, `i8`; default both).
    #[arg(long, value_delimiter = ',', value_parser = parse_precision)]
    pub precisions: Vec<Precision>,
    /// Also run every setting on a pack with a mip pyramid of N levels
    /// (`analyze --pyramid N`; column `pyramid`; default 0: none).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=8))]
    pub pyramid: u16,
    /// With `--pyramid`: extra rows on the pyramid pack at K = 20 (plain
    /// and each `--lod`) drawn at this `render --pyramid-margin` (1 to 16;
    /// column `pyramid_margin`, empty for the default 1.5).
    #[arg(long, requires = "pyramid")]
    pub pyramid_margin: Option<f32>,
}

fn parse_kernel(s: &str) -> Result<Resample, String> {
    match s {
        "nearest" => Ok(Resample::Nearest),
        "bilinear" => Ok(Resample::Bilinear),
        "bicubic" => Ok(Resample::Bicubic),
        _ => Err(format!("{s}: expected nearest, bilinear or bicubic")),
    }
}

fn parse_precision(s: &str) -> Result<Precision, String> {
    match s {
        "i16" => Ok(Precision::I16),
        "i8" => Ok(Precision::I8),
        _ => Err(format!("{s}: expected i16 or i8")),
    }
}

struct Row {
    precision: Precision,
    /// Pyramid levels of the pack (0: none).
    pyramid: usize,
    /// Pyramid margin in 1/16 (`None`: the default).
    margin_q4: Option<u16>,
    levels: usize,
    resample: Resample,
    lod: Option<Lod>,
    fps: f64,
    instructions: Option<f64>,
    pack_bytes: usize,
    scratch_bytes: usize,
    real: Score,
    reference_db: f64,
}

/// A margin in 1/16 as `render --pyramid-margin` takes it (`20` → `1.25`).
fn margin_text(q4: u16) -> String {
    (f64::from(q4) / 16.0).to_string()
}

fn kernel_name(r: Resample) -> &'static str {
    match r {
        Resample::Nearest => "nearest",
        Resample::Bilinear => "bilinear",
        Resample::Bicubic => "bicubic",
    }
}

/// Instructions of `lanesprite render` of the replay from `start` for
/// `frames` frames (Y4M to a discarded stdout, no still cache) under
/// callgrind: the whole command, so the caller subtracts a 0-frame run.
fn callgrind(scene: &std::path::Path, set: &Setting, start: u64, frames: u64) -> Option<f64> {
    let (levels, r) = (set.levels, set.resample);
    let mut lod: Vec<String> = set
        .lod
        .map(|l| vec!["--lod".into(), l.threshold().to_string()])
        .unwrap_or_default();
    if let Some(q) = set.margin_q4 {
        lod.extend(["--pyramid-margin".into(), margin_text(q)]);
    }
    let exe = std::env::current_exe().ok()?;
    // No gdb server: valgrind would otherwise leave its FIFOs in $TMPDIR
    // when stopped.
    let out = std::process::Command::new("valgrind")
        .args([
            "--tool=callgrind",
            "--callgrind-out-file=/dev/null",
            "--vgdb=no",
        ])
        .arg(exe)
        .args(["render", "--quiet", "--scenario", "replay", "-o", "-"])
        .args(["--still-cache-mib", "0", "--scene"])
        .arg(scene)
        .args([
            "--levels",
            &levels.to_string(),
            "--resample",
            kernel_name(r),
        ])
        .args([
            "--start",
            &start.to_string(),
            "--frames",
            &frames.to_string(),
        ])
        .args(&lod)
        .stdout(std::process::Stdio::null())
        .output()
        .ok()?;
    let err = String::from_utf8_lossy(&out.stderr);
    let line = err.lines().find(|l| l.contains("Collected :"))?;
    line.rsplit(':')
        .next()?
        .trim()
        .replace(',', "")
        .parse()
        .ok()
}

/// Run `bench`.
pub fn run(args: BenchArgs) -> Result<(), CliError> {
    // Before any work: no output may be an input or the other output, and
    // their folders must exist (found now, not after the analysis).
    let (input, annotations) = (
        args.input.to_string_lossy(),
        args.annotations.to_string_lossy(),
    );
    let (csv_spec, svg_spec) = (
        args.csv.as_ref().map(|p| p.to_string_lossy()),
        args.svg.as_ref().map(|p| p.to_string_lossy()),
    );
    let inputs = [
        Named::new("--input", &input),
        Named::new("--annotations", &annotations),
    ];
    let mut outputs = Vec::new();
    if let Some(c) = &csv_spec {
        outputs.push(Named::new("--csv", c));
    }
    if let Some(s) = &svg_spec {
        outputs.push(Named::new("--svg", s));
    }
    check_distinct(&inputs, &outputs)?;
    let mut outs = Outputs::default();
    let csv_slot = args.csv.as_ref().map(|p| outs.reserve(p)).transpose()?;
    let svg_slot = args.svg.as_ref().map(|p| outs.reserve(p)).transpose()?;
    let fps = match &args.fps {
        Some(s) => Some(
            parse_fps(s).ok_or_else(|| CliError::usage(format!("--fps {s}: expected N or N/D")))?,
        ),
        None => None,
    };
    // Refused before the analysis, not minutes into it.
    let lods = args
        .lod
        .iter()
        .map(|t| super::render::parse_lod(t))
        .collect::<Result<Vec<Lod>, CliError>>()?;
    let margin = args
        .pyramid_margin
        .map(super::render::margin_q4)
        .transpose()?;
    let mut bars = Bars::default();
    let a = analyze(
        &args.input,
        &args.annotations,
        &AnalyzeOptions {
            fps,
            ..AnalyzeOptions::default()
        },
        &mut bars,
    )?;
    let frames = crate::measure::eval::between_keys(&a.keys, &a);
    let mut all: Vec<i64> = frames.iter().flatten().copied().collect();
    all.sort_unstable();
    all.dedup();
    // Frames for timing and the reference comparison: every 8th scored frame.
    let sample: Vec<i64> = all.iter().copied().step_by(8).collect();
    let levels = [0usize, 1, 2, 5, 10, 20];
    let kernels = if args.kernels.is_empty() {
        vec![Resample::Nearest, Resample::Bilinear, Resample::Bicubic]
    } else {
        args.kernels.clone()
    };
    let precisions = if args.precisions.is_empty() {
        vec![Precision::I16, Precision::I8]
    } else {
        args.precisions.clone()
    };
    // The pack the callgrind child renders: in a private scratch folder
    // (made exclusively, mode 0700, never a predictable path), removed on
    // any exit: drop, error, or the termination-signal cleanup.
    let scratch = if args.callgrind {
        Some(Scratch::create("bench")?)
    } else {
        None
    };
    let scene = scratch.as_ref().map(|s| s.file("scene.lspk"));
    let mut rows = Vec::new();
    let pyramids: Vec<usize> = if args.pyramid > 0 {
        vec![0, args.pyramid as usize]
    } else {
        vec![0]
    };
    let packs: Vec<(Precision, usize)> = precisions
        .iter()
        .flat_map(|&p| pyramids.iter().map(move |&l| (p, l)))
        .collect();
    for &(precision, pyramid) in &packs {
        let bytes = pack_bytes_with(&a.model, precision, pyramid).map_err(CliError::failure)?;
        let pack =
            ScenePack::parse(&bytes).map_err(|e| CliError::failure(format!("internal: {e}")))?;
        let lods = &lods;
        let settings: Vec<Setting> = kernels
            .iter()
            .flat_map(|&r| {
                let plain = levels.iter().map(move |&k| Setting {
                    levels: k,
                    resample: r,
                    lod: None,
                    margin_q4: None,
                });
                let lod = lods.iter().map(move |&l| Setting {
                    levels: 20,
                    resample: r,
                    lod: Some(l),
                    margin_q4: None,
                });
                // The margin's rows: K = 20 plain and at each LOD, on the
                // pyramid pack only.
                let at_margin = margin
                    .filter(|_| pyramid > 0)
                    .into_iter()
                    .flat_map(move |q| {
                        core::iter::once(None)
                            .chain(lods.iter().map(|&l| Some(l)))
                            .map(move |lod| Setting {
                                levels: 20,
                                resample: r,
                                lod,
                                margin_q4: Some(q),
                            })
                    });
                plain.chain(lod).chain(at_margin)
            })
            .collect();
        let scores = evaluate(&bytes, &args.input, fps, &frames, &settings)?;
        if let Some(p) = &scene {
            std::fs::write(p, &bytes)
                .map_err(|e| CliError::failure(format!("{}: {e}", p.display())))?;
        }
        let inst: Vec<Instance> = (0..pack.vehicle_count() as u16)
            .map(|v| Instance::replay(v, 0, 0))
            .collect();
        let mut buf = vec![0u8; pack.layout().frame_bytes(pack.width(), pack.height())];
        let mut scratch = vec![0i32; scratch_words(&pack)];
        let (w, h) = (pack.width(), pack.height());
        for (s, set) in settings.iter().enumerate() {
            // A termination signal: stop between settings (nothing written;
            // the scratch folder and the reserved outputs are dropped).
            if let Some(sig) = crate::interrupt::requested() {
                return Err(CliError::interrupted(
                    sig,
                    format!(
                        " after {} of {} settings; nothing written",
                        rows.len(),
                        packs.len() * settings.len()
                    ),
                ));
            }
            let opts = RenderOptions {
                levels: set.levels,
                resample: set.resample,
                fill_background: true,
                lod: set.lod,
                ..RenderOptions::default()
            };
            let pack = set.margin_q4.map_or(pack, |q| pack.with_pyramid_margin(q));
            // Speed: three passes over the sample frames, the median.
            let mut times = Vec::new();
            for _ in 0..3 {
                let t = Instant::now();
                for &f in &sample {
                    render_frame(&pack, &inst, f as u64, &opts, &mut buf, &mut scratch)
                        .map_err(CliError::failure)?;
                }
                times.push(t.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let fps_v = sample.len() as f64 / times[1];
            // Against the f64 reference on the unquantised model, luma in the windows.
            let (mut sse, mut n) = (0f64, 0usize);
            for &f in sample.iter().step_by(4) {
                render_frame(&pack, &inst, f as u64, &opts, &mut buf, &mut scratch)
                    .map_err(CliError::failure)?;
                let r = crate::measure::reference::render(
                    &a.model,
                    &inst,
                    f as u64,
                    set.levels,
                    set.resample,
                );
                for i in &inst {
                    if let Some((win, _)) = crate::measure::reference::place(&a.model, i, f as u64)
                    {
                        let x0 = win[0].floor().max(0.0) as usize;
                        let y0 = win[1].floor().max(0.0) as usize;
                        let x1 = (win[2].ceil().max(0.0) as usize).min(w);
                        let y1 = (win[3].ceil().max(0.0) as usize).min(h);
                        for y in y0..y1 {
                            for x in x0..x1 {
                                let d = buf[y * w + x] as f64 - r.planes[0][y * w + x] as f64;
                                sse += d * d;
                                n += 1;
                            }
                        }
                    }
                }
            }
            // The reference has no level of detail: not comparable.
            let reference_db = if set.lod.is_some() {
                f64::NAN
            } else if sse == 0.0 {
                f64::INFINITY
            } else {
                10.0 * (255.0f64 * 255.0 * n as f64 / sse).log10()
            };
            let instructions = scene.as_deref().and_then(|p| {
                let n = 4u64;
                let start = sample.get(sample.len() / 2).copied().unwrap_or(0) as u64;
                match (callgrind(p, set, start, n), callgrind(p, set, start, 0)) {
                    (Some(with), Some(without)) => Some((with - without) / n as f64),
                    _ => None,
                }
            });
            let mut real = Score::default();
            scores.scores[s].iter().for_each(|x| real.add(x));
            rows.push(Row {
                precision,
                pyramid,
                margin_q4: set.margin_q4,
                levels: set.levels,
                resample: set.resample,
                lod: set.lod,
                fps: fps_v,
                instructions,
                pack_bytes: bytes.len(),
                scratch_bytes: 4 * scratch_words(&pack),
                real,
                reference_db,
            });
            eprint!(".");
        }
    }
    eprintln!();
    drop(scratch);
    let front = pareto(&rows);
    let mut csv = String::from(
        "precision,levels,resample,lod,pyramid,pyramid_margin,fps,instructions_per_frame,pack_bytes,scratch_bytes,psnr_real_db,ssim_real,psnr_reference_db,pareto\n",
    );
    for (i, r) in rows.iter().enumerate() {
        let _ = writeln!(
            csv,
            "{:?},{},{},{},{},{},{:.1},{},{},{},{:.3},{:.4},{},{}",
            r.precision,
            r.levels,
            kernel_name(r.resample),
            r.lod.map_or(String::new(), |l| l.threshold().to_string()),
            r.pyramid,
            r.margin_q4.map_or(String::new(), margin_text),
            r.fps,
            r.instructions.map_or(String::new(), |v| format!("{v:.0}")),
            r.pack_bytes,
            r.scratch_bytes,
            r.real.psnr(),
            r.real.ssim(),
            if r.reference_db.is_nan() {
                String::new()
            } else {
                format!("{:.2}", r.reference_db)
            },
            front.contains(&i)
        );
    }
    crate::say!("{}", csv.trim_end());
    if let Some(slot) = csv_slot {
        outs.fill(slot, |w| w.write_all(csv.as_bytes()))?;
    }
    if let Some(slot) = svg_slot {
        let svg = plot(&rows, &front, &args.input.display().to_string());
        outs.fill(slot, |w| w.write_all(svg.as_bytes()))?;
    }
    outs.commit()?;
    Ok(())
}

/// Indices of the settings no other setting beats in both speed and
/// accuracy. Speed is instructions per frame when counted (repeatable),
/// else frames/s (noisy on a shared machine).
fn pareto(rows: &[Row]) -> Vec<usize> {
    let speed = |r: &Row| r.instructions.map_or(r.fps, |i| 1.0 / i.max(1.0));
    (0..rows.len())
        .filter(|&i| {
            let r = &rows[i];
            !rows.iter().any(|o| {
                let (so, sr) = (speed(o), speed(r));
                so >= sr
                    && o.real.psnr() >= r.real.psnr()
                    && (so > sr || o.real.psnr() > r.real.psnr())
            })
        })
        .collect()
}

fn plot(rows: &[Row], front: &[usize], title: &str) -> String {
    let (w, h, m) = (760.0, 480.0, 60.0);
    // With callgrind counts the x axis is frames/s at 10^9 instructions/s:
    // repeatable, unlike wall-clock frames/s on a shared machine.
    let counted = rows.iter().all(|r| r.instructions.is_some());
    let speed = |r: &Row| {
        if counted {
            1e9 / r.instructions.unwrap_or(1.0).max(1.0)
        } else {
            r.fps
        }
    };
    let fmax = rows.iter().map(speed).fold(0.0, f64::max) * 1.05;
    let (pmin, pmax) = rows
        .iter()
        .map(|r| r.real.psnr())
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p), b.max(p)));
    let (pmin, pmax) = ((pmin - 0.5).floor(), (pmax + 0.5).ceil());
    let x = |f: f64| m + (w - 2.0 * m) * f / fmax;
    let y = |p: f64| h - m - (h - 2.0 * m) * (p - pmin) / (pmax - pmin);
    // The Pareto front's settings are listed in a key right of the plot,
    // numbered; the plot marks each front point with its number only
    // (close settings' full labels overlapped).
    let key_w = 280.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{h}\" font-family=\"sans-serif\" font-size=\"11\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
        w + key_w
    );
    let _ = writeln!(s, "<text x=\"{m}\" y=\"20\" font-size=\"13\">Replay PSNR in vehicle windows vs render speed — {title}</text>");
    let _ = writeln!(
        s,
        "<line x1=\"{m}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"black\"/>",
        h - m,
        w - m,
        h - m
    );
    let _ = writeln!(
        s,
        "<line x1=\"{m}\" y1=\"{m}\" x2=\"{m}\" y2=\"{}\" stroke=\"black\"/>",
        h - m
    );
    for i in 0..=5 {
        let f = fmax * i as f64 / 5.0;
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{:.0}</text>",
            x(f),
            h - m + 16.0,
            f
        );
        let p = pmin + (pmax - pmin) * i as f64 / 5.0;
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{:.1}</text>",
            m - 6.0,
            y(p) + 4.0,
            p
        );
    }
    let xlabel = if counted {
        "frames per second at 10^9 instructions/s (callgrind count; one thread)"
    } else {
        "frames per second (replay, one thread, wall clock)"
    };
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{xlabel}</text>",
        w / 2.0,
        h - 20.0
    );
    let _ = writeln!(s, "<text x=\"16\" y=\"{}\" transform=\"rotate(-90 16 {})\" text-anchor=\"middle\">luma PSNR vs real frames (dB)</text>", h / 2.0, h / 2.0);
    let mut pts: Vec<&usize> = front.iter().collect();
    pts.sort_by(|a, b| speed(&rows[**a]).total_cmp(&speed(&rows[**b])));
    let path: Vec<String> = pts
        .iter()
        .map(|&&i| format!("{:.1},{:.1}", x(speed(&rows[i])), y(rows[i].real.psnr())))
        .collect();
    let _ = writeln!(
        s,
        "<polyline points=\"{}\" fill=\"none\" stroke=\"#d33\" stroke-width=\"1.5\"/>",
        path.join(" ")
    );
    for (i, r) in rows.iter().enumerate() {
        let colour = match r.resample {
            Resample::Nearest => "#888",
            Resample::Bilinear => "#27c",
            Resample::Bicubic => "#2a5",
        };
        let shape = if r.precision == Precision::I8 {
            "rect"
        } else {
            "circle"
        };
        let (cx, cy) = (x(speed(r)), y(r.real.psnr()));
        if r.pyramid > 0 {
            // A pyramid pack: a diamond, outlined with --lod.
            let fill = if r.lod.is_some() { "none" } else { colour };
            let _ = writeln!(
                s,
                "<polygon points=\"{:.1},{:.1} {:.1},{:.1} {:.1},{:.1} {:.1},{:.1}\" fill=\"{fill}\" stroke=\"{colour}\" stroke-width=\"1.5\"/>",
                cx,
                cy - 5.0,
                cx + 5.0,
                cy,
                cx,
                cy + 5.0,
                cx - 5.0,
                cy
            );
        } else if r.lod.is_some() {
            // Level of detail: a ring.
            let _ = writeln!(
                s,
                "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"5\" fill=\"none\" stroke=\"{colour}\" stroke-width=\"2\"/>"
            );
        } else if shape == "circle" {
            let _ = writeln!(
                s,
                "<circle cx=\"{cx:.1}\" cy=\"{cy:.1}\" r=\"4\" fill=\"{colour}\"/>"
            );
        } else {
            let _ = writeln!(
                s,
                "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"7\" height=\"7\" fill=\"{colour}\"/>",
                cx - 3.5,
                cy - 3.5
            );
        }
        if let Some(rank) = pts.iter().position(|&&p| p == i) {
            // Neighbours on the front are often close: numbers alternate
            // above and below their points.
            let dy = if rank % 2 == 0 { -4.0 } else { 14.0 };
            let _ = writeln!(
                s,
                "<text x=\"{:.1}\" y=\"{:.1}\" fill=\"#d33\">{}</text>",
                cx + 6.0,
                cy + dy,
                rank + 1
            );
        }
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{m}\" font-weight=\"bold\">Pareto front, slowest first</text>",
        w
    );
    // 16 px a line, closer when the front is long (the key stays inside).
    let step = (16.0f64).min((h - m - 10.0) / (pts.len() as f64 + 1.0));
    for (rank, &&i) in pts.iter().enumerate() {
        let r = &rows[i];
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\">{}. K{} {:?} {}{}{}{}</text>",
            w,
            m + step * (rank + 1) as f64,
            rank + 1,
            r.levels,
            r.precision,
            kernel_name(r.resample),
            r.lod
                .map_or(String::new(), |l| format!(" lod {}", l.threshold())),
            if r.pyramid > 0 {
                format!(" pyramid {}", r.pyramid)
            } else {
                String::new()
            },
            r.margin_q4
                .map_or(String::new(), |q| format!(" margin {}", margin_text(q)))
        );
    }
    let _ = writeln!(s, "<text x=\"{m}\" y=\"36\">circles i16, squares i8, rings --lod, diamonds a pyramid pack (outlined with --lod);</text>");
    let _ = writeln!(s, "<text x=\"{m}\" y=\"50\">grey nearest, blue bilinear, green bicubic; red: the Pareto front, numbered as in the key</text>");
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(pyramid: usize, lod: Option<f32>, instructions: f64, sse: f64) -> Row {
        Row {
            precision: Precision::I16,
            pyramid,
            margin_q4: None,
            levels: 20,
            resample: Resample::Bilinear,
            lod: lod.and_then(Lod::new),
            fps: 0.0,
            instructions: Some(instructions),
            pack_bytes: 0,
            scratch_bytes: 0,
            real: Score {
                frames: 1,
                samples: 1000,
                sse,
                ssim: 0.9,
            },
            reference_db: 60.0,
        }
    }

    /// Pyramid rows are diamonds (outlined with LOD) and say so in their
    /// labels; neighbouring labels on the front alternate above and below.
    #[test]
    fn the_plot_marks_pyramid_rows_and_staggers_labels() {
        let rows = [
            row(0, None, 4e6, 100.0),
            row(3, None, 3e6, 200.0),
            row(3, Some(1.25), 2e6, 400.0),
        ];
        let front = pareto(&rows);
        assert_eq!(front.len(), 3, "{front:?}");
        let svg = plot(&rows, &front, "t");
        assert_eq!(svg.matches("<polygon").count(), 2, "{svg}");
        assert_eq!(svg.matches("fill=\"none\" stroke=\"#27c\"").count(), 1);
        assert!(svg.contains("K20 I16 bilinear lod 1.25 pyramid 3</text>"));
        assert!(svg.contains("K20 I16 bilinear pyramid 3</text>"));
        let num = |l: &str, key: &str| -> f64 {
            let v = l.split(key).nth(1).unwrap();
            let end = v.find(|c: char| c != '.' && c != '-' && !c.is_ascii_digit());
            v[..end.unwrap_or(v.len())].parse().unwrap()
        };
        // Marker centres (a circle's cy, a diamond's second vertex's y) and
        // label baselines, both in row order.
        let marks: Vec<f64> = svg
            .lines()
            .filter_map(|l| {
                if l.starts_with("<circle") {
                    Some(num(l, "cy=\""))
                } else if l.starts_with("<polygon") {
                    Some(num(l.split(' ').nth(2).unwrap(), ","))
                } else {
                    None
                }
            })
            .collect();
        let labels: Vec<f64> = svg
            .lines()
            .filter(|l| l.starts_with("<text") && l.contains("#d33"))
            .map(|l| num(l, "y=\""))
            .collect();
        assert_eq!((marks.len(), labels.len()), (3, 3), "{svg}");
        // Slowest first along the front: above, below, above.
        let dy: Vec<f64> = labels.iter().zip(&marks).map(|(l, m)| l - m).collect();
        assert_eq!(dy, [-4.0, 14.0, -4.0], "{svg}");
    }
}
