//! What the engine is told: frame rate, seed, car-following parameters, the
//! flow on each lane, the vehicle models and the scheduled events. Plain
//! structs in SI units (metres, seconds, km/h); the engine converts them
//! once to per-frame fixed point.

use crate::event::Event;

/// Most vehicle models.
pub const MAX_MODELS: usize = 32;

/// Most scheduled events.
pub const MAX_EVENTS: usize = 16;

/// A vehicle model's body on the road.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ModelSpec {
    /// Bumper to bumper, metres (`0 < length ≤ MAX_VEHICLE_M`).
    pub length_m: f32,
    /// Width, metres.
    pub width_m: f32,
    /// The direction of travel it was seen driving: it is spawned on lanes
    /// of that direction only.
    pub direction: u8,
}

/// Traffic on one lane.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct LaneFlow {
    /// Mean arrivals per second (Bernoulli per frame; 0 = none; at or above
    /// the frame rate every frame has one, and arrivals queue at the entry).
    pub rate_per_s: f32,
    /// Desired speed, km/h (> 0).
    pub speed_kmh: f32,
}

/// The intelligent driver model (Treiber, Hennecke, Helbing 2000) and the
/// engine's hard limits, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Idm {
    /// Maximum acceleration `a`, m/s².
    pub accel: f32,
    /// Comfortable deceleration `b`, m/s².
    pub decel: f32,
    /// Time headway `T`, seconds.
    pub headway_s: f32,
    /// Jam distance `s0`: the bumper-to-bumper gap of a standing queue, m.
    pub jam_gap_m: f32,
    /// Free-road exponent `δ`.
    pub delta: f32,
    /// The gap the engine never lets a vehicle close below, whatever the
    /// model says (`≤ jam_gap_m`), metres.
    pub min_gap_m: f32,
    /// Each vehicle's desired speed is the lane's times a factor uniform in
    /// `1 ± spread` (0 ≤ spread < 1).
    pub speed_spread: f32,
    /// Frames a lane change takes to draw (the vehicle belongs to its new
    /// lane for car following from the first).
    pub lane_change_s: f32,
}

impl Default for Idm {
    /// Textbook motorway values: a = 1 m/s², b = 1.5 m/s², T = 1.5 s,
    /// s0 = 2 m, δ = 4; never closer than 1 m; ±10 % desired speeds; 3 s
    /// lane changes.
    fn default() -> Idm {
        Idm {
            accel: 1.0,
            decel: 1.5,
            headway_s: 1.5,
            jam_gap_m: 2.0,
            delta: 4.0,
            min_gap_m: 1.0,
            speed_spread: 0.1,
            lane_change_s: 3.0,
        }
    }
}

/// Everything the engine needs besides the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Config<'a> {
    /// Frames per second (> 0).
    pub fps: f32,
    /// Seed of the arrivals and model choices.
    pub seed: u64,
    /// Car following.
    pub idm: Idm,
    /// One per lane of the road, same order.
    pub flows: &'a [LaneFlow],
    /// Models to draw from (index = the caller's model id).
    pub models: &'a [ModelSpec],
    /// Scheduled events, any order.
    pub events: &'a [Event],
}

/// Why a configuration is refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum ConfigError {
    /// `fps` not finite and positive.
    Fps,
    /// `flows` is not one per lane.
    Flows {
        /// Lanes in the road.
        lanes: usize,
        /// Flows given.
        flows: usize,
    },
    /// A flow's rate or speed is out of range.
    Flow {
        /// Lane index.
        lane: usize,
    },
    /// A lane with traffic but no model of its direction.
    NoModel {
        /// Lane index.
        lane: usize,
    },
    /// No models, or more than [`MAX_MODELS`].
    Models(usize),
    /// A model's length or width is out of range.
    Model {
        /// Model index.
        model: usize,
    },
    /// An IDM parameter is out of range (named).
    Idm(&'static str),
    /// More than [`MAX_EVENTS`] events.
    TooManyEvents(usize),
    /// An event names a lane or model that does not exist, or a lane change
    /// between lanes of different directions, or a bad value.
    Event {
        /// Event index.
        event: usize,
    },
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            ConfigError::Fps => f.write_str("fps must be finite and positive"),
            ConfigError::Flows { lanes, flows } => {
                write!(f, "{flows} lane flows for {lanes} lanes")
            }
            ConfigError::Flow { lane } => write!(
                f,
                "lane {lane}: rate must be finite and >= 0, speed finite and > 0"
            ),
            ConfigError::NoModel { lane } => {
                write!(f, "lane {lane} has traffic but no model of its direction")
            }
            ConfigError::Models(n) => write!(f, "{n} models, need 1 to {MAX_MODELS}"),
            ConfigError::Model { model } => {
                write!(f, "model {model}: length must be in (0, 64] m, width > 0")
            }
            ConfigError::Idm(what) => write!(f, "IDM parameter {what} out of range"),
            ConfigError::TooManyEvents(n) => write!(f, "{n} events, at most {MAX_EVENTS}"),
            ConfigError::Event { event } => write!(
                f,
                "event {event}: unknown lane or model, a lane change across directions, or a bad value"
            ),
        }
    }
}
