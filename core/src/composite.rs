//! The per-pixel compositing operators: shadow multiply, alpha paste.
//!
//! Small branch-light integer kernels, written once and tested for exact
//! bytes. A vehicle is drawn as `out = lerp(bg · shadow, sprite, alpha)`:
//! outside its polygon (alpha 0) the frame is darkened by the shadow map,
//! inside it the reconstructed sprite replaces the frame. Occlusion (static
//! pixels on top) is applied by the renderer, which leaves static pixels
//! untouched.

use crate::fixed::{sat_u8, ALPHA_ONE, SAMPLE_MAX, UNIT_BITS};

/// Largest shadow ratio applied: just under 4.0 (Q2.13 `i16` range).
pub const SHADOW_MAX: i32 = i16::MAX as i32;

/// `bg · shadow` with `shadow` Q2.13 (clamped to `0..=SHADOW_MAX`), rounded,
/// saturated. Bound: `255 · 2^15 < 2^23`.
#[inline]
pub fn shade(bg: u8, shadow: i32) -> u8 {
    let s = shadow.clamp(0, SHADOW_MAX);
    sat_u8((bg as i32 * s + (1 << (UNIT_BITS - 1))) >> UNIT_BITS)
}

/// Paste `sprite` (Q8.7, clamped to `0..=SAMPLE_MAX`) over `under` with
/// `alpha` in `0..=256`, rounded to nearest.
/// Bound: `32640 · 256 + 255 · 128 · 256 < 2^24`.
#[inline]
pub fn paste(under: u8, sprite: i32, alpha: u16) -> u8 {
    let a = alpha.min(ALPHA_ONE) as i32;
    let s = sprite.clamp(0, SAMPLE_MAX);
    let v = s * a + ((under as i32) << 7) * (ALPHA_ONE as i32 - a);
    sat_u8((v + (1 << 14)) >> 15)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shade_identity_and_extremes() {
        for bg in [0u8, 1, 127, 254, 255] {
            assert_eq!(shade(bg, 8192), bg, "1.0 leaves the pixel");
            assert_eq!(shade(bg, 0), 0);
            assert_eq!(shade(bg, -5000), 0, "negative ratios clamp to 0");
        }
        assert_eq!(shade(255, 16384), 255, "brightening saturates");
        assert_eq!(shade(100, 4096), 50);
        assert_eq!(shade(101, 4096), 51, "50.5 rounds up");
        assert_eq!(shade(200, i32::MAX), 255);
    }

    #[test]
    fn identities_the_still_cache_relies_on() {
        for px in 0..=255u8 {
            assert_eq!(shade(px, crate::fixed::UNIT), px, "shade by 1.0");
            for sprite in [0, 1, 128 << 7, SAMPLE_MAX] {
                assert_eq!(paste(px, sprite, 0), px, "alpha 0");
            }
        }
    }

    #[test]
    fn paste_exact_bytes() {
        assert_eq!(paste(10, 200 << 7, 256), 200, "opaque");
        assert_eq!(paste(10, 200 << 7, 0), 10, "transparent");
        assert_eq!(paste(0, 255 << 7, 128), 128, "127.5 rounds up");
        assert_eq!(paste(255, 0, 128), 128);
        assert_eq!(paste(255, i32::MAX, 256), 255, "sprite saturates");
        assert_eq!(paste(0, -9999, 256), 0, "sprite clamps at black");
        assert_eq!(paste(77, 77 << 7, 200), 77, "same colour under and over");
    }
}
