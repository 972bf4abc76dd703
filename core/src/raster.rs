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
        pair_spans(edges[0], edges[1], y, x0, x_end, out);
    } else {
        general_spans(&edges, y, x0, x_end, out);
    }
    prefix_alpha(out);
}

/// One edge `(ax, ay, bx, by)`, Q15.16.
type Edge = (i32, i32, i32, i32);

/// The spans of any edges crossing row `y`: the row's sub-scanlines cut
/// where an edge starts or stops crossing, so that each piece has one set
/// of crossing edges; a piece crossed by exactly two (most of a row through
/// a vertex) is a pair ([`pair_segment`]), any other is sorted per
/// sub-scanline ([`sorted_spans`]). The same integers as sorting on every
/// sub-scanline.
fn general_spans(edges: &[Edge], y: i64, x0: i64, x_end: i64, out: &mut [i32]) {
    let yb = (y << 16) + (1 << 16) / (2 * SUBROWS);
    let mut ranges: Vec<(i64, i64), MAX_VERTICES> = Vec::new();
    // Cuts: 0, SUBROWS and every edge's range ends, sorted (≤ 2n + 2).
    let mut cuts: Vec<i64, { 2 * MAX_VERTICES + 2 }> = Vec::new();
    let _ = cuts.push(0);
    let _ = cuts.push(SUBROWS);
    for &e in edges {
        let r = sub_range(e, yb);
        let _ = ranges.push(r); // ≤ edges.len() ≤ MAX_VERTICES
        let _ = cuts.push(r.0);
        let _ = cuts.push(r.1);
    }
    cuts.sort_unstable();
    for w in cuts.windows(2) {
        let (s0, s1) = (w[0], w[1]);
        if s0 >= s1 {
            continue;
        }
        // An edge crosses all of `s0..s1` or none of it (no cut inside).
        let mut on: Vec<Edge, MAX_VERTICES> = Vec::new();
        for (&e, &(lo, hi)) in edges.iter().zip(&ranges) {
            if lo <= s0 && s1 <= hi {
                let _ = on.push(e);
            }
        }
        match on.len() {
            0 => {}
            2 => pair_segment(on[0], on[1], yb, (s0, s1), x0, x_end, out),
            _ => sorted_spans(&on, yb, (s0, s1), x0, x_end, out),
        }
    }
}

/// The spans of `edges` on sub-scanlines `s0..s1` (sub-scanline 0 at
/// `yb`): per sub-scanline the crossings, sorted, paired (even-odd). The
/// reference every other path equals.
fn sorted_spans(
    edges: &[Edge],
    yb: i64,
    (s0, s1): (i64, i64),
    x0: i64,
    x_end: i64,
    out: &mut [i32],
) {
    for s in s0..s1 {
        // Sub-scanline position, Q16: y + (s + 1/2) / 16.
        let ys = yb + s * SUBSTEP;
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
}

/// Distance in Q16 between sub-scanlines.
const SUBSTEP: i64 = (1 << 16) / SUBROWS;

/// [`general_spans`] for exactly two edges: on the sub-scanlines both
/// cross (one range of them, found without a search), the span between the
/// two crossings ([`pair_segment`]).
fn pair_spans(e0: Edge, e1: Edge, y: i64, x0: i64, x_end: i64, out: &mut [i32]) {
    // Sub-scanline 0, Q16: y + 1/32; sub-scanline s is SUBSTEP·s below.
    let yb = (y << 16) + (1 << 16) / (2 * SUBROWS);
    let (lo0, hi0) = sub_range(e0, yb);
    let (lo1, hi1) = sub_range(e1, yb);
    let (lo, hi) = (lo0.max(lo1), hi0.min(hi1));
    if lo >= hi {
        return;
    }
    pair_segment(e0, e1, yb, (lo, hi), x0, x_end, out);
}

/// The spans between two edges that both cross every sub-scanline of
/// `lo..hi` (non-empty; sub-scanline 0 at `yb`). The crossings are stepped
/// from one sub-scanline to the next ([`Stepper`]) rather than divided out
/// each time: the same integers as [`crossing`], so the same differences
/// as [`sorted_spans`].
fn pair_segment(
    e0: Edge,
    e1: Edge,
    yb: i64,
    (lo, hi): (i64, i64),
    x0: i64,
    x_end: i64,
    out: &mut [i32],
) {
    match (Stepper::new(e0, yb, lo, hi), Stepper::new(e1, yb, lo, hi)) {
        (Some(mut a), Some(mut b)) => {
            let (lo_q, hi_q) = (x0 << 16, x_end << 16);
            // When one edge is provably left of the other on every
            // sub-scanline, each edge's rises are added on their own (one
            // stepper live at a time); else sorted per sub-scanline.
            if let Some(side) = order(e0, e1, &a, &b, yb + (hi - 1) * SUBSTEP) {
                rises(out, a, hi - lo, lo_q, hi_q, side);
                rises(out, b, hi - lo, lo_q, hi_q, -side);
                return;
            }
            for _ in lo..hi {
                let (l, r) = (a.x.min(b.x), a.x.max(b.x));
                // The span [l, r) as a rise at l and a fall at r, each
                // clamped to the row: the differences `add_span` adds.
                rise(out, l.clamp(lo_q, hi_q) - lo_q, 1);
                rise(out, r.clamp(lo_q, hi_q) - lo_q, -1);
                a.step();
                b.step();
            }
        }
        _ => {
            for s in lo..hi {
                let ys = yb + s * SUBSTEP;
                if let (Some(a), Some(b)) = (crossing(e0, ys), crossing(e1, ys)) {
                    let (a, b) = if a <= b { (a, b) } else { (b, a) };
                    add_span(a, b, x0, x_end, out);
                }
            }
        }
    }
}

/// The sub-scanlines `lo..hi` (within `0..SUBROWS`) that edge `e` crosses,
/// sub-scanline 0 at `yb`: those with `min(ay, by) ≤ ys < max(ay, by)`,
/// the condition of [`crossing`], i.e. `s ≥ ⌈(min − yb)/SUBSTEP⌉` and
/// `s < ⌈(max − yb)/SUBSTEP⌉`.
#[inline(always)]
fn sub_range((_, ay, _, by): Edge, yb: i64) -> (i64, i64) {
    let (lo, hi) = if ay <= by { (ay, by) } else { (by, ay) };
    // ⌈d / 2^12⌉ = −⌊−d / 2^12⌋ (arithmetic shift floors).
    let ceil = |v: i32| (-((yb - v as i64) >> SUBSTEP.trailing_zeros())).clamp(0, SUBROWS);
    (ceil(lo), ceil(hi))
}

/// An edge's crossings `ax + trunc(dx·t / dy)` (`t = ys − ay`) on
/// consecutive sub-scanlines of its range. On the range `t / dy ≥ 0`, so
/// the crossing is `ax + sign(dx)·⌊u·T / d⌋` with `u = |dx|`, `T = |t|`,
/// `d = |dy|`; `T` moves by `SUBSTEP` a sub-scanline (up when `dy > 0`,
/// down when `dy < 0`), so the quotient and remainder of `u·T` by `d` step
/// by those of `u·SUBSTEP`. Bounds: built only when `u < 2^31` and
/// `T < 2^31` on the whole range, so `u·T < 2^62` (the same guard under
/// which [`crossing`] divides in `i64`); `0 ≤ r < d ≤ 2^32`.
///
/// Kept as the crossing itself and one carry test a step, whichever way
/// `T` moves: with `T` shrinking the remainder is kept as `d − 1 − r`, so
/// that its borrow (`r − dr < 0`) is the same test as a carry.
struct Stepper {
    /// The crossing at the current sub-scanline, Q16.
    x: i64,
    /// The remainder (`r`, or `d − 1 − r` when `T` shrinks), `0..d`.
    r: i64,
    /// The remainder's step, `(u·SUBSTEP) mod d`.
    dr: i64,
    d: i64,
    /// The crossing's step without and with a carry.
    dx: i64,
    dx_carry: i64,
}

impl Stepper {
    /// At sub-scanline `lo` of the range `lo..hi` (non-empty, inside the
    /// edge's [`sub_range`]); `None` outside the `i64` bound.
    #[inline(always)]
    fn new((ax, ay, bx, by): Edge, yb: i64, lo: i64, hi: i64) -> Option<Stepper> {
        let (ax, ay, bx, by) = (ax as i64, ay as i64, bx as i64, by as i64);
        let (dx, dy) = (bx - ax, by - ay);
        let (t_lo, t_hi) = (yb + lo * SUBSTEP - ay, yb + (hi - 1) * SUBSTEP - ay);
        let limit = 1u64 << 31;
        if dy == 0
            || dx.unsigned_abs() >= limit
            || t_lo.unsigned_abs() >= limit
            || t_hi.unsigned_abs() >= limit
        {
            return None;
        }
        let (u, d) = (dx.abs(), dy.abs());
        let n = u * t_lo.abs();
        let du = u * SUBSTEP;
        let (q, r, dq, dr) = (n / d, n % d, du / d, du % d);
        // T grows (dy > 0): q += dq, +1 on a carry; shrinks: q −= dq, −1
        // on a borrow. The crossing moves by sign(dx) times that.
        let (step, r) = if dy > 0 {
            (dx.signum(), r)
        } else {
            (-dx.signum(), d - 1 - r)
        };
        Some(Stepper {
            x: ax + dx.signum() * q,
            r,
            dr,
            d,
            dx: step * dq,
            dx_carry: step * (dq + 1),
        })
    }

    /// On to the next sub-scanline.
    #[inline(always)]
    fn step(&mut self) {
        self.r += self.dr;
        let carry = self.r >= self.d;
        if carry {
            self.r -= self.d;
        }
        self.x += if carry { self.dx_carry } else { self.dx };
    }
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
/// alpha. Four pixels at a time on SSE2 targets ([`prefix4`]), the rest
/// (or all, elsewhere) by [`prefix_alpha_scalar`]; the same integers.
#[inline(always)]
fn prefix_alpha(out: &mut [i32]) {
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    {
        let (run, done) = prefix4(out);
        prefix_alpha_scalar(run, &mut out[done..]);
        return;
    }
    #[allow(unreachable_code)]
    prefix_alpha_scalar(0, out);
}

/// [`prefix_alpha`] pixel by pixel, the running sum starting at `run`.
#[inline(always)]
fn prefix_alpha_scalar(mut run: i32, out: &mut [i32]) {
    for o in out.iter_mut() {
        run += *o;
        // Σ ≤ 2^20 → alpha in 0..=256, rounded.
        *o = ((run + (1 << 11)) >> 12).min(ALPHA_ONE as i32);
    }
}

/// [`prefix_alpha`] on whole groups of four (SSE2 through `safe_arch`): the
/// in-register prefix sum (add the lanes shifted by one, then by two), plus
/// the running sum carried in from the group before; rounded, and the
/// `min` as a compare and select. Returns the running sum and the pixels
/// done. The sums are the scalar path's (`≤ 2^20`, see [`coverage_row`]).
#[cfg(all(
    any(target_arch = "x86", target_arch = "x86_64"),
    target_feature = "sse2"
))]
#[inline(always)]
fn prefix4(out: &mut [i32]) -> (i32, usize) {
    use safe_arch::{
        add_i32_m128i, bitand_m128i, bitandnot_m128i, bitor_m128i, byte_shl_imm_u128_m128i,
        cmp_gt_mask_i32_m128i, m128i, set_splat_i32_m128i, shr_imm_i32_m128i,
        shuffle_ai_f32_all_m128i, zeroed_m128i,
    };
    let mut carry = zeroed_m128i();
    let half = set_splat_i32_m128i(1 << 11);
    let one = set_splat_i32_m128i(ALPHA_ONE as i32);
    let done = out.len() / 4 * 4;
    for c in out[..done].chunks_exact_mut(4) {
        let x = m128i::from([c[0], c[1], c[2], c[3]]);
        let x = add_i32_m128i(x, byte_shl_imm_u128_m128i::<4>(x));
        let x = add_i32_m128i(x, byte_shl_imm_u128_m128i::<8>(x));
        let x = add_i32_m128i(x, carry);
        // The group's last running sum in every lane.
        carry = shuffle_ai_f32_all_m128i::<0xFF>(x);
        let v = shr_imm_i32_m128i::<12>(add_i32_m128i(x, half));
        let over = cmp_gt_mask_i32_m128i(v, one);
        let v: [i32; 4] = bitor_m128i(bitandnot_m128i(over, v), bitand_m128i(over, one)).into();
        c.copy_from_slice(&v);
    }
    let run: [i32; 4] = carry.into();
    (run[0], done)
}

/// Which of two edges' crossings is left on every sub-scanline from the
/// steppers' current one to the one at `ys_last` (both edges cross both):
/// `1` when `a`'s, `−1` when `b`'s, `None` when that is not proven. Each
/// crossing is the edge's exact crossing `X` (linear in the sub-scanline)
/// truncated toward the edge's first vertex, so within 1 unit of it; a gap
/// of at least 4 units at both ends puts the exact crossings at least 2
/// apart at both ends, so everywhere between (their gap is linear), and
/// the truncated ones in the same order.
#[inline(always)]
fn order(e0: Edge, e1: Edge, a: &Stepper, b: &Stepper, ys_last: i64) -> Option<i32> {
    let (la, lb) = (crossing(e0, ys_last)?, crossing(e1, ys_last)?);
    if b.x - a.x >= 4 && lb - la >= 4 {
        Some(1)
    } else if a.x - b.x >= 4 && la - lb >= 4 {
        Some(-1)
    } else {
        None
    }
}

/// An edge's crossings on `n` consecutive sub-scanlines from the
/// stepper's current one, each a [`rise`] of `sign` clamped to the row
/// `[lo_q, hi_q)` (Q16). A steep edge's consecutive crossings mostly fall
/// in one pixel: their rises are summed while they do and added once, the
/// same integers (`cnt ≤ 16`, `sum < 2^20`).
#[inline(always)]
fn rises(out: &mut [i32], mut e: Stepper, n: i64, lo_q: i64, hi_q: i64, sign: i32) {
    let (mut p, mut cnt, mut sum) = (usize::MAX, 0i32, 0i32);
    for _ in 0..n {
        let at = e.x.clamp(lo_q, hi_q) - lo_q;
        let q = (at >> 16) as usize;
        if q != p {
            add_rises(out, p, cnt, sum, sign);
            (p, cnt, sum) = (q, 0, 0);
        }
        cnt += 1;
        sum += (at & 0xffff) as i32;
        e.step();
    }
    add_rises(out, p, cnt, sum, sign);
}

/// `cnt` rises of `sign` in pixel `p` whose fractions sum to `sum`: the
/// sum of their [`rise`]s.
#[inline(always)]
fn add_rises(out: &mut [i32], p: usize, cnt: i32, sum: i32, sign: i32) {
    if cnt == 0 {
        return;
    }
    if let Some(o) = out.get_mut(p) {
        *o += sign * ((cnt << 16) - sum);
    }
    if let Some(o) = out.get_mut(p.wrapping_add(1)) {
        *o += sign * sum;
    }
}

/// A span edge at `at` (Q16 px from the row's first pixel, `≥ 0`) as
/// differences, times `sign` (1: the span starts there, −1: it ends): its
/// pixel `p` gains the part right of it, `2^16 − f`, the next pixel `f`.
/// A rise at `a` and a fall at `b ≥ a` are exactly what [`add_span`] adds
/// for `[a, b)` (both clamped to the row; the entries past the row are not
/// kept, as there). Entries stay within `add_span`'s bound: per
/// sub-scanline each changes by at most `2^16` twice.
#[inline(always)]
fn rise(out: &mut [i32], at: i64, sign: i32) {
    let p = (at >> 16) as usize;
    let f = (at & 0xffff) as i32;
    if let Some(o) = out.get_mut(p) {
        *o += sign * ((1 << 16) - f);
    }
    if let Some(o) = out.get_mut(p + 1) {
        *o += sign * f;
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
    // `0 ≤ first ≤ last` (`a ≥ x0·2^16`, `b > a`); `last < out.len()` and
    // the entries after them at most `out.len()`, where nothing is added
    // (`b ≤ x_end·2^16`). One check an entry.
    let first = ((a >> 16) - x0) as usize;
    let last = (((b - 1) >> 16) - x0) as usize;
    let mut add = |i: usize, v: i32| {
        if let Some(o) = out.get_mut(i) {
            *o += v;
        }
    };
    if first == last {
        let v = (b - a) as i32;
        add(first, v);
        add(first + 1, -v);
        return;
    }
    let head = (((first as i64 + x0 + 1) << 16) - a) as i32;
    let tail = (b - ((last as i64 + x0) << 16)) as i32;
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

    /// The two-edge path (crossings stepped) gives the same difference
    /// array as the general one (each crossing divided out) for random
    /// pairs of edges: steep, flat, vertical, horizontal, far outside the
    /// row and beyond the `i64` stepping bound, on rows at any offset.
    #[test]
    fn stepped_pairs_equal_divided_crossings() {
        let mut rng = crate::testpack::Lcg(0x9e37_79b9_7f4a_7c15);
        let mut next = move || (rng.step() >> 33) as i64;
        const W: usize = 40;
        for round in 0..100_000 {
            let y = next() % 64 - 8;
            let x0 = next() % 32 - 16;
            // Coordinates near the row (most rounds) or anywhere in i32.
            let coord = |next: &mut dyn FnMut() -> i64, around: i64| -> i32 {
                match next() % 8 {
                    0 => (next() << 1 ^ next()) as i32,
                    1 => (around << 16) as i32,
                    // On a 1/16 px grid: exact quotients, remainders that
                    // reach the divisor.
                    2 | 3 => ((around << 16) + ((next() % 97 - 48) << 12)) as i32,
                    _ => ((around << 16) + next() % (6 << 16) - (3 << 16)) as i32,
                }
            };
            let edge = |next: &mut dyn FnMut() -> i64| {
                let (ax, ay) = (coord(next, x0 + 20), coord(next, y));
                let (bx, by) = match next() % 6 {
                    0 => (ax, coord(next, y)),
                    1 => (coord(next, x0 + 20), ay),
                    // Spanning a few sub-scanlines, with small divisors.
                    2 => {
                        let dy = (next() % 16 + 1) * 4096 + next() % 8;
                        let dy = if next() % 2 == 0 { dy } else { -dy };
                        (coord(next, x0 + 20), (ay as i64 + dy) as i32)
                    }
                    _ => (coord(next, x0 + 20), coord(next, y)),
                };
                (ax, ay, bx, by)
            };
            let (e0, e1) = (edge(&mut next), edge(&mut next));
            let x_end = x0 + W as i64;
            let mut a = [0i32; W];
            let mut b = [0i32; W];
            pair_spans(e0, e1, y, x0, x_end, &mut a);
            let yb = (y << 16) + (1 << 16) / (2 * SUBROWS);
            sorted_spans(&[e0, e1], yb, (0, SUBROWS), x0, x_end, &mut b);
            assert_eq!(a, b, "round {round}: {e0:?} {e1:?} y {y} x0 {x0}");
        }
    }

    /// The same for pairs whose crossings nearly meet or cross inside the
    /// row (an X, a sliver a few units wide, a shared vertex), where the
    /// two edges' order is not provable and the sorted path must be taken.
    #[test]
    fn stepped_pairs_equal_divided_crossings_where_edges_meet() {
        let mut rng = crate::testpack::Lcg(0x0dd_ba11);
        let mut next = move || (rng.step() >> 33) as i64;
        const W: usize = 24;
        for round in 0..100_000 {
            let y = next() % 8;
            let x0 = next() % 8 - 4;
            let (ax, ay) = (
                ((8 + next() % 8) << 16) | (next() % 65536),
                (y << 16) - next() % (1 << 17),
            );
            let dx = next() % (6 << 16) - (3 << 16);
            let dy = 1 + next() % (3 << 16);
            let e0 = (ax as i32, ay as i32, (ax + dx) as i32, (ay + dy) as i32);
            // A copy a few units over, reversed or not, or mirrored into
            // an X crossing near the middle of the row.
            let off = next() % 9 - 4;
            let e1 = match next() % 3 {
                0 => (e0.0 + off as i32, e0.1, e0.2 + off as i32, e0.3),
                1 => (e0.2 + off as i32, e0.3, e0.0 + off as i32, e0.1),
                _ => (e0.2 + off as i32, e0.1, e0.0 + off as i32, e0.3),
            };
            let x_end = x0 + W as i64;
            let mut a = [0i32; W];
            let mut b = [0i32; W];
            pair_spans(e0, e1, y, x0, x_end, &mut a);
            let yb = (y << 16) + (1 << 16) / (2 * SUBROWS);
            sorted_spans(&[e0, e1], yb, (0, SUBROWS), x0, x_end, &mut b);
            assert_eq!(a, b, "round {round}: {e0:?} {e1:?} y {y} x0 {x0}");
        }
    }

    /// Rows cut into pieces by the edges' ranges ([`general_spans`]) give
    /// the same differences as sorting on every sub-scanline, for random
    /// polygons of 3 to `MAX_VERTICES` vertices (self-intersecting ones
    /// among them), vertices inside rows, on sub-scanlines and between.
    #[test]
    fn pieces_of_a_row_equal_sorting_every_sub_scanline() {
        let mut rng = crate::testpack::Lcg(0x51ece5);
        let mut next = move || (rng.step() >> 33) as i64;
        const W: usize = 32;
        for round in 0..40_000 {
            let n = 3 + (next() as usize) % (MAX_VERTICES - 2);
            let y = next() % 6;
            let x0 = next() % 8 - 4;
            let mut poly = [(0i32, 0i32); MAX_VERTICES];
            for v in poly.iter_mut().take(n) {
                let px = next() % (40 << 16) - (4 << 16);
                let py = match next() % 3 {
                    // On the sub-scanline grid, or anywhere near the row.
                    0 => ((y << 16) + (next() % 20 - 2) * SUBSTEP + SUBSTEP / 2) as i32,
                    _ => ((y << 16) + next() % (3 << 16) - (1 << 16)) as i32,
                };
                *v = (px as i32, py);
            }
            let mut edges: Vec<Edge, MAX_VERTICES> = Vec::new();
            let mut prev = poly[n - 1];
            for &v in &poly[..n] {
                let _ = edges.push((prev.0, prev.1, v.0, v.1));
                prev = v;
            }
            let x_end = x0 + W as i64;
            let mut a = [0i32; W];
            let mut b = [0i32; W];
            general_spans(&edges, y, x0, x_end, &mut a);
            let yb = (y << 16) + (1 << 16) / (2 * SUBROWS);
            sorted_spans(&edges, yb, (0, SUBROWS), x0, x_end, &mut b);
            assert_eq!(a, b, "round {round}: {:?} y {y} x0 {x0}", &poly[..n]);
        }
    }

    /// Four at a time = pixel by pixel, for random difference arrays of
    /// every length up to 23 whose prefix sums stay within the bound.
    #[test]
    fn prefix_alpha_simd_equals_scalar() {
        let mut rng = crate::testpack::Lcg(0x51d);
        for round in 0..5_000 {
            let n = round % 24;
            let mut a = [0i32; 24];
            for v in a.iter_mut().take(n) {
                // Steps of up to 2^17 either way, sums clamped into 0..=2^20.
                *v = ((rng.step() >> 40) as i32 % (1 << 17)) - (1 << 16);
            }
            let mut run = 0i32;
            for v in a.iter_mut().take(n) {
                let next = (run + *v).clamp(0, 1 << 20);
                *v = next - run;
                run = next;
            }
            let mut b = a;
            prefix_alpha(&mut a[..n]);
            prefix_alpha_scalar(0, &mut b[..n]);
            assert_eq!(a, b, "round {round}");
        }
    }
}
