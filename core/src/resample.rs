//! Resampling from the common sprite size to a window at a sub-pixel position.
//!
//! A source coordinate `s` (Q15.16, in source pixel-index units: sample `i`'s
//! centre is at `s = i`) is turned into up to four taps with Q0.12 weights
//! summing to exactly 4096. The fraction is quantised to 1/256 px. Taps past
//! the edge repeat the edge sample.
//!
//! On real footage the resampler sets the accuracy ceiling (METHOD.md): the
//! analysis resamples window → common size, the renderer common size →
//! window, and a bilinear round trip alone caps full-K reconstruction near
//! 25–28 dB, so [`Resample::Bicubic`] is the default.

/// Weight scale: 4096 = 1.0 (Q0.12).
pub const WEIGHT_BITS: u32 = 12;

/// Resampling kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Resample {
    /// Nearest sample: fastest, blocky.
    Nearest,
    /// Linear in x and y.
    Bilinear,
    /// Catmull–Rom cubic (a = −½) in x and y: sharp, slight overshoot.
    #[default]
    Bicubic,
}

const fn div_round_const(n: i64, d: i64) -> i64 {
    if n >= 0 {
        (n + d / 2) / d
    } else {
        -((-n + d / 2) / d)
    }
}

const fn cubic_table() -> [[i16; 4]; 256] {
    let mut t = [[0i16; 4]; 256];
    let mut i = 0;
    while i < 256 {
        let f = i as i64;
        let d = 256i64;
        // Catmull-Rom weights × 2·d³ (exact integers).
        let w0 = -f * f * f + 2 * f * f * d - f * d * d;
        let w2 = -3 * f * f * f + 4 * f * f * d + f * d * d;
        let w3 = f * f * f - f * f * d;
        // × 4096 / (2·d³) = / 2^13.
        let w0 = div_round_const(w0, 1 << 13);
        let w2 = div_round_const(w2, 1 << 13);
        let w3 = div_round_const(w3, 1 << 13);
        let w1 = 4096 - w0 - w2 - w3;
        t[i] = [w0 as i16, w1 as i16, w2 as i16, w3 as i16];
        i += 1;
    }
    t
}

/// Catmull–Rom weights for each 1/256 fraction, Q0.12, each row sums to 4096.
pub static CUBIC: [[i16; 4]; 256] = cubic_table();

/// Taps for one coordinate: sample indices `first..first + n` with `weights`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Taps {
    /// Index of the first tap (may be outside the source; clamp when reading).
    pub first: i64,
    /// Number of taps used (1, 2 or 4).
    pub n: usize,
    /// Q0.12 weights, the first `n` used.
    pub weights: [i32; 4],
}

impl Resample {
    /// Taps at source coordinate `s` (Q15.16 index units).
    #[inline]
    pub fn taps(self, s: i64) -> Taps {
        match self {
            Resample::Nearest => Taps {
                first: (s + (1 << 15)) >> 16,
                n: 1,
                weights: [4096, 0, 0, 0],
            },
            Resample::Bilinear => {
                let f = ((s >> 8) & 0xFF) as i32;
                Taps {
                    first: s >> 16,
                    n: 2,
                    weights: [(256 - f) << 4, f << 4, 0, 0],
                }
            }
            Resample::Bicubic => {
                let f = ((s >> 8) & 0xFF) as usize;
                let w = CUBIC[f];
                Taps {
                    first: (s >> 16) - 1,
                    n: 4,
                    weights: [w[0] as i32, w[1] as i32, w[2] as i32, w[3] as i32],
                }
            }
        }
    }

    /// How many source rows/columns one output sample reads.
    pub fn support(self) -> usize {
        match self {
            Resample::Nearest => 1,
            Resample::Bilinear => 2,
            Resample::Bicubic => 4,
        }
    }
}

/// Apply `taps` to `row` (clamping indices to the row), result in the row's
/// unit, rounded. Bound: `|v| ≤ 2^15` and `Σ|w| ≤ 5120` give `|Σ| < 2^28`.
#[inline]
pub fn apply(row: &[i32], taps: &Taps) -> i32 {
    let last = row.len() as i64 - 1;
    let mut acc = 0i32;
    for j in 0..taps.n {
        let i = (taps.first + j as i64).clamp(0, last) as usize;
        acc += row[i] * taps.weights[j];
    }
    (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
}

impl Taps {
    /// These taps folded onto `N` distinct, in-range, consecutive source
    /// indices `first..first + N` of a `len`-sample line (`len ≥ N`; a
    /// shorter line gives `first = 0`): taps that clamp to the same edge
    /// sample have their weights added. Returns `first` and the `N` Q0.12
    /// weights. The weighted sum over the folded taps is the same integer as
    /// over the clamped ones (no rounding in between), so
    /// [`apply_folded`] gives exactly [`apply`]'s result. Folded weights
    /// keep `Σ|w| ≤ 5120`.
    #[inline]
    pub fn folded<const N: usize>(&self, len: usize) -> (usize, [i32; N]) {
        let last = len as i64 - 1;
        let first = self.first.clamp(0, (len as i64 - N as i64).max(0));
        let mut w = [0i32; N];
        for j in 0..self.n.min(4) {
            let c = (self.first + j as i64).clamp(0, last.max(0));
            // c − first ∈ 0..N: if self.first ≤ 0, first = 0 and
            // c ≤ self.first + N − 1 ≤ N − 1; if self.first ≥ len − N,
            // first = len − N and c ≥ min(self.first, last) ≥ len − N;
            // otherwise nothing clamps.
            let m = ((c - first).max(0) as usize).min(N - 1);
            w[m] += self.weights[j];
        }
        (first as usize, w)
    }
}

/// `round(Σ_m row[first + m] · w[m] / 2^12)`: taps folded by
/// [`Taps::folded`] applied without clamping (they are in range).
/// Bound: `|row| ≤ 2^15`, `Σ|w| ≤ 5120`: `|Σ| < 2^28`.
#[inline(always)]
pub fn apply_folded<const N: usize>(row: &[i32], first: usize, w: &[i32]) -> i32 {
    let src = &row[first..first + N];
    let mut acc = 0i32;
    for m in 0..N {
        acc += src[m] * w[m];
    }
    (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
}

/// Source coordinate of destination sample `i` for a `dst_len` (Q15.16)
/// long destination starting at `dst0` (Q15.16) mapped onto `src_len`
/// samples: `s = (i + ½ − dst0) · src_len / dst_len − ½`, plus the per-sample
/// step. Both Q15.16 in `i64`. `dst_len` must be positive.
#[inline]
pub fn mapping(i0: i64, dst0: i64, dst_len: i64, src_len: usize) -> (i64, i64) {
    let num = (((i0 << 16) + (1 << 15) - dst0) as i128) * ((src_len as i128) << 16);
    let s = crate::fixed::div_round_i128(num, dst_len as i128) as i64 - (1 << 15);
    let step = crate::fixed::div_round_i128((src_len as i128) << 32, dst_len as i128) as i64;
    (s, step)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_weights_sum_to_one_and_interpolate() {
        for (f, w) in CUBIC.iter().enumerate() {
            assert_eq!(w.iter().map(|&x| x as i32).sum::<i32>(), 4096, "f={f}");
        }
        assert_eq!(CUBIC[0], [0, 4096, 0, 0]);
        assert_eq!(CUBIC[128], [-256, 2304, 2304, -256]);
    }

    #[test]
    fn kernels_reproduce_samples_at_integer_positions() {
        let row = [0, 1000, 5000, 32640, 7];
        for k in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
            for i in 0..row.len() {
                assert_eq!(
                    apply(&row, &k.taps((i as i64) << 16)),
                    row[i],
                    "{k:?} at {i}"
                );
            }
        }
    }

    #[test]
    fn kernels_reproduce_a_ramp_between_samples() {
        let row: [i32; 8] = core::array::from_fn(|i| 1000 * i as i32);
        for k in [Resample::Bilinear, Resample::Bicubic] {
            let t = k.taps((3 << 16) + (1 << 14)); // 3.25
            assert_eq!(apply(&row, &t), 3250, "{k:?}");
        }
    }

    #[test]
    fn folded_taps_apply_exactly_as_clamped_taps() {
        let row: [i32; 9] = core::array::from_fn(|i| (i as i32 * 7919) % 32641 - 9000);
        for len in 4..=row.len() {
            let row = &row[..len];
            for s in (-6i64 << 16..(len as i64 + 6) << 16).step_by(4099) {
                for k in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
                    let t = k.taps(s);
                    let want = apply(row, &t);
                    let got = match k {
                        Resample::Nearest => {
                            let (f, w) = t.folded::<1>(len);
                            apply_folded::<1>(row, f, &w)
                        }
                        Resample::Bilinear => {
                            let (f, w) = t.folded::<2>(len);
                            apply_folded::<2>(row, f, &w)
                        }
                        Resample::Bicubic => {
                            let (f, w) = t.folded::<4>(len);
                            apply_folded::<4>(row, f, &w)
                        }
                    };
                    assert_eq!(got, want, "{k:?} at {s} on {len} samples");
                }
            }
        }
    }

    #[test]
    fn mapping_covers_the_window() {
        // 10 source samples onto a 20 px window at x = 5: dst pixel 5's centre
        // maps to source -0.25, dst pixel 24's to 9.25.
        let (s, step) = mapping(5, 5 << 16, 20 << 16, 10);
        assert_eq!(s, -(1 << 14));
        assert_eq!(step, 1 << 15);
        assert_eq!(s + 19 * step, 9 * 65536 + (1 << 14));
    }
}
