//! The streaming runtime: a scene pack and a compiled scenario rendered frame
//! by frame through the core, with ground-truth labels and output pacing.

pub mod labels;
pub mod pacing;
