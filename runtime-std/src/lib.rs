//! lanesprite runtime
// Image code indexes several planes and kernels by the same loop index;
// iterator chains would hide that, so the range-loop lint is off here.
#![allow(clippy::needless_range_loop)]
pub mod analysis;
pub mod annotation;
pub mod benchscene;
pub mod cli;
pub mod error;
pub mod eval;
pub mod labels;
pub mod limits;
pub mod model;
pub mod pacing;
pub mod pack_writer;
pub mod pipeline;
pub mod reference;
pub mod scenario;
pub mod synth;
pub mod toy;
pub mod v4l2;
pub mod video;
