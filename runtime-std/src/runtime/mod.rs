//! The streaming runtime: a scene pack and a compiled scenario rendered frame
//! by frame through the core, with ground-truth labels and output pacing.
//!
//! - [`engine`]: the reusable per-frame renderer (bands, scratch, still
//!   cache).
//! - [`job`]: a whole run: base frames, pacing, sink, labels, summary.
//! - [`labels`]: MOTChallenge-style ground truth and its atomic file.
//! - [`pacing`]: free, real-time and triggered pacing, send-time statistics.

pub mod engine;
pub mod error;
pub mod job;
pub mod labels;
pub mod pacing;

pub use engine::{Renderer, DEFAULT_STILL_MIB, MAX_THREADS};
pub use error::RuntimeError;
pub use job::{open_base, run_job, Job, Pace, Summary};
pub use labels::LabelFile;
