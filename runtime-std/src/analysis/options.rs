//! What `analyze` can be told: the trajectory fit, the resampler, the PCA
//! budget and weights, the occlusion rule, shadows and the hold-out used to
//! measure extrapolation.

use crate::analysis::ar::ArMethod;
use crate::analysis::occlusion::OcclusionParams;
use lanesprite_core::resample::Resample;
use std::path::PathBuf;

/// Which trajectory fit to use. Keyed is the default: the joint model held
/// within 1 px of every key. The independent fit passes 3 hand keys exactly
/// but follows their noise, and lost 0.9 / 2.3 dB on held-back extrapolated
/// frames (cdnet / uk); analyze names every key the fit misses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum FitKind {
    /// The keyed fit where it passes within [`KEY_TOLERANCE`] of every key,
    /// else the independent fit where that does, else whichever passes
    /// nearer its worst key (and analyze names that key).
    Auto,
    /// One denominator for the four coordinates (a point moving uniformly
    /// in 3-D seen by a pinhole camera): the physically right model.
    Joint,
    /// The joint model held within [`KEY_TOLERANCE`] of every key
    /// ([`crate::analysis::trajectory_fit::fit_joint_keyed`]): physical
    /// between and beyond the keys, and on them.
    #[default]
    Keyed,
    /// The paper's independent fit per coordinate.
    Independent,
}

/// How far (pixels) a fitted window edge may pass from a key's before
/// analyze warns (and [`FitKind::Auto`] tries another fit).
pub const KEY_TOLERANCE: f64 = 1.0;

impl FitKind {
    /// The name analyze prints.
    pub fn name(self) -> &'static str {
        match self {
            FitKind::Auto => "auto",
            FitKind::Joint => "joint",
            FitKind::Keyed => "keyed",
            FitKind::Independent => "independent",
        }
    }
}

/// Everything `analyze` can be told.
#[derive(Clone, Debug)]
pub struct AnalyzeOptions {
    /// Most PCA levels kept per vehicle.
    pub levels: usize,
    /// Retained-energy fraction that chooses K (then capped by `levels`).
    pub energy: f64,
    /// Trajectory fit.
    pub fit: FitKind,
    /// Resampler from window to common grid.
    pub resample: Resample,
    /// Coefficient extrapolation for cut-off frames.
    pub extrapolation: ArMethod,
    /// Occlusion-map rule.
    pub occlusion: OcclusionParams,
    /// A hand-edited occlusion map (PNG, ≥ 128 = static) instead of the computed one.
    pub occlusion_map: Option<PathBuf>,
    /// Frame-rate override for inputs whose header is wrong.
    pub fps: Option<(u32, u32)>,
    /// Largest common sprite width or height.
    pub max_common: usize,
    /// Model shadows (shadow maps) where a vehicle casts one.
    pub shadows: bool,
    /// Blend the shadow map to 1 over this fraction of the window at its
    /// border (0 = off): hides the seam where the road outside the window
    /// differs from the median.
    pub feather: f64,
    /// Pixels each key window is grown by on every side for the window the
    /// replay draws; the shadow map fades to 1 over them
    /// ([`crate::analysis::driver::grow_windows`]). 0 draws the key windows
    /// as they are (uk-motorway-cctv then shows a box: border seam +2.87
    /// grey levels over the real frame's; 2 px: -0.47, and K=20 37.54 ->
    /// 37.73 dB; cdnet-highway -0.26 -> -0.75, 33.26 -> 33.20 dB).
    pub window_margin: f64,
    /// Away from the mask, keep only the shadow in the shadow map: the ratio
    /// averaged over 2 px and pulled towards 1 by this much
    /// ([`crate::analysis::appearance::smooth_shadow`]); `None` (the
    /// default) keeps the raw ratio. Measured on uk-motorway-cctv with 0.03:
    /// border seam +2.74 -> +2.53 grey levels, K=20 37.67 -> 37.48 dB.
    pub shadow_smooth: Option<f64>,
    /// PCA weight of one polygon coordinate, in common-grid pixels (a 1 px
    /// vertex error weighs as much as this many grey levels).
    pub polygon_weight: f64,
    /// How far beyond the first and last key (as a fraction of their span)
    /// frames are used for the PCA; further out the extrapolated trajectory
    /// is not trusted to find the vehicle, and coefficients are extrapolated.
    pub key_margin: f64,
    /// Ridge `ε` of the fit that makes each grid draw back into its own
    /// window as the frame ([`crate::analysis::crop::fit_to_window`]); `None`
    /// keeps the forward resampling alone.
    pub grid_fit: Option<f64>,
    /// Measure each frame's exposure gain, model the vehicles at exposure 1
    /// and store the gains for replays ([`crate::analysis::exposure`]).
    pub exposure: bool,
    /// Register each PCA frame's window against its neighbours'
    /// ([`crate::analysis::register`]) and store the corrections.
    pub registration: bool,
    /// Fit each PCA frame's coefficients to what its window draws (the
    /// renderer's resampling of the luma sprite and the shadow map) rather
    /// than project it on the common grid ([`crate::analysis::drawn_fit`]).
    pub drawn_coefficients: bool,
    /// Rounds of filling what each frame's window cannot draw (the detail
    /// of a grid larger than the window) from the model and redoing the
    /// PCA ([`crate::analysis::drawn_fit::fill_undrawn`]); 0 = off. Each
    /// round costs one more PCA. Shared scorer, K = 20, 0 / 1 / 3 / 6 / 12
    /// rounds: cdnet-highway 33.34 / 33.84 / 34.25 / 34.49 / 34.67 dB,
    /// uk-motorway-cctv 37.63 / 38.12 / 38.51 / 38.77 / 38.99 dB.
    pub fill_rounds: usize,
    /// Hold back the last fraction of each vehicle's usable frames from the
    /// PCA and extrapolate them instead (for measuring extrapolation).
    pub holdout: f64,
    /// Keep every PCA frame's appearance vector in
    /// [`Analysis::samples`](crate::analysis::Analysis::samples), for
    /// measuring the analysis stage by stage (costs their memory).
    pub keep_samples: bool,
}

impl Default for AnalyzeOptions {
    fn default() -> Self {
        AnalyzeOptions {
            levels: 20,
            energy: 0.9999,
            fit: FitKind::Keyed,
            resample: Resample::Bicubic,
            extrapolation: ArMethod::Validated,
            occlusion: OcclusionParams {
                frac: 0.002,
                ..OcclusionParams::default()
            },
            occlusion_map: None,
            fps: None,
            max_common: 192,
            shadows: true,
            feather: 0.0,
            window_margin: 2.0,
            shadow_smooth: None,
            polygon_weight: 4.0,
            key_margin: 0.1,
            grid_fit: Some(0.3),
            exposure: true,
            registration: true,
            drawn_coefficients: true,
            fill_rounds: 6,
            holdout: 0.0,
            keep_samples: false,
        }
    }
}
