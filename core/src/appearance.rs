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
//! magnitude, and with `K ≤ 64` components plus the mean the sum stays below
//! `65 · 2^15 < 2^22`.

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

/// Rebuild elements `start..start + out.len()` into `out`.
pub fn reconstruct(model: &VehicleModel<'_>, start: usize, w: &Weights, out: &mut [i32]) {
    let n = out.len();
    let mean = model.mean_bytes(start, n);
    for (o, m) in out.iter_mut().zip(mean.chunks_exact(2)) {
        *o = i16::from_le_bytes([m[0], m[1]]) as i32;
    }
    if model.basis_is_i8() {
        for (k, &wk) in w.as_slice().iter().enumerate() {
            let wk = wk as i32;
            let b = model.basis_bytes(k, start, n);
            for (o, &bv) in out.iter_mut().zip(b.iter()) {
                *o += (wk * (bv as i8 as i32) + (1 << 6)) >> 7;
            }
        }
    } else {
        for (k, &wk) in w.as_slice().iter().enumerate() {
            let wk = wk as i32;
            let b = model.basis_bytes(k, start, n);
            for (o, bv) in out.iter_mut().zip(b.chunks_exact(2)) {
                let bv = i16::from_le_bytes([bv[0], bv[1]]) as i32;
                *o += (wk * bv + (1 << 14)) >> 15;
            }
        }
    }
}
