//! lanesprite runtime
pub mod analysis;
pub mod video;
