//! The scene on the std side: the unquantised [`model::SceneModel`] that the
//! analysis produces, and the [`writer`] that quantises it into the core's
//! pack layout.

pub mod model;
pub mod road;
pub mod writer;
