//! Level of detail: how many PCA levels an instance needs at this frame, in
//! grey levels a user can choose.
//!
//! **The rule.** `--lod T` drops the longest tail of components whose
//! combined contribution to the luma sprite, at the instance's current
//! weights, is below `T` grey levels RMS per pixel of the vehicle's window:
//! the drawn levels `L` are the fewest with
//!
//! ```text
//! (1/G) Σ_p ( Σ_{L ≤ k < K} w_k(t) · b_k(p) / 2^S / 128 )²  <  T²
//! ```
//!
//! over a fixed grid of `G` ≤ [`GRID`]² sample elements of the luma plane
//! at the common size (`b_k` the stored basis, `S` = 15 for `i16`, 7 for
//! `i8`, `/128` from Q8.7 to grey levels). Elements outside the vehicle
//! carry no basis and count as 0, so the figure is per window pixel, as the
//! replay scorer measures. It is what dropping the tail adds to the luma
//! mean squared error of that frame (before resampling), whatever the
//! pack's eigenvalue scale: a PSNR cost of at most `10·log10(1 + T²/MSE)`
//! dB where the rest of the error is uncorrelated with the tail.
//!
//! `L` is then rounded up to an even count (at most `K`): the
//! reconstruction does components in pairs, so an odd count is slower than
//! the next even one; the tail dropped is then shorter, still below `T`.
//!
//! **No window factor.** The renderer point-samples the common-size sprite
//! (nearest, bilinear or bicubic taps, no prefilter), so a component's
//! mean square per output pixel is its mean square at the common size at
//! any window size: a small window shows fewer pixels, not weaker ones.
//! (The earlier rule scaled the eigenvalue by window/common area, which
//! dropped everything on vehicles seen small.)
//!
//! **Cost.** Per instance and call, `G` multiply-adds and squares for each
//! component examined, from the last one down until the tail reaches `T`:
//! at most `K · G` (64 × 20 = 1280), nothing when off. Integer sums, one
//! `f64` comparison: the same result on every target. Off unless asked
//! for: it changes bytes.

use crate::appearance::Weights;
use crate::pack::VehicleView;

/// Sample grid side: at most `GRID × GRID` luma elements per component.
pub const GRID: usize = 8;

/// A level-of-detail threshold in grey levels (RMS per window pixel), kept
/// as the `f32`'s bits so that render options stay comparable (`Eq`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Lod(u32);

impl Lod {
    /// The threshold `t` in grey levels; `None` unless finite and positive.
    pub fn new(t: f32) -> Option<Lod> {
        (t.is_finite() && t > 0.0).then(|| Lod(t.to_bits()))
    }

    /// The threshold in grey levels.
    pub fn threshold(self) -> f32 {
        f32::from_bits(self.0)
    }

    /// Levels (at most `levels` and the weights given) to draw `model` with
    /// at weights `w` (the instance's weights at this frame): see the module
    /// doc. Overflow bound: a term `w_k · b` is below `2^30` (`i16`) or
    /// `2^22` (`i8`), a tail of at most 512 ([`crate::pack::MAX_COMPONENTS`])
    /// below `2^39` or `2^31` in `i64`; shifted by `S` (rounded) it is below
    /// `2^24` in Q8.7, its square below `2^48`, and `GRID²` = 64 of those
    /// below `2^54`.
    pub fn levels(self, model: &VehicleView<'_>, w: &Weights, levels: usize) -> usize {
        let w = w.as_slice();
        let k = levels.min(model.components()).min(w.len());
        if k == 0 {
            return 0;
        }
        let luma = model.plane_part(0);
        let (gx, gy) = (luma.width.min(GRID), luma.height.min(GRID));
        let g = gx * gy;
        if g == 0 {
            return k;
        }
        // Sample p = (i, j) at the centre of cell (i, j) of a gx × gy grid.
        let mut at = [0usize; GRID * GRID];
        for j in 0..gy {
            let y = (2 * j + 1) * luma.height / (2 * gy);
            for i in 0..gx {
                let x = (2 * i + 1) * luma.width / (2 * gx);
                at[j * gx + i] = luma.start + y * luma.width + x;
            }
        }
        let s = if model.basis_is_i8() { 7 } else { 15 };
        let half = 1i64 << (s - 1);
        // T² in (Q8.7)² per sample, times the samples.
        let t = f64::from(self.threshold()) * 128.0;
        let need = t * t * g as f64;
        let mut tail = [0i64; GRID * GRID];
        // The samples' values of component `c` (all in the luma part).
        let mut b = [0i64; GRID * GRID];
        for c in (0..k).rev() {
            let wc = i64::from(w[c]);
            let comp = model.basis_component(c);
            for (b, &a) in b[..g].iter_mut().zip(&at[..g]) {
                *b = comp.get(a).map_or(0, i64::from);
            }
            let mut e = 0i64;
            for (v, &b) in tail[..g].iter_mut().zip(&b[..g]) {
                *v += wc * b;
                let q = (*v + half) >> s;
                e += q * q;
            }
            if e as f64 >= need {
                // Rounded up to even: the reconstruction does components
                // in pairs, and an odd count costs more than the next even
                // one (PAL bench, K 19: 64.3 M, K 20: 63.6 M).
                return (c + 1 + ((c + 1) & 1)).min(k);
            }
        }
        0
    }
}

/// The PCA levels an instance of `model` at weights `w` (its weights at
/// this frame, all stored levels or more) is drawn with: `levels` (at most
/// what the model stores), fewer under level of detail `lod`. The renderer
/// and the labeller both ask here, so that a label describes the polygon
/// that was drawn.
pub fn drawn_levels(
    lod: Option<Lod>,
    model: &VehicleView<'_>,
    w: &Weights,
    levels: usize,
) -> usize {
    match lod {
        Some(lod) => lod.levels(model, w, levels),
        None => levels.min(model.components()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::FRAME;
    use crate::frame::Layout;
    use crate::pack::layout::vehicle as vh;
    use crate::testpack::{build, scene};

    /// The tail `c..k` at the rule's sample points, exactly (`f64`, no
    /// rounding): its mean square in grey levels².
    fn tail_ms(m: &VehicleView<'_>, w: &Weights, c: usize, k: usize) -> f64 {
        let luma = m.plane_part(0);
        let (gx, gy) = (luma.width.min(GRID), luma.height.min(GRID));
        let s = if m.basis_is_i8() { 128.0 } else { 32768.0 };
        let mut sum = 0.0;
        for j in 0..gy {
            for i in 0..gx {
                let (x, y) = (
                    (2 * i + 1) * luma.width / (2 * gx),
                    (2 * j + 1) * luma.height / (2 * gy),
                );
                let e = luma.start + y * luma.width + x;
                let v: f64 = (c..k)
                    .map(|q| f64::from(w.as_slice()[q]) * f64::from(m.basis(q, e)))
                    .sum();
                sum += (v / s / 128.0).powi(2);
            }
        }
        sum / (gx * gy) as f64
    }

    #[test]
    fn dropped_tail_stays_below_the_threshold_in_grey_levels() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let mut seen = [false; 4];
        for v in 0..pack.vehicle_count() {
            let m = pack.vehicle(v).expect("vehicle");
            let k = m.components();
            for f in [0i64, 7, 19, 33] {
                let w = Weights::at(&m, f * FRAME, k);
                for t in [0.05f32, 0.2, 0.5, 1.0, 2.0, 4.0] {
                    let l = Lod::new(t).expect("positive").levels(&m, &w, usize::MAX);
                    assert!(l <= k);
                    seen[l.min(3)] = true;
                    // Rounding each sample to Q8.7 moves an RMS by at most
                    // half a step, 1/256 grey level.
                    let (lo, hi) = ((t - 1.0 / 256.0) as f64, (t + 1.0 / 256.0) as f64);
                    // Every tail the rule dropped, and every shorter one, is
                    // below T; the one it kept reaches it.
                    for c in l..k {
                        assert!(tail_ms(&m, &w, c, k) < hi * hi, "v {v} f {f} t {t} c {c}");
                    }
                    // Even, or all of them; the tail one (or, rounded up,
                    // two) longer reaches T.
                    assert!(
                        l.is_multiple_of(2) || l == k,
                        "v {v} f {f} t {t}: {l} of {k}"
                    );
                    if l > 0 {
                        let reach = |c: usize| tail_ms(&m, &w, c, k) >= lo * lo;
                        assert!(
                            reach(l - 1) || (l.is_multiple_of(2) && l >= 2 && reach(l - 2)),
                            "v {v} f {f} t {t}"
                        );
                    }
                    // Capped by the levels asked for: the same rule on the
                    // first `cap` components.
                    for cap in 0..k {
                        let lc = Lod::new(t).unwrap().levels(&m, &w, cap);
                        assert!(lc <= cap && (lc.is_multiple_of(2) || lc == cap));
                        for c in lc..cap {
                            assert!(tail_ms(&m, &w, c, cap) < hi * hi);
                        }
                    }
                }
            }
        }
        // Every even level and the full K = 3 are reached; an odd count
        // below K never is.
        assert_eq!(seen, [true, false, true, true], "levels reached");
    }

    #[test]
    fn stored_eigenvalues_do_not_enter() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        // Every stored eigenvalue times 10⁶: the same levels.
        let scaled = b.patched(|bytes| {
            for v in 0..pack.vehicle_count() {
                let m = pack.vehicle(v).unwrap();
                let es = if m.basis_is_i8() { 1 } else { 2 };
                let (n, k) = (m.elements(), m.components());
                let eig = b.record(v) + vh::ARRAYS + 2 * n + es * k * n + 4 * k;
                for c in 0..k {
                    let o = eig + 4 * c;
                    let x = f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
                    bytes[o..o + 4].copy_from_slice(&(x * 1e6).to_le_bytes());
                }
            }
        });
        let other = scaled.pack();
        for v in 0..pack.vehicle_count() {
            let (m, n) = (pack.vehicle(v).unwrap(), other.vehicle(v).unwrap());
            assert_eq!(n.eigenvalue(0), m.eigenvalue(0) * 1e6);
            for f in [0i64, 11, 30] {
                let w = Weights::at(&m, f * FRAME, m.components());
                for t in [0.1f32, 0.5, 1.5] {
                    let lod = Lod::new(t).unwrap();
                    assert_eq!(lod.levels(&m, &w, 9), lod.levels(&n, &w, 9));
                }
            }
        }
    }

    #[test]
    fn extremes_and_invalid_thresholds() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let m = pack.vehicle(0).expect("vehicle");
        let k = m.components();
        let w = Weights::at(&m, 5 * FRAME, k);
        // Huge thresholds keep nothing, tiny ones everything (the test
        // weights are not zero), zero weights nothing.
        assert_eq!(Lod::new(f32::MAX).unwrap().levels(&m, &w, 9), 0);
        assert_eq!(Lod::new(1e-6).unwrap().levels(&m, &w, 9), k);
        let zero = Weights::from_slice(&[0; 3]);
        assert_eq!(Lod::new(1e-6).unwrap().levels(&m, &zero, 9), 0);
        // Fewer weights than components: at most those.
        let two = Weights::from_slice(&w.as_slice()[..2]);
        assert!(Lod::new(1e-6).unwrap().levels(&m, &two, 9) <= 2);
        // Off: the levels asked for, capped by the model.
        assert_eq!(drawn_levels(None, &m, &zero, 9), k);
        assert_eq!(drawn_levels(None, &m, &zero, 1), 1);
        // No threshold is not a setting.
        assert!(Lod::new(0.0).is_none() && Lod::new(f32::NAN).is_none());
        assert!(Lod::new(-1.0).is_none() && Lod::new(f32::INFINITY).is_none());
        assert!(Lod::new(-0.0).is_none());
    }
}
