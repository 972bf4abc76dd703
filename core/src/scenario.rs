//! Scenario time maps: per instance, output frame → source time.
//!
//! The runtime compiles a scenario file into one [`Instance`] per vehicle on
//! screen; the core evaluates the map per frame. Time is piecewise linear in
//! the output frame: a start frame, a source time there, and events that set
//! the speed (source frames per output frame: 1 normal, 0.3 slow, 0 stopped,
//! negative reversing) from a given output frame on.

use crate::fixed::{Time, FRAME};
use core::fmt;
use heapless::Vec;

/// Most speed events per instance.
pub const MAX_EVENTS: usize = 32;

/// Speed of one source frame per output frame, Q15.16.
pub const SPEED_ONE: i32 = 1 << 16;

/// Why a time map cannot be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum TimeMapError {
    /// Events must be at or after the start and in increasing order.
    Unordered {
        /// Index of the offending event.
        event: usize,
    },
    /// More than [`MAX_EVENTS`] events.
    TooManyEvents,
}

impl fmt::Display for TimeMapError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TimeMapError::Unordered { event } => {
                write!(
                    f,
                    "event {event} is before the start or before the previous event"
                )
            }
            TimeMapError::TooManyEvents => write!(f, "more than {MAX_EVENTS} events"),
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct Segment {
    /// Output frame where this speed starts.
    at: u64,
    /// Source time at `at`.
    t_at: Time,
    /// Speed, Q15.16.
    speed: i32,
}

/// Output frame → source time, piecewise linear.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct TimeMap {
    start: u64,
    segments: Vec<Segment, { MAX_EVENTS + 1 }>,
}

impl TimeMap {
    /// A map that starts at output frame `start` with source time `t0` and
    /// speed `speed` (Q15.16), then changes speed at each `(at, speed)` event.
    pub fn new(
        start: u64,
        t0: Time,
        speed: i32,
        events: &[(u64, i32)],
    ) -> Result<TimeMap, TimeMapError> {
        if events.len() > MAX_EVENTS {
            return Err(TimeMapError::TooManyEvents);
        }
        let mut segments = Vec::new();
        let mut cur = Segment {
            at: start,
            t_at: t0,
            speed,
        };
        for (i, &(at, sp)) in events.iter().enumerate() {
            if at < cur.at {
                return Err(TimeMapError::Unordered { event: i });
            }
            let t_at = advance(cur.t_at, cur.speed, at - cur.at);
            let _ = segments.push(cur); // capacity MAX_EVENTS + 1: never full
            cur = Segment {
                at,
                t_at,
                speed: sp,
            };
        }
        let _ = segments.push(cur);
        Ok(TimeMap { start, segments })
    }

    /// Uniform motion at speed 1 from source time `t0` at output `start`.
    pub fn constant(start: u64, t0: Time) -> TimeMap {
        let mut segments = Vec::new();
        let _ = segments.push(Segment {
            at: start,
            t_at: t0,
            speed: SPEED_ONE,
        });
        TimeMap { start, segments }
    }

    /// First output frame.
    pub fn start(&self) -> u64 {
        self.start
    }

    /// Source time at output frame `f`, `None` before the start. Saturates
    /// rather than wrapping however long the run.
    pub fn source_time(&self, f: u64) -> Option<Time> {
        if f < self.start {
            return None;
        }
        let seg = self.segments.iter().rev().find(|s| s.at <= f)?;
        Some(advance(seg.t_at, seg.speed, f - seg.at))
    }

    /// Speed (Q15.16) in force at output frame `f`.
    pub fn speed(&self, f: u64) -> i32 {
        self.segments
            .iter()
            .rev()
            .find(|s| s.at <= f)
            .map_or(0, |s| s.speed)
    }
}

fn advance(t: Time, speed: i32, frames: u64) -> Time {
    let frames = frames.min(i64::MAX as u64) as i64;
    t.saturating_add((speed as i64).saturating_mul(frames))
}

/// One vehicle on screen: whose appearance, on whose path, when.
#[derive(Clone, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Instance {
    /// Vehicle index of the appearance model.
    pub model: u16,
    /// Vehicle index whose trajectory it follows (its lane).
    pub lane: u16,
    /// Output frame → the lane's source time.
    pub time: TimeMap,
    /// Pixel offset `(dx, dy)`, Q15.16 px.
    pub offset: (i32, i32),
    /// Placed by the caller this frame (a traffic engine's vehicle): its
    /// window and the model's source time, instead of the lane's path.
    pub placed: Option<Placed>,
}

/// A window and appearance time given directly, for vehicles whose position
/// comes from elsewhere (the traffic engine) rather than a path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Placed {
    /// Window, Q15.16 frame pixels.
    pub window: crate::trajectory::Window,
    /// Source time on the model's own track (its appearance there).
    pub model_time: Time,
}

impl Instance {
    /// A vehicle on its own path at its own times, drawn from output frame
    /// `start` (the replay of the input when `start` = 0 and `t0` = 0).
    pub fn replay(vehicle: u16, start: u64, t0: Time) -> Instance {
        Instance {
            model: vehicle,
            lane: vehicle,
            time: TimeMap::constant(start, t0),
            offset: (0, 0),
            placed: None,
        }
    }
}

/// Whole frames to [`Time`].
pub const fn frames(n: i64) -> Time {
    n * FRAME
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_linear_with_stop_and_reverse() {
        let m = TimeMap::new(10, frames(5), SPEED_ONE, &[(20, 0), (30, -SPEED_ONE)]).unwrap();
        assert_eq!(m.source_time(9), None);
        assert_eq!(m.source_time(10), Some(frames(5)));
        assert_eq!(m.source_time(20), Some(frames(15)));
        assert_eq!(m.source_time(25), Some(frames(15)), "stopped");
        assert_eq!(m.source_time(30), Some(frames(15)));
        assert_eq!(m.source_time(35), Some(frames(10)), "reversing");
        assert_eq!(m.speed(22), 0);
    }

    #[test]
    fn unordered_events_are_rejected() {
        assert_eq!(
            TimeMap::new(10, 0, SPEED_ONE, &[(5, 0)]),
            Err(TimeMapError::Unordered { event: 0 })
        );
        assert_eq!(
            TimeMap::new(0, 0, SPEED_ONE, &[(8, 0), (7, 0)]),
            Err(TimeMapError::Unordered { event: 1 })
        );
    }

    #[test]
    fn long_runs_saturate_instead_of_wrapping() {
        let m = TimeMap::new(0, 0, i32::MAX, &[]).unwrap();
        assert_eq!(m.source_time(u64::MAX), Some(i64::MAX));
        let m = TimeMap::new(0, 0, i32::MIN, &[]).unwrap();
        assert_eq!(m.source_time(u64::MAX), Some(i64::MIN));
        let m = TimeMap::constant(0, 0);
        assert_eq!(m.source_time(1_000_000), Some(frames(1_000_000)));
    }
}
