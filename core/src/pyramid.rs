//! The mip pyramid of a vehicle's appearance model (pack version 4, vehicle
//! flag [`crate::pack::VFLAG_PYRAMID`]): levels `1..=N` of the mean and the
//! basis, each a smaller appearance model that the renderer draws through
//! the same [`crate::pack::VehicleView`] as level 0.
//!
//! Reconstruction is linear, so a linear downsampling `D` of the model gives
//! `D(mean + Σ c_k b_k) = D(mean) + Σ c_k D(b_k)`: the stored weights work
//! at every level, and the coefficient track, scales and eigenvalues are
//! shared.
//!
//! Level `L` of a part of `W × H` elements is `W_L × H_L`, `W_L =
//! ⌈W / 2^L⌉` ([`level_size`]; each plane of the layout at the level's
//! common size, as at level 0). Element `(j, r)` of the level is the area
//! average of the level-0 part over the rectangle `[j·W/W_L, (j+1)·W/W_L) ×
//! [r·H/H_L, (r+1)·H/H_L)` (level-0 pixel edges): for even sizes exactly the
//! `2^L × 2^L` box, for odd sizes a box of `W/W_L` pixels, so that the
//! level's pixel centres `(j + ½)·W/W_L − ½` lie where the renderer's
//! centre-aligned mapping ([`crate::resample::mapping`]) puts them: a
//! window drawn from level `L` samples the same positions of the vehicle
//! as from level 0 (no half-pixel shift). The polygon is not an image: its
//! `2·nv` elements are copied unchanged into every level.
//!
//! Quantisation: a level's value is the exact integer area sum of the
//! stored level-0 values divided once, rounded to nearest (half away from
//! zero), saturated to the stored type (`i16`; `−127..=127` for an `i8`
//! basis): the same Q format as level 0 (Q8.7 sprite, Q2.13 shadow and
//! polygon), and as an average it never leaves the level-0 range. Bound:
//! `|value| ≤ 2^15`, the overlap weights of one level element sum to
//! `W · H ≤ 2^20`, so the sum stays below `2^35` in `i64`.
//!
//! A level's reconstruction sum is bounded like level 0's (every level's
//! [`crate::appearance::accumulator_bound`] is checked by
//! [`crate::pack::ScenePack::parse`]).

use crate::fixed::PIXEL;
use crate::frame::Layout;
use crate::trajectory::Window;

/// Most pyramid levels above level 0 a pack may store.
pub const MAX_LEVELS: usize = 8;

/// The default of how much larger than the window a level must stay, in
/// both axes, to be drawn, Q4 (16 = 1×): 1.5×, which cost no measurable
/// PSNR on either footage clip where 1× cost 0.52 dB on one (see
/// docs/performance.md "Mip pyramid" for the measured trade).
pub const DEFAULT_MARGIN_Q4: u16 = 24;

/// Size of level `level` of a `w × h` part: `⌈w / 2^L⌉ × ⌈h / 2^L⌉` (at
/// least 1 × 1 for a non-empty part).
pub const fn level_size(w: usize, h: usize, level: usize) -> (usize, usize) {
    let d = 1usize << level;
    (w.div_ceil(d), h.div_ceil(d))
}

/// Elements of level `level` of an appearance vector: the polygon (`2·nv`),
/// every plane of `layout` at the level's common size, and a shadow map
/// at that size when `shadow`.
pub fn level_elements(
    layout: Layout,
    common: (usize, usize),
    vertices: usize,
    shadow: bool,
    level: usize,
) -> usize {
    let (w, h) = level_size(common.0, common.1, level);
    let mut n = 2 * vertices;
    for p in 0..layout.planes() {
        let (pw, ph) = layout.plane_size(p, w, h);
        n += pw * ph;
    }
    if shadow {
        n += w * h;
    }
    n
}

/// Overlap of level-0 pixel `i` with level element `j` when `src` pixels
/// are averaged into `dst` (`dst ≤ src`), in units of `1/dst` pixel: the
/// element covers `[j·src, (j+1)·src)`, the pixel `[i·dst, (i+1)·dst)`.
/// The overlaps of one element sum to `src`.
#[inline]
fn overlap(i: usize, j: usize, src: usize, dst: usize) -> i64 {
    let lo = (j * src).max(i * dst);
    let hi = ((j + 1) * src).min((i + 1) * dst);
    hi.saturating_sub(lo) as i64
}

/// Area-average the `src.0 × src.1` part read by `read(index)` into the
/// `dst.0 × dst.1` part given to `write(index, value)`, row-major, each
/// value rounded to nearest and clamped to `lo..=hi` (see the module docs).
/// `dst` must not exceed `src` in either axis (a level is never larger).
pub fn downsample(
    src: (usize, usize),
    dst: (usize, usize),
    (lo, hi): (i32, i32),
    read: impl Fn(usize) -> i32,
    mut write: impl FnMut(usize, i32),
) {
    let (sw, sh) = src;
    let (dw, dh) = dst;
    if dw == 0 || dh == 0 || sw < dw || sh < dh {
        return;
    }
    let den = (sw * sh) as i64;
    for r in 0..dh {
        // Level-0 rows the element's rectangle touches.
        let (y0, y1) = ((r * sh) / dh, ((r + 1) * sh).div_ceil(dh));
        for j in 0..dw {
            let (x0, x1) = ((j * sw) / dw, ((j + 1) * sw).div_ceil(dw));
            let mut sum = 0i64;
            for y in y0..y1.min(sh) {
                let oy = overlap(y, r, sh, dh);
                for x in x0..x1.min(sw) {
                    sum += read(y * sw + x) as i64 * overlap(x, j, sw, dw) * oy;
                }
            }
            let q = crate::fixed::div_round_i128(sum as i128, den as i128) as i64;
            write(r * dw + j, q.clamp(lo as i64, hi as i64) as i32);
        }
    }
}

/// Level `level` of a whole appearance vector (layout order: polygon,
/// planes, shadow) of a `common`-sized model: `read(e)` gives level-0
/// element `e`, `write(e, value)` takes level element `e`; values clamped
/// to `range`. Level 0 copies.
#[allow(clippy::too_many_arguments)]
pub fn downsample_vector(
    layout: Layout,
    common: (usize, usize),
    vertices: usize,
    shadow: bool,
    level: usize,
    range: (i32, i32),
    read: impl Fn(usize) -> i32,
    mut write: impl FnMut(usize, i32),
) {
    let (lw, lh) = level_size(common.0, common.1, level);
    for e in 0..2 * vertices {
        write(e, read(e));
    }
    let (mut s, mut d) = (2 * vertices, 2 * vertices);
    let mut parts = [((0, 0), (0, 0)); 4];
    let mut n = 0;
    for (p, part) in parts.iter_mut().enumerate().take(layout.planes()) {
        *part = (
            layout.plane_size(p, common.0, common.1),
            layout.plane_size(p, lw, lh),
        );
        n += 1;
    }
    if shadow {
        parts[n] = (common, (lw, lh));
        n += 1;
    }
    for &(src, dst) in &parts[..n] {
        downsample(src, dst, range, |i| read(s + i), |i, v| write(d + i, v));
        s += src.0 * src.1;
        d += dst.0 * dst.1;
    }
}

/// The pyramid level to draw a `common`-sized model into `window` when
/// `levels` levels above 0 are stored: the largest `L ≤ levels` whose
/// luma size is still at least `margin_q4 / 16` times the window's in both
/// axes (`16·W_L ≥ margin·ww`, Q15.16 compared exactly in `i64`: `|ww| <
/// 2^31`, margin `< 2^16`), so a level is never magnified. 0 when no level
/// is small enough, or without levels.
pub fn choose_level(
    common: (usize, usize),
    window: &Window,
    levels: usize,
    margin_q4: u16,
) -> usize {
    let m = margin_q4.max(16) as i64;
    let (ww, wh) = (window.width() as i64 * m, window.height() as i64 * m);
    let mut best = 0;
    for l in 1..=levels.min(MAX_LEVELS) {
        let (w, h) = level_size(common.0, common.1, l);
        let one = 16 * PIXEL as i64;
        if (w as i64) * one < ww || (h as i64) * one < wh {
            break;
        }
        best = l;
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_halve_rounding_up() {
        assert_eq!(level_size(8, 6, 1), (4, 3));
        assert_eq!(level_size(9, 5, 1), (5, 3));
        assert_eq!(level_size(9, 5, 2), (3, 2));
        assert_eq!(level_size(3, 2, 4), (1, 1));
    }

    #[test]
    fn even_sizes_are_the_plain_box_and_odd_ones_keep_the_sum() {
        // 4 × 2 → 2 × 1: each element the mean of its 2 × 2 block.
        let src = [10, 20, 30, 41, 50, 60, 70, 80];
        let mut out = [0; 2];
        downsample((4, 2), (2, 1), (-1000, 1000), |i| src[i], |i, v| out[i] = v);
        assert_eq!(out, [35, 55]); // (10+20+50+60)/4, (30+41+70+80)/4 = 55.25
                                   // A constant stays constant at any size.
        let mut out = [0; 6];
        downsample((5, 3), (3, 2), (-1000, 1000), |_| -77, |i, v| out[i] = v);
        assert_eq!(out, [-77; 6]);
        // 3 → 2: element 0 covers [0, 1.5): 2/3 of pixel 0, 1/3 of pixel 1.
        let src = [30, 60, 90];
        let mut out = [0; 2];
        downsample((3, 1), (2, 1), (-1000, 1000), |i| src[i], |i, v| out[i] = v);
        assert_eq!(out, [40, 80]);
    }

    #[test]
    fn rounding_is_to_nearest_and_clamped() {
        let src = [1, 2, -1, -2];
        let mut out = [0; 2];
        downsample((2, 2), (1, 2), (-1000, 1000), |i| src[i], |i, v| out[i] = v);
        assert_eq!(out, [2, -2]); // 1.5 → 2, −1.5 → −2 (half away from zero)
        let mut out = [0; 1];
        downsample((2, 1), (1, 1), (-127, 127), |_| 500, |i, v| out[i] = v);
        assert_eq!(out, [127]);
    }

    #[test]
    fn the_level_is_the_largest_not_smaller_than_the_window() {
        let win = |w: i32, h: i32| Window {
            x0: 0,
            y0: 0,
            x1: w << 16,
            y1: h << 16,
        };
        assert_eq!(choose_level((80, 40), &win(80, 40), 3, 16), 0);
        assert_eq!(choose_level((80, 40), &win(40, 20), 3, 16), 1);
        assert_eq!(choose_level((80, 40), &win(41, 20), 3, 16), 0);
        assert_eq!(choose_level((80, 40), &win(10, 5), 3, 16), 3);
        assert_eq!(choose_level((80, 40), &win(10, 5), 2, 16), 2);
        assert_eq!(choose_level((80, 40), &win(3, 2), 0, 16), 0);
        // A margin of 1.5: level 1 (40 × 20) needs a window of 26.7 × 13.3.
        assert_eq!(choose_level((80, 40), &win(27, 13), 3, 24), 0);
        assert_eq!(choose_level((80, 40), &win(26, 13), 3, 24), 1);
        // Below 1× counts as 1×.
        assert_eq!(choose_level((80, 40), &win(40, 20), 3, 0), 1);
    }
}
