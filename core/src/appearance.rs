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

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // pixel coordinates read best as indices
mod tests {
    use super::*;
    use crate::frame::Layout;
    use crate::testpack::{build, scene};

    /// Element `e` by the formula in the module docs, one term at a time.
    fn naive(model: &VehicleModel<'_>, e: usize, w: &Weights) -> i32 {
        let shift = if model.basis_is_i8() { 7 } else { 15 };
        let mut v = model.mean(e) as i32;
        for (k, &wk) in w.as_slice().iter().enumerate() {
            v += (wk as i32 * model.basis(k, e) as i32 + (1 << (shift - 1))) >> shift;
        }
        v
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
