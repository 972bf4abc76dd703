//! One vehicle's state and what a label says about it.

use crate::units::{Metres, Speed};

/// Which way a vehicle drives its lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Travel {
    /// Entry to exit: the lane's direction.
    With,
    /// Exit to entry: a wrong-way driver.
    Against,
}

/// What a vehicle is doing, for labels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Status {
    /// Driving.
    Moving,
    /// Held up: slower than half its desired speed while following a vehicle
    /// or a stop line closer than twice its IDM desired gap `s*`.
    Queued,
    /// Standing by a stop event.
    Stopped,
    /// Driving against the lane's direction.
    WrongWay,
}

/// A vehicle's own hold, set by events.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub(crate) enum Hold {
    /// Drives at its desired speed.
    Free,
    /// Braking for a stop line at travel position `at`.
    StopAt { at: Metres, duration: u32 },
    /// Standing; `left` frames more (`None`: until resumed).
    Stopped { left: Option<u32> },
    /// Wants `speed`; `left` frames more (`None`: until resumed).
    Slow { speed: Speed, left: Option<u32> },
}

/// A lane change being drawn: the vehicle is already in its new lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Shift {
    /// The lane it came from.
    pub from: u8,
    /// Its position in the old lane minus its position in the new one.
    pub offset: Metres,
    /// Frames of the change still to draw.
    pub left: u16,
    /// Frames the change takes.
    pub total: u16,
}

impl Shift {
    /// How far across it is, 0 (old lane) to 1 (new lane).
    pub fn progress(&self) -> f32 {
        1.0 - self.left as f32 / self.total.max(1) as f32
    }
}

/// One vehicle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Vehicle {
    /// Serial number from 1, taken when it arrives (never reused).
    pub id: u64,
    /// Model index.
    pub model: u8,
    /// Lane index.
    pub lane: u8,
    /// Front bumper, along its travel from where it entered: lane position
    /// `s = u` when [`Travel::With`], `s = length − u` when against.
    pub u: Metres,
    /// Speed along its travel (≥ 0).
    pub v: Speed,
    /// Which way it drives the lane.
    pub travel: Travel,
    /// A lane change in progress.
    pub shift: Option<Shift>,
    pub(crate) base: Speed,
    pub(crate) hold: Hold,
    pub(crate) wants: Option<u8>,
    pub(crate) queued: bool,
    pub(crate) length: Metres,
}

impl Vehicle {
    /// What it is doing.
    pub fn status(&self) -> Status {
        if self.travel == Travel::Against {
            Status::WrongWay
        } else if matches!(self.hold, Hold::Stopped { .. }) {
            Status::Stopped
        } else if self.queued {
            Status::Queued
        } else {
            Status::Moving
        }
    }

    /// Its body length.
    pub fn length(&self) -> Metres {
        self.length
    }

    /// The speed it wants now.
    pub fn desired(&self) -> Speed {
        match self.hold {
            Hold::Slow { speed, .. } => speed,
            _ => self.base,
        }
    }
}
