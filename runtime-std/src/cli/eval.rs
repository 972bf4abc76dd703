//! `lanesprite eval`: analyse a clip in memory and score replays of it
//! against the real frames — the accuracy studies of METHOD.md.

use super::analyze::{parse_fps, ExtrapolationArg, ResampleArg};
use super::progress::Bars;
use crate::analysis::ar::ArMethod;
use crate::analysis::{analyze, Analysis, AnalyzeOptions, FitKind};
use crate::cli::error::CliError;
use crate::measure::eval::{evaluate, Evaluation, Score, Setting};
use crate::measure::stages::{stage_scores, Stage};
use crate::scene::writer::{pack_bytes, Precision};
use clap::{Args, ValueEnum};
use lanesprite_core::resample::Resample;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Arguments of `eval`.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  lanesprite eval -i ../shared/footage/cdnet-highway.avi -a fixtures/annotations/cdnet-highway.toml --fps 30
  lanesprite eval -i clip.y4m -a cars.toml --study extrapolation
  lanesprite eval -i clip.y4m -a cars.toml --study resample --csv resample.csv")]
pub struct EvalArgs {
    /// Input video.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Key-frame annotations.
    #[arg(long, short)]
    pub annotations: PathBuf,
    /// Frame rate override.
    #[arg(long)]
    pub fps: Option<String>,
    /// What to compare.
    #[arg(long, value_enum, default_value_t = Study::Levels)]
    pub study: Study,
    /// Also write the table as CSV.
    #[arg(long)]
    pub csv: Option<PathBuf>,
}

/// The accuracy studies.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Study {
    /// PSNR/SSIM per vehicle at K = 0, 1, 2, 5, 10, 20 and all components, and the background alone.
    Levels,
    /// Hold back the last 20 % of each vehicle's usable frames and extrapolate them.
    Extrapolation,
    /// Bilinear against bicubic, both directions, full K.
    Resample,
    /// Shadow-map feathering at the window border off and on.
    Feather,
    /// Joint against independent trajectory fit.
    Fit,
    /// i16 against i8 basis.
    Precision,
    /// The loss stage by stage: background, resampling round trip, each
    /// frame's own appearance vector, the f64 model and the pack at all
    /// components and at K = 20; each vehicle alone, in the windows of its
    /// keys' exact fit (the shared scorer's).
    Stages,
    /// The seam: mean absolute luma step across each window's border and
    /// across the mask edge, replay (default settings) against the real
    /// frame, over the usable frames between the keys.
    Seams,
}

struct Row {
    label: String,
    per_vehicle: Vec<Score>,
}

fn run_analysis(args: &EvalArgs, opts: &AnalyzeOptions) -> Result<Analysis, CliError> {
    let mut bars = Bars::default();
    Ok(analyze(&args.input, &args.annotations, opts, &mut bars)?)
}

fn score(
    args: &EvalArgs,
    fps: Option<(u32, u32)>,
    a: &Analysis,
    precision: Precision,
    frames: &[Vec<i64>],
    settings: &[Setting],
) -> Result<Evaluation, CliError> {
    let bytes = pack_bytes(&a.model, precision).map_err(CliError::failure)?;
    Ok(evaluate(&bytes, &args.input, fps, frames, settings)?)
}

/// Usable frames between the first and last key of each vehicle.
fn key_ranges(a: &Analysis) -> Vec<Vec<i64>> {
    crate::measure::eval::between_keys(&a.keys, a)
}

/// Analyse with `opts`, score the replay at `settings` (i16) between the
/// keys: the vehicle names and, per setting, the per-vehicle scores.
fn variant(
    args: &EvalArgs,
    fps: Option<(u32, u32)>,
    opts: &AnalyzeOptions,
    settings: &[Setting],
) -> Result<(Vec<String>, Vec<Vec<Score>>), CliError> {
    let a = run_analysis(args, opts)?;
    let frames = key_ranges(&a);
    let e = score(args, fps, &a, Precision::I16, &frames, settings)?;
    Ok((
        a.vehicles.iter().map(|r| r.name.clone()).collect(),
        e.scores,
    ))
}

/// Run `eval`.
pub fn run(args: EvalArgs) -> Result<(), CliError> {
    let fps = match &args.fps {
        Some(s) => Some(
            parse_fps(s).ok_or_else(|| CliError::usage(format!("--fps {s}: expected N or N/D")))?,
        ),
        None => None,
    };
    let base = AnalyzeOptions {
        fps,
        ..AnalyzeOptions::default()
    };
    let full = |r: Resample| Setting {
        levels: usize::MAX,
        resample: r,
        lod: None,
        margin_q4: None,
    };
    let mut rows: Vec<Row> = Vec::new();
    let mut names: Vec<String> = Vec::new();
    match args.study {
        Study::Levels => {
            let a = run_analysis(
                &args,
                &AnalyzeOptions {
                    levels: lanesprite_core::pack::MAX_COMPONENTS,
                    energy: 1.0,
                    ..base.clone()
                },
            )?;
            names = a.vehicles.iter().map(|r| r.name.clone()).collect();
            let frames = key_ranges(&a);
            let ks = [0usize, 1, 2, 5, 10, 20, usize::MAX];
            let settings: Vec<Setting> = ks
                .iter()
                .map(|&k| Setting {
                    levels: k,
                    resample: Resample::Bicubic,
                    lod: None,
                    margin_q4: None,
                })
                .collect();
            let e = score(&args, fps, &a, Precision::I16, &frames, &settings)?;
            rows.push(Row {
                label: "background".into(),
                per_vehicle: e.background.clone(),
            });
            for (k, s) in ks.iter().zip(e.scores) {
                let label = if *k == usize::MAX {
                    let all: Vec<String> = a.vehicles.iter().map(|r| r.k.to_string()).collect();
                    format!("K=all ({})", all.join("/"))
                } else {
                    format!("K={k}")
                };
                rows.push(Row {
                    label,
                    per_vehicle: s,
                });
            }
        }
        Study::Extrapolation => {
            let methods: [(&str, ArMethod); 10] = [
                (
                    "validated (per component, the best forecaster of the observed end)",
                    ArMethod::Validated,
                ),
                (
                    "BurgDiff (AR(3) on differences, damping 0.9)",
                    ArMethod::from(ExtrapolationArg::BurgDiff),
                ),
                (
                    "BurgDiff damping 0.8",
                    ArMethod::BurgDiff {
                        order: 3,
                        damping: 0.8,
                    },
                ),
                (
                    "BurgDiff damping 0.97",
                    ArMethod::BurgDiff {
                        order: 3,
                        damping: 0.97,
                    },
                ),
                (
                    "Burg AR(3), damping 0.9",
                    ArMethod::from(ExtrapolationArg::Burg),
                ),
                ("Trend (10, 0.9)", ArMethod::from(ExtrapolationArg::Trend)),
                (
                    "smoothed level (line end of last 8, no slope)",
                    ArMethod::Trend {
                        window: 8,
                        damping: 0.0,
                    },
                ),
                (
                    "smoothed level (line end of last 16, no slope)",
                    ArMethod::Trend {
                        window: 16,
                        damping: 0.0,
                    },
                ),
                ("repeat last (baseline)", ArMethod::RepeatLast),
                ("mean appearance (baseline)", ArMethod::Mean),
            ];
            let mut n = Vec::new();
            for (label, m) in methods {
                let opts = AnalyzeOptions {
                    holdout: 0.2,
                    extrapolation: m,
                    ..base.clone()
                };
                let a = run_analysis(&args, &opts)?;
                n = a.vehicles.iter().map(|r| r.name.clone()).collect();
                let frames: Vec<Vec<i64>> =
                    a.vehicles.iter().map(|r| r.held_back.clone()).collect();
                let e = score(
                    &args,
                    fps,
                    &a,
                    Precision::I16,
                    &frames,
                    &[full(Resample::Bicubic)],
                )?;
                rows.push(Row {
                    label: label.into(),
                    per_vehicle: e.scores[0].clone(),
                });
            }
            names = n;
        }
        Study::Resample => {
            for r in [ResampleArg::Bilinear, ResampleArg::Bicubic] {
                let opts = AnalyzeOptions {
                    resample: r.into(),
                    ..base.clone()
                };
                let (n, s) = variant(
                    &args,
                    fps,
                    &opts,
                    &[full(Resample::Bilinear), full(Resample::Bicubic)],
                )?;
                names = n;
                for (kernel, per_vehicle) in ["Bilinear", "Bicubic"].iter().zip(s) {
                    rows.push(Row {
                        label: format!("analyse {r:?}, render {kernel}"),
                        per_vehicle,
                    });
                }
            }
        }
        Study::Feather => {
            for f in [0.0, 0.1, 0.2] {
                let opts = AnalyzeOptions {
                    feather: f,
                    ..base.clone()
                };
                let (n, mut s) = variant(&args, fps, &opts, &[full(Resample::Bicubic)])?;
                names = n;
                rows.push(Row {
                    label: format!("feather {f}"),
                    per_vehicle: s.remove(0),
                });
            }
        }
        Study::Fit => {
            for fit in [FitKind::Keyed, FitKind::Joint, FitKind::Independent] {
                let opts = AnalyzeOptions {
                    fit,
                    ..base.clone()
                };
                let (n, mut s) = variant(&args, fps, &opts, &[full(Resample::Bicubic)])?;
                names = n;
                rows.push(Row {
                    label: format!("fit {fit:?}"),
                    per_vehicle: s.remove(0),
                });
            }
        }
        Study::Stages => {
            let a = run_analysis(
                &args,
                &AnalyzeOptions {
                    levels: lanesprite_core::pack::MAX_COMPONENTS,
                    energy: 1.0,
                    keep_samples: true,
                    ..base.clone()
                },
            )?;
            names = a.vehicles.iter().map(|r| r.name.clone()).collect();
            let bytes = pack_bytes(&a.model, Precision::I16).map_err(CliError::failure)?;
            let k = AnalyzeOptions::default().levels;
            let stages = [
                (Stage::Background, "background".to_string()),
                (Stage::RoundTrip, "round trip (no mask, no shadow)".into()),
                (Stage::Sample, "own sample (no PCA)".into()),
                (Stage::Model(usize::MAX), "model f64, K=all".into()),
                (Stage::Pack(usize::MAX), "pack, K=all".into()),
                (Stage::Model(k), format!("model f64, K={k}")),
                (Stage::Pack(k), format!("pack, K={k}")),
            ];
            // K = 20 as analyze gives it: the default analysis, whose
            // coefficients are fitted to a truncated model (drawn fit, fill
            // rounds), not the full-rank model cut to 20 components.
            let d = run_analysis(
                &args,
                &AnalyzeOptions {
                    keep_samples: true,
                    ..base.clone()
                },
            )?;
            let d_bytes = pack_bytes(&d.model, Precision::I16).map_err(CliError::failure)?;
            let list: Vec<Stage> = stages[..5].iter().map(|s| s.0).collect();
            let mut scores = stage_scores(&a, &bytes, &args.input, fps, &list)?;
            let list: Vec<Stage> = stages[5..].iter().map(|s| s.0).collect();
            scores.extend(stage_scores(&d, &d_bytes, &args.input, fps, &list)?);
            for ((_, label), per_vehicle) in stages.into_iter().zip(scores) {
                rows.push(Row { label, per_vehicle });
            }
        }
        Study::Seams => {
            let a = run_analysis(&args, &base)?;
            let frames = key_ranges(&a);
            let bytes = pack_bytes(&a.model, Precision::I16).map_err(CliError::failure)?;
            let seams = crate::measure::seam::seams(&bytes, &a.model, &args.input, fps, &frames)?;
            return print_seams(&args, &a, &seams);
        }
        Study::Precision => {
            let a = run_analysis(&args, &base)?;
            names = a.vehicles.iter().map(|r| r.name.clone()).collect();
            let frames = key_ranges(&a);
            for p in [Precision::I16, Precision::I8] {
                let e = score(&args, fps, &a, p, &frames, &[full(Resample::Bicubic)])?;
                rows.push(Row {
                    label: format!("basis {p:?}"),
                    per_vehicle: e.scores[0].clone(),
                });
            }
        }
    }
    print_table(&args, &names, &rows)
}

fn print_seams(
    args: &EvalArgs,
    a: &Analysis,
    seams: &[crate::measure::seam::Seam],
) -> Result<(), CliError> {
    use crate::measure::seam::Steps;
    let mut out = String::new();
    let mut csv = String::from("vehicle,edge,pairs,replay_step,real_step,excess\n");
    let _ = writeln!(
        out,
        "{:<14} {:>24} {:>24}",
        "seam step (grey levels)", "window border replay/real", "mask edge replay/real"
    );
    let (mut border, mut mask) = (Steps::default(), Steps::default());
    let mut line = |out: &mut String, name: &str, b: &Steps, m: &Steps| {
        let (br, bf) = b.means();
        let (mr, mf) = m.means();
        let _ = writeln!(
            out,
            "{name:<23} {br:>8.2}/{bf:.2} ({:+.2}) {mr:>10.2}/{mf:.2} ({:+.2})",
            b.excess(),
            m.excess()
        );
        for (edge, s) in [("border", b), ("mask", m)] {
            let (r, f) = s.means();
            let _ = writeln!(
                csv,
                "{name},{edge},{},{r:.3},{f:.3},{:.3}",
                s.pairs,
                s.excess()
            );
        }
    };
    for (r, s) in a.vehicles.iter().zip(seams) {
        border.add(&s.border);
        mask.add(&s.mask);
        line(&mut out, &r.name, &s.border, &s.mask);
    }
    line(&mut out, "all", &border, &mask);
    crate::say!("{}", out.trim_end());
    if let Some(p) = &args.csv {
        crate::io::atomic_write(p, |w| w.write_all(csv.as_bytes()))?;
    }
    Ok(())
}

fn print_table(args: &EvalArgs, names: &[String], rows: &[Row]) -> Result<(), CliError> {
    let mut out = String::new();
    let mut csv = String::from("setting,vehicle,frames,psnr_db,ssim\n");
    let _ = write!(out, "{:<46}", "luma PSNR dB / SSIM in windows");
    for n in names {
        let _ = write!(out, " {:>14}", n);
    }
    let _ = writeln!(out, " {:>14} {:>7}", "all", "mean dB");
    for r in rows {
        let _ = write!(out, "{:<46}", r.label);
        let mut all = Score::default();
        // The mean of the vehicles' dB: the shared scorer's clip figure.
        let mut db = 0.0;
        for (n, s) in names.iter().zip(&r.per_vehicle) {
            all.add(s);
            db += s.psnr() / names.len().max(1) as f64;
            let _ = write!(out, " {:>8.2}/{:.3}", s.psnr(), s.ssim());
            let _ = writeln!(
                csv,
                "{},{},{},{:.3},{:.4}",
                r.label,
                n,
                s.frames,
                s.psnr(),
                s.ssim()
            );
        }
        let _ = writeln!(out, " {:>8.2}/{:.3} {db:>7.2}", all.psnr(), all.ssim());
        let _ = writeln!(
            csv,
            "{},all,{},{:.3},{:.4}",
            r.label,
            all.frames,
            all.psnr(),
            all.ssim()
        );
    }
    crate::say!("{}", out.trim_end());
    if let Some(p) = &args.csv {
        crate::io::atomic_write(p, |w| w.write_all(csv.as_bytes()))?;
    }
    Ok(())
}
