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
    fn mapping_covers_the_window() {
        // 10 source samples onto a 20 px window at x = 5: dst pixel 5's centre
        // maps to source -0.25, dst pixel 24's to 9.25.
        let (s, step) = mapping(5, 5 << 16, 20 << 16, 10);
        assert_eq!(s, -(1 << 14));
        assert_eq!(step, 1 << 15);
        assert_eq!(s + 19 * step, 9 * 65536 + (1 << 14));
    }
}
