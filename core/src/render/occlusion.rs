//! Occlusion masking: static pixels of the pack's occlusion map (gantries,
//! lamp posts, signs) stay in front of every vehicle. Both per-plane paths
//! mark them in the alpha row with −1, and a marked pixel is never sampled
//! or written.

use crate::pack::ScenePack;

/// Alpha of a static pixel in a row: left untouched.
pub(crate) const STATIC: i32 = -1;

/// Set `alpha[i] = STATIC` where pixel `x0 + i` of row `y` of a plane
/// subsampled by `2^s` lies on a static luma pixel: the plane pixel's first
/// luma column and row (`x << s`, `y << s`). Only the non-zero bytes of the
/// occlusion row's span are looked at: most rows have no static pixel under
/// a given window.
pub(crate) fn mark_static(pack: &ScenePack<'_>, s: u32, y: usize, x0: usize, alpha: &mut [i32]) {
    let Some(bits) = pack.occlusion_row(y << s) else {
        return;
    };
    let fw = pack.width();
    let n = alpha.len();
    let lx0 = x0 << s;
    let lx1 = ((x0 + n) << s).min(fw);
    if lx0 >= lx1 {
        return;
    }
    for (j, &b) in bits.iter().enumerate().take(lx1.div_ceil(8)).skip(lx0 / 8) {
        if b == 0 {
            continue;
        }
        for k in 0..8 {
            let lx = 8 * j + k;
            // Only luma columns that are a plane pixel's first column count.
            if (b >> k) & 1 != 0 && lx >= lx0 && lx < lx1 && lx & ((1 << s) - 1) == 0 {
                alpha[(lx >> s) - x0] = STATIC;
            }
        }
    }
}
