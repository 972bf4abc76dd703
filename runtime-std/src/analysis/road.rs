//! Lanes and the ground plane from the fitted paths.
//!
//! 1. Each vehicle's body anchor (the bottom centre of its mean polygon, not
//!    of its window, which holds the shadow too) is followed over its
//!    observed frames. A vehicle at constant speed on a straight lane makes
//!    a straight image line (the rational trajectory's shape), and all the
//!    lanes' lines meet at the road's vanishing point: the least-squares
//!    intersection of the paths' lines.
//! 2. A pinhole camera with zero roll, focal length `f` and principal point
//!    `(w/2, cy)` (both declared in the annotations' `[road]` table or
//!    assumed: `f = w`, i.e. a 53° horizontal field of view, and `cy = h/2`)
//!    looking towards that point fixes the road plane up to its scale: the
//!    road → image homography is `K [e_x | e_d | h·n]` with `e_d` the road
//!    direction, `e_x` across it and `n` the way down to the road.
//! 3. Paths mapped onto the road group into lanes by their lateral position
//!    (within 0.6 of a median vehicle width of each other); each lane gets
//!    its direction of travel (away from or towards the camera) from its
//!    vehicles' motion.
//! 4. The scale: adjacent lanes' centres are one lane width apart (declared
//!    `lane_width_m`, or 3.5 m assumed); with a single lane, a vehicle body
//!    is taken as 1.8 m wide. Which one was used is reported.

use crate::scene::model::VehicleModel;
use crate::scene::road::{LaneModel, RoadModel};
use nalgebra::{Matrix3, Vector3};

/// Lane width assumed when the annotations declare none, metres.
pub const ASSUMED_LANE_WIDTH_M: f64 = 3.5;

/// Body width a single lane's scale is taken from, metres.
pub const ASSUMED_BODY_WIDTH_M: f64 = 1.8;

pub use crate::annotation::RoadHints;

/// How the road was found, for the analysis report.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadReport {
    /// The vanishing point of the road direction, pixels.
    pub vanishing_point: [f64; 2],
    /// What fixed the scale, in words.
    pub scale_from: String,
    /// Vehicles left out of every lane (paths too short or far off).
    pub unassigned: Vec<u16>,
}

/// The bottom centre of a vehicle's body in window-normalised coordinates
/// (0..1 across and down the window), from its mean polygon.
pub fn body_anchor(v: &VehicleModel) -> [f64; 2] {
    let n = v.vertices;
    let (mut x0, mut x1, mut y1) = (f64::MAX, f64::MIN, f64::MIN);
    for k in 0..n {
        let (u, w) = (v.mean[2 * k] as f64, v.mean[2 * k + 1] as f64);
        x0 = x0.min(u);
        x1 = x1.max(u);
        y1 = y1.max(w);
    }
    if n == 0 {
        return [0.5, 1.0];
    }
    [0.5 * (x0 + x1), y1]
}

/// [`body_anchor`] of a pack vehicle, plus the body's width as a fraction
/// of the window: `[x, y, width]`.
pub fn body_anchor_core(m: &lanesprite_core::pack::VehicleView<'_>) -> [f64; 3] {
    let n = m.vertices();
    let (mut x0, mut x1, mut y1) = (f64::MAX, f64::MIN, f64::MIN);
    for k in 0..n {
        let u = m.mean(2 * k) as f64 / 8192.0;
        let w = m.mean(2 * k + 1) as f64 / 8192.0;
        x0 = x0.min(u);
        x1 = x1.max(u);
        y1 = y1.max(w);
    }
    if n == 0 {
        return [0.5, 1.0, 1.0];
    }
    [0.5 * (x0 + x1), y1, x1 - x0]
}

/// The body anchor of `v` in pixels at frame `t`.
pub fn anchor_px(v: &VehicleModel, a: [f64; 2], t: f64) -> Option<[f64; 2]> {
    let w = v.window(t)?;
    Some([w[0] + a[0] * (w[2] - w[0]), w[1] + a[1] * (w[3] - w[1])])
}

/// Body width in pixels of `v` at frame `t`.
fn body_width_px(v: &VehicleModel, t: f64) -> Option<f64> {
    let n = v.vertices;
    let (mut x0, mut x1) = (f64::MAX, f64::MIN);
    for k in 0..n {
        x0 = x0.min(v.mean[2 * k] as f64);
        x1 = x1.max(v.mean[2 * k] as f64);
    }
    let w = v.window(t)?;
    Some((x1 - x0) * (w[2] - w[0]))
}

struct Track {
    vehicle: u16,
    /// Anchor pixels at the observed frames.
    px: Vec<[f64; 2]>,
    /// Anchor pixels over the drawable path.
    path_px: Vec<[f64; 2]>,
    /// Body width in pixels at the observed frames.
    width_px: Vec<f64>,
}

/// Least-squares point nearest to the lines `a·x + b·y = c` (unit normals),
/// each weighted.
fn intersect(lines: &[([f64; 3], f64)]) -> Option<[f64; 2]> {
    let (mut s11, mut s12, mut s22, mut r1, mut r2) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for &([a, b, c], w) in lines {
        s11 += w * a * a;
        s12 += w * a * b;
        s22 += w * b * b;
        r1 += w * a * c;
        r2 += w * b * c;
    }
    let det = s11 * s22 - s12 * s12;
    if det.abs() < 1e-12 * (s11 + s22).max(1e-300).powi(2) {
        return None;
    }
    Some([(r1 * s22 - r2 * s12) / det, (s11 * r2 - s12 * r1) / det])
}

/// Total-least-squares line through points: unit normal `(a, b)` and `c`.
fn fit_line(p: &[[f64; 2]]) -> Option<[f64; 3]> {
    let n = p.len() as f64;
    if p.len() < 2 {
        return None;
    }
    let (mx, my) = (
        p.iter().map(|q| q[0]).sum::<f64>() / n,
        p.iter().map(|q| q[1]).sum::<f64>() / n,
    );
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for q in p {
        let (dx, dy) = (q[0] - mx, q[1] - my);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    // Direction = principal eigenvector; the normal is perpendicular to it.
    let theta = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (dx, dy) = (theta.cos(), theta.sin());
    if sxx + syy < 1.0 {
        return None; // shorter than a pixel
    }
    let (a, b) = (-dy, dx);
    Some([a, b, a * mx + b * my])
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The road → image homography of a zero-roll camera with focal length `f`
/// and principal point `(cx, cy)` looking along the direction whose
/// vanishing point is `vp`, `height` above the road (any unit: the road's).
/// Road x is across (to the image's right), road y along (away).
fn camera_homography(f: f64, cx: f64, cy: f64, vp: [f64; 2], height: f64) -> Matrix3<f64> {
    let k = Matrix3::new(f, 0.0, cx, 0.0, f, cy, 0.0, 0.0, 1.0);
    let d = Vector3::new((vp[0] - cx) / f, (vp[1] - cy) / f, 1.0).normalize();
    // Zero roll: the camera's x axis lies in the road plane.
    let x = Vector3::new(1.0, 0.0, 0.0);
    let ex = (x - d * d.dot(&x)).normalize();
    // Down to the road (camera y points down in the image).
    let mut n = d.cross(&ex).normalize();
    if n.y < 0.0 {
        n = -n;
    }
    let m = Matrix3::from_columns(&[ex, d, n * height]);
    k * m
}

fn to_road(hinv: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    let q = hinv * Vector3::new(p[0], p[1], 1.0);
    (q.z.abs() > 1e-12).then(|| [q.x / q.z, q.y / q.z])
}

/// Finds the lanes and the ground plane of `vehicles` in a `w × h` frame,
/// or `None` when the paths do not meet in a vanishing point (fewer than
/// two usable paths, or all parallel).
pub fn find_road(
    vehicles: &[VehicleModel],
    w: usize,
    h: usize,
    hints: RoadHints,
) -> Option<(RoadModel, RoadReport)> {
    let mut tracks = Vec::new();
    for (i, v) in vehicles.iter().enumerate() {
        let a = body_anchor(v);
        let mut px = Vec::new();
        let mut width_px = Vec::new();
        for t in v.observed.0..=v.observed.1 {
            if let (Some(p), Some(bw)) = (anchor_px(v, a, t as f64), body_width_px(v, t as f64)) {
                px.push(p);
                width_px.push(bw);
            }
        }
        let path_px = (v.path.0..=v.path.1)
            .filter_map(|t| anchor_px(v, a, t as f64))
            .collect();
        tracks.push(Track {
            vehicle: i as u16,
            px,
            path_px,
            width_px,
        });
    }
    let lines: Vec<([f64; 3], f64)> = tracks
        .iter()
        .filter_map(|t| {
            let l = fit_line(&t.px)?;
            let (a, b) = (t.px[0], t.px[t.px.len() - 1]);
            let len = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            Some((l, len))
        })
        .collect();
    if lines.len() < 2 {
        return None;
    }
    let mut vp = intersect(&lines)?;
    // One pass of outlier rejection: drop lines far from the first estimate.
    let mut res: Vec<f64> = lines
        .iter()
        .map(|(l, _)| (l[0] * vp[0] + l[1] * vp[1] - l[2]).abs())
        .collect();
    let cut = 3.0 * median(&mut res.clone()).max(2.0);
    let kept: Vec<_> = lines
        .iter()
        .zip(&res)
        .filter(|(_, &r)| r <= cut)
        .map(|(l, _)| *l)
        .collect();
    if kept.len() >= 2 {
        vp = intersect(&kept).unwrap_or(vp);
    }
    res.clear();
    let f = hints.focal_px.unwrap_or(w as f64);
    let (cx, cy) = (w as f64 / 2.0, hints.principal_y.unwrap_or(h as f64 / 2.0));
    if vp[1] >= h as f64 {
        return None; // vanishing below the frame: not a road seen from above
    }
    let h1 = camera_homography(f, cx, cy, vp, 1.0);
    let h1inv = h1.try_inverse()?;
    // Lateral position, body width (road units at height 1) and motion.
    struct OnRoad {
        vehicle: u16,
        x: f64,
        width: f64,
        towards: bool,
        samples: Vec<[f64; 2]>,
        path: Vec<[f64; 2]>,
    }
    let mut on = Vec::new();
    for t in &tracks {
        let samples: Vec<[f64; 2]> = t.px.iter().filter_map(|&p| to_road(&h1inv, p)).collect();
        if samples.len() < 2 {
            continue;
        }
        let mut xs: Vec<f64> = samples.iter().map(|p| p[0]).collect();
        // Body width in road units: pixels over the local across-scale.
        let mut ws: Vec<f64> =
            t.px.iter()
                .zip(&t.width_px)
                .filter_map(|(&p, &bw)| {
                    let a = to_road(&h1inv, [p[0] - bw / 2.0, p[1]])?;
                    let b = to_road(&h1inv, [p[0] + bw / 2.0, p[1]])?;
                    Some(((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
                })
                .collect();
        let towards = samples[samples.len() - 1][1] < samples[0][1];
        on.push(OnRoad {
            vehicle: t.vehicle,
            x: median(&mut xs),
            width: median(&mut ws),
            towards,
            samples,
            path: t
                .path_px
                .iter()
                .filter_map(|&p| to_road(&h1inv, p))
                .collect(),
        });
    }
    if on.is_empty() {
        return None;
    }
    let body = median(&mut on.iter().map(|o| o.width).collect::<Vec<_>>());
    on.sort_by(|a, b| a.x.total_cmp(&b.x));
    // Group by lateral position.
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for i in 0..on.len() {
        match groups.last_mut() {
            Some(g) if on[i].x - on[*g.last().unwrap_or(&i)].x < 0.6 * body => g.push(i),
            _ => groups.push(vec![i]),
        }
    }
    groups.truncate(lanesprite_core::road::MAX_ROAD_LANES);
    let centres: Vec<f64> = groups
        .iter()
        .map(|g| median(&mut g.iter().map(|&i| on[i].x).collect::<Vec<_>>()))
        .collect();
    let lane_w = hints.lane_width_m.unwrap_or(ASSUMED_LANE_WIDTH_M);
    let (scale, scale_from) = if centres.len() >= 2 {
        // The smallest spacing of neighbours is one lane width.
        let spacing = centres
            .windows(2)
            .map(|c| c[1] - c[0])
            .fold(f64::MAX, f64::min);
        (
            lane_w / spacing,
            format!(
                "adjacent lanes {} m apart ({})",
                lane_w,
                if hints.lane_width_m.is_some() {
                    "declared"
                } else {
                    "assumed"
                }
            ),
        )
    } else {
        (
            ASSUMED_BODY_WIDTH_M / body,
            format!("one lane: vehicle bodies assumed {ASSUMED_BODY_WIDTH_M} m wide"),
        )
    };
    // Height `scale` makes road units metres.
    let hm = camera_homography(f, cx, cy, vp, scale);
    let mut lanes = Vec::new();
    let mut unassigned = Vec::new();
    for (g, &c) in groups.iter().zip(&centres) {
        let towards = g.iter().filter(|&&i| on[i].towards).count() * 2 > g.len();
        let members: Vec<u16> = g
            .iter()
            .filter(|&&i| on[i].towards == towards)
            .map(|&i| on[i].vehicle)
            .collect();
        unassigned.extend(
            g.iter()
                .filter(|&&i| on[i].towards != towards)
                .map(|&i| on[i].vehicle),
        );
        let ds = |pts: &dyn Fn(&OnRoad) -> &Vec<[f64; 2]>| {
            let mut lo = f64::MAX;
            let mut hi = f64::MIN;
            for &i in g.iter().filter(|&&i| on[i].towards == towards) {
                for p in pts(&on[i]) {
                    lo = lo.min(p[1] * scale);
                    hi = hi.max(p[1] * scale);
                }
            }
            (lo, hi)
        };
        let (o_lo, o_hi) = ds(&|o: &OnRoad| &o.samples);
        let (p_lo, p_hi) = ds(&|o: &OnRoad| &o.path);
        let (lo, hi) = (p_lo.min(o_lo), p_hi.max(o_hi));
        // NaN-safe: a lane needs a finite extent of positive length.
        if hi.partial_cmp(&lo) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        let x = c * scale;
        let (entry, exit) = if towards { (hi, lo) } else { (lo, hi) };
        let len = (hi - lo).abs();
        let observed = if towards {
            (entry - o_hi, entry - o_lo)
        } else {
            (o_lo - entry, o_hi - entry)
        };
        lanes.push(LaneModel {
            direction: u8::from(towards),
            points: vec![[x, entry], [x, exit]],
            observed: (observed.0.clamp(0.0, len), observed.1.clamp(0.0, len)),
            members,
        });
    }
    if lanes.is_empty() {
        return None;
    }
    let homography = [
        [hm[(0, 0)], hm[(0, 1)], hm[(0, 2)]],
        [hm[(1, 0)], hm[(1, 1)], hm[(1, 2)]],
        [hm[(2, 0)], hm[(2, 1)], hm[(2, 2)]],
    ];
    // Not normalised to h33 = 1: the road origin (below the camera) may be
    // out of view, even at infinity for a shift lens; w > 0 ahead of it.
    Some((
        RoadModel {
            lane_width_m: lane_w,
            declared: hints.lane_width_m.is_some(),
            homography,
            focal_px: f,
            lanes,
        },
        RoadReport {
            vanishing_point: vp,
            scale_from,
            unassigned,
        },
    ))
}
