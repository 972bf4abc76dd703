//! Bilinear sampling of a span, four pixels at a time (SSE2 through
//! `safe_arch`, no `unsafe`): the same integers as
//! [`super::plane::part_values_scalar`] with two taps.
//!
//! Per pixel the two source values of each of the two rows (`i32` in
//! `0..=i16::MAX`, as the caches clamp them) are packed into one word, so
//! one `pmaddwd` against the pixel's packed column weights (Q0.12 in
//! `0..=4096`, bilinear weights are not negative) gives the horizontal sum
//! of four pixels. The rounded horizontal values lie in `0..=i16::MAX`
//! again (a convex combination), so the two rows' values pack into one word
//! and a second `pmaddwd` against the row weights gives the vertical sum.
//! Every sum is exact in `i32` (`2 · 32767 · 4096 < 2^28`) and rounded as
//! the scalar path rounds; the clamp saturates to `i16` first, exact
//! because the clamp ranges lie inside `i16`.

#![cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]

use super::plane::{part_values_scalar, Keep, COL_STRIDE};
use crate::composite::SHADOW_MAX;
use crate::fixed::{ALPHA_ONE, SAMPLE_MAX, UNIT};
use crate::resample::WEIGHT_BITS;
use safe_arch::{
    add_i32_m128i, bitand_m128i, bitandnot_m128i, bitor_m128i, cmp_gt_mask_i32_m128i,
    cmp_lt_mask_i32_m128i, m128i, max_i16_m128i, min_i16_m128i, mul_i16_horizontal_add_m128i,
    pack_i32_to_i16_m128i, set_i64_m128i_s, set_splat_i16_m128i, set_splat_i32_m128i,
    shl_imm_u32_m128i, shr_imm_i32_m128i, unpack_low_i64_m128i, zeroed_m128i,
};

/// Two values in `0..=i16::MAX` (or two Q0.12 weights in `0..=4096`) as
/// the `i16` pair `pmaddwd` reads: `a` low, `b` high (no mask needed: both
/// are non-negative and below `2^15`).
#[inline(always)]
pub(crate) fn pair(a: i32, b: i32) -> i32 {
    a | (b << 16)
}

/// Values `fe`, `fe + 1` of a cached row as the low two `i32` lanes (one
/// 64-bit load). The caller keeps `fe + 1 < r.len()` (it clamps `fe` to
/// `r.len() − 2`, which folded taps never pass), so neither index is
/// checked again.
#[inline(always)]
fn two(r: &[i32], fe: usize) -> m128i {
    set_i64_m128i_s((r[fe] as u32 as i64) | ((r[fe + 1] as i64) << 32))
}

/// The four pixels' source pairs of each row (`g0`, `g1`) and their packed
/// column weights, from their column taps `c`: `packssdw` of each pixel's
/// two `i32` values gives the `i16` pairs in pixel order (exact: the
/// cached values lie in `0..=i16::MAX`), as [`pair`] packs them. A first
/// column is clamped to `lim` (see [`two`]).
#[inline(always)]
fn gather4(r0: &[i32], r1: &[i32], lim: usize, c: &[i32; 4 * COL_STRIDE]) -> (m128i, m128i, m128i) {
    let zero = zeroed_m128i();
    let mut q0 = [zero; 4];
    let mut q1 = [zero; 4];
    let mut gw = [0i32; 4];
    for l in 0..4 {
        let fe = (c[l * COL_STRIDE] as usize).min(lim);
        q0[l] = two(r0, fe);
        q1[l] = two(r1, fe);
        gw[l] = c[l * COL_STRIDE + 3];
    }
    let g0 = pack_i32_to_i16_m128i(
        unpack_low_i64_m128i(q0[0], q0[1]),
        unpack_low_i64_m128i(q0[2], q0[3]),
    );
    let g1 = pack_i32_to_i16_m128i(
        unpack_low_i64_m128i(q1[0], q1[1]),
        unpack_low_i64_m128i(q1[2], q1[3]),
    );
    (g0, g1, m128i::from(gw))
}

/// AVX2: eight pixels at a time, each half gathered as [`gather4`] does and
/// the arithmetic done once in 256 bits; the same integers (every step is
/// the 128-bit one per lane, and lane `j` holds pixels `4j..4j + 4`).
#[cfg(target_feature = "avx2")]
mod wide {
    use super::{gather4, Keep, COL_STRIDE};
    use crate::composite::SHADOW_MAX;
    use crate::fixed::{ALPHA_ONE, SAMPLE_MAX, UNIT};
    use crate::resample::WEIGHT_BITS;
    use safe_arch::{
        add_i32_m256i, bitand_m256i, bitandnot_m256i, bitor_m256i, cmp_gt_mask_i32_m256i, m256i,
        max_i16_m256i, min_i16_m256i, mul_i16_horizontal_add_m256i, pack_i32_to_i16_m256i,
        set_m128i_m256i, set_splat_i16_m256i, set_splat_i32_m256i, shl_imm_u32_m256i,
        shr_imm_i32_m256i, zeroed_m256i,
    };

    /// The values of the first `8·⌊m/8⌋` pixels (`m = out.len()`, rows cut
    /// to one length, `lim = len − 2`, see [`super::part_values`]); returns
    /// the pixels done.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub(super) fn part_values8(
        r0: &[i32],
        r1: &[i32],
        lim: usize,
        cols: &[i32],
        wy: &[i32; 2],
        alpha: &[i32],
        out: &mut [i16],
        keep: Keep,
    ) -> usize {
        let half = set_splat_i32_m256i(1 << (WEIGHT_BITS - 1));
        let wyv = set_splat_i32_m256i(super::pair(wy[0], wy[1]));
        let (hi, other) = match keep {
            Keep::Sprite => (SAMPLE_MAX, 0),
            Keep::Shadow => (SHADOW_MAX, UNIT),
        };
        let (hiv, otherv) = (
            set_splat_i16_m256i(hi as i16),
            set_splat_i16_m256i(other as i16),
        );
        let zero = zeroed_m256i();
        let m = out.len().min(alpha.len());
        let (groups, _) = out[..m].as_chunks_mut::<8>();
        let (alphas, _) = alpha[..m].as_chunks::<8>();
        let (taps, _) = cols.as_chunks::<{ 4 * COL_STRIDE }>();
        let mut done = 0;
        for ((o, a), c) in groups.iter_mut().zip(alphas).zip(taps.chunks_exact(2)) {
            let (a0, a1, wa) = gather4(r0, r1, lim, &c[0]);
            let (b0, b1, wb) = gather4(r0, r1, lim, &c[1]);
            let (g0, g1, wx) = (
                set_m128i_m256i(b0, a0),
                set_m128i_m256i(b1, a1),
                set_m128i_m256i(wb, wa),
            );
            let round =
                |v: m256i| shr_imm_i32_m256i::<{ WEIGHT_BITS as i32 }>(add_i32_m256i(v, half));
            let h0 = round(mul_i16_horizontal_add_m256i(g0, wx));
            let h1 = round(mul_i16_horizontal_add_m256i(g1, wx));
            let v = round(mul_i16_horizontal_add_m256i(
                bitor_m256i(h0, shl_imm_u32_m256i::<16>(h1)),
                wyv,
            ));
            // In-lane pack: lane j's i16s 0..4 are pixels 4j..4j + 4.
            let v = pack_i32_to_i16_m256i(v, v);
            let v = min_i16_m256i(max_i16_m256i(v, zero), hiv);
            let av = m256i::from(*a);
            let keep_mask = match keep {
                Keep::Sprite => cmp_gt_mask_i32_m256i(av, zero),
                Keep::Shadow => bitand_m256i(
                    cmp_gt_mask_i32_m256i(av, set_splat_i32_m256i(-1)),
                    cmp_gt_mask_i32_m256i(set_splat_i32_m256i(ALPHA_ONE as i32), av),
                ),
            };
            let k = pack_i32_to_i16_m256i(keep_mask, keep_mask);
            let r: [i16; 16] = bitor_m256i(bitand_m256i(k, v), bitandnot_m256i(k, otherv)).into();
            *o = [r[0], r[1], r[2], r[3], r[8], r[9], r[10], r[11]];
            done += 8;
        }
        done
    }
}

/// [`super::plane::part_values`] for two taps: `rows` the two cached
/// source rows, `cols` the pixels' column taps (first column, two
/// weights, the two weights as one [`pair`]), `wy` the row weights; four
/// pixels at a time, the rest scalar.
#[inline(always)]
pub(super) fn part_values(
    rows: &[&[i32]; 2],
    cols: &[i32],
    wy: &[i32; 2],
    alpha: &[i32],
    out: &mut [i16],
    keep: Keep,
) {
    let m = out.len().min(alpha.len());
    let half = set_splat_i32_m128i(1 << (WEIGHT_BITS - 1));
    let wyv = set_splat_i32_m128i(pair(wy[0], wy[1]));
    let (hi, other) = match keep {
        Keep::Sprite => (SAMPLE_MAX, 0),
        Keep::Shadow => (SHADOW_MAX, UNIT),
    };
    let (hiv, otherv) = (
        set_splat_i16_m128i(hi as i16),
        set_splat_i16_m128i(other as i16),
    );
    let zero = zeroed_m128i();
    let (r0, r1) = (rows[0], rows[1]);
    // Both rows cut to one length; a pixel's first column clamped to
    // `len − 2` (a no-op for folded taps, which stay inside the row) so
    // that its two values are read without a bounds check each.
    let len = r0.len().min(r1.len());
    let (r0, r1) = (&r0[..len], &r1[..len]);
    let Some(lim) = len.checked_sub(2) else {
        part_values_scalar::<2>(rows, cols, wy, &alpha[..m], &mut out[..m], keep);
        return;
    };
    // Eight at a time first where the build has AVX2.
    #[cfg(target_feature = "avx2")]
    let mut i = wide::part_values8(r0, r1, lim, cols, wy, &alpha[..m], &mut out[..m], keep);
    #[cfg(not(target_feature = "avx2"))]
    let mut i = 0;
    // Groups of four pixels as arrays (`as_chunks`): their outputs, alphas
    // and column taps, walked by one index.
    let (groups, _) = out[i..m].as_chunks_mut::<4>();
    let (alphas, _) = alpha[i..m].as_chunks::<4>();
    let (taps, _) = cols[i * COL_STRIDE..].as_chunks::<{ 4 * COL_STRIDE }>();
    for ((o, a), c) in groups.iter_mut().zip(alphas).zip(taps) {
        let (g0, g1, wx) = gather4(r0, r1, lim, c);
        let round = |v: m128i| shr_imm_i32_m128i::<{ WEIGHT_BITS as i32 }>(add_i32_m128i(v, half));
        let h0 = round(mul_i16_horizontal_add_m128i(g0, wx));
        let h1 = round(mul_i16_horizontal_add_m128i(g1, wx));
        let v = round(mul_i16_horizontal_add_m128i(
            bitor_m128i(h0, shl_imm_u32_m128i::<16>(h1)),
            wyv,
        ));
        let v = pack_i32_to_i16_m128i(v, v);
        let v = min_i16_m128i(max_i16_m128i(v, zero), hiv);
        let av = m128i::from(*a);
        let keep_mask = match keep {
            Keep::Sprite => cmp_gt_mask_i32_m128i(av, zero),
            Keep::Shadow => bitand_m128i(
                cmp_gt_mask_i32_m128i(av, set_splat_i32_m128i(-1)),
                cmp_lt_mask_i32_m128i(av, set_splat_i32_m128i(ALPHA_ONE as i32)),
            ),
        };
        let k = pack_i32_to_i16_m128i(keep_mask, keep_mask);
        let r: [i16; 8] = bitor_m128i(bitand_m128i(k, v), bitandnot_m128i(k, otherv)).into();
        *o = [r[0], r[1], r[2], r[3]];
        i += 4;
    }
    part_values_scalar::<2>(
        rows,
        &cols[i * COL_STRIDE..],
        wy,
        &alpha[i..m],
        &mut out[i..m],
        keep,
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::resample::Resample;
    use crate::testpack::Lcg;

    /// Four pixels at a time = pixel by pixel, for random cached rows (the
    /// extremes included), random bilinear taps folded as the renderer
    /// folds them, every alpha class and every span length.
    #[test]
    fn simd_and_scalar_agree_on_every_input() {
        const W: usize = 40;
        const P: usize = 23;
        let mut rng = Lcg(0xb11);
        for round in 0..400 {
            let keep = if round % 2 == 0 {
                Keep::Sprite
            } else {
                Keep::Shadow
            };
            let hi = if round % 2 == 0 {
                SAMPLE_MAX
            } else {
                SHADOW_MAX
            };
            let mut r0 = [0i32; W];
            let mut r1 = [0i32; W];
            for v in r0.iter_mut().chain(r1.iter_mut()) {
                *v = match rng.next() % 4 {
                    0 => 0,
                    1 => hi,
                    _ => (rng.next() % (hi as u32 + 1)) as i32,
                };
            }
            let mut cols = [0i32; P * COL_STRIDE];
            let mut alpha = [0i32; P];
            // Non-decreasing source positions, as a window maps them.
            let mut s = (rng.next() % (8 << 16)) as i64 - (1 << 16);
            let step = (rng.next() % (3 << 16)) as i64;
            for (col, a) in cols.chunks_exact_mut(COL_STRIDE).zip(alpha.iter_mut()) {
                let (fe, w) = Resample::Bilinear.taps(s).folded::<2>(W);
                col[0] = fe as i32;
                col[1..3].copy_from_slice(&w);
                col[3] = pair(w[0], w[1]);
                s += step;
                *a = match rng.next() % 6 {
                    0 => -1,
                    1 => 0,
                    2 => ALPHA_ONE as i32,
                    _ => (rng.next() % 258) as i32 - 1,
                };
            }
            let (_, wy) = Resample::Bilinear
                .taps((rng.next() % (20 << 16)) as i64)
                .folded::<2>(W);
            let rows = [&r0[..], &r1[..]];
            let n = round % (P + 1);
            let mut a = [7i16; P];
            let mut b = [7i16; P];
            part_values_scalar::<2>(&rows, &cols, &wy, &alpha[..n], &mut a[..n], keep);
            part_values(&rows, &cols, &wy, &alpha[..n], &mut b[..n], keep);
            assert_eq!(a, b, "round {round}, {n} pixels");
        }
    }
}
