//! Binary morphology on `bool` masks with a square structuring element.
//!
//! Shared by the occlusion map (speckle removal) and the automatic mask
//! proposal. The element is the `(2r+1) x (2r+1)` square; pixels outside the
//! image are *ignored* (neither set nor unset), so erosion does not eat the
//! border and dilation does not grow from it. Separable (rows then columns),
//! so the cost is `O(w * h * r)`. A radius of 0 is the identity.

/// Erosion: a pixel stays set only if every in-bounds pixel of its square is set.
pub fn erode(mask: &[bool], w: usize, h: usize, radius: usize) -> Vec<bool> {
    filter(mask, w, h, radius, true)
}

/// Dilation: a pixel becomes set if any in-bounds pixel of its square is set.
pub fn dilate(mask: &[bool], w: usize, h: usize, radius: usize) -> Vec<bool> {
    filter(mask, w, h, radius, false)
}

/// Opening (erode, then dilate): removes set specks smaller than the square.
pub fn open(mask: &[bool], w: usize, h: usize, radius: usize) -> Vec<bool> {
    dilate(&erode(mask, w, h, radius), w, h, radius)
}

/// Closing (dilate, then erode): fills unset holes smaller than the square.
pub fn close(mask: &[bool], w: usize, h: usize, radius: usize) -> Vec<bool> {
    erode(&dilate(mask, w, h, radius), w, h, radius)
}

/// Separable min (`all == true`) or max filter. A mask whose length is not
/// `w * h` is returned unchanged (no panic on bad input).
fn filter(mask: &[bool], w: usize, h: usize, radius: usize, all: bool) -> Vec<bool> {
    if radius == 0 || w == 0 || h == 0 || mask.len() != w * h {
        return mask.to_vec();
    }
    // `all`: result is set iff no unset pixel in range; otherwise iff any set.
    let hit = |v: bool| if all { !v } else { v };
    let mut tmp = vec![false; w * h];
    for y in 0..h {
        let row = &mask[y * w..(y + 1) * w];
        // Prefix counts of "hit" pixels in the row.
        let mut pre = vec![0u32; w + 1];
        for x in 0..w {
            pre[x + 1] = pre[x] + u32::from(hit(row[x]));
        }
        for x in 0..w {
            let lo = x.saturating_sub(radius);
            let hi = (x + radius + 1).min(w);
            let any_hit = pre[hi] - pre[lo] > 0;
            tmp[y * w + x] = if all { !any_hit } else { any_hit };
        }
    }
    let mut out = vec![false; w * h];
    let mut pre = vec![0u32; h + 1];
    for x in 0..w {
        for y in 0..h {
            pre[y + 1] = pre[y] + u32::from(hit(tmp[y * w + x]));
        }
        for y in 0..h {
            let lo = y.saturating_sub(radius);
            let hi = (y + radius + 1).min(h);
            let any_hit = pre[hi] - pre[lo] > 0;
            out[y * w + x] = if all { !any_hit } else { any_hit };
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_removes_speck_close_fills_hole() {
        let (w, h) = (9, 9);
        let mut m = vec![false; w * h];
        m[4 * w + 4] = true;
        assert!(open(&m, w, h, 1).iter().all(|&v| !v));
        let mut full = vec![true; w * h];
        full[4 * w + 4] = false;
        assert!(close(&full, w, h, 1).iter().all(|&v| v));
        // A 3x3 block survives opening unchanged; border is not eroded.
        let all = vec![true; w * h];
        assert_eq!(erode(&all, w, h, 1), all);
        let mut b = vec![false; w * h];
        for y in 2..5 {
            for x in 2..5 {
                b[y * w + x] = true;
            }
        }
        assert_eq!(open(&b, w, h, 1), b);
    }
}
