//! Appearance reconstruction: mean plus `K` PCA levels, one row at a time.
//!
//! Element `e` of the appearance vector is rebuilt as
//!
//! ```text
//! value_e = mean_e + Σ_{k < K} round(w_k · b_ke / 2^S)      S = 15 (i16 basis) or 7 (i8)
//! ```
//!
//! in the element's own unit (Q2.13 polygon and shadow, Q8.7 sprite). The
//! weights `w_k` (`i16`) are the coefficient track interpolated at the source
//! time; each already carries its component's scale, so the inner loop is an
//! integer multiply-add. Overflow bound: `|w_k · b_ke| ≤ 2^15 · 2^15 = 2^30`
//! fits `i32` before the shift; after it each term is at most `2^15` in
//! magnitude, and with `K ≤ 512` components ([`MAX_COMPONENTS`]) plus the
//! mean the sum stays below `513 · 2^15 < 2^25`.

use crate::fixed::{Time, FRAME};
use crate::pack::{Part, VehicleModel, MAX_COMPONENTS};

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
    pub fn at(model: &VehicleModel<'_>, t: Time, levels: usize) -> Weights {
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
}

/// Rebuild `out.len()` elements of `part` starting at row `row`, column 0,
/// into `out` (element units, unclamped).
pub fn reconstruct_row(
    model: &VehicleModel<'_>,
    part: Part,
    row: usize,
    w: &Weights,
    out: &mut [i32],
) {
    let n = out.len().min(part.width);
    let start = part.start + row * part.width;
    reconstruct(model, start, w, &mut out[..n]);
}

/// Elements per chunk of [`reconstruct`]: the chunk's accumulators stay in
/// registers across all `K` components, and a full chunk is a fixed-length
/// loop the compiler unrolls and vectorises.
const CHUNK: usize = 16;

/// Rebuild elements `start..start + out.len()` into `out`.
///
/// Chunk by chunk of 16 elements: accumulators start at the mean and
/// take every component's rounded term in turn, in the same order as a
/// component-outer loop would, so the sums are the same integers.
pub fn reconstruct(model: &VehicleModel<'_>, start: usize, w: &Weights, out: &mut [i32]) {
    let n = out.len();
    let mean = model.mean_bytes(start, n);
    let ws = w.as_slice();
    let v = model.elements();
    let basis = model.basis_all();
    let i8_basis = model.basis_is_i8();
    for (c, (o, m)) in out
        .chunks_mut(CHUNK)
        .zip(mean.chunks(2 * CHUNK))
        .enumerate()
    {
        let at = start + c * CHUNK;
        // A partial chunk is computed whole when the full chunk's elements
        // exist (`at + CHUNK ≤ V`; then every component's are in the basis
        // too), and only its first elements stored: the fixed-length loop is
        // cheaper than a variable one, and an element's value does not depend
        // on its neighbours.
        let whole = at + CHUNK <= v;
        if o.len() == CHUNK {
            chunk::<CHUNK>(o, m, basis, v, at, ws, i8_basis);
        } else if whole {
            let mut tmp = [0i32; CHUNK];
            chunk::<CHUNK>(
                &mut tmp,
                model.mean_bytes(at, CHUNK),
                basis,
                v,
                at,
                ws,
                i8_basis,
            );
            let k = o.len();
            o.copy_from_slice(&tmp[..k]);
        } else {
            chunk_var(o, m, basis, v, at, ws, i8_basis);
        }
    }
}

/// One full chunk, `M` elements from element `at`.
#[inline(always)]
fn chunk<const M: usize>(
    out: &mut [i32],
    mean: &[u8],
    basis: &[u8],
    v: usize,
    at: usize,
    ws: &[i16],
    i8_basis: bool,
) {
    let mut acc = [0i32; M];
    for (a, m) in acc.iter_mut().zip(mean[..2 * M].chunks_exact(2)) {
        *a = i16::from_le_bytes([m[0], m[1]]) as i32;
    }
    if i8_basis {
        for (k, &wk) in ws.iter().enumerate() {
            let wk = wk as i32;
            let o = k * v + at;
            for (a, &bv) in acc.iter_mut().zip(basis[o..o + M].iter()) {
                *a += (wk * (bv as i8 as i32) + (1 << 6)) >> 7;
            }
        }
    } else {
        for (k, &wk) in ws.iter().enumerate() {
            let wk = wk as i32;
            let o = 2 * (k * v + at);
            for (a, bv) in acc.iter_mut().zip(basis[o..o + 2 * M].chunks_exact(2)) {
                let bv = i16::from_le_bytes([bv[0], bv[1]]) as i32;
                *a += (wk * bv + (1 << 14)) >> 15;
            }
        }
    }
    out[..M].copy_from_slice(&acc);
}

/// A partial chunk (fewer than [`CHUNK`] elements).
#[inline(never)]
fn chunk_var(
    out: &mut [i32],
    mean: &[u8],
    basis: &[u8],
    v: usize,
    at: usize,
    ws: &[i16],
    i8_basis: bool,
) {
    let n = out.len().min(CHUNK);
    let mut acc = [0i32; CHUNK];
    let acc = &mut acc[..n];
    for (a, m) in acc.iter_mut().zip(mean.chunks_exact(2)) {
        *a = i16::from_le_bytes([m[0], m[1]]) as i32;
    }
    if i8_basis {
        for (k, &wk) in ws.iter().enumerate() {
            let wk = wk as i32;
            let o = k * v + at;
            for (a, &bv) in acc.iter_mut().zip(basis[o..o + n].iter()) {
                *a += (wk * (bv as i8 as i32) + (1 << 6)) >> 7;
            }
        }
    } else {
        for (k, &wk) in ws.iter().enumerate() {
            let wk = wk as i32;
            let o = 2 * (k * v + at);
            for (a, bv) in acc.iter_mut().zip(basis[o..o + 2 * n].chunks_exact(2)) {
                let bv = i16::from_le_bytes([bv[0], bv[1]]) as i32;
                *a += (wk * bv + (1 << 14)) >> 15;
            }
        }
    }
    out[..n].copy_from_slice(acc);
}
