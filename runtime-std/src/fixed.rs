//! Typed fixed point at the boundary between the std side (floats: TOML,
//! analysis, labels) and the core (integers): the two Q formats that cross
//! it, each with its checked, round-to-nearest conversions, so no literal
//! `65536.0` is written anywhere else.

use lanesprite_core::fixed::{Time, FRAME, PIXEL};

/// A Q15.16 value: pixels (window corners, offsets) or a speed in source
/// frames per output frame (`1 << 16` = 1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct Q16(pub i32);

impl Q16 {
    /// One, `1 << 16`.
    pub const ONE: Q16 = Q16(PIXEL);

    /// From a float, rounded to nearest; `None` when not finite or outside
    /// `i32`.
    pub fn from_f64(v: f64) -> Option<Q16> {
        let r = (v * PIXEL as f64).round();
        (r.is_finite() && r.abs() < i32::MAX as f64).then_some(Q16(r as i32))
    }

    /// As a float (exact).
    pub fn to_f64(self) -> f64 {
        self.0 as f64 / PIXEL as f64
    }
}

/// A source time in frames as the core keeps it ([`Time`], Q47.16).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Default)]
pub struct SourceTime(pub Time);

impl SourceTime {
    /// From float frames, rounded to nearest; `None` when not finite or
    /// beyond 2^44 frames (far inside `Time`).
    pub fn from_frames(frames: f64) -> Option<SourceTime> {
        let r = (frames * FRAME as f64).round();
        (r.is_finite() && r.abs() < (1u64 << 60) as f64).then_some(SourceTime(r as Time))
    }

    /// In frames, as a float (exact below 2^37 frames).
    pub fn frames(self) -> f64 {
        self.0 as f64 / FRAME as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_to_nearest_and_refuse_what_does_not_fit() {
        assert_eq!(Q16::from_f64(1.0), Some(Q16::ONE));
        assert_eq!(Q16::from_f64(0.5 / 65536.0 + 1e-12), Some(Q16(1)));
        assert_eq!(Q16::from_f64(-1.5), Some(Q16(-98304)));
        assert_eq!(Q16::from_f64(f64::NAN), None);
        assert_eq!(Q16::from_f64(40000.0), None);
        assert_eq!(Q16(98304).to_f64(), 1.5);
        assert_eq!(
            SourceTime::from_frames(12.25),
            Some(SourceTime(12 * 65536 + 16384))
        );
        assert_eq!(SourceTime::from_frames(f64::INFINITY), None);
        assert_eq!(SourceTime::from_frames(1e30), None);
        assert_eq!(SourceTime(-65536 * 3).frames(), -3.0);
    }
}
