//! Binary morphology on `u8` masks (0 or 1 per pixel) with a square
//! `(2r+1)^2` element, separable, written for speed: the detector runs it
//! on every frame. Pixels outside the image are ignored (neither set nor
//! unset), as in [`crate::analysis::morph`], whose results these match.

/// Reusable scratch rows for the operators.
#[derive(Default, Debug, Clone)]
pub struct Scratch {
    tmp: Vec<u8>,
    out: Vec<u8>,
}

/// Dilation of `m` (`w x h`, values 0/1) in place.
pub fn dilate(m: &mut [u8], w: usize, h: usize, r: usize, s: &mut Scratch) {
    filter(m, w, h, r, s, false);
}

/// Erosion of `m` in place.
pub fn erode(m: &mut [u8], w: usize, h: usize, r: usize, s: &mut Scratch) {
    filter(m, w, h, r, s, true);
}

/// Opening (erode, then dilate): removes set parts thinner than `2r+1`.
pub fn open(m: &mut [u8], w: usize, h: usize, r: usize, s: &mut Scratch) {
    erode(m, w, h, r, s);
    dilate(m, w, h, r, s);
}

/// Closing (dilate, then erode): fills gaps thinner than `2r+1`.
pub fn close(m: &mut [u8], w: usize, h: usize, r: usize, s: &mut Scratch) {
    dilate(m, w, h, r, s);
    erode(m, w, h, r, s);
}

/// Separable min (`min == true`) or max filter over a `2r+1` window,
/// ignoring out-of-image pixels.
fn filter(m: &mut [u8], w: usize, h: usize, r: usize, s: &mut Scratch, min: bool) {
    if r == 0 || w == 0 || h == 0 || m.len() != w * h {
        return;
    }
    s.tmp.resize(w * h, 0);
    // Rows: combine the row with itself shifted by -r..=r (each shift a
    // whole-slice operation, which vectorises); out-of-row pixels ignored.
    for y in 0..h {
        let src = &m[y * w..(y + 1) * w];
        let dst = &mut s.tmp[y * w..(y + 1) * w];
        dst.copy_from_slice(src);
        for k in 1..=r.min(w - 1) {
            // dst[x] op= src[x + k] for x < w - k; dst[x] op= src[x - k] for x >= k.
            let (head, tail) = (&mut dst[..w - k], &src[k..]);
            if min {
                head.iter_mut().zip(tail).for_each(|(d, &v)| *d &= v);
            } else {
                head.iter_mut().zip(tail).for_each(|(d, &v)| *d |= v);
            }
            let (head, tail) = (&mut dst[k..], &src[..w - k]);
            if min {
                head.iter_mut().zip(tail).for_each(|(d, &v)| *d &= v);
            } else {
                head.iter_mut().zip(tail).for_each(|(d, &v)| *d |= v);
            }
        }
    }
    // Columns: combine whole rows at once (vectorises).
    s.out.resize(w * h, 0);
    for y in 0..h {
        let lo = y.saturating_sub(r);
        let hi = (y + r + 1).min(h);
        let dst = &mut s.out[y * w..(y + 1) * w];
        dst.copy_from_slice(&s.tmp[lo * w..(lo + 1) * w]);
        for yy in lo + 1..hi {
            let row = &s.tmp[yy * w..(yy + 1) * w];
            if min {
                dst.iter_mut().zip(row).for_each(|(d, &v)| *d &= v);
            } else {
                dst.iter_mut().zip(row).for_each(|(d, &v)| *d |= v);
            }
        }
    }
    m.copy_from_slice(&s.out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::morph;

    #[test]
    fn matches_the_reference_morphology() {
        let (w, h) = (23, 17);
        let mut seed = 5u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 61) < 3
        };
        let mask: Vec<bool> = (0..w * h).map(|_| next()).collect();
        let m8: Vec<u8> = mask.iter().map(|&b| u8::from(b)).collect();
        let mut s = Scratch::default();
        for r in 0..3 {
            let mut a = m8.clone();
            dilate(&mut a, w, h, r, &mut s);
            let b: Vec<u8> = morph::dilate(&mask, w, h, r)
                .iter()
                .map(|&b| u8::from(b))
                .collect();
            assert_eq!(a, b, "dilate r {r}");
            let mut a = m8.clone();
            erode(&mut a, w, h, r, &mut s);
            let b: Vec<u8> = morph::erode(&mask, w, h, r)
                .iter()
                .map(|&b| u8::from(b))
                .collect();
            assert_eq!(a, b, "erode r {r}");
            let mut a = m8.clone();
            close(&mut a, w, h, r, &mut s);
            let b: Vec<u8> = morph::close(&mask, w, h, r)
                .iter()
                .map(|&b| u8::from(b))
                .collect();
            assert_eq!(a, b, "close r {r}");
        }
    }
}
