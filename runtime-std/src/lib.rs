//! lanesprite runtime
pub mod video;
