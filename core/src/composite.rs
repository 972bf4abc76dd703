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

/// Composite one row from its composite-ready values `rec`, laid out as
/// `[alpha × n, sprite × n, shadow × n]` (`n = out.len()`): alpha in
/// `-1..=256` (−1: a static pixel, left as it is), the sprite Q8.7 clamped
/// to `0..=SAMPLE_MAX`, the shadow Q2.13 clamped to `0..=SHADOW_MAX`
/// (`UNIT` where none applies). Written without branches so that the loop
/// vectorises; the same bytes as shading then pasting pixel by pixel
/// because `shade(px, UNIT) == px` and `paste(under, _, 0) == under` for
/// every byte (tested below). Used for rows just sampled and for rows from
/// the still cache alike.
#[inline]
pub(crate) fn composite_row(out: &mut [u8], rec: &[i16]) {
    let n = out.len();
    let (a, rest) = rec.split_at(n);
    let (sp, sh) = rest.split_at(n);
    for (((px, &a), &sp), &sh) in out.iter_mut().zip(a).zip(sp).zip(sh) {
        let v = paste(shade(*px, sh as i32), sp as i32, a.max(0) as u16);
        *px = if a < 0 { *px } else { v };
    }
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
    fn composite_row_equals_shading_then_pasting_each_pixel() {
        let alphas = [-1i16, 0, 1, 100, 255, 256];
        let sprites = [0i16, 1, 77 << 7, SAMPLE_MAX as i16];
        let shadows = [0i16, 1, 4096, crate::fixed::UNIT as i16, SHADOW_MAX as i16];
        let mut n = 0;
        let mut rec = [0i16; 3 * 32];
        let mut out = [0u8; 32];
        let mut want = [0u8; 32];
        for &a in &alphas {
            for &sp in &sprites {
                for &sh in &shadows {
                    for px in [0u8, 3, 128, 255] {
                        let i = n % 32;
                        out[i] = px;
                        rec[i] = a;
                        rec[32 + i] = sp;
                        rec[64 + i] = sh;
                        // The per-pixel loop: static pixels stay, else
                        // shade, then paste where alpha > 0.
                        want[i] = if a < 0 {
                            px
                        } else {
                            let under = shade(px, sh as i32);
                            if a == 0 {
                                under
                            } else {
                                paste(under, sp as i32, a as u16)
                            }
                        };
                        n += 1;
                        if n % 32 == 0 {
                            composite_row(&mut out, &rec);
                            assert_eq!(out, want);
                        }
                    }
                }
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
