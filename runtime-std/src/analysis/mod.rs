//! Numerical building blocks of the offline analysis (METHOD.md "Analysis").
//!
//! Pure functions and small streaming builders in `f64` (pixels stay `u8`,
//! large PCA data `f32`). Images are plain row-major planes without padding:
//! `&[u8]` of `w * h` samples. Nothing here does I/O; the pipeline that
//! glues these together lives elsewhere.

pub mod ar;
pub mod detect;
pub mod mask;
pub mod median;
pub mod morph;
pub mod occlusion;
pub mod pca;
pub mod polygon;
pub mod trajectory_fit;
