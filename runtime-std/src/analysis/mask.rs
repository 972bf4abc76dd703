//! Vehicle masks: exact soft rasterisation of a polygon, and an automatic
//! mask proposal for keys without a drawn polygon (METHOD.md "Masks").
//!
//! [`rasterize_soft`] gives each pixel the exact area of its square covered
//! by the polygon (anti-aliased edge: the "soft" edge that avoids a seam).
//! It accumulates, per pixel row, `∫ clamp(x(y) - i, 0, 1) dy` along every
//! edge (Green's theorem on the polygon clipped to the row and the column):
//! horizontal clip edges contribute nothing, so each edge is simply cut to
//! the row and split at integer `x`. Cost `O(edges * rows crossed + w * h)`.
//!
//! [`propose_mask`]: `|window - background|`, threshold (Otsu, floored by a
//! noise-relative level), 3x3 opening then closing, largest 8-connected
//! component, holes filled, outer contour, Douglas-Peucker simplification.
//! The contour is traced along pixel *edges* (a crack follower with Moore's
//! 8-connected turning rule) rather than through pixel centres, so the
//! polygon bounds the pixels instead of shrinking the mask by half a pixel.

use super::morph;

/// Exact coverage in [0, 1] of every pixel (pixel `(x, y)` is the square
/// `[x, x+1) x [y, y+1)`) by the polygon (any orientation; self-overlaps
/// count by winding, clamped). Row-major `w * h`. Parts outside the grid
/// are ignored; non-finite vertices give an all-zero mask.
pub fn rasterize_soft(poly: &[[f64; 2]], w: usize, h: usize) -> Vec<f32> {
    let mut out = vec![0f32; w * h];
    let n = poly.len();
    if n < 3 || w == 0 || h == 0 || poly.iter().flatten().any(|v| !v.is_finite()) {
        return out;
    }
    let orient = {
        let a: f64 = (0..n)
            .map(|i| {
                let (p, q) = (poly[i], poly[(i + 1) % n]);
                0.5 * (p[0] + q[0]) * (q[1] - p[1])
            })
            .sum();
        if a < 0.0 {
            -1.0
        } else {
            1.0
        }
    };
    // Per row: `cell[i]` partial contributions, `full[j]`: dy added to every cell < j.
    let mut cell = vec![0f64; w];
    let mut full = vec![0f64; w + 1];
    let mut rows: Vec<Vec<[[f64; 2]; 2]>> = vec![Vec::new(); h];
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if a[1] == b[1] {
            continue;
        }
        let (ylo, yhi) = (a[1].min(b[1]), a[1].max(b[1]));
        let r0 = ylo.floor().max(0.0) as usize;
        let r1 = (yhi.ceil().min(h as f64)).max(0.0) as usize;
        for (y, row) in rows.iter_mut().enumerate().take(r1).skip(r0) {
            let (s0, s1) = (y as f64, y as f64 + 1.0);
            let ya = a[1].clamp(s0, s1);
            let yb = b[1].clamp(s0, s1);
            if ya == yb {
                continue;
            }
            let at = |yy: f64| a[0] + (b[0] - a[0]) * (yy - a[1]) / (b[1] - a[1]);
            row.push([[at(ya), ya], [at(yb), yb]]);
        }
    }
    for (y, segs) in rows.iter().enumerate() {
        if segs.is_empty() {
            continue;
        }
        cell.iter_mut().for_each(|c| *c = 0.0);
        full.iter_mut().for_each(|c| *c = 0.0);
        for &[p, q] in segs {
            accumulate(p, q, w, &mut cell, &mut full);
        }
        let mut suffix = full[w];
        for x in (0..w).rev() {
            let v = orient * (cell[x] + suffix);
            out[y * w + x] = v.clamp(0.0, 1.0) as f32;
            suffix += full[x];
        }
    }
    out
}

/// Adds `∫ clamp(x(y) - i, 0, 1) dy` of segment `p → q` (within one row) to
/// cell `i`: split at integer x; in column `j` the cell `j` gets
/// `dy * (mean x - j)` and every cell left of `j` gets `dy`.
fn accumulate(p: [f64; 2], q: [f64; 2], w: usize, cell: &mut [f64], full: &mut [f64]) {
    let (x0, x1) = (p[0], q[0]);
    let dy_total = q[1] - p[1];
    // Breakpoints in parameter u ∈ [0, 1] at integer x crossings.
    let mut us = vec![0.0, 1.0];
    if x1 != x0 {
        let (lo, hi) = (x0.min(x1), x0.max(x1));
        let mut k = lo.floor() + 1.0;
        while k < hi {
            us.push((k - x0) / (x1 - x0));
            k += 1.0;
        }
    }
    us.sort_by(f64::total_cmp);
    for win in us.windows(2) {
        let (u0, u1) = (win[0], win[1]);
        if u1 <= u0 {
            continue;
        }
        let (xa, xb) = (x0 + (x1 - x0) * u0, x0 + (x1 - x0) * u1);
        let dy = dy_total * (u1 - u0);
        let xm = 0.5 * (xa + xb);
        let j = xm.floor();
        if j < 0.0 {
            continue;
        }
        if j >= w as f64 {
            full[w] += dy;
            continue;
        }
        let j = j as usize;
        cell[j] += dy * (xm - j as f64);
        full[j] += dy;
    }
}

/// Parameters of [`propose_mask_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProposeParams {
    /// Lowest difference threshold in grey levels (floor under Otsu).
    pub min_threshold: f64,
    /// Threshold at least `k` noise sigmas (MAD of the window's border ring).
    pub k: f64,
    /// Morphology radius.
    pub radius: usize,
    /// Douglas-Peucker tolerance in pixels (grown until `max_vertices` holds).
    pub tolerance: f64,
    /// Vertex cap of the proposed polygon.
    pub max_vertices: usize,
    /// Smallest component kept, in pixels.
    pub min_pixels: usize,
}

impl Default for ProposeParams {
    fn default() -> Self {
        ProposeParams {
            min_threshold: 8.0,
            k: 3.0,
            radius: 1,
            tolerance: 1.0,
            max_vertices: 24,
            min_pixels: 4,
        }
    }
}

/// A mask polygon for a key window from its pixels and the background's
/// pixels under it (both `w * h`), in window pixel coordinates (corners:
/// `[0, w] x [0, h]`), positive [`super::polygon::signed_area`]. `None` when
/// nothing differs from the background or the inputs are inconsistent.
pub fn propose_mask(window: &[u8], background: &[u8], w: usize, h: usize) -> Option<Vec<[f64; 2]>> {
    propose_mask_with(window, background, w, h, ProposeParams::default())
}

/// [`propose_mask`] with explicit parameters.
pub fn propose_mask_with(
    window: &[u8],
    background: &[u8],
    w: usize,
    h: usize,
    params: ProposeParams,
) -> Option<Vec<[f64; 2]>> {
    let n = w.checked_mul(h)?;
    if n == 0 || window.len() != n || background.len() != n {
        return None;
    }
    let diff: Vec<u8> = window
        .iter()
        .zip(background)
        .map(|(&a, &b)| a.abs_diff(b))
        .collect();
    let t = otsu(&diff)
        .max(params.min_threshold)
        .max(params.k * border_sigma(window, background, w, h));
    let fg: Vec<bool> = diff.iter().map(|&d| f64::from(d) > t).collect();
    let fg = morph::close(&morph::open(&fg, w, h, params.radius), w, h, params.radius);
    let comp = largest_component(&fg, w, h);
    if comp.iter().filter(|&&v| v).count() < params.min_pixels.max(1) {
        return None;
    }
    let filled = fill_holes(&comp, w, h);
    let contour = trace_outer(&filled, w, h)?;
    let mut tol = params.tolerance.max(1e-3);
    let cap = params.max_vertices.max(3);
    for _ in 0..60 {
        let s = simplify_closed(&contour, tol);
        if s.len() <= cap {
            return (s.len() >= 3).then_some(s);
        }
        tol *= 1.5;
    }
    None
}

/// Otsu threshold of a u8 sample: pixels `> t` are the upper class.
fn otsu(v: &[u8]) -> f64 {
    let mut hist = [0u64; 256];
    for &x in v {
        hist[x as usize] += 1;
    }
    let total = v.len() as f64;
    let sum_all: f64 = hist
        .iter()
        .enumerate()
        .map(|(i, &c)| i as f64 * c as f64)
        .sum();
    let (mut w0, mut sum0, mut best, mut best_t) = (0.0, 0.0, -1.0, 0.0);
    for (t, &c) in hist.iter().enumerate() {
        w0 += c as f64;
        sum0 += t as f64 * c as f64;
        let w1 = total - w0;
        if w0 == 0.0 || w1 == 0.0 {
            continue;
        }
        let (m0, m1) = (sum0 / w0, (sum_all - sum0) / w1);
        let between = w0 * w1 * (m0 - m1) * (m0 - m1);
        if between > best {
            best = between;
            best_t = t as f64;
        }
    }
    best_t
}

/// `1.4826 * MAD` of the signed difference on the window's border ring.
fn border_sigma(a: &[u8], b: &[u8], w: usize, h: usize) -> f64 {
    let mut d: Vec<i32> = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if x == 0 || y == 0 || x + 1 == w || y + 1 == h {
                let i = y * w + x;
                d.push(i32::from(a[i]) - i32::from(b[i]));
            }
        }
    }
    if d.is_empty() {
        return 0.0;
    }
    let mid = (d.len() - 1) / 2;
    let med = *d.select_nth_unstable(mid).1;
    let mut dev: Vec<i32> = d.iter().map(|&x| (x - med).abs()).collect();
    1.4826 * f64::from(*dev.select_nth_unstable(mid).1)
}

fn largest_component(m: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut label = vec![0u32; m.len()];
    let (mut best, mut best_size, mut next) = (0u32, 0usize, 0u32);
    let mut stack = Vec::new();
    for start in 0..m.len() {
        if !m[start] || label[start] != 0 {
            continue;
        }
        next += 1;
        label[start] = next;
        stack.push(start);
        let mut size = 0;
        while let Some(i) = stack.pop() {
            size += 1;
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            for dy in -1..=1 {
                for dx in -1..=1 {
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if m[j] && label[j] == 0 {
                        label[j] = next;
                        stack.push(j);
                    }
                }
            }
        }
        if size > best_size {
            best_size = size;
            best = next;
        }
    }
    label.iter().map(|&l| l != 0 && l == best).collect()
}

/// Unset pixels not 4-connected to the border become set.
fn fill_holes(m: &[bool], w: usize, h: usize) -> Vec<bool> {
    let mut outside = vec![false; m.len()];
    let mut stack: Vec<usize> = (0..m.len())
        .filter(|&i| {
            let (x, y) = (i % w, i / w);
            !m[i] && (x == 0 || y == 0 || x + 1 == w || y + 1 == h)
        })
        .collect();
    for &i in &stack {
        outside[i] = true;
    }
    while let Some(i) = stack.pop() {
        let (x, y) = (i % w, i / w);
        let mut visit = |j: usize| {
            if !m[j] && !outside[j] {
                outside[j] = true;
                stack.push(j);
            }
        };
        if x > 0 {
            visit(i - 1);
        }
        if x + 1 < w {
            visit(i + 1);
        }
        if y > 0 {
            visit(i - w);
        }
        if y + 1 < h {
            visit(i + w);
        }
    }
    outside.iter().map(|&o| !o).collect()
}

/// Outer boundary of the set pixels along pixel edges, foreground on the
/// right of travel (positive shoelace area); vertices only at turns. With
/// several 8-components, traces the first in raster order.
fn trace_outer(m: &[bool], w: usize, h: usize) -> Option<Vec<[f64; 2]>> {
    let first = m.iter().position(|&v| v)?;
    let fg = |x: i64, y: i64| -> bool {
        x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h && m[y as usize * w + x as usize]
    };
    // Directions E, S, W, N.
    const D: [(i64, i64); 4] = [(1, 0), (0, 1), (-1, 0), (0, -1)];
    // (right, left) pixel of the edge leaving corner (cx, cy) in direction d.
    let sides = |cx: i64, cy: i64, d: usize| -> (bool, bool) {
        match d {
            0 => (fg(cx, cy), fg(cx, cy - 1)),
            1 => (fg(cx - 1, cy), fg(cx, cy)),
            2 => (fg(cx - 1, cy - 1), fg(cx - 1, cy)),
            _ => (fg(cx, cy - 1), fg(cx - 1, cy - 1)),
        }
    };
    let start = ((first % w) as i64, (first / w) as i64);
    let mut pos = start;
    let mut d = 0usize;
    let mut verts = vec![[start.0 as f64, start.1 as f64]];
    let limit = 4 * (w + 1) * (h + 1) + 8;
    for _ in 0..limit {
        pos = (pos.0 + D[d].0, pos.1 + D[d].1);
        let mut nd = None;
        for cand in [(d + 3) % 4, d, (d + 1) % 4] {
            let (r, l) = sides(pos.0, pos.1, cand);
            if r && !l {
                nd = Some(cand);
                break;
            }
        }
        let nd = nd?;
        if pos == start && nd == 0 {
            return Some(verts);
        }
        if nd != d {
            verts.push([pos.0 as f64, pos.1 as f64]);
        }
        d = nd;
    }
    None
}

/// Douglas-Peucker on a closed polygon: split at vertex 0 and the vertex
/// farthest from it, simplify both chains.
fn simplify_closed(poly: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
    let n = poly.len();
    if n <= 3 {
        return poly.to_vec();
    }
    let far = (1..n)
        .max_by(|&a, &b| d2(poly[0], poly[a]).total_cmp(&d2(poly[0], poly[b])))
        .unwrap_or(n / 2);
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[far] = true;
    let chain_b: Vec<usize> = (far..=n).map(|i| i % n).collect();
    let chain_a: Vec<usize> = (0..=far).collect();
    for chain in [chain_a, chain_b] {
        dp(poly, &chain, tol, &mut keep);
    }
    (0..n).filter(|&i| keep[i]).map(|i| poly[i]).collect()
}

fn dp(poly: &[[f64; 2]], chain: &[usize], tol: f64, keep: &mut [bool]) {
    if chain.len() < 3 {
        return;
    }
    let (a, b) = (poly[chain[0]], poly[chain[chain.len() - 1]]);
    let (mut best, mut best_d) = (0, -1.0);
    for (k, &i) in chain.iter().enumerate().take(chain.len() - 1).skip(1) {
        let d = seg_dist(poly[i], a, b);
        if d > best_d {
            best_d = d;
            best = k;
        }
    }
    if best_d > tol {
        keep[chain[best]] = true;
        dp(poly, &chain[..=best], tol, keep);
        dp(poly, &chain[best..], tol, keep);
    }
}

fn d2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let l2 = d2(a, b);
    if l2 == 0.0 {
        return d2(p, a).sqrt();
    }
    let t = (((p[0] - a[0]) * (b[0] - a[0]) + (p[1] - a[1]) * (b[1] - a[1])) / l2).clamp(0.0, 1.0);
    d2(p, [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::super::polygon::signed_area;
    use super::*;

    fn total(v: &[f32]) -> f64 {
        v.iter().map(|&x| f64::from(x)).sum()
    }

    #[test]
    fn aligned_square_is_exact() {
        let sq = [[2.0, 2.0], [5.0, 2.0], [5.0, 5.0], [2.0, 5.0]];
        let m = rasterize_soft(&sq, 8, 8);
        for y in 0..8 {
            for x in 0..8 {
                let inside = (2..5).contains(&x) && (2..5).contains(&y);
                assert_eq!(m[y * 8 + x], if inside { 1.0 } else { 0.0 }, "({x},{y})");
            }
        }
        let rev: Vec<[f64; 2]> = sq.iter().rev().copied().collect();
        assert_eq!(rasterize_soft(&rev, 8, 8), m);
    }

    #[test]
    fn coverage_sums_to_area() {
        let polys: Vec<Vec<[f64; 2]>> = vec![
            vec![[1.3, 1.7], [9.9, 2.2], [4.4, 8.6]],
            // Concave "L" with fractional corners, clockwise.
            vec![
                [1.25, 1.5],
                [1.25, 9.75],
                [8.5, 9.75],
                [8.5, 7.1],
                [3.3, 7.1],
                [3.3, 1.5],
            ],
            // Rotated rectangle.
            (0..4)
                .map(|k| {
                    let a = 0.4 + k as f64 * std::f64::consts::FRAC_PI_2;
                    [
                        6.0 + 3.7 * a.cos() - 1.1 * a.sin(),
                        5.5 + 3.7 * a.sin() + 1.1 * a.cos(),
                    ]
                })
                .collect(),
            // A sliver.
            vec![[0.5, 0.5], [10.5, 10.4], [10.5, 10.5]],
        ];
        for p in &polys {
            let m = rasterize_soft(p, 12, 12);
            let area = signed_area(p).abs();
            assert!(
                (total(&m) - area).abs() < 1e-5,
                "sum {} area {area}",
                total(&m)
            );
            assert!(m.iter().all(|&v| (0.0..=1.0).contains(&v)));
        }
    }

    #[test]
    fn clipped_to_grid() {
        // [-2, 3] x [1, 4] on a 10x10 grid: visible part is 3 x 3.
        let p = [[-2.0, 1.0], [3.0, 1.0], [3.0, 4.0], [-2.0, 4.0]];
        assert!((total(&rasterize_soft(&p, 10, 10)) - 9.0).abs() < 1e-9);
        // Sticking out right and bottom: [7.5, 12] x [8.5, 15] → 2.5 x 1.5.
        let q = [[7.5, 8.5], [12.0, 8.5], [12.0, 15.0], [7.5, 15.0]];
        assert!((total(&rasterize_soft(&q, 10, 10)) - 3.75).abs() < 1e-9);
        assert!(
            rasterize_soft(&[[0.0, 0.0], [f64::NAN, 1.0], [1.0, 1.0]], 4, 4)
                .iter()
                .all(|&v| v == 0.0)
        );
        assert!(rasterize_soft(&p, 0, 0).is_empty());
    }

    #[test]
    fn proposes_rotated_rectangle_on_noise() {
        let (w, h) = (64usize, 48usize);
        let mut seed = 99u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let bg: Vec<u8> = (0..w * h).map(|_| (90.0 + 30.0 * rnd()) as u8).collect();
        // A genuine rotated rectangle: centre ± u * 14 ± v * 6.
        let (c, s) = (0.45f64.cos(), 0.45f64.sin());
        let rect = vec![
            [32.0 - 14.0 * c + 6.0 * s, 24.0 - 14.0 * s - 6.0 * c],
            [32.0 + 14.0 * c + 6.0 * s, 24.0 + 14.0 * s - 6.0 * c],
            [32.0 + 14.0 * c - 6.0 * s, 24.0 + 14.0 * s + 6.0 * c],
            [32.0 - 14.0 * c - 6.0 * s, 24.0 - 14.0 * s + 6.0 * c],
        ];
        let cover = rasterize_soft(&rect, w, h);
        let win: Vec<u8> = (0..w * h)
            .map(|i| {
                let noisy = f64::from(bg[i]) + 6.0 * (rnd() - 0.5);
                let v = noisy * (1.0 - f64::from(cover[i])) + 220.0 * f64::from(cover[i]);
                v.round().clamp(0.0, 255.0) as u8
            })
            .collect();
        let poly = propose_mask(&win, &bg, w, h).expect("a mask");
        assert!(
            poly.len() >= 3 && poly.len() <= 24,
            "{} vertices",
            poly.len()
        );
        assert!(signed_area(&poly) > 0.0);
        let got = rasterize_soft(&poly, w, h);
        let (mut inter, mut union) = (0.0, 0.0);
        for (a, b) in got.iter().zip(&cover) {
            inter += f64::from(a.min(*b));
            union += f64::from(a.max(*b));
        }
        let iou = inter / union;
        println!("proposed mask: {} vertices, soft IoU {iou:.3}", poly.len());
        assert!(iou > 0.9, "iou {iou}");
        // Nothing there → None.
        assert!(propose_mask(&bg, &bg, w, h).is_none());
        assert!(propose_mask(&bg, &bg[..10], w, h).is_none());
    }

    #[test]
    fn trace_exact_for_pixel_sets() {
        // An L of pixels plus a diagonal neighbour (8-connected).
        let (w, h) = (6, 5);
        let mut m = vec![false; w * h];
        for &(x, y) in &[(1, 1), (2, 1), (1, 2), (1, 3), (2, 3), (3, 3), (4, 4)] {
            m[y * w + x] = true;
        }
        let c = trace_outer(&m, w, h).unwrap();
        let cov = rasterize_soft(&c, w, h);
        for i in 0..w * h {
            assert_eq!(cov[i], if m[i] { 1.0 } else { 0.0 }, "pixel {i}");
        }
    }
}
