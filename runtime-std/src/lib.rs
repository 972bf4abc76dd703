//! `lanesprite`: the std half of lanesprite — offline analysis of a traffic
//! video into a scene pack, and the streaming runtime that renders scenarios
//! from a pack through the no_std core (`lanesprite-core`).
//!
//! Each module is one role (`docs/architecture.md` follows both data flows
//! file by file):
//!
//! - [`analysis`]: a video plus keys → a [`scene::model::SceneModel`]: the
//!   median background, the occlusion map, trajectories, masks, sprites,
//!   shadow maps, PCA and extrapolation. Keys come through
//!   [`analysis::KeySource`] (an annotation file today).
//! - [`annotation`]: the user's key windows and masks, TOML or LabelMe,
//!   validated.
//! - [`scene`]: the unquantised scene model and the pack writer that
//!   quantises it into the core's byte layout.
//! - [`scenario`]: scenario TOML and the generators → the core's instances.
//! - [`runtime`]: the streaming engine (frame by frame through the core),
//!   ground-truth labels and output pacing, with its own error type.
//! - [`io`]: frames, video sources and sinks behind one dispatcher (Y4M,
//!   PNG folders, ffmpeg, V4L2), atomic files, and reading a pack through
//!   its size limit.
//! - [`measure`]: accuracy against real frames, and the f64 reference
//!   renderer.
//! - [`cli`]: arguments, printing and exit statuses only.
//! - [`fixed`]: the Q formats that cross into the core, typed.
//! - [`text`]: one-line, terminal-safe messages and line numbers of spans.
//! - [`interrupt`]: termination signals: stop cleanly, remove temporaries.
//! - [`memory`]: large buffers allocated fallibly (out of memory is an
//!   error, not an abort).
//!
//! Test scenes (the synthetic scene, the toy pack, the bench scenes) live in
//! the `lanesprite-testkit` crate, not here.
// Image code indexes several planes and kernels by the same loop index;
// iterator chains would hide that, so the range-loop lint is off here.
#![allow(clippy::needless_range_loop)]
pub mod analysis;
pub mod annotation;
pub mod cli;
pub mod fixed;
pub mod interrupt;
pub mod io;
pub mod limits;
pub mod measure;
pub mod memory;
pub mod runtime;
pub mod scenario;
pub mod scene;
pub mod text;
