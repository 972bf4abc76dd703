//! Fixed-point formats and the few operations the renderer does on them.
//!
//! Every quantity on the per-frame path is an integer with a stated format.
//! `Qm.n` means a two's-complement value `raw / 2^n` with `m` integer bits.
//! Conversions round to nearest (ties towards +∞, i.e. `(v + 2^(s-1)) >> s`,
//! the same on every platform) and saturate instead of wrapping.
//!
//! | quantity | type | format |
//! |---|---|---|
//! | source time, frames | [`Time`] (`i64`) | Q47.16 |
//! | speed, source frames per output frame | `i32` | Q15.16 |
//! | window / pixel coordinates | `i32` | Q15.16 px |
//! | trajectory `p`, `q` | `i32` | Q15.16 (px/frame, px) |
//! | trajectory `r` | `i32` | Q1.30 (1/frame) |
//! | sprite samples (reconstructed) | `i32` | Q8.7 grey levels (128 = 1 level) |
//! | polygon vertices, shadow ratio | `i32` | Q2.13 (8192 = 1.0) |
//! | alpha | `u16` | 0..=256 (256 = opaque) |

/// Source time in frames, Q47.16 (`65536` = one frame). Absolute: frame 0 of
/// the analysed input is time 0.
pub type Time = i64;

/// One frame in [`Time`] units.
pub const FRAME: Time = 1 << 16;

/// One pixel in Q15.16 coordinates.
pub const PIXEL: i32 = 1 << 16;

/// Fractional bits of the sprite sample format Q8.7.
pub const SAMPLE_BITS: u32 = 7;

/// The largest sprite sample: grey level 255 in Q8.7.
pub const SAMPLE_MAX: i32 = 255 << SAMPLE_BITS;

/// Fractional bits of the unit-scale format Q2.13 (polygon vertices, shadow).
pub const UNIT_BITS: u32 = 13;

/// 1.0 in Q2.13.
pub const UNIT: i32 = 1 << UNIT_BITS;

/// Alpha of an opaque pixel.
pub const ALPHA_ONE: u16 = 256;

/// `v / 2^s` rounded to nearest (ties towards +∞). `s` must be in `1..=62`.
#[inline]
pub const fn round_shift_i64(v: i64, s: u32) -> i64 {
    (v + (1 << (s - 1))) >> s
}

/// `v / 2^s` rounded to nearest (ties towards +∞) in `i32`. `s` in `1..=30`;
/// the caller bounds `v` so that `v + 2^(s-1)` does not overflow.
#[inline]
pub const fn round_shift(v: i32, s: u32) -> i32 {
    (v + (1 << (s - 1))) >> s
}

/// Saturate to `0..=255`.
#[inline]
pub const fn sat_u8(v: i32) -> u8 {
    if v < 0 {
        0
    } else if v > 255 {
        255
    } else {
        v as u8
    }
}

/// Saturate to the `i16` range.
#[inline]
pub const fn sat_i16(v: i32) -> i16 {
    if v < i16::MIN as i32 {
        i16::MIN
    } else if v > i16::MAX as i32 {
        i16::MAX
    } else {
        v as i16
    }
}

/// Saturate an `i64` to the `i32` range.
#[inline]
pub const fn sat_i32(v: i64) -> i32 {
    if v < i32::MIN as i64 {
        i32::MIN
    } else if v > i32::MAX as i64 {
        i32::MAX
    } else {
        v as i32
    }
}

/// `n / d` rounded to nearest, ties away from zero. `d` must be positive;
/// `|n| + d/2` must not overflow (callers use `i128` operands well inside it).
/// Operands inside `±2^62` are divided in `i64` (the same integers, a
/// hardware division instead of a 128-bit one): `|n| + d/2 < 2^63`.
#[inline]
pub const fn div_round_i128(n: i128, d: i128) -> i128 {
    const LIM: i128 = 1 << 62;
    if n > -LIM && n < LIM && d < LIM {
        let (n, d) = (n as i64, d as i64);
        return if n >= 0 {
            (n + d / 2) / d
        } else {
            -((-n + d / 2) / d)
        } as i128;
    }
    if n >= 0 {
        (n + d / 2) / d
    } else {
        -((-n + d / 2) / d)
    }
}

/// `a · b` for Q15.16 operands, rounded, saturated.
#[inline]
pub const fn mul_q16(a: i32, b: i32) -> i32 {
    sat_i32(round_shift_i64(a as i64 * b as i64, 16))
}

/// `a / b` for Q15.16 operands, rounded, saturated; `None` when `b == 0`.
#[inline]
pub const fn div_q16(a: i32, b: i32) -> Option<i32> {
    if b == 0 {
        return None;
    }
    let (n, d) = if b < 0 {
        (-((a as i128) << 16), -(b as i128))
    } else {
        ((a as i128) << 16, b as i128)
    };
    let q = div_round_i128(n, d);
    Some(if q > i32::MAX as i128 {
        i32::MAX
    } else if q < i32::MIN as i128 {
        i32::MIN
    } else {
        q as i32
    })
}

/// The whole-frame part of a time (floor).
#[inline]
pub const fn time_floor(t: Time) -> i64 {
    t >> 16
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `div_round_i128` in 128 bits only, as it was before the `i64` path.
    fn div_round_wide(n: i128, d: i128) -> i128 {
        if n >= 0 {
            (n + d / 2) / d
        } else {
            -((-n + d / 2) / d)
        }
    }

    #[test]
    fn division_in_i64_gives_the_i128_quotient() {
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let edge = [1i128, 2, 3, (1 << 62) - 1, 1 << 62, (1 << 62) + 1, 1 << 70];
        for i in 0..50_000u32 {
            let r = next();
            // Magnitudes of every size, the edges of the i64 path included.
            let n = if i % 8 == 0 {
                edge[(r % 7) as usize] * if r & 8 == 0 { 1 } else { -1 } - ((r >> 4) % 3) as i128
            } else {
                (next() as i64 as i128) >> (r % 64) << (r % 9)
            };
            let d = if i % 5 == 0 {
                edge[(r >> 8) as usize % 7] + ((r >> 12) % 2) as i128
            } else {
                1 + ((next() >> (r % 63)) as i128)
            };
            assert_eq!(div_round_i128(n, d), div_round_wide(n, d), "{n} / {d}");
        }
    }

    #[test]
    fn rounding_is_to_nearest_ties_up() {
        assert_eq!(round_shift(3, 1), 2); // 1.5 -> 2
        assert_eq!(round_shift(-3, 1), -1); // -1.5 -> -1
        assert_eq!(round_shift(5, 2), 1); // 1.25 -> 1
        assert_eq!(round_shift(7, 2), 2); // 1.75 -> 2
        assert_eq!(round_shift_i64(-7, 2), -2);
    }

    #[test]
    fn saturation_never_wraps() {
        assert_eq!(sat_u8(-1), 0);
        assert_eq!(sat_u8(256), 255);
        assert_eq!(sat_u8(i32::MAX), 255);
        assert_eq!(sat_i16(40000), i16::MAX);
        assert_eq!(sat_i16(-40000), i16::MIN);
        assert_eq!(sat_i32(i64::MAX), i32::MAX);
        assert_eq!(mul_q16(i32::MAX, i32::MAX), i32::MAX);
    }

    #[test]
    fn q16_mul_div_within_half_lsb() {
        let vals = [-5.75f64, -1.0, -0.3, 0.0, 0.001, 0.5, 1.0, 3.25, 1000.125];
        for &a in &vals {
            for &b in &vals {
                let qa = (a * 65536.0).round() as i32;
                let qb = (b * 65536.0).round() as i32;
                let exact = qa as f64 * qb as f64 / 65536.0;
                if exact.abs() < 2e9 {
                    assert!((mul_q16(qa, qb) as f64 - exact).abs() <= 0.5, "{a}*{b}");
                } else {
                    let sat = if exact > 0.0 { i32::MAX } else { i32::MIN };
                    assert_eq!(mul_q16(qa, qb), sat, "{a}*{b} saturates");
                }
                if qb != 0 {
                    let exact = qa as f64 * 65536.0 / qb as f64;
                    let got = div_q16(qa, qb).unwrap() as f64;
                    if exact.abs() < 2e9 {
                        assert!((got - exact).abs() <= 0.5, "{a}/{b}");
                    }
                }
            }
        }
        assert_eq!(div_q16(1, 0), None);
    }
}
