//! Road units in fixed point: positions along a lane and speeds.
//!
//! | quantity | type | format | resolution | range |
//! |---|---|---|---|---|
//! | position along a lane | [`Metres`] (`i64`) | Q32.32 m | 0.23 nm | ±2^31 m |
//! | speed | [`Speed`] (`i64`) | Q32.32 m per frame | 0.23 nm/frame | ±2^31 m/frame |
//!
//! Q32.32 keeps a step's acceleration (of order 10⁻³ m/frame² at 25 fps)
//! resolved to better than 10⁻⁶ of itself at any frame rate.
//!
//! Positions are relative to the lane a vehicle drives (0 at the lane's
//! entry), never absolute or accumulated over the run, and a vehicle leaves
//! once past the lane's end, so every position stays within
//! `[-MAX_VEHICLE_M, MAX_LANE_M + MAX_VEHICLE_M]` however long the run.
//! A frame's motion is an exact integer addition of a [`Speed`] to a
//! [`Metres`]; floats appear only in the acceleration, rounded to nearest.

/// One metre in Q32.32.
pub const METRE: i64 = 1 << 32;

/// Longest lane the engine accepts, metres.
pub const MAX_LANE_M: f32 = 8192.0;

/// Longest vehicle the engine accepts, metres.
pub const MAX_VEHICLE_M: f32 = 64.0;

/// Q32.32 from an `f32`, rounded to nearest, saturating (NaN → 0).
#[inline]
pub fn q32_from_f32(v: f32) -> i64 {
    let r = v * METRE as f32;
    if r.is_nan() {
        0
    } else if r >= i64::MAX as f32 {
        i64::MAX
    } else if r <= i64::MIN as f32 {
        i64::MIN
    } else {
        // Round half away from zero without libm: truncation of r ± 0.5.
        (if r >= 0.0 { r + 0.5 } else { r - 0.5 }) as i64
    }
}

/// Q32.32 to `f32`, rounded to nearest by the conversion.
#[inline]
pub fn q32_to_f32(v: i64) -> f32 {
    v as f32 * (1.0 / METRE as f32)
}

/// A position or distance along a lane, Q32.32 metres.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Metres(pub i64);

impl Metres {
    /// Zero.
    pub const ZERO: Metres = Metres(0);

    /// From metres, rounded to nearest, saturating.
    pub fn from_m(m: f32) -> Metres {
        Metres(q32_from_f32(m))
    }

    /// In metres, to f32 precision.
    pub fn m(self) -> f32 {
        q32_to_f32(self.0)
    }

    /// `self + d`, saturating.
    pub fn saturating_add(self, d: Metres) -> Metres {
        Metres(self.0.saturating_add(d.0))
    }

    /// `self - d`, saturating.
    pub fn saturating_sub(self, d: Metres) -> Metres {
        Metres(self.0.saturating_sub(d.0))
    }
}

/// A speed along a lane, Q32.32 metres per frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord, Hash)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Speed(pub i64);

impl Speed {
    /// Standing still.
    pub const ZERO: Speed = Speed(0);

    /// From km/h at `fps` frames per second, rounded, saturating.
    pub fn from_kmh(kmh: f32, fps: f32) -> Speed {
        Speed(q32_from_f32(kmh / 3.6 / fps))
    }

    /// In metres per frame.
    pub fn m_per_frame(self) -> f32 {
        q32_to_f32(self.0)
    }

    /// In km/h at `fps` frames per second.
    pub fn kmh(self, fps: f32) -> f32 {
        self.m_per_frame() * fps * 3.6
    }

    /// The distance covered in one frame.
    pub fn per_frame(self) -> Metres {
        Metres(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_to_nearest_and_saturate() {
        assert_eq!(Metres::from_m(1.0).0, METRE);
        assert_eq!(
            Metres::from_m(-0.5 / METRE as f32).0,
            -1,
            "half rounds away from zero"
        );
        assert_eq!(Metres::from_m(0.4 / METRE as f32).0, 0);
        assert_eq!(Metres::from_m(1e19).0, i64::MAX);
        assert_eq!(Metres::from_m(-1e19).0, i64::MIN);
        assert_eq!(Metres::from_m(f32::NAN).0, 0);
        // 90 km/h at 25 fps is exactly one metre per frame.
        assert_eq!(Speed::from_kmh(90.0, 25.0).0, METRE);
        assert!((Speed(METRE).kmh(25.0) - 90.0).abs() < 1e-4);
        assert_eq!(Metres(i64::MAX).saturating_add(Metres(1)).0, i64::MAX);
    }
}
