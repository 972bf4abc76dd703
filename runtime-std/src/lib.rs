//! lanesprite runtime
pub mod annotation;
pub mod video;
