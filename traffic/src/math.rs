//! The f32 maths backend of the engine: exact ([`Libm`], the default) or
//! approximate and faster ([`Micromath`], feature `micromath`).
//!
//! The engine is generic over [`Math`] so both builds can run side by side in
//! one program (the drift measurement in `examples/drift.rs` does). Only the
//! car-following law uses it: `powf` for the IDM's free-road term
//! `(v/v0)^δ` and `sqrt` for `√(a·b)` at configuration. Everything else is
//! integer (positions, spawning) or plain IEEE arithmetic (`+ − × ÷`), which
//! is exact and the same on every platform.

/// A set of f32 functions for the engine.
pub trait Math: Copy + core::fmt::Debug + 'static {
    /// Name for reports (`libm`, `micromath`).
    const NAME: &'static str;
    /// Square root of `x ≥ 0`.
    fn sqrt(x: f32) -> f32;
    /// `x^y` for `x ≥ 0`.
    fn powf(x: f32, y: f32) -> f32;
}

/// Exact: libm's correctly rounded `sqrtf` and its `powf` (< 1 ulp).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Libm;

impl Math for Libm {
    const NAME: &'static str = "libm";
    #[inline]
    fn sqrt(x: f32) -> f32 {
        libm::sqrtf(x)
    }
    #[inline]
    fn powf(x: f32, y: f32) -> f32 {
        libm::powf(x, y)
    }
}

/// Approximate: micromath's bit-trick `sqrt` and `exp(y·ln x)` `powf`
/// (coarse: `powf` is off by up to 0.18 for `x⁴` on `[0, 1]`, `sqrt(2)` is
/// 1.5; measured in docs/traffic.md).
#[cfg(feature = "micromath")]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Micromath;

#[cfg(feature = "micromath")]
impl Math for Micromath {
    const NAME: &'static str = "micromath";
    #[inline]
    fn sqrt(x: f32) -> f32 {
        micromath::F32(x).sqrt().0
    }
    #[inline]
    fn powf(x: f32, y: f32) -> f32 {
        // micromath's powf of 0 is not 0 for every y; the power law needs it.
        if x <= 0.0 {
            0.0
        } else {
            micromath::F32(x).powf(micromath::F32(y)).0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn libm_is_exact_on_easy_values() {
        assert_eq!(Libm::sqrt(16.0), 4.0);
        assert_eq!(Libm::powf(0.5, 4.0), 0.0625);
        assert_eq!(Libm::powf(0.0, 4.0), 0.0);
    }

    #[cfg(feature = "micromath")]
    #[test]
    fn micromath_power_law_is_monotone_with_exact_ends() {
        // What the IDM's free-road term needs: 0 at 0, 1 at 1, monotone in
        // between. The size of the error is measured, not bounded here
        // (docs/traffic.md: up to 0.18 absolute for x^4, at x ≈ 0.88).
        let mut prev = 0.0f32;
        let mut differs = false;
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            let y = Micromath::powf(x, 4.0);
            assert!(y >= prev && y <= 1.0, "x={x} y={y} prev={prev}");
            differs |= y != Libm::powf(x, 4.0);
            prev = y;
        }
        assert_eq!(Micromath::powf(0.0, 4.0), 0.0);
        assert_eq!(Micromath::powf(1.0, 4.0), 1.0);
        assert!(differs, "micromath differs from libm somewhere");
    }
}
