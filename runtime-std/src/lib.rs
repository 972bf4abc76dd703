//! lanesprite runtime
pub mod analysis;
pub mod model;
pub mod pack_writer;
pub mod reference;
pub mod toy;
pub mod video;
