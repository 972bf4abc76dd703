//! `lanesprite-testkit`: what the tests and benchmarks of lanesprite share,
//! kept out of the product crate (`publish = false`).
//!
//! - [`synth`]: a deterministic synthetic traffic scene with exact ground
//!   truth (windows, polygons, appearance, shadows), the fixture generator
//!   behind `fixtures/synth/` and the demo pack `fixtures/demo/demo.lspk`.
//! - [`toy`]: a tiny scene model with every feature of the pack format,
//!   small enough to truncate and bit-flip at every byte.
//! - [`benchscene`]: the fixed benchmark scenes (QVGA, PAL) sized like real
//!   cameras, for `benches/render.rs` and `examples/frame_cost.rs`.
//! - [`helpers`] (re-exported at the root): packs of a model, whole and
//!   banded rendering through the core, PSNR, pictures for a person to look
//!   at.
//!
//! Where each kind of test goes is written in `docs/architecture.md`.
#![allow(clippy::needless_range_loop)]
pub mod benchscene;
pub mod helpers;
pub mod synth;
pub mod toy;

pub use helpers::*;
