//! Appearance reconstruction: mean plus `K` PCA levels, one row at a time.
//!
//! Element `e` of the appearance vector is rebuilt as
//!
//! ```text
//! value_e = mean_e + round(Σ_{k < K} w_k · b_ke / 2^S)      S = 15 (i16 basis) or 7 (i8)
//! ```
//!
//! in the element's own unit (Q2.13 polygon and shadow, Q8.7 sprite), with
//! one rounding per element: `(Σ + 2^(S−1)) >> S`, at most ½ LSB from the
//! exact sum. The weights `w_k` (`i16`) are the coefficient track
//! interpolated at the source time; each already carries its component's
//! scale, so the inner loop is an integer multiply-add.
//!
//! Overflow bound: the sum is accumulated in `i32`. A term is at most
//! `2^15 · 2^15 = 2^30` (`i16` basis) or `2^15 · 2^7 = 2^22` (`i8`), so with
//! up to `K = 512` components ([`MAX_COMPONENTS`]) the format alone would
//! allow `K · 2^30` or `2^31`. [`crate::pack::ScenePack::parse`] computes
//! each vehicle's [`accumulator_bound`] — `max_e Σ_k W_k·|b_ke| + 2^(S−1)`,
//! `W_k` the largest `|w_k|` on its track (interpolated weights lie between
//! two stored ones) — and where it is at most `i32::MAX` no partial sum can
//! overflow the `i32` paths. A vehicle over it (a full-rank model of a long
//! track can be: the bound adds every component's worst case at once) is
//! summed in `i64` by [`reconstruct`], same formula, same integers: at most
//! `512 · 2^30 + 2^14 < 2^40`. The mean is added after the
//! shift (`|value| < 2^15 + 2^16`).
//!
//! Two paths give the same integers: [`reconstruct_scalar`], portable, and
//! on x86/x86-64 with SSE2 an explicit SIMD path (`safe_arch`, safe code):
//! two components at a time, their basis rows interleaved so that one
//! `pmaddwd` does two multiply-adds per element. Integer sums are exact and
//! the scalar path wraps like the vector one, so the two agree on every
//! input (a property test checks it).

use crate::fixed::{Time, FRAME};
use crate::pack::{basis_index, Part, VehicleView, MAX_COMPONENTS};
/// Per-instance weights `w_0..w_{K-1}` for one frame.
#[derive(Clone, Copy, Debug)]
pub struct Weights {
    w: [i16; MAX_COMPONENTS],
    k: usize,
}

impl Weights {
    /// Weights of `model` at source time `t` (Q47.16, on the model's own
    /// track), linearly interpolated between stored frames, held at the ends,
    /// truncated to `levels` components (at most what the pack stores).
    pub fn at(model: &VehicleView<'_>, t: Time, levels: usize) -> Weights {
        let k = levels.min(model.components());
        let (first, len) = model.track_range();
        let last = (len as i64 - 1) * FRAME;
        let rel = t.saturating_sub(first * FRAME).clamp(0, last);
        let i = (rel >> 16) as usize;
        let frac = (rel & 0xFFFF) as i32; // Q0.16
        let mut w = [0i16; MAX_COMPONENTS];
        for (c, wc) in w.iter_mut().enumerate().take(k) {
            let a = model.weight(i, c) as i32;
            let v = if frac == 0 || i + 1 >= len {
                a
            } else {
                let b = model.weight(i + 1, c) as i32;
                // |b - a| < 2^16, frac < 2^16: the product fits i32 after
                // widening to i64 for the rounding add.
                a + (((b - a) as i64 * frac as i64 + (1 << 15)) >> 16) as i32
            };
            *wc = v as i16; // a convex combination of two i16 stays in range
        }
        Weights { w, k }
    }

    /// Weights given directly (tests and tools); `k ≤ MAX_COMPONENTS`.
    pub fn from_slice(w: &[i16]) -> Weights {
        let k = w.len().min(MAX_COMPONENTS);
        let mut a = [0i16; MAX_COMPONENTS];
        a[..k].copy_from_slice(&w[..k]);
        Weights { w: a, k }
    }

    /// The active weights.
    pub fn as_slice(&self) -> &[i16] {
        &self.w[..self.k]
    }

    /// The first `levels` of these weights (all when fewer). Each weight
    /// is interpolated on its own, so `Weights::at(m, t, K).truncated(k)`
    /// equals `Weights::at(m, t, k)`.
    pub fn truncated(&self, levels: usize) -> Weights {
        let k = levels.min(self.k);
        let mut w = [0i16; MAX_COMPONENTS];
        w[..k].copy_from_slice(&self.w[..k]);
        Weights { w, k }
    }
}

/// Rebuild `out.len()` elements of `part` starting at row `row`, column 0,
/// into `out` (element units, unclamped).
pub fn reconstruct_row(
    model: &VehicleView<'_>,
    part: Part,
    row: usize,
    w: &Weights,
    out: &mut [i32],
) {
    let n = out.len().min(part.width);
    let start = part.start + row * part.width;
    reconstruct(model, start, w, &mut out[..n]);
}

/// Rebuild elements `start..start + out.len()` of `model`'s appearance
/// vector into `out` (see the module docs): the SIMD path where the target
/// has SSE2, else [`reconstruct_scalar`]; the same integers either way.
#[inline]
pub fn reconstruct(model: &VehicleView<'_>, start: usize, w: &Weights, out: &mut [i32]) {
    dispatch(&Raw::of(model), start, &Prepared::new(w), out, None);
}

/// [`reconstruct`] with every value clamped to `lo..=hi` (the range the
/// renderer's caches keep): the same integers as reconstructing, then
/// clamping. The SIMD path clamps in registers (saturating to `i16`, then
/// `lo`/`hi`, exact because `lo..=hi` lies inside `i16`).
#[inline]
pub fn reconstruct_clamped(
    model: &VehicleView<'_>,
    start: usize,
    w: &Weights,
    range: (i16, i16),
    out: &mut [i32],
) {
    reconstruct_prepared(model, start, &Prepared::new(w), Some(range), out);
}

/// Weights laid out once for the reconstruction's inner loop: on SSE2
/// targets each pair of components' weights `(w_2p, w_2p+1)` splat into
/// the `pmaddwd` operand. A renderer reconstructs many short stretches of
/// one instance with the same weights; building the pairs once per
/// instance rather than per stretch saves about 190 instructions a
/// stretch at K = 20.
#[derive(Clone, Copy)]
pub struct Prepared<'w> {
    weights: &'w Weights,
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    pairs: simd::Prepared,
}

impl<'w> Prepared<'w> {
    /// The pairs of `weights`.
    #[inline]
    pub fn new(weights: &'w Weights) -> Prepared<'w> {
        Prepared {
            weights,
            #[cfg(all(
                any(target_arch = "x86", target_arch = "x86_64"),
                target_feature = "sse2"
            ))]
            pairs: simd::Prepared::new(weights.as_slice()),
        }
    }

    /// The weights these were built from.
    #[inline]
    pub fn weights(&self) -> &'w Weights {
        self.weights
    }
}

/// [`reconstruct`] (clamped to `clamp` when given) with weights prepared
/// by [`Prepared::new`]: the same integers as [`reconstruct_clamped`].
#[inline]
pub fn reconstruct_prepared(
    model: &VehicleView<'_>,
    start: usize,
    w: &Prepared<'_>,
    clamp: Option<(i16, i16)>,
    out: &mut [i32],
) {
    dispatch(&Raw::of(model), start, w, out, clamp);
}

/// [`reconstruct`] on raw arrays, clamped to `clamp` when given. The SIMD
/// path takes at most 64 components (32 pairs); more go the scalar way.
#[inline]
fn dispatch(
    raw: &Raw<'_>,
    start: usize,
    w: &Prepared<'_>,
    out: &mut [i32],
    clamp: Option<(i16, i16)>,
) {
    let ws = w.weights.as_slice();
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    {
        if !raw.wide && ws.len() <= simd::MAX_K {
            simd::reconstruct_i16(raw, start, ws, &w.pairs, out, clamp);
            return;
        }
    }
    if raw.wide {
        scalar_wide(raw, start, ws, out);
    } else {
        scalar(raw, start, ws, out);
    }
    clamp_all(out, clamp);
}

/// Clamp every value of `out` to `clamp` when given.
#[inline]
fn clamp_all(out: &mut [i32], clamp: Option<(i16, i16)>) {
    if let Some((lo, hi)) = clamp {
        for v in out.iter_mut() {
            *v = (*v).clamp(lo as i32, hi as i32);
        }
    }
}

/// The portable reconstruction: one element at a time, the sum in wrapping
/// `i32` (exact within [`accumulator_bound`]), rounded once.
pub fn reconstruct_scalar(model: &VehicleView<'_>, start: usize, w: &Weights, out: &mut [i32]) {
    let raw = Raw::of(model);
    scalar(&raw, start, w.as_slice(), out);
}

/// A model's arrays as the reconstruction reads them.
#[derive(Clone, Copy)]
struct Raw<'a> {
    /// `V` mean values, `i16` little-endian.
    mean: &'a [u8],
    /// `K × V` basis values, `i16` LE or `i8`, in the order of
    /// [`crate::pack::basis_index`].
    basis: &'a [u8],
    i8_basis: bool,
    /// The basis is in component pairs (pack version 5).
    paired: bool,
    /// `K` stored: where the pairs end.
    components: usize,
    /// Sum in `i64` ([`VehicleView::wide_sum`]).
    wide: bool,
    /// `V`.
    elements: usize,
}

impl<'a> Raw<'a> {
    fn of(model: &VehicleView<'a>) -> Raw<'a> {
        Raw {
            mean: model.mean_bytes(0, model.elements()),
            basis: model.basis_all(),
            i8_basis: model.basis_is_i8(),
            paired: model.basis_is_paired(),
            components: model.components(),
            wide: model.wide_sum(),
            elements: model.elements(),
        }
    }
}

/// [`reconstruct_scalar`] on raw arrays.
fn scalar(raw: &Raw<'_>, start: usize, ws: &[i16], out: &mut [i32]) {
    let n = out.len();
    let mean = &raw.mean[2 * start..2 * (start + n)];
    let (v, basis, i8_basis) = (raw.elements, raw.basis, raw.i8_basis);
    let shift = if i8_basis { 7 } else { 15 };
    let half = 1i32 << (shift - 1);
    // Components below this are read two at a time (sums wrap, so the
    // order of the terms does not change them).
    let paired = if raw.paired { raw.components & !1 } else { 0 };
    for (c, (o, m)) in out
        .chunks_mut(CHUNK)
        .zip(mean.chunks(2 * CHUNK))
        .enumerate()
    {
        let at = start + c * CHUNK;
        let k = o.len();
        let mut acc = [half; CHUNK];
        let acc = &mut acc[..k];
        let mut j = 0;
        while let Some(&w0) = ws.get(j) {
            let w0 = w0 as i32;
            if j < paired {
                // Components j and j + 1 side by side from value
                // j·V + 2·at; an odd last weight's partner is 0.
                let w1 = ws.get(j + 1).map_or(0, |&w| w as i32);
                let row = j * v + 2 * at;
                if i8_basis {
                    for (a, b) in acc.iter_mut().zip(basis[row..row + 2 * k].chunks_exact(2)) {
                        let t = w0.wrapping_mul(b[0] as i8 as i32);
                        *a = a.wrapping_add(t.wrapping_add(w1.wrapping_mul(b[1] as i8 as i32)));
                    }
                } else {
                    let b = &basis[2 * row..2 * (row + 2 * k)];
                    for (a, b) in acc.iter_mut().zip(b.chunks_exact(4)) {
                        let t = w0.wrapping_mul(i16::from_le_bytes([b[0], b[1]]) as i32);
                        let u = w1.wrapping_mul(i16::from_le_bytes([b[2], b[3]]) as i32);
                        *a = a.wrapping_add(t.wrapping_add(u));
                    }
                }
                j += 2;
                continue;
            }
            let row = j * v + at;
            if i8_basis {
                for (a, &b) in acc.iter_mut().zip(&basis[row..row + k]) {
                    *a = a.wrapping_add(w0.wrapping_mul(b as i8 as i32));
                }
            } else {
                let b = &basis[2 * row..2 * (row + k)];
                for (a, b) in acc.iter_mut().zip(b.chunks_exact(2)) {
                    let b = i16::from_le_bytes([b[0], b[1]]) as i32;
                    *a = a.wrapping_add(w0.wrapping_mul(b));
                }
            }
            j += 1;
        }
        for ((o, a), m) in o.iter_mut().zip(acc.iter()).zip(m.chunks_exact(2)) {
            *o = i16::from_le_bytes([m[0], m[1]]) as i32 + (a >> shift);
        }
    }
}

/// [`scalar`] with `i64` sums, for a vehicle whose bound passes `i32`
/// (at most `2^40`, see the module docs): the same value wherever the `i32`
/// sum would not overflow.
fn scalar_wide(raw: &Raw<'_>, start: usize, ws: &[i16], out: &mut [i32]) {
    let (v, basis, i8_basis) = (raw.elements, raw.basis, raw.i8_basis);
    let shift = if i8_basis { 7 } else { 15 };
    let half = 1i64 << (shift - 1);
    for (i, o) in out.iter_mut().enumerate() {
        let e = start + i;
        let mut acc = half;
        for (j, &wk) in ws.iter().enumerate() {
            let i = basis_index(raw.paired, raw.components, v, j, e);
            let b = if i8_basis {
                basis[i] as i8 as i64
            } else {
                i16::from_le_bytes([basis[2 * i], basis[2 * i + 1]]) as i64
            };
            acc += wk as i64 * b;
        }
        let m = i16::from_le_bytes([raw.mean[2 * e], raw.mean[2 * e + 1]]) as i64;
        // |m| < 2^15 and |acc >> S| < 2^40 / 2^7: saturate into i32.
        *o = (m + (acc >> shift)).clamp(i32::MIN as i64, i32::MAX as i64) as i32;
    }
}

/// Elements per chunk of [`reconstruct_scalar`]: the chunk's accumulators
/// stay in registers across all `K` components.
const CHUNK: usize = 16;

/// `max_e Σ_k W_k·|b_ke| + 2^(S−1)` for a basis of `components` rows of
/// `elements` values (`i16` little-endian pairs, or `i8` bytes; in pairs
/// when `paired`, see [`crate::pack::basis_index`]), `W_k` =
/// `wmax[k]`: the largest magnitude the reconstruction sum of one element
/// can reach with weights `|w_k| ≤ W_k`, and of every partial sum on the
/// way. Reconstruction is exact when it is at most `i32::MAX`. `u64`:
/// `512 · 2^15 · 2^15 + 2^14 < 2^40`.
pub fn accumulator_bound(
    basis: &[u8],
    i8_basis: bool,
    paired: bool,
    components: usize,
    elements: usize,
    wmax: &[u32],
) -> u64 {
    let es = if i8_basis { 1 } else { 2 };
    let mut worst = 0u64;
    // In chunks of elements, so the running sums stay in a small buffer.
    let mut sums = [0u64; 256];
    let mut e0 = 0;
    while e0 < elements {
        let n = (elements - e0).min(sums.len());
        let sums = &mut sums[..n];
        sums.fill(0);
        for (k, &wk) in wmax.iter().enumerate().take(components) {
            // Component k's values from `e0` in steps of `step` values
            // (2 within a pair, else 1); missing bytes count as 0.
            let first = basis_index(paired, components, elements, k, e0);
            let step = basis_index(paired, components, elements, k, e0 + 1) - first;
            let row = basis.get(es * first..).unwrap_or(&[]);
            let wk = wk as u64;
            if i8_basis {
                for (s, &b) in sums.iter_mut().zip(row.iter().step_by(step)) {
                    *s += wk * (b as i8).unsigned_abs() as u64;
                }
            } else {
                let (vals, _) = row.as_chunks::<2>();
                for (s, &b) in sums.iter_mut().zip(vals.iter().step_by(step)) {
                    *s += wk * i16::from_le_bytes(b).unsigned_abs() as u64;
                }
            }
        }
        worst = sums.iter().fold(worst, |w, &s| w.max(s));
        e0 += n;
    }
    let half = if i8_basis { 1u64 << 6 } else { 1u64 << 14 };
    worst + half
}

/// The explicit SIMD path (SSE2 through `safe_arch`, no `unsafe`; AVX2
/// blocks of 16 elements where the build targets it, the same integers).
#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
mod simd {
    use super::{clamp_all, scalar, Raw};
    use safe_arch::{
        add_i32_m128i, m128i, max_i16_m128i, min_i16_m128i, mul_i16_horizontal_add_m128i,
        pack_i32_to_i16_m128i, set_i64_m128i_s, set_splat_i16_m128i, set_splat_i32_m128i,
        shr_imm_i16_m128i, shr_imm_i32_m128i, unpack_high_i16_m128i, unpack_low_i16_m128i,
        unpack_low_i8_m128i,
    };

    /// Elements per SSE2 block: two registers of four `i32` sums.
    const BLOCK: usize = 8;

    /// Most components the SIMD path takes (32 pairs).
    pub(super) const MAX_K: usize = 64;

    /// A register width the reconstruction runs at: `BYTES` bytes of one
    /// basis row (`BYTES / 2` elements) a block, its sums in two registers
    /// of `i32`. Every width computes the same wrapping `i32` sums, pair by
    /// pair in the same order, so their bytes are the same.
    pub(super) trait Lanes: Copy {
        /// Bytes of a register.
        const BYTES: usize;
        /// `x` in every `i32` lane.
        fn splat_i32(x: i32) -> Self;
        /// `BYTES` bytes from `b[at..]` (the caller's arrays hold them).
        fn load(b: &[u8], at: usize) -> Self;
        /// `BYTES / 2` `i8` values from `b[at..]`, each sign-extended to
        /// an `i16` lane: the register [`Lanes::load`] gives for the same
        /// values stored as `i16`.
        fn load_i8(b: &[u8], at: usize) -> Self;
        /// `acc + w_0·b0 + w_1·b1` of one block, rows `b0`, `b1`
        /// interleaved against the pair `wv` (`pmaddwd`), in the lane order
        /// [`Lanes::store`] undoes.
        fn madd(acc: [Self; 2], b0: Self, b1: Self, wv: Self) -> [Self; 2];
        /// `acc + w_0·b0 + w_1·b1` of one block whose rows are stored in
        /// pairs (pack version 5): `lo` and `hi` hold the block's first and
        /// second halves already interleaved, so the sums come out in
        /// element order (`NATURAL` in [`Lanes::store`]).
        fn madd_pairs(acc: [Self; 2], lo: Self, hi: Self, wv: Self) -> [Self; 2];
        /// The 64-bit quarters of each 128-bit lane reordered so that the
        /// per-lane unpacks of the result take elements in order: the
        /// low unpack elements `0..BYTES/4`, the high one the rest.
        /// Identity at 128 bits.
        fn spread(self) -> Self;
        /// `mean + (acc >> S)` of one block (`S` = 15 for an `i16` basis,
        /// 7 for `i8`), clamped to `clamp` when given
        /// (saturated to `i16`, then `lo`/`hi`: the same as clamping the
        /// `i32` because `lo..=hi` lies inside `i16`), into `dst`
        /// (`BYTES / 2` values, element order). `NATURAL`: the sums are in
        /// element order ([`Lanes::madd_pairs`]), else in [`Lanes::madd`]'s
        /// per-lane order.
        fn store<const S: i32, const NATURAL: bool>(
            acc: [Self; 2],
            mean: Self,
            dst: &mut [i32],
            clamp: Option<(i16, i16)>,
        );
    }

    impl Lanes for m128i {
        const BYTES: usize = 16;

        #[inline(always)]
        fn splat_i32(x: i32) -> Self {
            set_splat_i32_m128i(x)
        }

        #[inline(always)]
        fn load(b: &[u8], at: usize) -> Self {
            let mut r = [0u8; 16];
            r.copy_from_slice(&b[at..at + 16]);
            m128i::from(r)
        }

        #[inline(always)]
        fn load_i8(b: &[u8], at: usize) -> Self {
            let mut r = [0u8; 8];
            r.copy_from_slice(&b[at..at + 8]);
            // Each byte twice in an i16 lane, then shifted down: sign-extended.
            let x = set_i64_m128i_s(i64::from_le_bytes(r));
            shr_imm_i16_m128i::<8>(unpack_low_i8_m128i(x, x))
        }

        #[inline(always)]
        fn madd(acc: [Self; 2], b0: Self, b1: Self, wv: Self) -> [Self; 2] {
            let lo = mul_i16_horizontal_add_m128i(unpack_low_i16_m128i(b0, b1), wv);
            let hi = mul_i16_horizontal_add_m128i(unpack_high_i16_m128i(b0, b1), wv);
            [add_i32_m128i(acc[0], lo), add_i32_m128i(acc[1], hi)]
        }

        #[inline(always)]
        fn madd_pairs(acc: [Self; 2], lo: Self, hi: Self, wv: Self) -> [Self; 2] {
            [
                add_i32_m128i(acc[0], mul_i16_horizontal_add_m128i(lo, wv)),
                add_i32_m128i(acc[1], mul_i16_horizontal_add_m128i(hi, wv)),
            ]
        }

        #[inline(always)]
        fn spread(self) -> Self {
            self
        }

        #[inline(always)]
        fn store<const S: i32, const NATURAL: bool>(
            acc: [Self; 2],
            mv: Self,
            dst: &mut [i32],
            clamp: Option<(i16, i16)>,
        ) {
            // One 128-bit lane: both orders are element order.
            // Sign-extend the mean's i16 lanes to i32: (m << 16) >> 16.
            let mlo = shr_imm_i32_m128i::<16>(unpack_low_i16_m128i(mv, mv));
            let mhi = shr_imm_i32_m128i::<16>(unpack_high_i16_m128i(mv, mv));
            let mut lo = add_i32_m128i(mlo, shr_imm_i32_m128i::<S>(acc[0]));
            let mut hi = add_i32_m128i(mhi, shr_imm_i32_m128i::<S>(acc[1]));
            if let Some((cl, ch)) = clamp {
                let p = pack_i32_to_i16_m128i(lo, hi);
                let p = min_i16_m128i(
                    max_i16_m128i(p, set_splat_i16_m128i(cl)),
                    set_splat_i16_m128i(ch),
                );
                lo = shr_imm_i32_m128i::<16>(unpack_low_i16_m128i(p, p));
                hi = shr_imm_i32_m128i::<16>(unpack_high_i16_m128i(p, p));
            }
            let lo: [i32; 4] = lo.into();
            let hi: [i32; 4] = hi.into();
            unlane::<4, true>(&lo, &hi, dst);
        }
    }

    /// AVX2: 16 elements a block. `vpunpck*wd`, `vpmaddwd` and `vpackssdw`
    /// work within each 128-bit half, so the sums of a block sit as
    /// elements 0–3, 8–11 (low register) and 4–7, 12–15 (high register);
    /// the store puts them back in order.
    #[cfg(target_feature = "avx2")]
    mod wide {
        use safe_arch::{
            add_i32_m256i, convert_to_i16_m256i_from_i8_m128i, m256i, max_i16_m256i, min_i16_m256i,
            mul_i16_horizontal_add_m256i, pack_i32_to_i16_m256i, set_splat_i16_m256i,
            set_splat_i32_m256i, shr_imm_i32_m256i, shuffle_ai_i64_all_m256i,
            unpack_high_i16_m256i, unpack_low_i16_m256i,
        };

        impl super::Lanes for m256i {
            const BYTES: usize = 32;

            #[inline(always)]
            fn splat_i32(x: i32) -> Self {
                set_splat_i32_m256i(x)
            }

            #[inline(always)]
            fn load(b: &[u8], at: usize) -> Self {
                let mut r = [0u8; 32];
                r.copy_from_slice(&b[at..at + 32]);
                m256i::from(r)
            }

            #[inline(always)]
            fn load_i8(b: &[u8], at: usize) -> Self {
                let mut r = [0u8; 16];
                r.copy_from_slice(&b[at..at + 16]);
                convert_to_i16_m256i_from_i8_m128i(safe_arch::m128i::from(r))
            }

            #[inline(always)]
            fn madd(acc: [Self; 2], b0: Self, b1: Self, wv: Self) -> [Self; 2] {
                let lo = mul_i16_horizontal_add_m256i(unpack_low_i16_m256i(b0, b1), wv);
                let hi = mul_i16_horizontal_add_m256i(unpack_high_i16_m256i(b0, b1), wv);
                [add_i32_m256i(acc[0], lo), add_i32_m256i(acc[1], hi)]
            }

            #[inline(always)]
            fn madd_pairs(acc: [Self; 2], lo: Self, hi: Self, wv: Self) -> [Self; 2] {
                [
                    add_i32_m256i(acc[0], mul_i16_horizontal_add_m256i(lo, wv)),
                    add_i32_m256i(acc[1], mul_i16_horizontal_add_m256i(hi, wv)),
                ]
            }

            #[inline(always)]
            fn spread(self) -> Self {
                // Quarters 0, 2, 1, 3: lane 0 holds elements 0–3 and 8–11.
                shuffle_ai_i64_all_m256i::<0b11_01_10_00>(self)
            }

            #[inline(always)]
            fn store<const S: i32, const NATURAL: bool>(
                acc: [Self; 2],
                mv: Self,
                dst: &mut [i32],
                clamp: Option<(i16, i16)>,
            ) {
                let mv = if NATURAL { mv.spread() } else { mv };
                let mlo = shr_imm_i32_m256i::<16>(unpack_low_i16_m256i(mv, mv));
                let mhi = shr_imm_i32_m256i::<16>(unpack_high_i16_m256i(mv, mv));
                let mut lo = add_i32_m256i(mlo, shr_imm_i32_m256i::<S>(acc[0]));
                let mut hi = add_i32_m256i(mhi, shr_imm_i32_m256i::<S>(acc[1]));
                if let Some((cl, ch)) = clamp {
                    let p = pack_i32_to_i16_m256i(lo, hi);
                    let p = min_i16_m256i(
                        max_i16_m256i(p, set_splat_i16_m256i(cl)),
                        set_splat_i16_m256i(ch),
                    );
                    lo = shr_imm_i32_m256i::<16>(unpack_low_i16_m256i(p, p));
                    hi = shr_imm_i32_m256i::<16>(unpack_high_i16_m256i(p, p));
                }
                let lo: [i32; 8] = lo.into();
                let hi: [i32; 8] = hi.into();
                super::unlane::<8, NATURAL>(&lo, &hi, dst);
            }
        }
    }

    /// AVX-512 (F and BW): 32 elements a block, the same per-128-bit-lane
    /// order as AVX2 over four lanes: the low register holds elements
    /// `8j..8j + 4` and the high one `8j + 4..8j + 8` of lane `j`.
    #[cfg(all(target_feature = "avx512f", target_feature = "avx512bw"))]
    mod widest {
        use safe_arch::{
            add_i32_m512i, convert_to_i16_m512i_from_i8_m256i, m512i, max_i16_m512i, min_i16_m512i,
            mul_i16_horizontal_add_m512i, pack_i32_to_i16_m512i, permute_i64_m512i,
            set_splat_i16_m512i, set_splat_i32_m512i, shr_all_i32_m512i, unpack_high_i16_m512i,
            unpack_low_i16_m512i,
        };

        impl super::Lanes for m512i {
            const BYTES: usize = 64;

            #[inline(always)]
            fn splat_i32(x: i32) -> Self {
                set_splat_i32_m512i(x)
            }

            #[inline(always)]
            fn load(b: &[u8], at: usize) -> Self {
                let mut r = [0u8; 64];
                r.copy_from_slice(&b[at..at + 64]);
                m512i::from(r)
            }

            #[inline(always)]
            fn load_i8(b: &[u8], at: usize) -> Self {
                let mut r = [0u8; 32];
                r.copy_from_slice(&b[at..at + 32]);
                convert_to_i16_m512i_from_i8_m256i(safe_arch::m256i::from(r))
            }

            #[inline(always)]
            fn madd(acc: [Self; 2], b0: Self, b1: Self, wv: Self) -> [Self; 2] {
                let lo = mul_i16_horizontal_add_m512i(unpack_low_i16_m512i(b0, b1), wv);
                let hi = mul_i16_horizontal_add_m512i(unpack_high_i16_m512i(b0, b1), wv);
                [add_i32_m512i(acc[0], lo), add_i32_m512i(acc[1], hi)]
            }

            #[inline(always)]
            fn madd_pairs(acc: [Self; 2], lo: Self, hi: Self, wv: Self) -> [Self; 2] {
                [
                    add_i32_m512i(acc[0], mul_i16_horizontal_add_m512i(lo, wv)),
                    add_i32_m512i(acc[1], mul_i16_horizontal_add_m512i(hi, wv)),
                ]
            }

            #[inline(always)]
            fn spread(self) -> Self {
                // Quarters 0, 4, 1, 5, 2, 6, 3, 7: lane j holds elements
                // 4j..4j + 4 and 16 + 4j..16 + 4j + 4.
                permute_i64_m512i(m512i::from([0i64, 4, 1, 5, 2, 6, 3, 7]), self)
            }

            #[inline(always)]
            fn store<const S: i32, const NATURAL: bool>(
                acc: [Self; 2],
                mv: Self,
                dst: &mut [i32],
                clamp: Option<(i16, i16)>,
            ) {
                let mv = if NATURAL { mv.spread() } else { mv };
                let sext = |v: m512i| shr_all_i32_m512i(v, 16);
                let mlo = sext(unpack_low_i16_m512i(mv, mv));
                let mhi = sext(unpack_high_i16_m512i(mv, mv));
                let mut lo = add_i32_m512i(mlo, shr_all_i32_m512i(acc[0], S as u32));
                let mut hi = add_i32_m512i(mhi, shr_all_i32_m512i(acc[1], S as u32));
                if let Some((cl, ch)) = clamp {
                    let p = pack_i32_to_i16_m512i(lo, hi);
                    let p = min_i16_m512i(
                        max_i16_m512i(p, set_splat_i16_m512i(cl)),
                        set_splat_i16_m512i(ch),
                    );
                    lo = sext(unpack_low_i16_m512i(p, p));
                    hi = sext(unpack_high_i16_m512i(p, p));
                }
                let lo: [i32; 16] = lo.into();
                let hi: [i32; 16] = hi.into();
                super::unlane::<16, NATURAL>(&lo, &hi, dst);
            }
        }
    }

    /// A block's sums into `dst` in element order (`2N` values; nothing
    /// when shorter). `NATURAL`: `lo` holds the first `N`, `hi` the rest.
    /// Else every width's unpack and `pmaddwd` work within 128-bit lanes,
    /// so lane `j` of the low register holds elements `8j..8j + 4` and of
    /// the high one `8j + 4..8j + 8`.
    #[inline(always)]
    fn unlane<const N: usize, const NATURAL: bool>(lo: &[i32; N], hi: &[i32; N], dst: &mut [i32]) {
        if let Some(d) = dst.get_mut(..2 * N) {
            if NATURAL {
                d[..N].copy_from_slice(lo);
                d[N..].copy_from_slice(hi);
                return;
            }
            for j in 0..N / 4 {
                d[8 * j..8 * j + 4].copy_from_slice(&lo[4 * j..4 * j + 4]);
                d[8 * j + 4..8 * j + 8].copy_from_slice(&hi[4 * j..4 * j + 4]);
            }
        }
    }

    /// The weight pairs `(w_2p, w_2p+1)` of up to [`MAX_K`] components,
    /// each splat into the `pmaddwd` operand (an odd last component's
    /// partner weight is 0).
    #[derive(Clone, Copy)]
    pub(super) struct Pairs<L> {
        v: [L; MAX_K / 2],
    }

    impl<L: Lanes> Pairs<L> {
        /// The pairs of `ws` (components past [`MAX_K`] are not laid out:
        /// the SIMD path is not taken for them).
        #[inline]
        pub(super) fn new(ws: &[i16]) -> Pairs<L> {
            let mut v = [L::splat_i32(0); MAX_K / 2];
            for (wv, w) in v.iter_mut().zip(ws.chunks(2)) {
                let lo = w[0] as u16 as u32;
                let hi = w.get(1).map_or(0, |&x| x as u16 as u32);
                *wv = L::splat_i32((lo | (hi << 16)) as i32);
            }
            Pairs { v }
        }
    }

    /// The pairs of both widths the build has.
    #[derive(Clone, Copy)]
    pub(super) struct Prepared {
        narrow: Pairs<m128i>,
        #[cfg(target_feature = "avx2")]
        wide: Pairs<safe_arch::m256i>,
        #[cfg(all(target_feature = "avx512f", target_feature = "avx512bw"))]
        widest: Pairs<safe_arch::m512i>,
    }

    impl Prepared {
        /// The pairs of `ws`.
        #[inline]
        pub(super) fn new(ws: &[i16]) -> Prepared {
            Prepared {
                narrow: Pairs::new(ws),
                #[cfg(target_feature = "avx2")]
                wide: Pairs::new(ws),
                #[cfg(all(target_feature = "avx512f", target_feature = "avx512bw"))]
                widest: Pairs::new(ws),
            }
        }
    }

    /// One pair's terms of `M` blocks: rows `r0`, `r1` (`B` bytes of two
    /// components' basis rows: `L::BYTES·M` of `i16`, or half as many `i8`
    /// when `I8`).
    #[inline(always)]
    fn madd<L: Lanes, const M: usize, const B: usize, const I8: bool>(
        acc: &mut [[L; 2]; M],
        r0: &[u8; B],
        r1: &[u8; B],
        wv: L,
    ) {
        for (m, acc) in acc.iter_mut().enumerate() {
            let (b0, b1) = if I8 {
                let at = L::BYTES / 2 * m;
                (L::load_i8(r0, at), L::load_i8(r1, at))
            } else {
                let at = L::BYTES * m;
                (L::load(r0, at), L::load(r1, at))
            };
            *acc = L::madd(*acc, b0, b1, wv);
        }
    }

    /// The sums `Σ_k w_k·b_k + 2^(S−1)` of `M` blocks (`B` bytes of each
    /// basis row, see [`madd`]; `S` = 15 for `i16`, 7 for `i8`) from byte
    /// `at` of component 0's row; `row` =
    /// bytes from one component's row to the next, `k` components, `pairs`
    /// their weight pairs. Components two at a time.
    ///
    /// Full pairs are read in steps of exactly `2·row` bytes from `at`
    /// (`chunks_exact`: no bounds check a pair past the step's); a last
    /// pair whose step would pass the basis's end, an odd last component
    /// (partner zeros) and spans that leave the basis (never, for a parsed
    /// pack's elements) are read pair by pair with zeros past the end.
    #[inline(always)]
    fn tile<L: Lanes, const M: usize, const B: usize, const I8: bool>(
        basis: &[u8],
        row: usize,
        at: usize,
        pairs: &[L],
        k: usize,
    ) -> [[L; 2]; M] {
        let half = L::splat_i32(if I8 { 1 << 6 } else { 1 << 14 });
        let mut acc = [[half; 2]; M];
        let z = [0u8; B];
        let full = k / 2;
        let np = k.div_ceil(2).min(pairs.len());
        // Pairs done by the fast path: the basis from `at` in steps of
        // exactly `2·row` bytes (`chunks_exact`, indexed by the zip), a
        // pair's rows at offsets 0 and `row` of its step (`row ≥ B`: both
        // rows' `B` bytes inside). A last pair whose step would pass the
        // basis's end, and an odd last component, are left to the
        // pair-by-pair loop.
        let mut p0 = 0;
        if row >= B {
            if let Some(rest) = basis.get(at..) {
                for (c, &wv) in rest.chunks_exact(2 * row).zip(&pairs[..full.min(np)]) {
                    let (r0, r1) = c.split_at(row);
                    let (Some(r0), Some(r1)) = (r0.first_chunk::<B>(), r1.first_chunk::<B>())
                    else {
                        break;
                    };
                    madd::<L, M, B, I8>(&mut acc, r0, r1, wv);
                    p0 += 1;
                }
            }
        }
        // The last full pair, when its step passed the basis's end (with
        // an even K, every tile but one at element 0): its `row + B` bytes
        // as one slice.
        if p0 + 1 == full.min(np) && row >= B {
            let c = basis
                .get(at + 2 * p0 * row..)
                .and_then(|s| s.get(..row + B))
                .map(|c| c.split_at(row));
            if let (Some((r0, r1)), Some(&wv)) = (c, pairs.get(p0)) {
                if let (Some(r0), Some(r1)) = (r0.first_chunk::<B>(), r1.first_chunk::<B>()) {
                    madd::<L, M, B, I8>(&mut acc, r0, r1, wv);
                    p0 += 1;
                }
            }
        }
        if p0 < np {
            for (p, &wv) in pairs.iter().enumerate().take(np).skip(p0) {
                let o = at + 2 * p * row;
                let r0 = basis.get(o..).and_then(|s| s.first_chunk::<B>());
                // An odd last component's partner has weight 0: zeros.
                let r1 = (2 * p + 1 < k)
                    .then(|| basis.get(o + row..).and_then(|s| s.first_chunk::<B>()))
                    .flatten();
                madd::<L, M, B, I8>(&mut acc, r0.unwrap_or(&z), r1.unwrap_or(&z), wv);
            }
        }
        acc
    }

    /// [`tile`] for a basis stored in pairs (pack version 5,
    /// [`crate::pack::basis_index`]): pair `p`'s `D = 2B` bytes of the
    /// tile at byte `2p·row + 2·at` (`row` = bytes of one component, `at`
    /// = the element's byte in one), read as they stand ([`Lanes::madd_pairs`]);
    /// `stored` components, an odd last one alone at `(stored − 1)·row +
    /// at`, spread to element order and paired with zeros. The sums come
    /// out in element order. A tile past the basis's end adds nothing, as
    /// zeros would (never, for a parsed pack's elements).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the tile's geometry, each a const or a count
    fn tile_paired<L: Lanes, const M: usize, const B: usize, const D: usize, const I8: bool>(
        basis: &[u8],
        row: usize,
        at: usize,
        pairs: &[L],
        k: usize,
        stored: usize,
    ) -> [[L; 2]; M] {
        let half = L::splat_i32(if I8 { 1 << 6 } else { 1 << 14 });
        let mut acc = [[half; 2]; M];
        let np = k.div_ceil(2).min(pairs.len());
        // Bytes of one block in a pair's tile, and the second half's start.
        let (blk, hi) = if I8 {
            (L::BYTES, L::BYTES / 2)
        } else {
            (2 * L::BYTES, L::BYTES)
        };
        let load = |b: &[u8; D], o: usize| if I8 { L::load_i8(b, o) } else { L::load(b, o) };
        let full = (stored / 2).min(np);
        // A tile past the basis's end adds nothing, as zeros would.
        for (p, &wv) in pairs.iter().enumerate().take(full) {
            let o = 2 * p * row + 2 * at;
            if let Some(t) = basis.get(o..).and_then(|s| s.first_chunk::<D>()) {
                for (m, acc) in acc.iter_mut().enumerate() {
                    *acc = L::madd_pairs(*acc, load(t, blk * m), load(t, blk * m + hi), wv);
                }
            }
        }
        // The odd last stored component (k = stored, odd): its weight
        // pair's partner is 0.
        if let (true, Some(&wv)) = (full < np, pairs.get(full)) {
            let zero = L::splat_i32(0);
            let o = 2 * full * row + at;
            if let Some(t) = basis.get(o..).and_then(|s| s.first_chunk::<B>()) {
                for (m, acc) in acc.iter_mut().enumerate() {
                    let b = if I8 {
                        L::load_i8(t, L::BYTES / 2 * m)
                    } else {
                        L::load(t, L::BYTES * m)
                    };
                    *acc = L::madd(*acc, b.spread(), zero, wv);
                }
            }
        }
        acc
    }

    /// Mean (`B` bytes from `mean`) plus the shifted sums, clamped to
    /// `clamp` when given, into `out` (at most `E = B / 2` values; a
    /// shorter `out` takes the first ones). An `out` of at least `E`
    /// values is stored straight into, else through a buffer.
    #[inline(always)]
    fn finish<L: Lanes, const M: usize, const E: usize, const S: i32, const NATURAL: bool>(
        acc: [[L; 2]; M],
        mean: &[u8],
        out: &mut [i32],
        clamp: Option<(i16, i16)>,
    ) {
        let values = |dst: &mut [i32; E]| {
            let n = L::BYTES / 2;
            for (m, a) in acc.iter().enumerate() {
                let mv = L::load(mean, L::BYTES * m);
                if let Some(d) = dst.get_mut(n * m..n * m + n) {
                    L::store::<S, NATURAL>(*a, mv, d, clamp);
                }
            }
        };
        match out.first_chunk_mut::<E>() {
            Some(d) => values(d),
            None => {
                let mut all = [0i32; E];
                values(&mut all);
                let n = out.len().min(E);
                out[..n].copy_from_slice(&all[..n]);
            }
        }
    }

    /// One tile of `M` blocks (`E` elements: `B = L::BYTES·M = 2E` bytes
    /// of an `i16` basis row, `E` of an `i8` one; `D = 2B`, a pair's
    /// bytes of an `i16` tile) at element `e` into `out`.
    #[inline(always)]
    fn one<L: Lanes, const M: usize, const B: usize, const E: usize, const D: usize>(
        raw: &Raw<'_>,
        e: usize,
        pairs: &[L],
        k: usize,
        out: &mut [i32],
        clamp: Option<(i16, i16)>,
    ) {
        let mean = &raw.mean[2 * e..2 * e + B];
        let (v, ks) = (raw.elements, raw.components);
        match (raw.paired, raw.i8_basis) {
            (true, true) => {
                let acc = tile_paired::<L, M, E, B, true>(raw.basis, v, e, pairs, k, ks);
                finish::<L, M, E, 7, true>(acc, mean, out, clamp);
            }
            (true, false) => {
                let acc = tile_paired::<L, M, B, D, false>(raw.basis, 2 * v, 2 * e, pairs, k, ks);
                finish::<L, M, E, 15, true>(acc, mean, out, clamp);
            }
            (false, true) => {
                let acc = tile::<L, M, E, true>(raw.basis, v, e, pairs, k);
                finish::<L, M, E, 7, false>(acc, mean, out, clamp);
            }
            (false, false) => {
                let acc = tile::<L, M, B, false>(raw.basis, 2 * v, 2 * e, pairs, k);
                finish::<L, M, E, 15, false>(acc, mean, out, clamp);
            }
        }
    }

    /// The first elements of `out` (`start` onwards) in AVX2 blocks of 16
    /// while `len` (a multiple of [`BLOCK`]) holds them: tiles of 5 blocks,
    /// then one of the 1–4 left. Returns how many were done (`len` or
    /// `len − 8`).
    #[cfg(target_feature = "avx2")]
    #[inline(always)]
    fn wide_blocks(
        raw: &Raw<'_>,
        start: usize,
        len: usize,
        k: usize,
        pairs: &Prepared,
        out: &mut [i32],
        clamp: Option<(i16, i16)>,
    ) -> usize {
        use safe_arch::m256i;
        let wide = &pairs.wide.v[..k.div_ceil(2)];
        let mut i = 0;
        while i + 80 <= len {
            one::<m256i, 5, 160, 80, 320>(raw, start + i, wide, k, &mut out[i..], clamp);
            i += 80;
        }
        // `i` may pass `out`'s end (a last block computed whole): sliced
        // only where a block is left.
        let e = start + i;
        match (len - i) / 16 {
            4 => one::<m256i, 4, 128, 64, 256>(raw, e, wide, k, &mut out[i..], clamp),
            3 => one::<m256i, 3, 96, 48, 192>(raw, e, wide, k, &mut out[i..], clamp),
            2 => one::<m256i, 2, 64, 32, 128>(raw, e, wide, k, &mut out[i..], clamp),
            1 => one::<m256i, 1, 32, 16, 64>(raw, e, wide, k, &mut out[i..], clamp),
            _ => {}
        }
        i + (len - i) / 16 * 16
    }

    /// [`wide_blocks`] in AVX-512 blocks of 32: tiles of 5 blocks, then
    /// one of the 1–4 left. Returns how many were done.
    #[cfg(all(target_feature = "avx512f", target_feature = "avx512bw"))]
    #[inline(always)]
    fn widest_blocks(
        raw: &Raw<'_>,
        start: usize,
        len: usize,
        k: usize,
        pairs: &Prepared,
        out: &mut [i32],
        clamp: Option<(i16, i16)>,
    ) -> usize {
        use safe_arch::m512i;
        let w = &pairs.widest.v[..k.div_ceil(2)];
        let mut i = 0;
        while i + 160 <= len {
            one::<m512i, 5, 320, 160, 640>(raw, start + i, w, k, &mut out[i..], clamp);
            i += 160;
        }
        let e = start + i;
        match (len - i) / 32 {
            4 => one::<m512i, 4, 256, 128, 512>(raw, e, w, k, &mut out[i..], clamp),
            3 => one::<m512i, 3, 192, 96, 384>(raw, e, w, k, &mut out[i..], clamp),
            2 => one::<m512i, 2, 128, 64, 256>(raw, e, w, k, &mut out[i..], clamp),
            1 => one::<m512i, 1, 64, 32, 128>(raw, e, w, k, &mut out[i..], clamp),
            _ => {}
        }
        i + (len - i) / 32 * 32
    }

    /// [`super::reconstruct`] for an `i16` basis and at most [`MAX_K`]
    /// components: AVX-512 blocks of 32 first where the build has it
    /// ([`widest_blocks`]), then AVX2 blocks ([`wide_blocks`]), then SSE2
    /// tiles of
    /// up to 5 blocks of 8 elements. A last partial block is computed
    /// whole when its elements exist (an element's value does not depend
    /// on its neighbours), else by the scalar path. Wrapping `i32` sums, as
    /// the scalar path.
    pub(super) fn reconstruct_i16(
        raw: &Raw<'_>,
        start: usize,
        ws: &[i16],
        pairs: &Prepared,
        out: &mut [i32],
        clamp: Option<(i16, i16)>,
    ) {
        let n = out.len();
        let k = ws.len().min(MAX_K);
        let v = raw.elements;
        let whole = n.div_ceil(BLOCK) * BLOCK;
        let len = if start + whole <= v {
            whole
        } else {
            n / BLOCK * BLOCK
        };
        #[cfg(all(target_feature = "avx512f", target_feature = "avx512bw"))]
        let mut i = widest_blocks(raw, start, len, k, pairs, out, clamp);
        #[cfg(not(all(target_feature = "avx512f", target_feature = "avx512bw")))]
        let mut i = 0;
        // Past AVX-512 at most one block of 16 is left; `len − i ≥ 16`
        // keeps `i` inside `out` (`len < n + 8`).
        #[cfg(target_feature = "avx2")]
        if len - i >= 16 {
            i += wide_blocks(raw, start + i, len - i, k, pairs, &mut out[i..], clamp);
        }
        let narrow = &pairs.narrow.v[..k.div_ceil(2)];
        while i + 5 * BLOCK <= len {
            one::<m128i, 5, 80, 40, 160>(raw, start + i, narrow, k, &mut out[i..], clamp);
            i += 5 * BLOCK;
        }
        let e = start + i;
        match (len - i) / BLOCK {
            4 => one::<m128i, 4, 64, 32, 128>(raw, e, narrow, k, &mut out[i..], clamp),
            3 => one::<m128i, 3, 48, 24, 96>(raw, e, narrow, k, &mut out[i..], clamp),
            2 => one::<m128i, 2, 32, 16, 64>(raw, e, narrow, k, &mut out[i..], clamp),
            1 => one::<m128i, 1, 16, 8, 32>(raw, e, narrow, k, &mut out[i..], clamp),
            _ => {}
        }
        if len < n {
            scalar(raw, start + len, ws, &mut out[len..]);
            clamp_all(&mut out[len..], clamp);
        }
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // pixel coordinates read best as indices
mod tests {
    use super::*;
    use crate::frame::Layout;
    use crate::testpack::Lcg;
    use crate::testpack::{build, scene};

    /// Element `e` by the formula in the module docs: the exact sum in
    /// `i64`, rounded once.
    fn naive(model: &VehicleView<'_>, e: usize, w: &Weights) -> i32 {
        let shift = if model.basis_is_i8() { 7 } else { 15 };
        let mut sum = 1i64 << (shift - 1);
        for (k, &wk) in w.as_slice().iter().enumerate() {
            sum += wk as i64 * model.basis(k, e) as i64;
        }
        model.mean(e) as i32 + (sum >> shift) as i32
    }

    /// The dispatched path (SIMD where the target has it) and the scalar
    /// one give the same integers for random arrays, every K up to 64 (and
    /// past it, where the dispatch goes the scalar way),
    /// every start and length, extreme values included — also where the
    /// sum wraps (which a parsed pack rules out), since both wrap alike.
    #[test]
    fn simd_and_scalar_agree_on_every_input() {
        // Past 160 elements: two of the widest tiles (AVX2, 80 each).
        const V: usize = 211;
        let mut rng = Lcg(0x5eed);
        let mut mean = [0u8; 2 * V];
        let mut basis = [0u8; 2 * MAX_COMPONENTS * V];
        let mut basis8 = [0u8; MAX_COMPONENTS * V];
        let mut pairs = [0u8; 2 * MAX_COMPONENTS * V];
        let mut pairs8 = [0u8; MAX_COMPONENTS * V];
        for round in 0..80 {
            for b in mean.chunks_exact_mut(2) {
                b.copy_from_slice(&rng.i16().to_le_bytes());
            }
            for b in basis.chunks_exact_mut(2) {
                b.copy_from_slice(&rng.i16().to_le_bytes());
            }
            for b in basis8.iter_mut() {
                *b = rng.next() as u8;
            }
            let k = [0, 1, 2, 3, 20, 21, 63, 64, 65, 100][round % 10];
            let mut w = [0i16; MAX_COMPONENTS];
            for x in w.iter_mut().take(k) {
                *x = rng.i16();
            }
            let ws = &w[..k];
            let weights = Weights::from_slice(ws);
            let prepared = Prepared::new(&weights);
            // Stored components: as many as drawn, or one more (a
            // truncated render; an odd K then reads its partner's pair).
            let stored = (k + round / 10 % 2).min(MAX_COMPONENTS);
            crate::pack::pair_basis(&basis, &mut pairs[..2 * stored * V], 2, stored, V);
            crate::pack::pair_basis(&basis8, &mut pairs8[..stored * V], 1, stored, V);
            for (paired, i8_basis) in [(false, false), (false, true), (true, false), (true, true)] {
                let raw = Raw {
                    mean: &mean,
                    basis: match (paired, i8_basis) {
                        (false, true) => &basis8[..stored * V],
                        (false, false) => &basis[..2 * stored * V],
                        (true, true) => &pairs8[..stored * V],
                        (true, false) => &pairs[..2 * stored * V],
                    },
                    i8_basis,
                    paired,
                    components: stored,
                    wide: false,
                    elements: V,
                };
                let wide_raw = Raw { wide: true, ..raw };
                for (start, len) in [
                    (0, V),
                    (0, 1),
                    (3, 16),
                    (5, 24),
                    (V - 17, 17),
                    (V - 1, 1),
                    (1, 8),
                    (2, 40),
                    (7, 50),
                    (1, 32),
                    (3, 64),
                    (1, 80),
                    (0, 96),
                    (4, 120),
                    (0, 160),
                    (9, 200),
                    (V - 97, 97),
                    (V - 88, 88),
                ] {
                    let mut a = [0i32; V];
                    let mut b = [0i32; V];
                    let mut c = [0i32; V];
                    scalar(&raw, start, ws, &mut a[..len]);
                    dispatch(&raw, start, &prepared, &mut b[..len], None);
                    dispatch(&wide_raw, start, &prepared, &mut c[..len], None);
                    assert_eq!(
                        a[..len],
                        b[..len],
                        "K {k} of {stored} paired {paired} i8 {i8_basis} start {start} len {len}"
                    );
                    // Clamped in registers = reconstructed, then clamped.
                    for (lo, hi) in [(0, 32640), (0, i16::MAX), (-5, 7), (i16::MIN, i16::MAX)] {
                        let mut d = [0i32; V];
                        dispatch(&raw, start, &prepared, &mut d[..len], Some((lo, hi)));
                        for (i, (&d, &a)) in d[..len].iter().zip(&a[..len]).enumerate() {
                            assert_eq!(d, a.clamp(lo as i32, hi as i32), "clamped, {i}");
                        }
                    }
                    // Within the bound the scalar path is the exact formula.
                    for (i, &got) in a[..len].iter().enumerate() {
                        let e = start + i;
                        let shift = if i8_basis { 7 } else { 15 };
                        let mut sum = 1i64 << (shift - 1);
                        for (c, &wc) in ws.iter().enumerate() {
                            let bv = if i8_basis {
                                basis8[c * V + e] as i8 as i64
                            } else {
                                let o = 2 * (c * V + e);
                                i16::from_le_bytes([basis[o], basis[o + 1]]) as i64
                            };
                            sum += wc as i64 * bv;
                        }
                        let m = i16::from_le_bytes([mean[2 * e], mean[2 * e + 1]]) as i64;
                        if sum.abs() < i32::MAX as i64 {
                            assert_eq!(got as i64, m + (sum >> shift), "element {e}");
                        }
                        // The i64 path is the exact formula on every input.
                        assert_eq!(c[i] as i64, m + (sum >> shift), "wide, element {e}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_accumulator_bound_is_the_largest_sum_of_magnitudes() {
        // Two components, three elements: |b| = (1, 2, -3), (32767, -32768, 0).
        let mut basis = [0u8; 12];
        for (i, v) in [1i16, 2, -3, 32767, -32768, 0].iter().enumerate() {
            basis[2 * i..2 * i + 2].copy_from_slice(&v.to_le_bytes());
        }
        let b = accumulator_bound(&basis, false, false, 2, 3, &[10, 2]);
        // Element 1: 10·2 + 2·32768.
        assert_eq!(b, 20 + 65536 + (1 << 14));
        let full = accumulator_bound(&basis, false, false, 2, 3, &[32768, 32768]);
        assert_eq!(full, 32768 * 2 + 32768 * 32768 + (1 << 14));
        assert!(full < i32::MAX as u64, "one full-scale term fits");
        // Two full-scale terms on one element pass i32::MAX.
        let mut worst = [0u8; 4];
        worst[..2].copy_from_slice(&i16::MIN.to_le_bytes());
        worst[2..].copy_from_slice(&i16::MIN.to_le_bytes());
        let two = accumulator_bound(&worst, false, false, 2, 1, &[32768, 32768]);
        assert_eq!(two, (1 << 31) + (1 << 14));
        assert!(two > i32::MAX as u64);
        let i8b = [0x80u8, 1, 2, 0x7f];
        assert_eq!(
            accumulator_bound(&i8b, true, false, 2, 2, &[1, 1]),
            128 + 2 + 64
        );
        // The same bases in pairs: the same bounds.
        let mut paired = [0u8; 12];
        crate::pack::pair_basis(&basis, &mut paired, 2, 2, 3);
        assert_ne!(paired, basis);
        assert_eq!(accumulator_bound(&paired, false, true, 2, 3, &[10, 2]), b);
        let mut p8 = [0u8; 4];
        crate::pack::pair_basis(&i8b, &mut p8, 1, 2, 2);
        assert_eq!(p8, [0x80, 2, 1, 0x7f]);
        assert_eq!(
            accumulator_bound(&p8, true, true, 2, 2, &[1, 1]),
            128 + 2 + 64
        );
        // An odd last component stays alone: three components of one
        // element are b0, b1 (a pair), then b2.
        let three = [1u8, 2, 3];
        let mut p3 = [0u8; 3];
        crate::pack::pair_basis(&three, &mut p3, 1, 3, 1);
        assert_eq!(p3, three);
    }

    #[test]
    fn reconstruction_follows_the_formula_for_every_span() {
        let b = build(&scene(Layout::Rgb));
        let pack = b.pack();
        for v in 0..pack.vehicle_count() {
            let model = pack.vehicle(v).expect("vehicle");
            let n = model.elements();
            let w = Weights::at(&model, 7 * FRAME + 12345, usize::MAX);
            assert_eq!(w.as_slice().len(), model.components());
            let mut out = [0i32; 512];
            // Spans across the 16-element chunks, up to the vector's end.
            let spans = [
                (0, n),
                (0, 1),
                (3, 16),
                (5, 17),
                (n - 17, 17),
                (n - 1, 1),
                (16, 33),
            ];
            for (start, len) in spans.into_iter().filter(|&(s, l)| s + l <= n) {
                reconstruct(&model, start, &w, &mut out[..len]);
                for i in 0..len {
                    assert_eq!(
                        out[i],
                        naive(&model, start + i, &w),
                        "vehicle {v} element {}",
                        start + i
                    );
                }
            }
            let part = model.plane_part(1);
            let mut row = [0i32; 64];
            reconstruct_row(&model, part, 1, &w, &mut row[..part.width]);
            for x in 0..part.width {
                assert_eq!(row[x], naive(&model, part.start + part.width + x, &w));
            }
        }
    }

    #[test]
    fn weights_interpolate_between_frames_and_hold_at_the_ends() {
        let b = build(&scene(Layout::Mono));
        let pack = b.pack();
        let model = pack.vehicle(0).expect("vehicle");
        let (first, len) = model.track_range();
        let k = model.components();
        for i in 0..len {
            let w = Weights::at(&model, (first + i as i64) * FRAME, usize::MAX);
            for c in 0..k {
                assert_eq!(w.as_slice()[c], model.weight(i, c), "frame {i}");
            }
        }
        let half = Weights::at(&model, (first + 4) * FRAME + FRAME / 2, usize::MAX);
        for c in 0..k {
            let (a, b) = (model.weight(4, c) as i32, model.weight(5, c) as i32);
            // Rounded to nearest, ties up.
            assert_eq!(
                half.as_slice()[c] as i32,
                a + ((b - a + 1).div_euclid(2)),
                "c {c}"
            );
        }
        let before = Weights::at(&model, (first - 10) * FRAME, usize::MAX);
        let after = Weights::at(&model, (first + len as i64 + 10) * FRAME, usize::MAX);
        for c in 0..k {
            assert_eq!(before.as_slice()[c], model.weight(0, c));
            assert_eq!(after.as_slice()[c], model.weight(len - 1, c));
        }
        let t = (first + 3) * FRAME + 777;
        for levels in 0..=k + 1 {
            let w = Weights::at(&model, t, levels);
            assert_eq!(w.as_slice().len(), levels.min(k));
            assert_eq!(
                Weights::at(&model, t, usize::MAX)
                    .truncated(levels)
                    .as_slice(),
                w.as_slice()
            );
        }
    }
}
