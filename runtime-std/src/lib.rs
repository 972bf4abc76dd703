//! `lanesprite`: the std half of lanesprite — offline analysis of a traffic
//! video into a scene pack, and the streaming runtime that renders scenarios
//! from a pack through the no_std core (`lanesprite-core`).
//!
//! - Analysis ([`pipeline`], built on [`analysis`], [`annotation`],
//!   [`video`]): median background, occlusion map, rational trajectory fits,
//!   Kent-corresponded masks, sprites and shadow maps, Gram-matrix PCA,
//!   stable AR extrapolation; [`model`] holds the unquantised result and
//!   [`pack_writer`] quantises it into the core's pack format.
//! - Runtime ([`scenario`], [`labels`], [`pacing`], [`v4l2`], [`cli`]):
//!   scenario TOML compiled to the core's time maps, Y4M / PNG / V4L2 output,
//!   free / real-time / triggered pacing, MOTChallenge-style labels.
//! - Measurement: [`reference`](mod@reference) (the core's maths in f64), [`eval`] (PSNR /
//!   SSIM against real frames), [`synth`] (a synthetic scene with exact
//!   truth), [`toy`] and [`benchscene`] (test and benchmark scenes).
//!
//! The binary's subcommands are `analyze`, `inspect`, `eval`, `render`,
//! `demo` and `bench`; see the README for what each measured.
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
