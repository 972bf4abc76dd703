//! The offline analysis (METHOD.md "Analysis"): a video plus keys → a
//! [`SceneModel`](crate::scene::model::SceneModel).
//!
//! [`analyze`] / [`analyze_with`] drive it ([`driver`] says the steps); the
//! keys come through the [`KeySource`] seam. The numerical building blocks
//! are pure functions and small streaming builders in `f64` (pixels stay
//! `u8`, large PCA data `f32`) on plain row-major planes without padding
//! (`&[u8]` of `w * h` samples); only [`passes`] reads the video.

pub mod appearance;
pub mod ar;
pub mod coverage;
pub mod crop;
pub mod detect;
pub mod drawn_fit;
pub mod driver;
pub mod error;
pub mod exposure;
pub mod keys;
pub mod mask;
pub mod median;
pub mod morph;
pub mod occlusion;
pub mod options;
pub mod passes;
pub mod pca;
pub mod polygon;
pub mod register;
pub mod repeat;
pub mod road;
pub mod track;
pub mod trajectory_fit;
pub mod vehicle;

pub use driver::{analyze, analyze_with, read_occlusion_png, Analysis, Progress, VehicleReport};
pub use error::AnalyzeError;
pub use keys::{AnnotationFile, KeySource, VideoFacts};
pub use options::{AnalyzeOptions, FitKind, KEY_TOLERANCE};
