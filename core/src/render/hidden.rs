//! Hidden-surface removal: the pixels of an instance that a nearer
//! instance, drawn later in the band, paints at full alpha. At alpha 256
//! `paste` does not look underneath (`composite`), so whatever the farther
//! instance wrote there is overwritten: such pixels are marked static
//! (alpha −1, left as they are) before sampling, and rows wholly covered
//! are skipped, with their coverage and reconstruction. The bytes are the
//! same; the work in a queue, where most of a vehicle is behind the one in
//! front of it, is much less.
//!
//! What counts as covered is conservative: per slab of the farther
//! instance's rows, an interval of columns where a nearer polygon's alpha
//! is exactly 256 on every row of the slab, proved from the polygon's edges
//! ([`opaque`]) the way [`crate::raster::coverage_row`] computes alpha.

use crate::pack::MAX_VERTICES;
use crate::plan::PlaneClip;
use heapless::Vec;

/// Most slabs a region's rows are cut into.
pub(crate) const SLABS: usize = 16;

/// Fewest rows a slab has (a small region has fewer slabs: each costs a
/// pass over a nearer polygon's edges).
const MIN_SLAB_ROWS: i64 = 8;

/// Nearer instances looked at per farther instance and plane.
pub(crate) const MAX_OCCLUDERS: usize = 4;

/// Disjoint covered intervals kept per slab (a new one past this many
/// replaces the narrowest when it is wider: coverage is only ever
/// understated).
const PER_SLAB: usize = 4;

/// Margin in Q16 units around an edge's extent: the computed crossings of
/// `coverage_row` truncate, so they lie within one unit of the exact ones;
/// two keep every computed crossing off a covered interval.
const MARGIN: i64 = 2;

/// The covered pixels of one plane region: per slab of its rows, sorted
/// disjoint column intervals (plane pixels, inside the region's columns).
pub(crate) struct Hidden {
    /// First row of the region and rows per slab.
    y0: i64,
    rows: i64,
    /// Region rows and columns.
    y1: i64,
    x0: i64,
    x1: i64,
    slabs: [Vec<(i64, i64), PER_SLAB>; SLABS],
}

impl Hidden {
    /// Nothing covered yet over columns `x0..x1`, rows `y0..y1`.
    pub(crate) fn new(x0: i64, x1: i64, y0: i64, y1: i64) -> Hidden {
        let n = (y1 - y0).max(1);
        Hidden {
            y0,
            rows: ((n + SLABS as i64 - 1) / SLABS as i64).max(MIN_SLAB_ROWS),
            y1,
            x0,
            x1,
            slabs: Default::default(),
        }
    }

    /// Add what a nearer instance covers: its polygon `poly` (Q15.16 plane
    /// pixels) where it is drawn, the plane clip `clip`.
    pub(crate) fn add(&mut self, poly: &[(i32, i32)], clip: PlaneClip) {
        for (k, slab) in self.slabs.iter_mut().enumerate() {
            let ya = self.y0 + k as i64 * self.rows;
            let yb = (ya + self.rows).min(self.y1);
            // The nearer instance draws every row of the slab.
            if ya >= yb || ya < clip.y0 as i64 || yb > clip.y1 as i64 {
                continue;
            }
            let lo = self.x0.max(clip.x0 as i64);
            let hi = self.x1.min(clip.x1 as i64);
            if lo >= hi {
                return;
            }
            if let Some((a, b)) = opaque(poly, ya, yb) {
                let (a, b) = (a.max(lo), b.min(hi));
                if a < b {
                    insert(slab, (a, b));
                }
            }
        }
    }

    /// The covered intervals of row `y` (sorted, disjoint, inside the
    /// region's columns).
    pub(crate) fn row(&self, y: i64) -> &[(i64, i64)] {
        let k = (y - self.y0) / self.rows.max(1);
        match usize::try_from(k).ok().and_then(|k| self.slabs.get(k)) {
            Some(s) if y < self.y1 => s,
            _ => &[],
        }
    }

    /// Whether nothing is covered.
    pub(crate) fn is_empty(&self) -> bool {
        self.slabs.iter().all(|s| s.is_empty())
    }
}

/// `iv` merged into the sorted disjoint intervals `s` (touching ones
/// joined); when `s` is full and `iv` meets none, the narrowest of them
/// and `iv` is dropped.
fn insert(s: &mut Vec<(i64, i64), PER_SLAB>, iv: (i64, i64)) {
    let (mut a, mut b) = iv;
    // Absorb every interval that meets `iv`.
    let mut i = 0;
    while i < s.len() {
        let (c, d) = s[i];
        if c <= b && a <= d {
            a = a.min(c);
            b = b.max(d);
            s.remove(i);
        } else {
            i += 1;
        }
    }
    if s.is_full() {
        let narrowest = s.iter().enumerate().min_by_key(|(_, &(c, d))| d - c);
        match narrowest {
            Some((j, &(c, d))) if d - c < b - a => {
                s.remove(j);
            }
            _ => return,
        }
    }
    let at = s.iter().position(|&(c, _)| c > a).unwrap_or(s.len());
    let _ = s.insert(at, (a, b)); // not full: one removed or room left
}

/// Columns `x0..x1` (plane pixels) where the polygon `poly` (Q15.16, the
/// even-odd rule of `coverage_row`) has alpha exactly 256 on every row of
/// `ya..yb`, or `None`: the widest gap between its edges' extents over the
/// rows that is inside the polygon.
///
/// Why it holds: no edge has a point in the gap × the rows' sub-scanlines
/// (each edge's extent over them, widened by [`MARGIN`], is outside the
/// gap), so on every sub-scanline the computed crossings left of the gap
/// are the same in parity as the exact ones, and the exact parity is the
/// same on all of them (the region gap × rows is connected and meets no
/// edge). Odd, on the middle sub-scanline: every sub-scanline's span
/// covers the gap, each whole pixel inside gets `2^16` sixteen times, and
/// its alpha is `min(256, (2^20 + 2^11) >> 12) = 256`.
pub(crate) fn opaque(poly: &[(i32, i32)], ya: i64, yb: i64) -> Option<(i64, i64)> {
    let n = poly.len().min(MAX_VERTICES);
    if n < 3 || ya >= yb {
        return None;
    }
    let (top, bot) = (ya << 16, yb << 16);
    // Each edge's x extent over `top..=bot`, widened.
    let mut ext: Vec<(i64, i64), MAX_VERTICES> = Vec::new();
    let mut prev = poly[n - 1];
    for &v in &poly[..n] {
        let (a, b) = (prev, v);
        prev = v;
        let (ax, ay, bx, by) = (a.0 as i64, a.1 as i64, b.0 as i64, b.1 as i64);
        let (lo, hi) = (ay.min(by), ay.max(by));
        if hi < top || lo > bot {
            continue;
        }
        let (xa, xb) = if ay == by {
            (ax, bx)
        } else {
            // x on the edge at y, exact rational truncated.
            let at = |y: i64| ax + edge_step(bx - ax, y - ay, by - ay);
            (at(lo.max(top)), at(hi.min(bot)))
        };
        let _ = ext.push((xa.min(xb) - MARGIN, xa.max(xb) + MARGIN)); // ≤ n edges
    }
    if ext.len() < 2 {
        return None;
    }
    sort(&mut ext);
    // The computed crossings on the middle row's first sub-scanline.
    let ys = (((ya + yb) / 2) << 16) + (1 << 11);
    let mut xs: Vec<i64, MAX_VERTICES> = Vec::new();
    let mut prev = poly[n - 1];
    for &v in &poly[..n] {
        let (a, b) = (prev, v);
        prev = v;
        if let Some(x) = crossing(a, b, ys) {
            let _ = xs.push(x); // ≤ n edges
        }
    }
    // Gaps between the merged extents; the widest inside one.
    let mut best: Option<(i64, i64)> = None;
    let mut end = ext[0].1;
    for &(s, e) in &ext[1..] {
        if s > end {
            let (g0, g1) = (end, s);
            let left = xs.iter().filter(|&&x| x < g0).count();
            // Whole pixels inside the gap.
            let (p0, p1) = ((g0 + 0xffff) >> 16, g1 >> 16);
            if left % 2 == 1 && p0 < p1 && best.is_none_or(|(b0, b1)| p1 - p0 > b1 - b0) {
                best = Some((p0, p1));
            }
        }
        end = end.max(e);
    }
    best
}

/// Insertion sort by start: a handful of edges.
fn sort(v: &mut [(i64, i64)]) {
    for i in 1..v.len() {
        let mut j = i;
        while j > 0 && v[j - 1].0 > v[j].0 {
            v.swap(j - 1, j);
            j -= 1;
        }
    }
}

/// Where edge `a`–`b` crosses the sub-scanline `ys` under the rule of
/// `coverage_row` (`(ay ≤ ys) ≠ (by ≤ ys)`), within one unit.
fn crossing(a: (i32, i32), b: (i32, i32), ys: i64) -> Option<i64> {
    let (ax, ay, bx, by) = (a.0 as i64, a.1 as i64, b.0 as i64, b.1 as i64);
    if (ay <= ys) == (by <= ys) {
        return None;
    }
    Some(ax + edge_step(bx - ax, ys - ay, by - ay))
}

/// `trunc(dx·t / dy)` exactly (`dy ≠ 0`; each operand `|·| < 2^33`, from
/// `i32` differences): in `i64` when the product fits (every real
/// outline), else in `i128` (`|dx·t| < 2^66`). Both truncate toward zero,
/// so the result is the same integer.
#[inline(always)]
fn edge_step(dx: i64, t: i64, dy: i64) -> i64 {
    match dx.checked_mul(t) {
        Some(p) => p / dy,
        None => (dx as i128 * t as i128 / dy as i128) as i64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::ALPHA_ONE;
    use crate::raster::coverage_row;
    use crate::testpack::Lcg;

    /// `(cos, sin) × 1000` every 22.5°.
    const UNIT_CIRCLE: [(i64, i64); 16] = [
        (1000, 0),
        (924, 383),
        (707, 707),
        (383, 924),
        (0, 1000),
        (-383, 924),
        (-707, 707),
        (-924, 383),
        (-1000, 0),
        (-924, -383),
        (-707, -707),
        (-383, -924),
        (0, -1000),
        (383, -924),
        (707, -707),
        (924, -383),
    ];

    /// Every pixel [`opaque`] names has alpha 256 on every row, for random
    /// polygons of every kind (convex, star-shaped, self-intersecting,
    /// degenerate) at every scale; and on convex ones it names most of
    /// the interior.
    #[test]
    fn edge_step_is_the_i128_quotient_at_every_magnitude() {
        let mut rng = Lcg(0x5eed_ed9e);
        let wide = |r: &mut Lcg, bits: u32| {
            let v = (r.next() as i64) << 32 | r.next() as i64;
            v >> (64 - bits)
        };
        for i in 0..20_000 {
            // Operands up to 2^33 (i32 differences); products past i64.
            let bits = 1 + (i % 34) as u32;
            let (dx, t) = (wide(&mut rng, bits), wide(&mut rng, 34));
            let dy = wide(&mut rng, 1 + (i % 33) as u32).max(1) * if i % 2 == 0 { 1 } else { -1 };
            let want = (dx as i128 * t as i128 / dy as i128) as i64;
            assert_eq!(edge_step(dx, t, dy), want, "{dx} * {t} / {dy}");
        }
    }

    #[test]
    fn opaque_pixels_have_full_alpha_on_every_row() {
        let mut rng = Lcg(0x41de);
        let mut named = 0usize;
        for round in 0..3000 {
            let n = 3 + (rng.next() % 14) as usize;
            let scale = 1 + (rng.next() % 60) as i64;
            let (cx, cy) = (40i64 << 16, 30i64 << 16);
            let mut poly: Vec<(i32, i32), MAX_VERTICES> = Vec::new();
            for i in 0..n {
                let (x, y) = match round % 3 {
                    // Convex: an ellipse's points in angle order (every
                    // 16th of a turn, some skipped).
                    0 => {
                        let (c, sn) = UNIT_CIRCLE[(i * 16 / n) % 16];
                        let r = scale * (80 + (rng.next() % 20) as i64);
                        (cx + c * r * 655 / 1000, cy + sn * r * 393 / 1000)
                    }
                    // Anything: random points (self-intersecting).
                    1 => (
                        cx + ((rng.next() % (2 * scale as u32 + 1)) as i64 - scale) * 65536
                            + (rng.next() % 65536) as i64,
                        cy + ((rng.next() % (2 * scale as u32 + 1)) as i64 - scale) * 65536
                            + (rng.next() % 65536) as i64,
                    ),
                    // Axis-aligned, on whole and half pixels.
                    _ => (
                        cx + ((rng.next() % (2 * scale as u32 + 1)) as i64 - scale) * 32768,
                        cy + ((rng.next() % (2 * scale as u32 + 1)) as i64 - scale) * 32768,
                    ),
                };
                let _ = poly.push((x as i32, y as i32));
            }
            let ya = (rng.next() % 60) as i64;
            let yb = ya + 1 + (rng.next() % 12) as i64;
            if let Some((x0, x1)) = opaque(&poly, ya, yb) {
                assert!(x0 < x1);
                for y in ya..yb {
                    let mut row = [0i32; 256];
                    coverage_row(&poly, y, -64, &mut row);
                    for x in x0..x1 {
                        assert_eq!(
                            row[(x + 64) as usize],
                            ALPHA_ONE as i32,
                            "round {round}: pixel {x} of row {y}, interval {x0}..{x1}, {poly:?}"
                        );
                        named += 1;
                    }
                }
            }
        }
        assert!(named > 100_000, "too few pixels named: {named}");
    }

    /// On a large rectangle, one slab of rows names every pixel inside but
    /// the edge columns (the margin the truncation needs).
    #[test]
    fn a_rectangle_is_covered_to_within_a_pixel() {
        let r = |x: i64, y: i64| ((x << 16) as i32, (y << 16) as i32);
        let poly = [r(10, 5), r(50, 5), r(50, 25), r(10, 25)];
        // Whole rows inside.
        assert_eq!(opaque(&poly, 6, 20), Some((11, 49)));
        // A slab over the top edge: nothing (its edge lies across the slab).
        assert_eq!(opaque(&poly, 3, 8), None);
        // Outside the polygon.
        assert_eq!(opaque(&poly, 30, 40), None);
    }

    /// Intervals merge when they meet; past capacity the narrowest goes.
    #[test]
    fn intervals_merge_and_keep_the_widest() {
        let mut s: Vec<(i64, i64), PER_SLAB> = Vec::new();
        insert(&mut s, (10, 20));
        insert(&mut s, (30, 40));
        insert(&mut s, (20, 30));
        assert_eq!(&s[..], &[(10, 40)]);
        insert(&mut s, (50, 51));
        insert(&mut s, (60, 62));
        insert(&mut s, (70, 73));
        assert_eq!(&s[..], &[(10, 40), (50, 51), (60, 62), (70, 73)]);
        insert(&mut s, (80, 90));
        assert_eq!(&s[..], &[(10, 40), (60, 62), (70, 73), (80, 90)]);
        insert(&mut s, (0, 1));
        assert_eq!(&s[..], &[(10, 40), (60, 62), (70, 73), (80, 90)]);
    }
}
