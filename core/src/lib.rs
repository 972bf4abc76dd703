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
//! - A frame is planned once ([`plan::FramePlan`]) and rendered whole or in
//!   bands of rows with identical bytes, so a device with a few KiB of RAM
//!   can stream a frame out ([`render::render_frame_to`] writes finished
//!   bands to an [`embedded_io::Write`] sink).
//! - Optionally, a [`still::StillCache`] over a caller's arena keeps the
//!   composite-ready rows of vehicles whose source time stands still
//!   (queues), so later frames only composite them — same bytes.
//!
//! # Module map
//!
//! The frame's data flow, in order:
//!
//! | module | what it is |
//! |---|---|
//! | [`pack`] | the scene pack read in place: validated once by `parse`, then infallible views; [`pack::layout`] names every byte offset |
//! | [`scenario`] | per instance, output frame → source time (time maps) |
//! | [`trajectory`] | the rational window trajectories `(p·t + q) / (1 + r·t)` |
//! | [`plan`] | placement: one [`plan::InstancePlan`] per drawn instance per frame (window, times, PCA weights, per-plane clips, draw-order key) in a [`plan::FramePlan`], read by every band, the still cache and label writers |
//! | [`band`] | band geometry: which rows of each plane a band holds and where they sit in its buffer |
//! | [`render`] | the API: check the band, fill the background, draw each planned instance back to front; the per-plane path (`render/plane.rs`: reconstruct, rasterise, sample, composite, one row loop for both samplers) occlusion masking (`render/occlusion.rs`) and hidden-surface removal (`render/hidden.rs`: what a nearer instance paints over at full alpha is not drawn) live beside it |
//! | [`appearance`] | mean plus `K` PCA levels, a row or a span at a time |
//! | [`raster`] | polygon rows to soft-edged alpha |
//! | [`resample`] | kernels, taps and their folding into range |
//! | [`composite`] | the per-pixel shade and paste, and the composite of a row from its composite-ready values |
//! | [`still`] | the still cache: keys, slots and the slot layout |
//! | [`fixed`], [`frame`], [`checksum`] | fixed-point formats, pixel layouts, CRC-32 |
//!
//! A typical frame: `plan.update(&pack, &instances, f)?`, then for each band
//! `render::render_plan(&pack, &plan, &opts, band, &mut scratch, still)?` (or
//! `render::render_frame_to` with a sink); labels read the same `plan`
//! ([`plan::InstancePlan::window`], [`plan::InstancePlan::polygon`],
//! [`plan::FramePlan::in_draw_order`]).
//!
//! Features: `defmt` derives `defmt::Format` for the public types.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod appearance;
pub mod band;
pub mod checksum;
pub mod composite;
pub mod exposure;
pub mod fixed;
pub mod frame;
pub mod lod;
pub mod pack;
pub mod plan;
pub mod pyramid;
pub mod raster;
pub mod render;
pub mod resample;
pub mod road;
pub mod scenario;
pub mod still;
#[cfg(test)]
mod testpack;
pub mod trajectory;
