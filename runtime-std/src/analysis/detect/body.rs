//! One detected object of one frame: its box (vehicle and cast shadow:
//! what a key window holds) and its body (the object minus its shadow:
//! what a key mask holds), as a convex polygon.
//!
//! The body: the object's foreground pixels that fail the shadow test
//! ([`super::foreground::is_shadow`]), opened (parts thinner than
//! `2 * open + 1` pixels go: the bright rim a soft shadow edge leaves),
//! closed, its largest part, and the convex hull of that part's pixels
//! (pixel corners, so it bounds the pixels). A convex hull fills the dark
//! windscreen or roof a shadow test takes for road, and a vehicle seen from
//! above is close to convex. An object with no body left (a dark vehicle in
//! soft light) keeps the hull of all its pixels.
//!
//! **Box fill**: the object's pixels (shadow-like or not) inside the body
//! part's bounding box join the body before the hull, when that part's
//! hull already fills at least [`BodyRule::fill_box_min`] of the box. The
//! cast shadow is what lies *beyond* the body's extent; inside it, the
//! pixels the shadow test takes are the dark bumper, tyres and underside
//! at the corner where body and shadow meet (the hull alone cut that corner
//! off diagonally, from the far end of the body's bottom edge to the far
//! end of its side). A body whose hull fills less of its box is a vehicle
//! seen at an angle: its box corners are road or shadow, and it keeps the
//! plain hull. Measured on cdnet-highway (hard low sun, shadows left and
//! below): mask IoU at the hand keys 0.789 -> 0.803; uk-motorway-cctv
//! (overcast) 0.843 -> 0.853.

use super::binary::{self, Scratch};
use super::components::{Component, Labeller};
use super::foreground::{is_shadow, Background, FrameNoise, ShadowRule};
use super::planes::WorkPlanes;

/// How a body is cut out of an object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyRule {
    /// The shadow test.
    pub shadow: ShadowRule,
    /// Opening radius of the non-shadow pixels.
    pub open: usize,
    /// Closing radius after it.
    pub close: usize,
    /// Most vertices of the body polygon.
    pub max_vertices: usize,
    /// Whether the object's pixels inside the body part's bounding box
    /// join the body (see [`object`]).
    pub fill_box: bool,
    /// ... only when the body part's hull fills at least this fraction of
    /// that box (a box-like body missing a corner, not a vehicle seen at an
    /// angle, whose box corners are road or shadow).
    pub fill_box_min: f64,
}

impl Default for BodyRule {
    fn default() -> Self {
        BodyRule {
            shadow: ShadowRule::default(),
            open: 2,
            close: 2,
            max_vertices: 16,
            fill_box: true,
            fill_box_min: 0.7,
        }
    }
}

/// An object found in one frame (working coordinates).
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    /// Box of the object (body and shadow), x1/y1 exclusive.
    pub bbox: [f32; 4],
    /// Foreground pixels of the object.
    pub pixels: u32,
    /// Convex body polygon (counter-clockwise on screen is not implied).
    pub body: Vec<[f32; 2]>,
    /// Pixels of the body part before the hull.
    pub body_pixels: u32,
    /// Pixels that passed the shadow test.
    pub shadow_pixels: u32,
}

/// Reusable buffers.
#[derive(Default, Debug, Clone)]
pub struct BodyScratch {
    mask: Vec<u8>,
    morph: Scratch,
    labels: Labeller,
}

/// The object of component `c` (labels of the grouped mask in `groups`,
/// foreground in `fg`).
#[allow(clippy::too_many_arguments)]
pub fn object(
    f: &WorkPlanes,
    bg: &Background,
    noise: &FrameNoise,
    fg: &[u8],
    groups: &Labeller,
    c: &Component,
    rule: &BodyRule,
    s: &mut BodyScratch,
) -> Object {
    let w = f.w;
    let [x0, y0, x1, y1] = c.bbox.map(|v| v as usize);
    let (bw, bh) = (x1 - x0, y1 - y0);
    s.mask.clear();
    s.mask.resize(bw * bh, 0);
    let (mut pixels, mut shadow) = (0u32, 0u32);
    for y in y0..y1 {
        for x in x0..x1 {
            let i = y * w + x;
            if groups.labels[i] != c.label || fg[i] == 0 {
                continue;
            }
            pixels += 1;
            if is_shadow(f, bg, noise, &rule.shadow, x, y) {
                shadow += 1;
            } else {
                s.mask[(y - y0) * bw + (x - x0)] = 1;
            }
        }
    }
    binary::open(&mut s.mask, bw, bh, rule.open, &mut s.morph);
    binary::close(&mut s.mask, bw, bh, rule.close, &mut s.morph);
    let parts = s.labels.label(&s.mask, bw, bh);
    let best = parts.iter().max_by_key(|p| p.pixels).copied();
    let (sel, body_pixels): (Box<dyn Fn(usize, usize) -> bool>, u32) = match best {
        Some(b) if b.pixels >= 4 => {
            let labels = &s.labels.labels;
            let [bx0, by0, bx1, by1] = b.bbox.map(|v| v as usize);
            let fill_box = rule.fill_box && {
                let part = row_hull(bw, bh, &|x, y| labels[y * bw + x] == b.label);
                hull_area(&part) >= rule.fill_box_min * ((bx1 - bx0) * (by1 - by0)) as f64
            };
            (
                Box::new(move |x, y| {
                    labels[y * bw + x] == b.label
                        || (fill_box && (bx0..bx1).contains(&x) && (by0..by1).contains(&y) && {
                            let i = (y0 + y) * w + x0 + x;
                            groups.labels[i] == c.label && fg[i] != 0
                        })
                }),
                b.pixels,
            )
        }
        _ => (
            Box::new(|x, y| {
                let i = (y0 + y) * w + x0 + x;
                groups.labels[i] == c.label && fg[i] != 0
            }),
            pixels,
        ),
    };
    let hull = row_hull(bw, bh, &*sel);
    let body = simplify_convex(&hull, rule.max_vertices, 1.0)
        .into_iter()
        .map(|[x, y]| [x + x0 as f32, y + y0 as f32])
        .collect();
    Object {
        bbox: [x0 as f32, y0 as f32, x1 as f32, y1 as f32],
        pixels,
        body,
        body_pixels,
        shadow_pixels: shadow,
    }
}

/// Shoelace area of a polygon (positive when counter-clockwise in the
/// [`row_hull`] sense), px².
fn hull_area(p: &[[f32; 2]]) -> f64 {
    0.5 * (0..p.len())
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            f64::from(a[0]) * f64::from(b[1]) - f64::from(b[0]) * f64::from(a[1])
        })
        .sum::<f64>()
}

/// Convex hull (positive [`crate::analysis::polygon::signed_area`]) of the pixel squares `sel(x, y)` selects in a
/// `w x h` grid, from each row's leftmost and rightmost pixel.
pub fn row_hull(w: usize, h: usize, sel: &dyn Fn(usize, usize) -> bool) -> Vec<[f32; 2]> {
    let mut pts: Vec<[i32; 2]> = Vec::new();
    for y in 0..h {
        let first = (0..w).find(|&x| sel(x, y));
        let Some(lo) = first else { continue };
        let hi = (lo..w).rev().find(|&x| sel(x, y)).unwrap_or(lo);
        let (y, lo, hi) = (y as i32, lo as i32, hi as i32 + 1);
        pts.extend_from_slice(&[[lo, y], [lo, y + 1], [hi, y], [hi, y + 1]]);
    }
    convex_hull(&mut pts)
        .into_iter()
        .map(|[x, y]| [x as f32, y as f32])
        .collect()
}

/// Monotone-chain convex hull of integer points, collinear points dropped,
/// positive shoelace area.
pub fn convex_hull(pts: &mut [[i32; 2]]) -> Vec<[i32; 2]> {
    pts.sort_unstable();
    let n = pts.len();
    if n < 3 {
        return pts.to_vec();
    }
    let cross = |o: [i32; 2], a: [i32; 2], b: [i32; 2]| -> i64 {
        i64::from(a[0] - o[0]) * i64::from(b[1] - o[1])
            - i64::from(a[1] - o[1]) * i64::from(b[0] - o[0])
    };
    let mut hull: Vec<[i32; 2]> = Vec::with_capacity(2 * n);
    for &p in pts.iter() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

/// The convex polygon `poly` (positive shoelace area) with every edge moved
/// inwards by `d` pixels; `poly` itself when that would collapse it.
pub fn shrink_convex(poly: &[[f32; 2]], d: f32) -> Vec<[f32; 2]> {
    let n = poly.len();
    if n < 3 || d <= 0.0 {
        return poly.to_vec();
    }
    // Offset line of edge i: point and direction.
    let lines: Vec<([f32; 2], [f32; 2])> = (0..n)
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let dir = [b[0] - a[0], b[1] - a[1]];
            let len = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt().max(1e-6);
            let nrm = [-dir[1] / len, dir[0] / len];
            ([a[0] + nrm[0] * d, a[1] + nrm[1] * d], dir)
        })
        .collect();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let (p, u) = lines[(i + n - 1) % n];
        let (q, v) = lines[i];
        let den = u[0] * v[1] - u[1] * v[0];
        if den.abs() < 1e-9 {
            out.push(q);
            continue;
        }
        let t = ((q[0] - p[0]) * v[1] - (q[1] - p[1]) * v[0]) / den;
        out.push([p[0] + u[0] * t, p[1] + u[1] * t]);
    }
    let area = |p: &[[f32; 2]]| -> f32 {
        (0..p.len())
            .map(|i| {
                let (a, b) = (p[i], p[(i + 1) % p.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum::<f32>()
            * 0.5
    };
    // Collapsed or turned inside out: keep the original.
    let a0 = area(poly);
    let a1 = area(&out);
    if a1 <= 0.25 * a0 || out.iter().flatten().any(|v| !v.is_finite()) {
        return poly.to_vec();
    }
    out
}

/// Drops the vertex cutting off the smallest triangle while more than
/// `max` vertices remain or that triangle is under `min_area` px² (at least
/// three vertices stay). On a convex polygon this only shrinks it.
pub fn simplify_convex(poly: &[[f32; 2]], max: usize, min_area: f32) -> Vec<[f32; 2]> {
    let mut p = poly.to_vec();
    let tri = |a: [f32; 2], b: [f32; 2], c: [f32; 2]| -> f32 {
        0.5 * ((b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])).abs()
    };
    while p.len() > 3 {
        let n = p.len();
        let (mut best, mut area) = (0usize, f32::INFINITY);
        for i in 0..n {
            let t = tri(p[(i + n - 1) % n], p[i], p[(i + 1) % n]);
            if t < area {
                area = t;
                best = i;
            }
        }
        if n <= max.max(3) && area >= min_area {
            break;
        }
        p.remove(best);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::polygon::signed_area;

    #[test]
    fn hull_bounds_the_pixels() {
        // A plus sign of 5 pixels in a 3x3 grid: hull is the octagon
        // through the pixel corners, area 7.
        let sel = |x: usize, y: usize| x == 1 || y == 1;
        let h = row_hull(3, 3, &sel);
        let f: Vec<[f64; 2]> = h.iter().map(|p| [p[0] as f64, p[1] as f64]).collect();
        assert!((signed_area(&f) - 7.0).abs() < 1e-9, "{h:?}");
        assert_eq!(h.len(), 8);
    }

    #[test]
    fn shrink_moves_edges_in() {
        let sq: Vec<[f32; 2]> = vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let s = shrink_convex(&sq, 1.0);
        let want = [[1.0, 1.0], [9.0, 1.0], [9.0, 9.0], [1.0, 9.0]];
        for (a, b) in s.iter().zip(want) {
            assert!(
                (a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5,
                "{s:?}"
            );
        }
        // Too much: unchanged.
        assert_eq!(shrink_convex(&sq, 6.0), sq);
    }

    #[test]
    fn simplify_keeps_the_bound() {
        let sq: Vec<[f32; 2]> = vec![
            [0.0, 0.0],
            [5.0, 0.0],
            [10.0, 0.0],
            [10.0, 10.0],
            [0.0, 10.0],
        ];
        let s = simplify_convex(&sq, 16, 1.0);
        assert_eq!(s.len(), 4, "collinear vertex dropped: {s:?}");
        let oct = simplify_convex(&sq, 3, 0.0);
        assert_eq!(oct.len(), 3);
    }

    /// A bright 20 x 16 body whose lower-left 6 x 6 corner is dark (a
    /// bumper the shadow test takes for shadow), with a cast shadow beyond
    /// its left and bottom sides, on a flat grey road.
    fn corner_scene() -> (WorkPlanes, Background) {
        let (w, h) = (48, 40);
        let flat = |v: u8| WorkPlanes {
            w,
            h,
            y: vec![v; w * h],
            cw: w / 2,
            ch: h / 2,
            u: vec![128; w * h / 4],
            v: vec![128; w * h / 4],
        };
        let bg = Background::new(
            flat(120),
            &[],
            &super::super::foreground::ForegroundRule::default(),
        );
        let mut f = flat(120);
        // Shadow: x 8..32, y 10..34 (left of and below the body), ratio 0.5.
        for y in 10..34 {
            for x in 8..32 {
                f.y[y * w + x] = 60;
            }
        }
        // Body: x 12..32, y 10..26; its lower-left corner x 12..18, y 20..26
        // darker than the shadow (ratio 0.25) and flat.
        for y in 10..26 {
            for x in 12..32 {
                f.y[y * w + x] = if x < 18 && y >= 20 { 30 } else { 220 };
            }
        }
        (f, bg)
    }

    fn corner_object(fill_box: bool) -> Object {
        let (f, bg) = corner_scene();
        let noise = super::super::foreground::frame_noise(&f, &bg.planes);
        let mut fg = Vec::new();
        super::super::foreground::foreground(
            &f,
            &bg,
            &noise,
            &super::super::foreground::ForegroundRule::default(),
            &mut fg,
        );
        let mut groups = Labeller::default();
        let comps = groups.label(&fg, f.w, f.h);
        let c = *comps.iter().max_by_key(|c| c.pixels).unwrap();
        let rule = BodyRule {
            fill_box,
            ..BodyRule::default()
        };
        object(
            &f,
            &bg,
            &noise,
            &fg,
            &groups,
            &c,
            &rule,
            &mut BodyScratch::default(),
        )
    }

    #[test]
    fn box_fill_keeps_the_dark_corner_and_drops_the_shadow() {
        let poly = |o: &Object| -> Vec<[f64; 2]> {
            o.body
                .iter()
                .map(|p| [f64::from(p[0]), f64::from(p[1])])
                .collect()
        };
        let filled = corner_object(true);
        let plain = corner_object(false);
        // The object box holds body and shadow.
        assert_eq!(filled.bbox, [8.0, 10.0, 32.0, 34.0]);
        assert!(filled.shadow_pixels > 0);
        let (a_fill, a_plain) = (signed_area(&poly(&filled)), signed_area(&poly(&plain)));
        // The body is 20 x 16 = 320 px, and the Sobel edge of its bright
        // part reaches one pixel into the shadow (those pixels fail the
        // texture test): at most 21 x 17. The plain hull cuts the dark
        // corner off diagonally.
        assert!(
            (320.0..=357.0).contains(&a_fill),
            "filled body area {a_fill}"
        );
        assert!(a_plain < a_fill - 12.0, "plain {a_plain}, filled {a_fill}");
        // None of the shadow beyond that is taken.
        for p in &filled.body {
            assert!(
                (11.0..=32.0).contains(&p[0]) && (10.0..=27.0).contains(&p[1]),
                "{:?}",
                filled.body
            );
        }
    }

    #[test]
    fn box_fill_leaves_an_angled_body_alone() {
        // A diagonal band (a vehicle seen at 45 degrees) fills half its
        // box: shadow-like pixels in its box corners stay out.
        let rule = BodyRule::default();
        let band = |x: usize, y: usize| (x as i32 - y as i32).abs() <= 3;
        let part = row_hull(20, 20, &band);
        assert!(hull_area(&part) < rule.fill_box_min * 400.0);
    }
}
