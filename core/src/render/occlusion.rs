//! Occlusion masking: static pixels of the pack's occlusion map (gantries,
//! lamp posts, signs) stay in front of every vehicle. Both per-plane paths
//! mark them in the alpha row with −1, and a marked pixel is never sampled
//! or written.

use crate::pack::ScenePack;

/// Alpha of a static pixel in a row: left untouched.
pub(crate) const STATIC: i32 = -1;

/// Set `alpha[i] = STATIC` where pixel `x0 + i` of row `y` of a plane
/// subsampled by `2^s` lies on a static luma pixel: the plane pixel's first
/// luma column and row (`x << s`, `y << s`). The occlusion row's bytes
/// under the span are read eight at a time as one little-endian `u64`
/// (bit `k` of the word is luma column `base + k`); a zero word (most:
/// few rows have static pixels under a given window) is skipped, and of
/// the others only the set bits are visited.
pub(crate) fn mark_static(pack: &ScenePack<'_>, s: u32, y: usize, x0: usize, alpha: &mut [i32]) {
    if let Some(bits) = pack.occlusion_row(y << s) {
        scan(bits, pack.width(), s, x0, alpha);
    }
}

/// [`mark_static`] on one packed occlusion row `bits` of `fw` luma columns.
#[inline(always)]
fn scan(bits: &[u8], fw: usize, s: u32, x0: usize, alpha: &mut [i32]) {
    let n = alpha.len();
    let lx0 = x0 << s;
    let lx1 = ((x0 + n) << s).min(fw);
    if lx0 >= lx1 {
        return;
    }
    let j0 = lx0 / 8;
    let Some(span) = bits.get(j0..lx1.div_ceil(8).min(bits.len())) else {
        return;
    };
    // Set bits of `m` (luma columns `base + k`) that are a plane pixel's
    // first column inside `lx0..lx1`.
    let mut mark = |base: usize, mut m: u64| {
        while m != 0 {
            let lx = base + m.trailing_zeros() as usize;
            m &= m - 1;
            if lx >= lx0 && lx < lx1 && lx & ((1 << s) - 1) == 0 {
                if let Some(a) = alpha.get_mut((lx >> s) - x0) {
                    *a = STATIC;
                }
            }
        }
    };
    let (words, tail) = span.as_chunks::<8>();
    for (w, b) in words.iter().enumerate() {
        let m = u64::from_le_bytes(*b);
        if m != 0 {
            mark(8 * (j0 + 8 * w), m);
        }
    }
    let t0 = j0 + 8 * words.len();
    for (t, &b) in tail.iter().enumerate() {
        if b != 0 {
            mark(8 * (t0 + t), b as u64);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testpack::Lcg;

    /// The word scan marks exactly the pixels the bit-by-bit definition
    /// does, for random occlusion rows, spans and subsampling shifts.
    #[test]
    fn marks_match_the_bit_by_bit_definition() {
        // The definition, on one packed row of `fw` luma columns.
        fn reference(bits: &[u8], fw: usize, s: u32, x0: usize, alpha: &mut [i32]) {
            for (i, a) in alpha.iter_mut().enumerate() {
                let lx = (x0 + i) << s;
                if lx < fw && (bits[lx / 8] >> (lx % 8)) & 1 != 0 {
                    *a = STATIC;
                }
            }
        }
        let mut rng = Lcg(0x0cc1);
        for round in 0..3000 {
            let fw = 1 + (rng.next() % 300) as usize;
            let mut bits = [0u8; 40];
            let stride = fw.div_ceil(8);
            for b in bits[..stride].iter_mut() {
                *b = match rng.next() % 4 {
                    0 => rng.next() as u8,
                    1 => 0xff,
                    _ => 0,
                };
            }
            let s = (round % 3) as u32;
            let pw = fw.div_ceil(1 << s);
            let x0 = (rng.next() as usize) % (pw + 2);
            let n = (rng.next() as usize) % 90;
            let mut a = [5i32; 90];
            let mut b = [5i32; 90];
            let fill = |a: &mut [i32]| a.iter_mut().enumerate().for_each(|(i, v)| *v = i as i32);
            fill(&mut a);
            fill(&mut b);
            reference(&bits[..stride], fw, s, x0, &mut a[..n]);
            scan(&bits[..stride], fw, s, x0, &mut b[..n]);
            assert_eq!(a, b, "round {round}: fw {fw} s {s} x0 {x0} n {n}");
        }
    }
}
