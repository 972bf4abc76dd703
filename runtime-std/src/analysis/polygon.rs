//! Vertex correspondence between key-frame mask polygons (Kent, Carlson and
//! Parent 1992, as METHOD.md "Masks" reads it) and their interpolation.
//!
//! The user draws one polygon per key window, with any vertex count, start
//! vertex and orientation. To interpolate them, all must have the same
//! vertex count and corresponding vertices. Steps of [`correspond`]:
//!
//! 1. Polygons arrive in their window's normalised coordinates
//!    ([`normalize`]: `u = (x - x0) / (x1 - x0)`, `v` likewise), so a
//!    vehicle that grows in its window still lines up.
//! 2. Clean (drop non-finite and repeated vertices), orient by signed area
//!    (shoelace in `(u, v)` positive, see [`signed_area`]).
//! 3. Reference = the polygon of largest area; its vertex 0 is the one
//!    nearest the box's top-left `(0, 0)`. Every other polygon picks the
//!    start vertex (and, if its area is degenerate, also the orientation)
//!    minimising the summed squared distance to the reference at 64
//!    arc-length samples.
//! 4. Projection: every vertex of every polygon, at arc-length fraction `s`
//!    of its own perimeter, inserts a vertex at fraction `s` on all others.
//!    Fractions closer than `merge_tol` merge; within a merged cluster a
//!    polygon keeps its own original vertex exactly (corners are not cut).
//! 5. Cap the count (`max_vertices`) by repeatedly dropping the vertex
//!    whose removal changes the polygons' areas least (summed over all).

/// Parameters of [`correspond_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrespondParams {
    /// Arc-length fractions closer than this merge into one vertex.
    pub merge_tol: f64,
    /// Largest vertex count of the result (at least 3).
    pub max_vertices: usize,
}

impl Default for CorrespondParams {
    fn default() -> Self {
        CorrespondParams {
            merge_tol: 1e-3,
            max_vertices: 32,
        }
    }
}

/// Areas below this (in normalised units, the box is 1 x 1) count as degenerate.
const AREA_EPS: f64 = 1e-9;
/// Arc-length samples used for start-vertex alignment.
const ALIGN_SAMPLES: usize = 64;

/// Shoelace signed area: positive for `(0,0),(1,0),(1,1),(0,1)` (clockwise
/// on screen with y down, counter-clockwise in the usual y-up picture).
pub fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    let mut a = 0.0;
    for i in 0..n {
        let (p, q) = (poly[i], poly[(i + 1) % n]);
        a += p[0] * q[1] - q[0] * p[1];
    }
    0.5 * a
}

/// Pixel polygon → the window's normalised coordinates. A window side of
/// zero (or negative) length is treated as length 1.
pub fn normalize(poly: &[[f64; 2]], window: [f64; 4]) -> Vec<[f64; 2]> {
    let (sx, sy) = side_lengths(window);
    poly.iter()
        .map(|p| [(p[0] - window[0]) / sx, (p[1] - window[1]) / sy])
        .collect()
}

/// Normalised polygon → pixel coordinates of `window` (inverse of [`normalize`]).
pub fn denormalize(poly: &[[f64; 2]], window: [f64; 4]) -> Vec<[f64; 2]> {
    let (sx, sy) = side_lengths(window);
    poly.iter()
        .map(|p| [window[0] + p[0] * sx, window[1] + p[1] * sy])
        .collect()
}

fn side_lengths(window: [f64; 4]) -> (f64, f64) {
    let side = |a: f64, b: f64| {
        if b - a > 0.0 && (b - a).is_finite() {
            b - a
        } else {
            1.0
        }
    };
    (side(window[0], window[2]), side(window[1], window[3]))
}

/// Corresponding polygons with the default parameters (merge 1e-3, cap 32).
pub fn correspond(polys: &[Vec<[f64; 2]>]) -> Vec<Vec<[f64; 2]>> {
    correspond_with(polys, CorrespondParams::default())
}

/// Arc-length parametrisation of a closed polygon.
struct Arc {
    pts: Vec<[f64; 2]>,
    /// Fraction of the perimeter at each vertex (`frac[0] == 0`).
    frac: Vec<f64>,
    perimeter: f64,
}

impl Arc {
    fn new(pts: Vec<[f64; 2]>) -> Arc {
        let n = pts.len();
        let mut cum = vec![0.0; n];
        for i in 1..n {
            cum[i] = cum[i - 1] + dist(pts[i - 1], pts[i]);
        }
        let perimeter = if n > 1 {
            cum[n - 1] + dist(pts[n - 1], pts[0])
        } else {
            0.0
        };
        let frac = if perimeter > 1e-12 {
            cum.iter().map(|c| c / perimeter).collect()
        } else {
            (0..n).map(|i| i as f64 / n.max(1) as f64).collect()
        };
        Arc {
            pts,
            frac,
            perimeter,
        }
    }

    /// The point at fraction `s` (wrapped to [0, 1)).
    fn at(&self, s: f64) -> [f64; 2] {
        let n = self.pts.len();
        if n == 0 {
            return [0.5, 0.5];
        }
        if self.perimeter <= 1e-12 || n == 1 {
            return self.pts[0];
        }
        let s = s.rem_euclid(1.0);
        // Last vertex whose fraction is <= s.
        let i = match self.frac.partition_point(|&f| f <= s) {
            0 => 0,
            k => k - 1,
        };
        let j = (i + 1) % n;
        let f1 = if j == 0 { 1.0 } else { self.frac[j] };
        let seg = f1 - self.frac[i];
        let a = if seg > 0.0 {
            ((s - self.frac[i]) / seg).clamp(0.0, 1.0)
        } else {
            0.0
        };
        lerp2(self.pts[i], self.pts[j], a)
    }
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn lerp2(a: [f64; 2], b: [f64; 2], t: f64) -> [f64; 2] {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

fn clean(poly: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::with_capacity(poly.len());
    for &p in poly.iter().filter(|p| p[0].is_finite() && p[1].is_finite()) {
        if out.last().is_none_or(|&q| dist(p, q) > 1e-12) {
            out.push(p);
        }
    }
    while out.len() > 1 && dist(out[0], out[out.len() - 1]) <= 1e-12 {
        out.pop();
    }
    if out.is_empty() {
        out.push([0.5, 0.5]);
    }
    out
}

fn rotated(poly: &[[f64; 2]], start: usize) -> Vec<[f64; 2]> {
    let n = poly.len();
    (0..n).map(|i| poly[(start + i) % n]).collect()
}

/// [`correspond`] with explicit parameters. Input and output are in
/// normalised window coordinates; the output polygons all have the same
/// vertex count (at most `max_vertices`, and never more than the union of
/// the inputs' vertices) with vertex `i` corresponding across polygons. An
/// empty input polygon is treated as the single point `(0.5, 0.5)`.
pub fn correspond_with(polys: &[Vec<[f64; 2]>], params: CorrespondParams) -> Vec<Vec<[f64; 2]>> {
    if polys.is_empty() {
        return Vec::new();
    }
    let mut cleaned: Vec<Vec<[f64; 2]>> = polys.iter().map(|p| clean(p)).collect();
    for p in cleaned.iter_mut() {
        if signed_area(p) < -AREA_EPS {
            p.reverse();
        }
    }
    // Reference: the largest area.
    let mut ref_idx = 0;
    for (i, p) in cleaned.iter().enumerate() {
        if signed_area(p).abs() > signed_area(&cleaned[ref_idx]).abs() {
            ref_idx = i;
        }
    }
    let start = {
        let r = &cleaned[ref_idx];
        let mut best = 0;
        for (i, p) in r.iter().enumerate() {
            if p[0] * p[0] + p[1] * p[1] < r[best][0] * r[best][0] + r[best][1] * r[best][1] - 1e-12
            {
                best = i;
            }
        }
        best
    };
    cleaned[ref_idx] = rotated(&cleaned[ref_idx], start);
    let reference = Arc::new(cleaned[ref_idx].clone());
    let samples: Vec<[f64; 2]> = (0..ALIGN_SAMPLES)
        .map(|m| reference.at(m as f64 / ALIGN_SAMPLES as f64))
        .collect();
    let arcs: Vec<Arc> = cleaned
        .iter()
        .enumerate()
        .map(|(i, p)| {
            if i == ref_idx {
                return Arc::new(p.clone());
            }
            let degenerate = signed_area(p).abs() <= AREA_EPS;
            let mut cands = vec![p.clone()];
            if degenerate {
                cands.push(p.iter().rev().copied().collect());
            }
            let mut best: Option<(f64, Vec<[f64; 2]>)> = None;
            for cand in &cands {
                for s in 0..cand.len() {
                    let arc = Arc::new(rotated(cand, s));
                    let cost: f64 = samples
                        .iter()
                        .enumerate()
                        .map(|(m, q)| {
                            let a = arc.at(m as f64 / ALIGN_SAMPLES as f64);
                            (a[0] - q[0]).powi(2) + (a[1] - q[1]).powi(2)
                        })
                        .sum();
                    if best.as_ref().is_none_or(|(c, _)| cost < *c - 1e-12) {
                        best = Some((cost, arc.pts));
                    }
                }
            }
            Arc::new(best.map(|(_, p)| p).unwrap_or_else(|| p.clone()))
        })
        .collect();

    // Union of fractions, clustered.
    let mut items: Vec<(f64, usize, usize)> = Vec::new();
    for (pi, arc) in arcs.iter().enumerate() {
        for (vi, &f) in arc.frac.iter().enumerate() {
            items.push((f, pi, vi));
        }
    }
    items.sort_by(|a, b| a.0.total_cmp(&b.0));
    let tol = params.merge_tol.max(0.0);
    // Each cluster: representative fraction, own vertex per polygon.
    let mut clusters: Vec<(f64, Vec<Option<usize>>)> = vec![(0.0, vec![None; arcs.len()])];
    let mut anchor = 0.0;
    let mut members: Vec<f64> = Vec::new();
    for &(f, pi, vi) in &items {
        let wrap = f >= 1.0 - tol;
        let ci = if f - anchor < tol || wrap {
            if wrap {
                0
            } else {
                clusters.len() - 1
            }
        } else {
            if clusters.len() > 1 {
                let last = clusters.len() - 1;
                clusters[last].0 = members.iter().sum::<f64>() / members.len().max(1) as f64;
            }
            members.clear();
            anchor = f;
            clusters.push((f, vec![None; arcs.len()]));
            clusters.len() - 1
        };
        if ci != 0 && !wrap {
            members.push(f);
        }
        if clusters[ci].1[pi].is_none() {
            clusters[ci].1[pi] = Some(vi);
        }
    }
    if clusters.len() > 1 && !members.is_empty() {
        let last = clusters.len() - 1;
        clusters[last].0 = members.iter().sum::<f64>() / members.len() as f64;
    }
    let mut out: Vec<Vec<[f64; 2]>> = arcs
        .iter()
        .enumerate()
        .map(|(pi, arc)| {
            clusters
                .iter()
                .map(|(f, own)| match own[pi] {
                    Some(vi) => arc.pts[vi],
                    None => arc.at(*f),
                })
                .collect()
        })
        .collect();
    cap_vertices(&mut out, params.max_vertices.max(3));
    out
}

/// Drop shared vertex indices, least total |area change| first, until at most `cap` remain.
fn cap_vertices(polys: &mut [Vec<[f64; 2]>], cap: usize) {
    let Some(n0) = polys.first().map(Vec::len) else {
        return;
    };
    let mut n = n0;
    while n > cap {
        let mut best = (f64::INFINITY, 0);
        for c in 0..n {
            let cost: f64 = polys
                .iter()
                .map(|p| {
                    let (a, b, d) = (p[(c + n - 1) % n], p[c], p[(c + 1) % n]);
                    ((b[0] - a[0]) * (d[1] - a[1]) - (d[0] - a[0]) * (b[1] - a[1])).abs()
                })
                .sum();
            if cost < best.0 {
                best = (cost, c);
            }
        }
        for p in polys.iter_mut() {
            p.remove(best.1);
        }
        n -= 1;
    }
}

/// The polygon at time `t`: piecewise linear between the keys (sorted by
/// time here), clamped to the first/last key outside. Keys should already
/// be corresponded; if their vertex counts differ they are corresponded
/// first with the defaults. No keys → an empty polygon.
pub fn interpolate(keys: &[(f64, Vec<[f64; 2]>)], t: f64) -> Vec<[f64; 2]> {
    if keys.is_empty() {
        return Vec::new();
    }
    let mut order: Vec<usize> = (0..keys.len()).collect();
    order.sort_by(|&a, &b| keys[a].0.total_cmp(&keys[b].0));
    let same = keys.iter().all(|k| k.1.len() == keys[0].1.len());
    let polys: Vec<Vec<[f64; 2]>> = if same {
        order.iter().map(|&i| keys[i].1.clone()).collect()
    } else {
        let sorted: Vec<Vec<[f64; 2]>> = order.iter().map(|&i| keys[i].1.clone()).collect();
        correspond(&sorted)
    };
    let times: Vec<f64> = order.iter().map(|&i| keys[i].0).collect();
    let last = times.len() - 1;
    if t.is_nan() || t <= times[0] {
        return polys[0].clone();
    }
    if t >= times[last] {
        return polys[last].clone();
    }
    let k = times.partition_point(|&x| x <= t).clamp(1, last);
    let (t0, t1) = (times[k - 1], times[k]);
    let a = if t1 > t0 { (t - t0) / (t1 - t0) } else { 0.0 };
    polys[k - 1]
        .iter()
        .zip(&polys[k])
        .map(|(&p, &q)| lerp2(p, q, a))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn contains_vertex(poly: &[[f64; 2]], v: [f64; 2]) -> bool {
        poly.iter().any(|&p| dist(p, v) < 1e-12)
    }

    #[test]
    fn different_counts_and_orientations() {
        let square = vec![[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]];
        // Clockwise-by-area pentagon, starting elsewhere.
        let pent = vec![
            [0.5, 0.95],
            [0.95, 0.4],
            [0.7, 0.05],
            [0.3, 0.05],
            [0.05, 0.4],
        ];
        let out = correspond(&[square.clone(), pent.clone()]);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].len(), out[1].len());
        assert!(out[0].len() >= 5 && out[0].len() <= 9);
        for (o, src) in out.iter().zip([&square, &pent]) {
            assert!(signed_area(o) > 0.0);
            assert!((signed_area(o) - signed_area(src).abs()).abs() < 1e-12);
            for &v in src.iter() {
                assert!(contains_vertex(o, v), "lost vertex {v:?}");
            }
        }
        // Corresponding vertices are close (same shape family).
        let mean_d: f64 = out[0]
            .iter()
            .zip(&out[1])
            .map(|(&a, &b)| dist(a, b))
            .sum::<f64>()
            / out[0].len() as f64;
        assert!(mean_d < 0.3, "mean distance {mean_d}");
    }

    #[test]
    fn start_vertex_and_orientation_aligned() {
        let a = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let b: Vec<[f64; 2]> = vec![[1.0, 1.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]]; // reversed, rotated
        let out = correspond(&[a, b]);
        assert_eq!(out[0], out[1]);
        assert_eq!(out[0].len(), 4);
        assert_eq!(out[0][0], [0.0, 0.0]);
    }

    #[test]
    fn nearly_collinear_polygon() {
        let good = vec![[0.0, 0.4], [1.0, 0.4], [1.0, 0.6], [0.0, 0.6]];
        let flat = vec![[1.0, 0.5], [0.5, 0.5 + 1e-13], [0.0, 0.5], [0.5, 0.5]];
        let out = correspond(&[good, flat, vec![], vec![[0.3, 0.3]]]);
        let n = out[0].len();
        assert!(out.iter().all(|p| p.len() == n));
        assert!(out
            .iter()
            .flatten()
            .all(|v| v[0].is_finite() && v[1].is_finite()));
        // The flat one's vertex 0 sits near the good one's (left end).
        assert!(
            dist(out[0][0], out[1][0]) < 0.2,
            "{:?} vs {:?}",
            out[0][0],
            out[1][0]
        );
        assert!(out[3].iter().all(|&v| v == [0.3, 0.3]));
    }

    #[test]
    fn cap_drops_least_area() {
        let circle: Vec<[f64; 2]> = (0..100)
            .map(|i| {
                let a = i as f64 / 100.0 * std::f64::consts::TAU;
                [0.5 + 0.4 * a.cos(), 0.5 + 0.4 * a.sin()]
            })
            .collect();
        let square = vec![[0.1, 0.1], [0.9, 0.1], [0.9, 0.9], [0.1, 0.9]];
        let out = correspond(&[circle.clone(), square.clone()]);
        assert_eq!(out[0].len(), 32);
        assert_eq!(out[1].len(), 32);
        let ratio = signed_area(&out[0]) / signed_area(&circle);
        assert!(ratio > 0.98 && ratio <= 1.0 + 1e-12, "{ratio}");
        assert!((signed_area(&out[1]) - 0.64).abs() < 1e-9);
    }

    #[test]
    fn interpolation_in_time() {
        let a = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        let b = vec![[0.0, 0.5], [2.0, 0.0], [1.0, 2.0]];
        let keys = vec![(10.0, b.clone()), (0.0, a.clone())];
        assert_eq!(interpolate(&keys, -5.0), a);
        assert_eq!(interpolate(&keys, 15.0), b);
        let mid = interpolate(&keys, 5.0);
        assert!(dist(mid[1], [1.5, 0.0]) < 1e-12);
        assert!(interpolate(&[], 1.0).is_empty());
        // Different vertex counts are corresponded on the fly.
        let sq = vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let m = interpolate(&[(0.0, a), (1.0, sq)], 0.5);
        assert!(m.len() >= 4);
    }

    #[test]
    fn normalize_roundtrip() {
        let w = [10.0, 20.0, 30.0, 60.0];
        let p = vec![[10.0, 20.0], [30.0, 60.0], [15.0, 40.0]];
        let n = normalize(&p, w);
        assert_eq!(n[1], [1.0, 1.0]);
        let back = denormalize(&n, w);
        assert!(back.iter().zip(&p).all(|(a, b)| dist(*a, *b) < 1e-12));
        let degenerate = normalize(&p, [10.0, 20.0, 10.0, 20.0]);
        assert!(degenerate.iter().flatten().all(|v| v.is_finite()));
    }
}
