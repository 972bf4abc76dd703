//! lanesprite runtime
pub mod synth;
pub mod video;
