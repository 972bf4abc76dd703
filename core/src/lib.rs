//! `lanesprite-core`: the no_std, allocation-free half of lanesprite.
//!
//! It renders frames of traffic for one fixed camera from a precomputed
//! [scene pack](pack) read in place from bytes, following the method of
//! *Video-Based Rendering of Traffic Sequences*: per vehicle a PCA appearance
//! model (mean plus `K` levels), a rational trajectory, a polygon mask and a
//! multiplicative shadow map, composited back to front over the background
//! with static occluders kept in front.
//!
//! - Everything on the per-frame path is integer fixed point with its
//!   format stated ([`fixed`]); the same inputs give the same bytes on every
//!   platform.
//! - Memory is the caller's: a band or frame buffer and an `i32` scratch
//!   slice of [`render::scratch_words`] words. Nothing allocates.
//! - A corrupt or hostile pack is an `Err` from [`pack::ScenePack::parse`],
//!   never a panic; after parsing, rendering has no data-dependent failure.
//! - A frame can be rendered whole or in bands of rows with identical bytes,
//!   so a device with a few KiB of RAM can stream a frame out.
//! - Optionally, a [`still::StillCache`] over a caller's arena keeps the
//!   composite-ready rows of vehicles whose source time stands still
//!   (queues), so later frames only composite them — same bytes.
//!
//! Features: `defmt` derives `defmt::Format` for the public types.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod appearance;
pub mod checksum;
pub mod composite;
pub mod exposure;
pub mod fixed;
pub mod frame;
pub mod pack;
pub mod raster;
pub mod render;
pub mod resample;
pub mod scenario;
pub mod still;
pub mod trajectory;
