//! Scheduled incidents: stop, slow, resume, lane closure, wrong-way
//! driver, lane change.
//!
//! An event fires at output frame `at` and then every `every` frames (0:
//! once), so a device can generate endless incidents. Events that act on
//! one vehicle pick it when they fire: the nearest vehicle upstream of
//! position `at_m` of `lane` (lane metres from its entry) that can do it;
//! while there is none the event waits armed (up to [`MAX_ARMED`] at once).

/// Most events waiting for a vehicle at once.
pub const MAX_ARMED: usize = 8;

/// One scheduled event.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Event {
    /// Output frame it first fires.
    pub at: u64,
    /// Period in frames after that; 0 = once.
    pub every: u64,
    /// What happens.
    pub kind: EventKind,
}

/// What an event does.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EventKind {
    /// The nearest vehicle upstream of `at_m` that can stop there (braking
    /// at most [`crate::engine::MAX_BRAKE`]) brakes at a constant
    /// deceleration to stand a jam gap before `at_m`, stands `duration`
    /// frames (0: until a [`EventKind::Resume`] of its lane), then drives
    /// on. It starts braking once it needs
    /// [`crate::engine::STOP_BRAKE`] or is within a time headway of the
    /// line (the event waits armed until then). Vehicles behind it queue.
    Stop {
        /// Lane index.
        lane: u8,
        /// Stop line, lane metres (the vehicle stops a jam gap before it).
        at_m: f32,
        /// Frames standing; 0 = until resumed.
        duration: u32,
    },
    /// The nearest vehicle upstream of `at_m` wants to drive at
    /// `speed_kmh` for `duration` frames (0: until resumed).
    Slow {
        /// Lane index.
        lane: u8,
        /// Where, lane metres.
        at_m: f32,
        /// New desired speed, km/h (> 0).
        speed_kmh: f32,
        /// Frames; 0 = until resumed.
        duration: u32,
    },
    /// Every stopped or slowed vehicle of `lane` drives on at its own
    /// desired speed.
    Resume {
        /// Lane index.
        lane: u8,
    },
    /// The lane is closed at `at_m` for `duration` frames (a red light, a
    /// bottleneck): vehicles that can still stop before it (braking at most
    /// [`crate::engine::MAX_BRAKE`]) do.
    /// Periodic closures make stop-and-go waves.
    Close {
        /// Lane index.
        lane: u8,
        /// Stop line, lane metres.
        at_m: f32,
        /// Frames closed (> 0).
        duration: u32,
    },
    /// A wrong-way driver: the lane closes at `leave_m` (at its entry when
    /// 0), and once no vehicle of the lane is past that point one vehicle
    /// enters at its exit and drives it against its direction until its
    /// front is a jam gap short of `leave_m`, where it leaves the road (at
    /// 0: once its rear passes the entry); then the lane opens again.
    /// Vehicles held at the closure queue there. `model`: which model
    /// (default: one seen driving another direction if there is one, else
    /// one of the lane's own direction, driving it reversed).
    WrongWay {
        /// Lane index.
        lane: u8,
        /// Model index, or any.
        model: Option<u8>,
        /// Where the driver leaves and the lane is closed meanwhile, lane
        /// metres (≥ 0, below the lane's length; 0: the whole lane).
        leave_m: f32,
    },
    /// The nearest vehicle upstream of `at_m` moves to lane `to` (same
    /// direction) as soon as the gaps there are safe.
    LaneChange {
        /// From lane.
        lane: u8,
        /// To lane.
        to: u8,
        /// Where, lane metres of `lane`.
        at_m: f32,
    },
}

impl EventKind {
    /// The lane it acts on.
    pub fn lane(&self) -> u8 {
        match *self {
            EventKind::Stop { lane, .. }
            | EventKind::Slow { lane, .. }
            | EventKind::Resume { lane }
            | EventKind::Close { lane, .. }
            | EventKind::WrongWay { lane, .. }
            | EventKind::LaneChange { lane, .. } => lane,
        }
    }
}
