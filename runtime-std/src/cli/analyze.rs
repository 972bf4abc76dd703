//! `lanesprite analyze`: a video plus key-frame annotations → a scene pack;
//! without annotations, the keys the detector proposes (`annotate`).

use super::progress::Bars;
use crate::analysis::ar::ArMethod;
use crate::analysis::detect::source::DetectedKeys;
use crate::analysis::trajectory_fit::FitError;
use crate::analysis::{analyze, analyze_with, AnalyzeOptions, FitKind};
use crate::cli::error::CliError;
use crate::io::{check_distinct, encode_gray_png, Named, Outputs};
use crate::scene::writer::{pack_bytes_with, Precision};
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
  lanesprite analyze -i frames/ -a labelme/ -o scene.lspk --occlusion-map edited.png
  lanesprite analyze -i highway.avi -o hw.lspk --save-keys keys.toml   (keys found automatically)")]
pub struct AnalyzeArgs {
    /// Input video: .y4m, a folder of numbered PNG/PGM frames, or anything ffmpeg reads.
    #[arg(long, short)]
    pub input: PathBuf,
    /// Key-frame annotations (TOML, a LabelMe JSON file or a folder of them);
    /// without them the vehicles are found, tracked and keyed automatically.
    #[arg(long, short)]
    pub annotations: Option<PathBuf>,
    /// Without --annotations: also write the keys found (annotation TOML, for review and reuse).
    #[arg(long, conflicts_with = "annotations")]
    pub save_keys: Option<PathBuf>,
    /// Without --annotations: model at most this many vehicles.
    #[arg(long, conflicts_with = "annotations")]
    pub max_vehicles: Option<usize>,
    /// Without --annotations: at most this many vehicles per lane and kind.
    #[arg(long, conflicts_with = "annotations")]
    pub per_lane: Option<usize>,
    /// Without --annotations: least frames in a row a vehicle is seen whole and on its own.
    #[arg(long, default_value_t = 15, conflicts_with = "annotations")]
    pub min_frames: usize,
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
    /// Also store a mip pyramid of each vehicle's mean and basis with up to
    /// N levels above the common size (half the size each; 0 = none, the
    /// default). `render` draws a far vehicle from the smallest level not
    /// smaller than its window (changes bytes; pack version 4).
    #[arg(long, default_value_t = 0, value_parser = clap::value_parser!(u16).range(0..=8))]
    pub pyramid: u16,
    /// Trajectory fit: one shared denominator held within 1 px of every key
    /// (keyed, the default), the same by plain least squares (joint), auto
    /// (keyed where it passes within 1 px of every key, else independent
    /// where that does, else the nearer) or the paper's per coordinate
    /// (independent). A key the fit misses by over 1 px is named.
    #[arg(long, value_enum, default_value_t = FitArg::Keyed)]
    pub fit: FitArg,
    /// Resampler from window to common size.
    #[arg(long, value_enum, default_value_t = ResampleArg::Bicubic)]
    pub resample: ResampleArg,
    /// Coefficient extrapolation for cut-off frames.
    #[arg(long, value_enum, default_value_t = ExtrapolationArg::Validated)]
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
    /// Occlusion map: the threshold is at least this many times the
    /// background's local contrast (3x3 max - min), so that codec drift on
    /// poles and branches is not taken for motion; 0 = one global threshold.
    /// 1.5 finds the poles of a heavily compressed clip, but can also make
    /// road markings static (docs/accuracy.md "A real occluder").
    #[arg(long, default_value_t = 0.0)]
    pub static_contrast: f64,
    /// Occlusion map: cap of the --static-contrast floor in grey levels, the
    /// most codec drift forgiven on high-contrast structure (default: no
    /// cap). With --static-contrast 1.5, 32 keeps more road markings moving
    /// (synthetic gantry IoU 0.82 -> 0.91) but fewer poles (0.45 -> 0.34).
    #[arg(long)]
    pub static_drift_cap: Option<f64>,
    /// Largest common sprite width or height.
    #[arg(long, default_value_t = 192)]
    pub max_common: usize,
    /// Fade the shadow map to 1 over this fraction of the window at its border (0 = off).
    #[arg(long, default_value_t = 0.0)]
    pub feather: f64,
    /// Shadow map away from the mask: average it over 2 px and pull it
    /// towards 1 by this ratio, e.g. 0.03 (default off: the raw ratio).
    #[arg(long)]
    pub shadow_smooth: Option<f64>,
    /// Grow each key window by this many pixels on every side for the
    /// window the replay draws, the shadow map fading to 1 over them.
    #[arg(long)]
    pub window_margin: Option<f64>,
    /// Do not model cast shadows.
    #[arg(long)]
    pub no_shadows: bool,
    /// Rounds of filling what a small window cannot draw from the model and
    /// redoing the PCA (0 = off; each round costs one PCA).
    #[arg(long, default_value_t = 6)]
    pub fill_rounds: usize,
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
    /// Keyed, or independent where only that passes within 1 px of every key.
    Auto,
    /// Shared denominator, least squares.
    Joint,
    /// Shared denominator held within 1 px of every key.
    Keyed,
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
    /// Per component, the simple forecaster that best forecast the end of the
    /// observed track (the default, measured best).
    Validated,
    /// Burg AR(3) on the first differences, damped.
    BurgDiff,
    /// Burg AR(3) on the coefficients, damped.
    Burg,
    /// Damped linear trend.
    Trend,
    /// Repeat the last usable frame's coefficients and window correction.
    RepeatLast,
    /// The mean appearance.
    Mean,
}

impl From<ExtrapolationArg> for ArMethod {
    fn from(e: ExtrapolationArg) -> ArMethod {
        match e {
            ExtrapolationArg::Validated => ArMethod::Validated,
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
        if let Some(m) = self.window_margin {
            within("--window-margin", m, 0.0, 32.0)?;
        }
        within("--static-fraction", self.static_fraction, 0.0, 1.0)?;
        within("--static-threshold", self.static_threshold, 0.0, 255.0)?;
        within("--static-contrast", self.static_contrast, 0.0, 255.0)?;
        if let Some(c) = self.static_drift_cap {
            within("--static-drift-cap", c, 0.0, 255.0)?;
        }
        Ok(AnalyzeOptions {
            levels: self.levels,
            energy: self.energy,
            fit: match self.fit {
                FitArg::Auto => FitKind::Auto,
                FitArg::Joint => FitKind::Joint,
                FitArg::Keyed => FitKind::Keyed,
                FitArg::Independent => FitKind::Independent,
            },
            resample: self.resample.into(),
            extrapolation: self.extrapolation.into(),
            occlusion_map: self.occlusion_map.clone(),
            fps,
            max_common: self.max_common,
            shadows: !self.no_shadows,
            fill_rounds: self.fill_rounds,
            feather: self.feather,
            shadow_smooth: self.shadow_smooth,
            window_margin: self
                .window_margin
                .unwrap_or(AnalyzeOptions::default().window_margin),
            occlusion: crate::analysis::occlusion::OcclusionParams {
                frac: self.static_fraction,
                t_min: self.static_threshold,
                contrast: self.static_contrast,
                drift_cap: self
                    .static_drift_cap
                    .unwrap_or(AnalyzeOptions::default().occlusion.drift_cap),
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
    let input = text(&args.input);
    let annotations = args.annotations.as_deref().map(text);
    let occlusion_map = args.occlusion_map.as_deref().map(text);
    let (output, save) = (text(&args.output), args.save_occlusion.as_deref().map(text));
    let save_keys = args.save_keys.as_deref().map(text);
    let mut inputs = vec![Named::new("--input", &input)];
    if let Some(a) = &annotations {
        inputs.push(Named::new("--annotations", a));
    }
    if let Some(m) = &occlusion_map {
        inputs.push(Named::new("--occlusion-map", m));
    }
    let mut outputs = vec![Named::new("--output", &output)];
    if let Some(s) = &save {
        outputs.push(Named::new("--save-occlusion", s));
    }
    if let Some(k) = &save_keys {
        outputs.push(Named::new("--save-keys", k));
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
    let (a, origin) = match &args.annotations {
        Some(p) => (analyze(&args.input, p, &opts, &mut bars)?, p.clone()),
        None => {
            let origin = args.save_keys.clone().unwrap_or_else(|| args.input.clone());
            let dopts = super::annotate::options(
                args.min_frames,
                args.max_vehicles,
                args.per_lane,
                &args.fps,
            )?;
            let mut keys = DetectedKeys::new(dopts, &origin, Box::new(Bars::default()));
            let result = analyze_with(&args.input, &mut keys, &opts, &mut bars);
            // The keys are worth keeping even when the analysis then fails.
            if let Some(d) = &keys.detection {
                crate::say!(
                    "keys found automatically: {} vehicles ({} tracks, {} rejected); `lanesprite annotate` says which and why",
                    d.proposals.len(),
                    d.tracks.len(),
                    d.rejected.len()
                );
                if let Some(path) = &args.save_keys {
                    let text = super::annotate::keys_toml(&args.input, d);
                    crate::io::atomic_write(path, |w: &mut dyn Write| {
                        w.write_all(text.as_bytes())
                    })?;
                    crate::say!("keys saved to {}", path.display());
                }
            }
            (result?, origin)
        }
    };
    let precision = match args.precision {
        PrecisionArg::I16 => Precision::I16,
        PrecisionArg::I8 => Precision::I8,
    };
    let bytes = pack_bytes_with(&a.model, precision, args.pyramid as usize)
        .map_err(|e| CliError::bad_input(&origin, e))?;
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
    let worst = a
        .vehicles
        .iter()
        .max_by(|x, y| x.worst_key.distance.total_cmp(&y.worst_key.distance))
        .map_or_else(String::new, |r| {
            format!(
                ", worst key residual {:.2} px ({} key {})",
                r.worst_key.distance, r.name, r.worst_key.t
            )
        });
    crate::say!(
        "{}: {}x{} {:?}, {} frames ({} repeat the previous one: left out of the PCA and the fits), {} vehicles, occlusion map {}, median memory {:.1} MB{worst}",
        args.output.display(),
        m.width,
        m.height,
        m.layout,
        a.frames,
        a.repeated.len(),
        m.vehicles.len(),
        if m.occlusion.is_some() {
            "stored"
        } else {
            "not needed"
        },
        a.median_bytes as f64 / 1e6
    );
    crate::say!(
        "{:<14} {:>6} {:>6} {:>4} {:>8} {:>7} {:>11} {:>9} {:>9} {:>8}",
        "vehicle",
        "used",
        "extrap",
        "K",
        "energy",
        "shadow",
        "fit",
        "fit rms",
        "worst key",
        "bytes"
    );
    let sizes = vehicle_bytes(&bytes);
    for (r, b) in a.vehicles.iter().zip(sizes) {
        crate::say!(
            "{:<14} {:>6} {:>6} {:>4} {:>8.5} {:>7} {:>11} {:>7.2}px {:>7.2}px {:>8}",
            crate::text::shown(&r.name),
            r.used,
            r.extrapolated,
            r.k,
            r.energy,
            if r.shadow { "yes" } else { "no" },
            r.fit.name(),
            r.fit_rms,
            r.worst_key.distance,
            b
        );
    }
    for r in &a.vehicles {
        if let Some(note) = fit_note(r) {
            crate::say!("{note}");
        }
    }
    match (&m.road, &a.road) {
        (Some(road), Some(rep)) => {
            crate::say!(
                "road: {} lanes, vanishing point ({:.1}, {:.1}), scale from {}, focal length {:.0} px {}{}",
                road.lanes.len(),
                rep.vanishing_point[0],
                rep.vanishing_point[1],
                rep.scale_from,
                road.focal_px,
                rep.focal_from,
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
            use crate::analysis::road::{median_speed, observed_speeds_kmh, PLAUSIBLE_SPEED_KMH};
            let fps = m.fps.0 as f64 / m.fps.1.max(1) as f64;
            let speeds = observed_speeds_kmh(&m.vehicles, road, fps);
            if let Some(med) = median_speed(&speeds) {
                let (lo, hi) = PLAUSIBLE_SPEED_KMH;
                let (min, max) = speeds
                    .iter()
                    .fold((f64::MAX, f64::MIN), |(a, b), &s| (a.min(s), b.max(s)));
                crate::say!(
                    "  observed speeds: median {med:.0} km/h ({min:.0}..{max:.0}, {} vehicles at {fps:.3} fps){}",
                    speeds.len(),
                    if (lo..=hi).contains(&med) {
                        String::new()
                    } else {
                        format!(
                            "; outside {lo:.0}..{hi:.0} km/h: the ground plane is probably mis-scaled \
                             (declare focal_px, dash_cycle_m or lane_width_m in [road], or check --fps)"
                        )
                    }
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

/// What analyze says about a vehicle's fit and its keys: nothing when the
/// first fit tried passes within 1 px of every key; which fit replaced it
/// when another does; a warning naming the key and the distance when none does.
pub fn fit_note(r: &crate::analysis::VehicleReport) -> Option<String> {
    let tried: Vec<String> = r
        .fits_tried
        .iter()
        .map(|(k, w)| match w {
            Ok(w) => format!(
                "{} {:.2} px from the key at frame {}",
                k.name(),
                w.distance,
                w.t
            ),
            Err(FitError::Strays { frame, .. }) => {
                format!("{} strays from the joint fit at frame {frame}", k.name())
            }
            Err(FitError::Undrawable) => format!("{} not drawable between the keys", k.name()),
            Err(e) => format!("{} {e}", k.name()),
        })
        .collect();
    if r.worst_key.distance > crate::analysis::KEY_TOLERANCE && r.fits_tried.len() == 1 {
        Some(format!(
            "warning: {}: the {} fit is {:.2} px from the key at frame {} (over {} px; --fit auto takes a fit that passes nearer)",
            r.name,
            r.fit.name(),
            r.worst_key.distance,
            r.worst_key.t,
            crate::analysis::KEY_TOLERANCE,
        ))
    } else if r.worst_key.distance > crate::analysis::KEY_TOLERANCE {
        Some(format!(
            "warning: {}: no fit passes within {} px of every key ({}); kept {}",
            r.name,
            crate::analysis::KEY_TOLERANCE,
            tried.join(", "),
            r.fit.name()
        ))
    } else if r.fits_tried.len() > 1 {
        Some(format!(
            "{}: {}; the {} fit passes within {:.2} px of every key and is used",
            r.name,
            tried[..tried.len() - 1].join(", "),
            r.fit.name(),
            r.worst_key.distance
        ))
    } else {
        None
    }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trajectory_fit::KeyResidual;
    use crate::analysis::VehicleReport;

    fn report(fit: FitKind, tried: &[(FitKind, f64)]) -> VehicleReport {
        let res = |d: f64| KeyResidual {
            key: 2,
            t: 140.0,
            distance: d,
        };
        let worst = tried.iter().find(|(k, _)| *k == fit).unwrap().1;
        VehicleReport {
            name: "car-2".into(),
            used: 10,
            extrapolated: 0,
            held_back: Vec::new(),
            usable: Vec::new(),
            repeated: 0,
            k: 1,
            energy: 1.0,
            fit_rms: 0.0,
            fit,
            worst_key: res(worst),
            fits_tried: tried.iter().map(|&(k, d)| (k, Ok(res(d)))).collect(),
            shadow: false,
        }
    }

    #[test]
    fn fit_note_names_the_key_and_the_fit_used() {
        let ok = report(FitKind::Joint, &[(FitKind::Joint, 0.4)]);
        assert_eq!(fit_note(&ok), None);
        let switched = report(
            FitKind::Independent,
            &[(FitKind::Joint, 18.0), (FitKind::Independent, 0.3)],
        );
        let note = fit_note(&switched).unwrap();
        assert!(
            note.contains("joint 18.00 px from the key at frame 140"),
            "{note}"
        );
        assert!(
            note.contains("independent fit passes within 0.30 px"),
            "{note}"
        );
        let bad = report(
            FitKind::Independent,
            &[(FitKind::Joint, 18.0), (FitKind::Independent, 5.5)],
        );
        let note = fit_note(&bad).unwrap();
        assert!(note.starts_with("warning: car-2:"), "{note}");
        assert!(
            note.contains("independent 5.50 px from the key at frame 140"),
            "{note}"
        );
        assert!(note.ends_with("kept independent"), "{note}");
    }
}
