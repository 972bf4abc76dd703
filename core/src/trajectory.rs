//! Vehicle trajectories: each window coordinate follows the rational form
//! `x(t) = (p·t + q) / (1 + r·t)` of METHOD.md, `t` in frames from `t_ref`.
//!
//! `r = 0` is uniform motion without perspective. The pole `t = −1/r` is
//! guarded: [`Rational::eval`] refuses times whose denominator falls below
//! [`MIN_DENOMINATOR`], and the pack reader rejects a vehicle whose drawable
//! path reaches that close to its pole.

use crate::fixed::{div_round_i128, Time};
pub use crate::pack::MIN_DENOMINATOR;

/// One coordinate's rational function. `p` Q15.16 px/frame, `q` Q15.16 px,
/// `r` Q1.30 per frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rational {
    /// Slope term, Q15.16 px per frame.
    pub p: i32,
    /// Value at `t = 0`, Q15.16 px.
    pub q: i32,
    /// Perspective term, Q1.30 per frame.
    pub r: i32,
}

/// Largest coordinate magnitude returned, Q15.16: ±16384 px. Further out a
/// window is off any frame this crate renders, and clamping keeps every later
/// product in range.
pub const COORD_LIMIT: i64 = 16384 << 16;

impl Rational {
    /// `1 + r·t` in Q1.30 for `t` in Q47.16 frames relative to `t_ref`.
    ///
    /// Bound: callers keep `|t| ≤ 2^41` (frame numbers are validated to
    /// `< 2^24`, so `|t| < 2^41` in Q16), and `|r| < 2^31`, so `r·t < 2^72`
    /// would overflow `i64`; the product is taken in `i128`.
    #[inline]
    pub fn denominator(&self, t: Time) -> i64 {
        let rt = (self.r as i128 * t as i128) >> 16;
        let d = (1i128 << 30) + rt;
        d.clamp(i64::MIN as i128, i64::MAX as i128) as i64
    }

    /// `x(t)` in Q15.16 px, rounded to nearest, clamped to ±[`COORD_LIMIT`];
    /// `None` where `1 + r·t < MIN_DENOMINATOR` (at, past or near the pole).
    #[inline]
    pub fn eval(&self, t: Time) -> Option<i32> {
        let d = self.denominator(t);
        if d < MIN_DENOMINATOR {
            return None;
        }
        // Numerator p·t + q in Q32: |p·t| < 2^31 · 2^41, in i128.
        let num = self.p as i128 * t as i128 + ((self.q as i128) << 16);
        // x = num / d: Q32 / Q30 = Q2; shift by 14 more for Q16.
        // |num << 14| < 2^87, far inside i128.
        let x = div_round_i128(num << 14, d as i128);
        Some(x.clamp(-(COORD_LIMIT as i128), COORD_LIMIT as i128) as i32)
    }
}

/// A window in Q15.16 pixel coordinates, `x1`/`y1` exclusive.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Window {
    /// Left edge.
    pub x0: i32,
    /// Top edge.
    pub y0: i32,
    /// Right edge (exclusive).
    pub x1: i32,
    /// Bottom edge (exclusive).
    pub y1: i32,
}

impl Window {
    /// Width in Q15.16 px (negative when degenerate).
    pub fn width(&self) -> i32 {
        self.x1.saturating_sub(self.x0)
    }
    /// Height in Q15.16 px.
    pub fn height(&self) -> i32 {
        self.y1.saturating_sub(self.y0)
    }
    /// Moved by `(dx, dy)` Q15.16 px, saturating.
    pub fn offset(self, dx: i32, dy: i32) -> Window {
        Window {
            x0: self.x0.saturating_add(dx),
            y0: self.y0.saturating_add(dy),
            x1: self.x1.saturating_add(dx),
            y1: self.y1.saturating_add(dy),
        }
    }
    /// Whether any part of it lies inside a `w × h` frame and it has area.
    pub fn meets_frame(&self, w: usize, h: usize) -> bool {
        self.x1 > self.x0
            && self.y1 > self.y0
            && self.x1 > 0
            && self.y1 > 0
            && (self.x0 as i64) < ((w as i64) << 16)
            && (self.y0 as i64) < ((h as i64) << 16)
    }
}

/// A vehicle's trajectory: the four window coordinates over time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Trajectory {
    /// Time origin, Q47.16 frames (an input frame number × 65536).
    pub t_ref: Time,
    /// x0, y0, x1, y1.
    pub coords: [Rational; 4],
}

impl Trajectory {
    /// The window at absolute source time `t`, or `None` near a pole.
    pub fn window(&self, t: Time) -> Option<Window> {
        let rel = t.checked_sub(self.t_ref)?;
        // Keep |rel| within the bound the evaluation states.
        if rel.unsigned_abs() > 1 << 41 {
            return None;
        }
        Some(Window {
            x0: self.coords[0].eval(rel)?,
            y0: self.coords[1].eval(rel)?,
            x1: self.coords[2].eval(rel)?,
            y1: self.coords[3].eval(rel)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::FRAME;

    fn rat(p: f64, q: f64, r: f64) -> Rational {
        Rational {
            p: (p * 65536.0).round() as i32,
            q: (q * 65536.0).round() as i32,
            r: (r * (1u64 << 30) as f64).round() as i32,
        }
    }

    #[test]
    fn uniform_motion_is_exact() {
        let c = rat(2.5, 10.0, 0.0);
        for f in -100..100i64 {
            assert_eq!(
                c.eval(f * FRAME),
                Some(((10.0 + 2.5 * f as f64) * 65536.0) as i32)
            );
        }
    }

    #[test]
    fn perspective_matches_f64_within_a_sixteenth_of_a_pixel() {
        let (p, q, r) = (3.0, 40.0, 0.01);
        let c = rat(p, q, r);
        let (pq, qq, rq) = (
            c.p as f64 / 65536.0,
            c.q as f64 / 65536.0,
            c.r as f64 / (1u64 << 30) as f64,
        );
        for i in -40..300 {
            let t = i as f64 * 0.37;
            let tq = (t * 65536.0).round() as i64;
            let tf = tq as f64 / 65536.0;
            let exact = (pq * tf + qq) / (1.0 + rq * tf);
            let got = c.eval(tq).unwrap() as f64 / 65536.0;
            assert!(
                (got - exact).abs() < 1.0 / 65536.0,
                "t={t} got={got} exact={exact}"
            );
        }
    }

    #[test]
    fn pole_is_guarded() {
        // Pole at t = -1/r = 50 frames.
        let c = rat(1.0, 0.0, -0.02);
        assert!(c.eval(49 * FRAME).is_some());
        assert_eq!(c.eval(50 * FRAME), None, "at the pole");
        assert_eq!(
            c.eval(50 * FRAME - 1),
            None,
            "a hair before the pole: denominator < 1/1024"
        );
        assert_eq!(
            c.eval(60 * FRAME),
            None,
            "past the pole the denominator is negative"
        );
        // Just outside the guard the value is huge but clamped, never wrapped.
        let near = (50.0 - 50.0 / 512.0) * 65536.0;
        let x = c.eval(near as i64).unwrap();
        assert!(x > 0 && x as i64 <= COORD_LIMIT);
    }

    #[test]
    fn extreme_parameters_do_not_overflow() {
        let c = Rational {
            p: i32::MAX,
            q: i32::MIN,
            r: i32::MIN,
        };
        for t in [i64::MIN / 2, -(1 << 41), -1, 0, 1, 1 << 41] {
            if let Some(x) = c.eval(t) {
                assert!((x as i64).abs() <= COORD_LIMIT);
            }
        }
        let tr = Trajectory {
            t_ref: 0,
            coords: [c; 4],
        };
        assert_eq!(tr.window(i64::MAX), None);
        assert_eq!(tr.window(i64::MIN), None);
    }
}
