//! `lanesprite-traffic`: the no_std, allocation-free traffic engine of
//! lanesprite.
//!
//! Vehicles drive lanes on the ground plane of one camera's road: they
//! arrive at a seeded random rate per lane, follow each other with the
//! intelligent driver model (IDM), queue behind stopped vehicles and lane
//! closures, change lanes, and drive the wrong way, as scheduled
//! [events](event) say. [`Traffic::step`] advances one frame with bounded
//! work and no allocation; [`place`](view::place) puts a vehicle on the road
//! and in the image through the ground-plane [homography](homography).
//!
//! - Time is the integer frame counter; positions are Q32.32 metres
//!   relative to the lane ([`units`]); nothing in the state grows with the
//!   length of a run, so a device can generate endless traffic.
//! - Seeded and deterministic: the same road, configuration and seed give
//!   the same traffic on every platform (integer state, IEEE f32 steps).
//! - Memory: `N` vehicles (a const generic, default 128), [`MAX_LANES`]
//!   lanes, [`MAX_PENDING`](engine::MAX_PENDING) waiting arrivals per lane.
//!
//! Features: `micromath` adds the approximate maths backend
//! [`math::Micromath`] (the exact [`math::Libm`] stays the default);
//! `defmt` derives `defmt::Format` for the public types.
#![no_std]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

pub mod config;
pub mod draw;
pub mod engine;
pub mod event;
pub mod homography;
pub mod math;
pub mod rng;
pub mod road;
pub mod sample;
pub mod units;
pub mod vehicle;
pub mod view;

pub use config::{Config, ConfigError, Idm, LaneFlow, ModelSpec};
pub use engine::{Stats, Traffic};
pub use event::{Event, EventKind};
pub use homography::Homography;
pub use road::{LaneSpec, Road, MAX_LANES};
pub use units::{Metres, Speed};
pub use vehicle::{Status, Travel, Vehicle};
