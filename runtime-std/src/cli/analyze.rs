//! `lanesprite analyze`: a video plus key-frame annotations → a scene pack.

use super::progress::Bars;
use crate::analysis::ar::ArMethod;
use crate::analysis::{analyze, AnalyzeOptions, FitKind};
use crate::cli::error::CliError;
use crate::io::{check_distinct, encode_gray_png, Named, Outputs};
use crate::scene::writer::{pack_bytes, Precision};
use clap::{Args, ValueEnum};
use lanesprite_core::resample::Resample;
use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `analyze`.
#[derive(Args, Debug)]
#[command(after_help = "Examples:
  lanesprite analyze --input clip.y4m --annotations cars.toml --output scene.lspk
  lanesprite analyze -i highway.avi -a fixtures/annotations/cdnet-highway.toml -o hw.lspk --fps 30
  lanesprite analyze -i frames/ -a labelme/ -o scene.lspk --occlusion-map edited.png")]
pub struct AnalyzeArgs {
    /// Input video: .y4m, a folder of numbered PNG/PGM frames, or anything ffmpeg reads.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Key-frame annotations (TOML, a LabelMe JSON file or a folder of them).
    #[arg(long, short)]
    pub annotations: PathBuf,
    /// Scene pack to write (atomically: complete or absent).
    #[arg(long, short)]
    pub output: PathBuf,
    /// Most PCA levels kept per vehicle.
    #[arg(long, default_value_t = 20)]
    pub levels: usize,
    /// Retained energy that chooses each vehicle's K (then capped by --levels).
    #[arg(long, default_value_t = 0.9999)]
    pub energy: f64,
    /// Basis precision in the pack.
    #[arg(long, value_enum, default_value_t = PrecisionArg::I16)]
    pub precision: PrecisionArg,
    /// Trajectory fit: one shared denominator (joint) or the paper's per coordinate.
    #[arg(long, value_enum, default_value_t = FitArg::Joint)]
    pub fit: FitArg,
    /// Resampler from window to common size.
    #[arg(long, value_enum, default_value_t = ResampleArg::Bicubic)]
    pub resample: ResampleArg,
    /// Coefficient extrapolation for cut-off frames.
    #[arg(long, value_enum, default_value_t = ExtrapolationArg::BurgDiff)]
    pub extrapolation: ExtrapolationArg,
    /// Frame rate to use when the video's header is wrong, e.g. 30 or 30000/1001.
    #[arg(long)]
    pub fps: Option<String>,
    /// Use this hand-edited occlusion map (PNG, white = static, drawn on top).
    #[arg(long)]
    pub occlusion_map: Option<PathBuf>,
    /// Also write the computed occlusion map (whole frame) as a PNG, for editing.
    #[arg(long)]
    pub save_occlusion: Option<PathBuf>,
    /// Occlusion map: a pixel is static when it departs from the background in
    /// at most this fraction of the frames.
    #[arg(long, default_value_t = 0.002)]
    pub static_fraction: f64,
    /// Occlusion map: smallest departure threshold in grey levels (the rule
    /// uses max(this, 3 × the estimated noise)).
    #[arg(long, default_value_t = 3.0)]
    pub static_threshold: f64,
    /// Largest common sprite width or height.
    #[arg(long, default_value_t = 192)]
    pub max_common: usize,
    /// Fade the shadow map to 1 over this fraction of the window at its border (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub feather: f64,
    /// Do not model cast shadows.
    #[arg(long)]
    pub no_shadows: bool,
}

/// Basis precision.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum PrecisionArg {
    /// 16-bit basis.
    I16,
    /// 8-bit basis: half the bytes.
    I8,
}

/// Trajectory fit.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FitArg {
    /// Shared denominator.
    Joint,
    /// Per coordinate (the paper).
    Independent,
}

/// Resampler.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum ResampleArg {
    /// Nearest sample.
    Nearest,
    /// Bilinear.
    Bilinear,
    /// Catmull-Rom bicubic.
    Bicubic,
}

impl From<ResampleArg> for Resample {
    fn from(r: ResampleArg) -> Resample {
        match r {
            ResampleArg::Nearest => Resample::Nearest,
            ResampleArg::Bilinear => Resample::Bilinear,
            ResampleArg::Bicubic => Resample::Bicubic,
        }
    }
}

/// Extrapolation method.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ExtrapolationArg {
    /// Burg AR(3) on the first differences, damped (the default, measured best).
    BurgDiff,
    /// Burg AR(3) on the coefficients, damped.
    Burg,
    /// Damped linear trend.
    Trend,
    /// Repeat the last usable frame's coefficients.
    RepeatLast,
    /// The mean appearance.
    Mean,
}

impl From<ExtrapolationArg> for ArMethod {
    fn from(e: ExtrapolationArg) -> ArMethod {
        match e {
            ExtrapolationArg::BurgDiff => ArMethod::BurgDiff {
                order: 3,
                damping: 0.9,
            },
            ExtrapolationArg::Burg => ArMethod::Burg {
                order: 3,
                damping: 0.9,
            },
            ExtrapolationArg::Trend => ArMethod::Trend {
                window: 10,
                damping: 0.9,
            },
            ExtrapolationArg::RepeatLast => ArMethod::RepeatLast,
            ExtrapolationArg::Mean => ArMethod::Mean,
        }
    }
}

/// Parse `30`, `25/1` or `30000/1001`.
pub fn parse_fps(s: &str) -> Option<(u32, u32)> {
    let (n, d) = s.split_once('/').unwrap_or((s, "1"));
    let (n, d) = (n.trim().parse().ok()?, d.trim().parse().ok()?);
    (n > 0 && d > 0).then_some((n, d))
}

impl AnalyzeArgs {
    /// The pipeline options these arguments ask for.
    pub fn options(&self) -> Result<AnalyzeOptions, CliError> {
        let fps = match &self.fps {
            Some(s) => Some(
                parse_fps(s)
                    .ok_or_else(|| CliError::usage(format!("--fps {s}: expected N or N/D")))?,
            ),
            None => None,
        };
        if self.levels > lanesprite_core::pack::MAX_COMPONENTS {
            return Err(CliError::usage(format!(
                "--levels {}: at most {}",
                self.levels,
                lanesprite_core::pack::MAX_COMPONENTS
            )));
        }
        if self.max_common < 4 || self.max_common > lanesprite_core::pack::MAX_COMMON_DIM {
            return Err(CliError::usage("--max-common must be within 4..1024"));
        }
        if let Some(f) = fps {
            crate::limits::check_fps(f).map_err(|e| CliError::usage(format!("--fps: {e}")))?;
        }
        let within = |name: &str, v: f64, lo: f64, hi: f64| {
            if v.is_finite() && (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(CliError::usage(format!(
                    "{name} {v}: must be within {lo}..{hi}"
                )))
            }
        };
        within("--energy", self.energy, 0.0, 1.0)?;
        within("--feather", self.feather, 0.0, 0.5)?;
        within("--static-fraction", self.static_fraction, 0.0, 1.0)?;
        within("--static-threshold", self.static_threshold, 0.0, 255.0)?;
        Ok(AnalyzeOptions {
            levels: self.levels,
            energy: self.energy,
            fit: match self.fit {
                FitArg::Joint => FitKind::Joint,
                FitArg::Independent => FitKind::Independent,
            },
            resample: self.resample.into(),
            extrapolation: self.extrapolation.into(),
            occlusion_map: self.occlusion_map.clone(),
            fps,
            max_common: self.max_common,
            shadows: !self.no_shadows,
            feather: self.feather,
            occlusion: crate::analysis::occlusion::OcclusionParams {
                frac: self.static_fraction,
                t_min: self.static_threshold,
                ..AnalyzeOptions::default().occlusion
            },
            ..AnalyzeOptions::default()
        })
    }
}

/// Run `analyze`.
pub fn run(args: AnalyzeArgs) -> Result<(), CliError> {
    let opts = args.options()?;
    if args.input.as_os_str() == "-" {
        return Err(CliError::usage(
            "--input -: the analysis reads the video twice and stdin only once; \
             save it to a file first (e.g. `cat > clip.y4m`) and analyse that",
        ));
    }
    // Before anything is read: no output may be an input or the other
    // output, and every output's folder must exist (its temporary is made
    // now, so a missing folder is found before the analysis, not after).
    let text = |p: &std::path::Path| p.to_string_lossy().into_owned();
    let (input, annotations) = (text(&args.input), text(&args.annotations));
    let occlusion_map = args.occlusion_map.as_deref().map(text);
    let (output, save) = (text(&args.output), args.save_occlusion.as_deref().map(text));
    let mut inputs = vec![
        Named::new("--input", &input),
        Named::new("--annotations", &annotations),
    ];
    if let Some(m) = &occlusion_map {
        inputs.push(Named::new("--occlusion-map", m));
    }
    let mut outputs = vec![Named::new("--output", &output)];
    if let Some(s) = &save {
        outputs.push(Named::new("--save-occlusion", s));
    }
    check_distinct(&inputs, &outputs)?;
    let mut outs = Outputs::default();
    let pack_slot = outs.reserve(&args.output)?;
    let occlusion_slot = match &args.save_occlusion {
        Some(p) => Some(outs.reserve(p)?),
        None => None,
    };

    let started = Instant::now();
    let mut bars = Bars::default();
    let a = analyze(&args.input, &args.annotations, &opts, &mut bars)?;
    let precision = match args.precision {
        PrecisionArg::I16 => Precision::I16,
        PrecisionArg::I8 => Precision::I8,
    };
    let bytes =
        pack_bytes(&a.model, precision).map_err(|e| CliError::bad_input(&args.annotations, e))?;
    // Check what we wrote reads back before it replaces anything.
    lanesprite_core::pack::ScenePack::parse(&bytes)
        .map_err(|e| CliError::failure(format!("internal: pack does not parse: {e}")))?;
    outs.fill(pack_slot, |w: &mut dyn Write| w.write_all(&bytes))?;
    if let Some(slot) = occlusion_slot {
        let img: Vec<u8> = a
            .occlusion
            .iter()
            .map(|&s| if s { 255 } else { 0 })
            .collect();
        let (w, h) = (a.model.width, a.model.height);
        outs.fill(slot, |out| encode_gray_png(out, w, h, &img))?;
    }
    // Both written and fsynced before either replaces anything.
    outs.commit()?;

    let m = &a.model;
    crate::say!(
        "{}: {}x{} {:?}, {} frames, {} vehicles, occlusion map {}, median memory {:.1} MB",
        args.output.display(),
        m.width,
        m.height,
        m.layout,
        a.frames,
        m.vehicles.len(),
        if m.occlusion.is_some() {
            "stored"
        } else {
            "not needed"
        },
        a.median_bytes as f64 / 1e6
    );
    crate::say!(
        "{:<14} {:>6} {:>6} {:>4} {:>8} {:>7} {:>9} {:>8}",
        "vehicle",
        "used",
        "extrap",
        "K",
        "energy",
        "shadow",
        "fit rms",
        "bytes"
    );
    let sizes = vehicle_bytes(&bytes);
    for (r, b) in a.vehicles.iter().zip(sizes) {
        crate::say!(
            "{:<14} {:>6} {:>6} {:>4} {:>8.5} {:>7} {:>8.2}px {:>8}",
            crate::text::shown(&r.name),
            r.used,
            r.extrapolated,
            r.k,
            r.energy,
            if r.shadow { "yes" } else { "no" },
            r.fit_rms,
            b
        );
    }
    match (&m.road, &a.road) {
        (Some(road), Some(rep)) => {
            crate::say!(
                "road: {} lanes, vanishing point ({:.1}, {:.1}), scale from {}, focal length {:.0} px{}",
                road.lanes.len(),
                rep.vanishing_point[0],
                rep.vanishing_point[1],
                rep.scale_from,
                road.focal_px,
                if rep.unassigned.is_empty() {
                    String::new()
                } else {
                    format!(", {} vehicles in no lane", rep.unassigned.len())
                }
            );
            for (i, l) in road.lanes.iter().enumerate() {
                let names: Vec<&str> = l
                    .members
                    .iter()
                    .map(|&v| m.vehicles[v as usize].name.as_str())
                    .collect();
                crate::say!(
                    "  lane {i}: {}, {:.0} m long, observed {:.0}..{:.0} m: {}",
                    if l.direction == 1 {
                        "towards the camera"
                    } else {
                        "away from the camera"
                    },
                    (l.points[l.points.len() - 1][1] - l.points[0][1]).abs(),
                    l.observed.0,
                    l.observed.1,
                    names.join(", ")
                );
            }
        }
        _ => crate::say!(
            "road: no lanes (the paths meet in no vanishing point); scenarios use the paths"
        ),
    }
    crate::say!(
        "pack {} bytes, {:.1} s",
        bytes.len(),
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// Bytes of each vehicle record of a pack (its vehicle table).
fn vehicle_bytes(pack: &[u8]) -> Vec<usize> {
    use lanesprite_core::pack::layout::{header, table};
    let Ok(p) = lanesprite_core::pack::ScenePack::parse(pack) else {
        return Vec::new();
    };
    let u32_at = |o: usize| u32::from_le_bytes([pack[o], pack[o + 1], pack[o + 2], pack[o + 3]]);
    let start = u32_at(header::TABLE) as usize;
    (0..p.vehicle_count())
        .map(|v| u32_at(start + table::BYTES * v + table::RECORD_BYTES) as usize)
        .collect()
}
