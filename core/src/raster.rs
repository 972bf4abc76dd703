//! Polygon rasterisation to a soft-edged alpha row, clipped to the frame.
//!
//! Coverage of pixel `[x, x+1) × [y, y+1)` is measured on [`SUBROWS`]
//! sub-scanlines at `y + (i + ½)/SUBROWS`; along each the covered length is
//! exact (Q15.16), so edges are anti-aliased over one pixel with no seam. The
//! fill rule is even-odd, which also gives a defined result for the
//! self-intersecting polygons a PCA reconstruction can produce.

use crate::fixed::ALPHA_ONE;
use crate::pack::MAX_VERTICES;
use heapless::Vec;

/// Sub-scanlines per pixel row.
pub const SUBROWS: i64 = 16;

/// Alpha (0..=256) of pixels `x0..x0 + out.len()` of row `y` for the polygon
/// `poly` (vertices in Q15.16 px of the plane being drawn). `out` is
/// overwritten.
///
/// Accumulator bound: each sub-scanline adds at most `2^16` per pixel, so 16
/// of them sum to at most `2^20`, well inside `i32`.
///
/// Work per row is linear in the edges and the width, not their product:
/// the edges that cross the row are picked once, and the covered lengths
/// are added as a difference array (exact integer sums, so the same alpha as
/// adding every pixel of every span) then summed once.
pub fn coverage_row(poly: &[(i32, i32)], y: i64, x0: i64, out: &mut [i32]) {
    for o in out.iter_mut() {
        *o = 0;
    }
    let n = poly.len().min(MAX_VERTICES);
    if n < 3 || out.is_empty() {
        return;
    }
    let x_end = x0 + out.len() as i64;
    // Sub-scanline `s` is at Q16 y + (s + 1/2)/16 = (y << 16) + (2s + 1)·2^11.
    let ys_first = (y << 16) + (1 << 16) / (2 * SUBROWS);
    let ys_last = (y << 16) + ((2 * SUBROWS - 1) << 16) / (2 * SUBROWS);
    // Edges with a crossing on some sub-scanline of this row: the crossing
    // test `(ay ≤ ys) ≠ (by ≤ ys)` holds for ys in [min(ay,by), max(ay,by)).
    let mut edges: Vec<(i32, i32, i32, i32), MAX_VERTICES> = Vec::new();
    let mut prev = poly[n - 1];
    for &v in &poly[..n] {
        let (a, b) = (prev, v);
        prev = v;
        let (lo, hi) = if a.1 <= b.1 { (a.1, b.1) } else { (b.1, a.1) };
        if (lo as i64) <= ys_last && (hi as i64) > ys_first {
            let _ = edges.push((a.0, a.1, b.0, b.1)); // ≤ n ≤ MAX_VERTICES
        }
    }
    if edges.len() < 2 {
        return;
    }
    if edges.len() == 2 {
        // The common case (a convex outline away from its top and bottom
        // vertices): two edges. A closed outline crosses every line an even
        // number of times, so on each sub-scanline both cross or neither;
        // the pair is the span. The same crossings, sorted, as below.
        let (e0, e1) = (edges[0], edges[1]);
        for s in 0..SUBROWS {
            let ys = (y << 16) + ((2 * s + 1) << 16) / (2 * SUBROWS);
            if let (Some(a), Some(b)) = (crossing(e0, ys), crossing(e1, ys)) {
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                add_span(a, b, x0, x_end, out);
            }
        }
        prefix_alpha(out);
        return;
    }
    for s in 0..SUBROWS {
        // Sub-scanline position, Q16: y + (s + 1/2) / 16.
        let ys = (y << 16) + ((2 * s + 1) << 16) / (2 * SUBROWS);
        let mut xs: Vec<i64, MAX_VERTICES> = Vec::new();
        for &e in edges.iter() {
            if let Some(x) = crossing(e, ys) {
                // At most one crossing per edge, n ≤ MAX_VERTICES: never full.
                let _ = xs.push(x);
            }
        }
        // Insertion sort: a handful of crossings.
        for i in 1..xs.len() {
            let mut j = i;
            while j > 0 && xs[j - 1] > xs[j] {
                xs.swap(j - 1, j);
                j -= 1;
            }
        }
        for pair in xs.chunks_exact(2) {
            add_span(pair[0], pair[1], x0, x_end, out);
        }
    }
    prefix_alpha(out);
}

/// Where edge `(ax, ay, bx, by)` (Q15.16) crosses the sub-scanline at `ys`
/// (Q16), if it does: `(ay ≤ ys) ≠ (by ≤ ys)`.
#[inline(always)]
fn crossing((ax, ay, bx, by): (i32, i32, i32, i32), ys: i64) -> Option<i64> {
    let (ax, ay, bx, by) = (ax as i64, ay as i64, bx as i64, by as i64);
    if (ay <= ys) == (by <= ys) {
        return None;
    }
    let (dx, dy, t) = (bx - ax, by - ay, ys - ay);
    // Truncating division either way; i64 when |dx·t| < 2^62,
    // else |dx·t| < 2^33 · 2^33 in i128.
    Some(
        if dx.unsigned_abs() < 1 << 31 && t.unsigned_abs() < 1 << 31 {
            ax + dx * t / dy
        } else {
            ax + (dx as i128 * t as i128 / dy as i128) as i64
        },
    )
}

/// Prefix sum of the difference array: the covered length per pixel, as
/// alpha.
#[inline(always)]
fn prefix_alpha(out: &mut [i32]) {
    let mut run = 0i32;
    for o in out.iter_mut() {
        run += *o;
        // Σ ≤ 2^20 → alpha in 0..=256, rounded.
        *o = ((run + (1 << 11)) >> 12).min(ALPHA_ONE as i32);
    }
}

/// Add the covered length of `[a, b)` (Q16 px) to the pixels it overlaps, as
/// differences: pixel `i`'s length is `Σ_{k ≤ i} out[k]`. Every prefix is a
/// partial coverage sum, so it stays within the `2^20` bound; single entries
/// are sums of at most 16 · 3 terms of magnitude ≤ `2^17`.
fn add_span(a: i64, b: i64, x0: i64, x_end: i64, out: &mut [i32]) {
    let a = a.max(x0 << 16);
    let b = b.min(x_end << 16);
    if b <= a {
        return;
    }
    let first = (a >> 16) - x0;
    let last = ((b - 1) >> 16) - x0;
    let len = out.len() as i64;
    let mut add = |i: i64, v: i32| {
        if i < len {
            out[i as usize] += v;
        }
    };
    if first == last {
        let v = (b - a) as i32;
        add(first, v);
        add(first + 1, -v);
        return;
    }
    let head = (((first + x0 + 1) << 16) - a) as i32;
    let tail = (b - ((last + x0) << 16)) as i32;
    add(first, head);
    add(first + 1, (1 << 16) - head);
    add(last, tail - (1 << 16));
    add(last + 1, -tail);
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    fn px(x: f64, y: f64) -> (i32, i32) {
        ((x * 65536.0) as i32, (y * 65536.0) as i32)
    }

    fn ascii(poly: &[(i32, i32)], w: usize, h: usize) -> [[u8; 8]; 6] {
        let mut art = [[b'.'; 8]; 6];
        let mut row = [0i32; 8];
        for y in 0..h {
            coverage_row(poly, y as i64, 0, &mut row[..w]);
            for x in 0..w {
                art[y][x] = match row[x] {
                    0 => b'.',
                    256 => b'#',
                    _ => b'+',
                };
            }
        }
        art
    }

    #[test]
    fn axis_aligned_square_on_pixel_grid_is_exact() {
        let sq = [px(1.0, 1.0), px(5.0, 1.0), px(5.0, 4.0), px(1.0, 4.0)];
        let art = ascii(&sq, 8, 6);
        let want: [&[u8; 8]; 6] = [
            b"........",
            b".####...",
            b".####...",
            b".####...",
            b"........",
            b"........",
        ];
        for y in 0..6 {
            assert_eq!(&art[y], want[y], "row {y}");
        }
    }

    #[test]
    fn half_pixel_edges_are_soft() {
        let sq = [px(1.5, 1.0), px(4.5, 1.0), px(4.5, 3.0), px(1.5, 3.0)];
        let mut row = [0i32; 6];
        coverage_row(&sq, 1, 0, &mut row);
        assert_eq!(row, [0, 128, 256, 256, 128, 0]);
    }

    #[test]
    fn clipped_to_the_given_columns() {
        // A polygon far larger than the row: every pixel fully covered.
        let big = [px(-1e4, -1e4), px(1e4, -1e4), px(1e4, 1e4), px(-1e4, 1e4)];
        let mut row = [0i32; 5];
        coverage_row(&big, 3, 100, &mut row);
        assert_eq!(row, [256; 5]);
        // Entirely left of the columns: nothing.
        let left = [px(0.0, 0.0), px(2.0, 0.0), px(2.0, 9.0), px(0.0, 9.0)];
        coverage_row(&left, 3, 10, &mut row);
        assert_eq!(row, [0; 5]);
    }

    #[test]
    fn triangle_area_is_preserved() {
        let tri = [px(0.3, 0.2), px(7.7, 1.1), px(2.9, 5.8)];
        let mut total = 0i64;
        let mut row = [0i32; 8];
        for y in 0..6 {
            coverage_row(&tri, y, 0, &mut row);
            total += row.iter().map(|&a| a as i64).sum::<i64>();
        }
        let area: f64 = 0.5 * ((7.7f64 - 0.3) * (5.8 - 0.2) - (2.9 - 0.3) * (1.1 - 0.2)).abs();
        let got = total as f64 / 256.0;
        assert!((got - area).abs() < 0.05 * area, "got {got} want {area}");
    }

    #[test]
    fn degenerate_polygons_cover_nothing() {
        let line = [px(0.0, 0.0), px(5.0, 5.0), px(2.5, 2.5)];
        let mut row = [0i32; 8];
        for y in 0..6 {
            coverage_row(&line, y, 0, &mut row);
            assert!(row.iter().all(|&a| a == 0));
        }
        coverage_row(&line[..2], 1, 0, &mut row);
        assert!(row.iter().all(|&a| a == 0));
    }
}
