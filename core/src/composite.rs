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
/// (`UNIT` where none applies). Without branches; the same bytes as
/// shading then pasting pixel by pixel because `shade(px, UNIT) == px` and
/// `paste(under, _, 0) == under` for every byte (tested below). On x86 with
/// SSE2 eight pixels at a time ([`simd::composite8`]), the rest (or all,
/// elsewhere) by [`composite_scalar`]; the same bytes. Used for rows just
/// sampled and for rows from the still cache alike.
#[inline]
pub(crate) fn composite_row(out: &mut [u8], rec: &[i16]) {
    let n = out.len();
    let (a, rest) = rec.split_at(n);
    let (sp, sh) = rest.split_at(n);
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    {
        let done = simd::composite8(out, a, sp, sh).min(n);
        // The last 1–7 pixels as one group of eight through a copy, the
        // padding static (alpha −1: left as it is, and not copied back).
        let rest = n - done;
        if rest > 0 && sh.len() >= n {
            let mut o = [0u8; 8];
            let mut v = [[-1i16; 8], [0; 8], [0; 8]];
            o[..rest].copy_from_slice(&out[done..]);
            v[0][..rest].copy_from_slice(&a[done..]);
            v[1][..rest].copy_from_slice(&sp[done..]);
            v[2][..rest].copy_from_slice(&sh[done..n]);
            simd::composite8(&mut o, &v[0], &v[1], &v[2]);
            out[done..].copy_from_slice(&o[..rest]);
            return;
        }
        composite_scalar(
            &mut out[done..],
            &a[done..],
            &sp[done..],
            &sh[done.min(sh.len())..],
        );
        return;
    }
    #[allow(unreachable_code)]
    composite_scalar(out, a, sp, sh);
}

/// [`composite_row`] pixel by pixel on its three value rows.
#[inline(always)]
fn composite_scalar(out: &mut [u8], a: &[i16], sp: &[i16], sh: &[i16]) {
    for (((px, &a), &sp), &sh) in out.iter_mut().zip(a).zip(sp).zip(sh) {
        let v = paste(shade(*px, sh as i32), sp as i32, a.max(0) as u16);
        *px = if a < 0 { *px } else { v };
    }
}

/// [`composite_row`] eight pixels at a time (SSE2 through `safe_arch`, no
/// `unsafe`), the same bytes as [`composite_scalar`].
#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
mod simd {
    use crate::fixed::{ALPHA_ONE, SAMPLE_MAX, UNIT_BITS};
    use safe_arch::{
        add_i32_m128i, bitand_m128i, bitandnot_m128i, bitor_m128i, cmp_gt_mask_i16_m128i, m128i,
        max_i16_m128i, min_i16_m128i, mul_i16_horizontal_add_m128i, mul_i16_keep_high_m128i,
        mul_i16_keep_low_m128i, pack_i16_to_u8_m128i, pack_i32_to_i16_m128i, set_i64_m128i_s,
        set_splat_i16_m128i, set_splat_i32_m128i, shl_imm_u16_m128i, shr_imm_i32_m128i,
        sub_i16_m128i, unpack_high_i16_m128i, unpack_low_i16_m128i, unpack_low_i8_m128i,
        zeroed_m128i,
    };

    /// Whole groups of eight pixels of `out` from their alpha `a`, sprite
    /// `sp` and shadow `sh` values; returns the pixels done. In `i16` lanes:
    /// the shadow clamped (`pmaxsw`; `SHADOW_MAX` is `i16::MAX`), `px · s`
    /// (`< 2^23`) from `pmullw`/`pmulhw`, rounded and shifted by 13, packed
    /// and `min 255` (it is not negative) — `shade`; then alpha and sprite
    /// clamped, and `s · a + (u << 7) · (256 − a)` as one `pmaddwd` of the
    /// pairs `(s, u << 7)` and `(a, 256 − a)` (every factor in
    /// `0..=32640`, the sum `≤ 32640 · 256 < 2^24`), rounded and shifted by
    /// 15 (`≤ 255`) — `paste`; static pixels (alpha < 0) keep `px`.
    #[inline(always)]
    pub(super) fn composite8(out: &mut [u8], a: &[i16], sp: &[i16], sh: &[i16]) -> usize {
        let zero = zeroed_m128i();
        let half13 = set_splat_i32_m128i(1 << (UNIT_BITS - 1));
        let half15 = set_splat_i32_m128i(1 << 14);
        let max8 = set_splat_i16_m128i(255);
        let one = set_splat_i16_m128i(ALPHA_ONE as i16);
        let smax = set_splat_i16_m128i(SAMPLE_MAX as i16);
        let (o8, _) = out.as_chunks_mut::<8>();
        let (a8, _) = a.as_chunks::<8>();
        let (s8, _) = sp.as_chunks::<8>();
        let (h8, _) = sh.as_chunks::<8>();
        let mut done = 0;
        for (((o, a), s), h) in o8.iter_mut().zip(a8).zip(s8).zip(h8) {
            let px = unpack_low_i8_m128i(set_i64_m128i_s(i64::from_le_bytes(*o)), zero);
            let av = m128i::from(*a);
            // shade: (px · s + 2^12) >> 13, saturated.
            let shv = max_i16_m128i(m128i::from(*h), zero);
            let (lo, hi) = (
                mul_i16_keep_low_m128i(px, shv),
                mul_i16_keep_high_m128i(px, shv),
            );
            let round13 = |v: m128i| shr_imm_i32_m128i::<13>(add_i32_m128i(v, half13));
            let u = pack_i32_to_i16_m128i(
                round13(unpack_low_i16_m128i(lo, hi)),
                round13(unpack_high_i16_m128i(lo, hi)),
            );
            let u7 = shl_imm_u16_m128i::<7>(min_i16_m128i(u, max8));
            // paste: (s · a + (u << 7) · (256 − a) + 2^14) >> 15.
            let al = min_i16_m128i(max_i16_m128i(av, zero), one);
            let na = sub_i16_m128i(one, al);
            let sv = min_i16_m128i(max_i16_m128i(m128i::from(*s), zero), smax);
            let round15 = |v: m128i| shr_imm_i32_m128i::<15>(add_i32_m128i(v, half15));
            let v = pack_i32_to_i16_m128i(
                round15(mul_i16_horizontal_add_m128i(
                    unpack_low_i16_m128i(sv, u7),
                    unpack_low_i16_m128i(al, na),
                )),
                round15(mul_i16_horizontal_add_m128i(
                    unpack_high_i16_m128i(sv, u7),
                    unpack_high_i16_m128i(al, na),
                )),
            );
            // Static pixels (alpha < 0) keep their byte.
            let keep = cmp_gt_mask_i16_m128i(zero, av);
            let r = bitor_m128i(bitand_m128i(keep, px), bitandnot_m128i(keep, v));
            let b: [u8; 16] = pack_i16_to_u8_m128i(r, r).into();
            *o = [b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]];
            done += 8;
        }
        done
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

    /// Eight at a time = pixel by pixel ([`composite_scalar`]), for random
    /// rows of every length and value class, the extremes included.
    #[test]
    fn simd_and_scalar_composite_agree() {
        let mut rng = crate::testpack::Lcg(0xc0c0);
        let pick = |rng: &mut crate::testpack::Lcg, vals: &[i16], lo: i32, hi: i32| {
            if rng.next().is_multiple_of(3) {
                vals[(rng.next() as usize) % vals.len()]
            } else {
                (lo + (rng.next() % (hi - lo + 1) as u32) as i32) as i16
            }
        };
        for round in 0..3000 {
            let n = round % 41;
            let mut rec = [0i16; 3 * 40];
            let mut px = [0u8; 40];
            for i in 0..n {
                rec[i] = pick(&mut rng, &[-1, 0, 1, 255, 256], -1, 256);
                rec[n + i] = pick(&mut rng, &[0, 1, SAMPLE_MAX as i16], 0, SAMPLE_MAX);
                rec[2 * n + i] = pick(
                    &mut rng,
                    &[0, 1, crate::fixed::UNIT as i16, SHADOW_MAX as i16],
                    0,
                    SHADOW_MAX,
                );
                px[i] = rng.next() as u8;
            }
            let (mut a, mut b) = (px, px);
            composite_row(&mut a[..n], &rec[..3 * n]);
            let (ra, rest) = rec[..3 * n].split_at(n);
            let (rs, rh) = rest.split_at(n);
            composite_scalar(&mut b[..n], ra, rs, rh);
            assert_eq!(a, b, "round {round}, {n} pixels");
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
