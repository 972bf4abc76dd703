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
    /// Where the focal length came from, in words.
    pub focal_from: String,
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

/// The frames of `v`'s fitted path from its drawn path outward to where
/// the window leaves the `w × h` picture or shrinks below 2 px (at most
/// 1500 frames each way): the lane's geometry. The drawn path stops where
/// the vehicle's scale is no longer plausible, but the lane goes on to the
/// picture's edge, where engine traffic enters and leaves.
fn geometric_path(v: &VehicleModel, w: usize, h: usize) -> (i64, i64) {
    let (w, h) = (w as f64, h as f64);
    let ok = |t: i64| {
        v.window(t as f64).is_some_and(|q| {
            q[2] - q[0] >= 2.0
                && q[3] - q[1] >= 2.0
                && q[2] > 0.0
                && q[0] < w
                && q[3] > 0.0
                && q[1] < h
        })
    };
    let (mut p0, mut p1) = v.path;
    while v.path.0 - p0 < 1500 && ok(p0 - 1) {
        p0 -= 1;
    }
    while p1 - v.path.1 < 1500 && ok(p1 + 1) {
        p1 += 1;
    }
    (p0, p1)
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
    find_road_on(vehicles, None, w, h, hints)
}

/// [`find_road`] with the scene's background luma (`w × h`, row-major):
/// when no focal length is declared it is taken from the dashes of the
/// lane lines between neighbouring lanes of one direction (one dash cycle
/// is `dash_cycle_m`, declared or [`ASSUMED_DASH_CYCLE_M`]), else assumed
/// `f = w`. The vanishing point and a lane width fix the road only up to
/// the focal length, which scales every distance along the road: the
/// assumption alone put cdnet-highway's cars at 16 km/h.
pub fn find_road_on(
    vehicles: &[VehicleModel],
    background: Option<&[u8]>,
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
        let (p0, p1) = geometric_path(v, w, h);
        let path_px = (p0..=p1)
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
    let (cx, cy) = (w as f64 / 2.0, hints.principal_y.unwrap_or(h as f64 / 2.0));
    if vp[1] >= h as f64 {
        return None; // vanishing below the frame: not a road seen from above
    }
    let camera = Camera { cx, cy, vp };
    let Some(f) = hints.focal_px else {
        let f0 = w as f64;
        let first = build(
            &tracks,
            camera,
            f0,
            hints,
            "assumed (f = frame width)".into(),
        )?;
        let Some(luma) = background.filter(|l| l.len() == w * h) else {
            return Some(first);
        };
        return Some(from_dashes(&tracks, camera, luma, w, h, hints, first));
    };
    build(&tracks, camera, f, hints, "declared".into())
}

/// Principal point and vanishing point, pixels.
#[derive(Clone, Copy, Debug)]
struct Camera {
    cx: f64,
    cy: f64,
    vp: [f64; 2],
}

/// The lanes and ground plane of `tracks` seen through `camera` with focal
/// length `f` (`focal_from` says where `f` came from).
fn build(
    tracks: &[Track],
    camera: Camera,
    f: f64,
    hints: RoadHints,
    focal_from: String,
) -> Option<(RoadModel, RoadReport)> {
    let Camera { cx, cy, vp } = camera;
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
    for t in tracks {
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
            focal_from,
            unassigned,
        },
    ))
}

/// One dash cycle (a dash and the gap to the next) of the lane lines
/// between lanes of one direction, metres, when none is declared: 12 m is
/// the US 10 ft + 30 ft and the Italian motorways' 4.5 + 7.5 m; UK
/// motorways use 9 m, German 18 m (declare `dash_cycle_m` there).
pub const ASSUMED_DASH_CYCLE_M: f64 = 12.0;

/// Dash ends found on the lane lines, image pixels: per line, each dash as
/// `[near end, far end]`, nearest first.
type Dashes = Vec<Vec<[[f64; 2]; 2]>>;

fn matrix(h: &[[f64; 3]; 3]) -> Matrix3<f64> {
    Matrix3::new(
        h[0][0], h[0][1], h[0][2], h[1][0], h[1][1], h[1][2], h[2][0], h[2][1], h[2][2],
    )
}

fn project(h: &Matrix3<f64>, p: [f64; 2]) -> Option<[f64; 2]> {
    to_road(h, p)
}

/// The focal length that makes the lane lines' dash cycle
/// `dash_cycle_m` long on the road, starting from the road `first` built
/// with the assumed focal length; `first` itself (its report saying why)
/// when the lines show no dashes to measure.
fn from_dashes(
    tracks: &[Track],
    camera: Camera,
    luma: &[u8],
    w: usize,
    h: usize,
    hints: RoadHints,
    first: (RoadModel, RoadReport),
) -> (RoadModel, RoadReport) {
    let dashes = find_dashes(&first.0, camera, luma, w, h);
    let count: usize = dashes.iter().map(Vec::len).sum();
    let keep_first = |why: &str| {
        let (m, mut r) = first.clone();
        r.focal_from = format!("{} ({why})", r.focal_from);
        (m, r)
    };
    let cycle_m = hints.dash_cycle_m.unwrap_or(ASSUMED_DASH_CYCLE_M);
    let mut f = first.0.focal_px;
    for _ in 0..12 {
        let Some((m, _)) = build(tracks, camera, f, hints, String::new()) else {
            break;
        };
        let Some(c) = dash_cycle(&m.homography, &dashes) else {
            return keep_first(if count == 0 {
                "no lane dashes seen"
            } else {
                "lane dashes seen, no regular cycle"
            });
        };
        let ratio = cycle_m / c;
        if !ratio.is_finite() || ratio <= 0.0 {
            break;
        }
        if (ratio - 1.0).abs() < 1e-6 {
            if !(0.25 * w as f64..=25.0 * w as f64).contains(&f) {
                return keep_first("the lane dashes give an implausible focal length");
            }
            let why = format!(
                "from lane dashes {cycle_m} m apart ({}; {count} dashes on {} lane lines)",
                if hints.dash_cycle_m.is_some() {
                    "declared"
                } else {
                    "assumed"
                },
                dashes.iter().filter(|d| !d.is_empty()).count()
            );
            return build(tracks, camera, f, hints, why).unwrap_or_else(|| keep_first("?"));
        }
        f *= ratio;
    }
    keep_first("the dash fit did not converge")
}

/// The lane lines between neighbouring lanes of one direction of `road`,
/// searched for dashes in the background `luma`.
fn find_dashes(road: &RoadModel, camera: Camera, luma: &[u8], w: usize, h: usize) -> Dashes {
    let hm = matrix(&road.homography);
    let Some(hinv) = hm.try_inverse() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for pair in road.lanes.windows(2) {
        if pair[0].direction != pair[1].direction {
            continue;
        }
        let xb = 0.5 * (pair[0].points[0][0] + pair[1].points[0][0]);
        let lane_m = (pair[1].points[0][0] - pair[0].points[0][0]).abs();
        let ys = pair.iter().flat_map(|l| l.points.iter().map(|p| p[1]));
        let lo = ys.clone().fold(f64::MAX, f64::min);
        let hi = ys.fold(f64::MIN, f64::max);
        let (Some(a), Some(b)) = (project(&hm, [xb, lo]), project(&hm, [xb, hi])) else {
            continue;
        };
        // Pixels of one lane width at image point `p`, along the row.
        let lane_px = |p: [f64; 2]| -> f64 {
            let Some(r) = to_road(&hinv, p) else {
                return 0.0;
            };
            match (
                project(&hm, [r[0] - 0.5 * lane_m, r[1]]),
                project(&hm, [r[0] + 0.5 * lane_m, r[1]]),
            ) {
                (Some(l), Some(r)) => ((l[0] - r[0]).powi(2) + (l[1] - r[1]).powi(2)).sqrt(),
                _ => 0.0,
            }
        };
        let near = if a[1] > b[1] { a } else { b };
        out.push(dashes_on(luma, w, h, camera.vp, near, &lane_px));
    }
    out
}

/// Luma at `(x, y)`, or `None` outside the frame.
fn at(luma: &[u8], w: usize, h: usize, x: i64, y: i64) -> Option<f64> {
    (x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h)
        .then(|| luma[y as usize * w + x as usize] as f64)
}

/// Marking contrast on row `v` around column `x`: the brightest pixel
/// within `reach` of it over the median of the road `0.2..0.4` lane widths
/// to either side; and that pixel's column.
fn contrast(
    luma: &[u8],
    w: usize,
    h: usize,
    x: f64,
    v: i64,
    reach: f64,
    lane: f64,
) -> Option<(f64, f64)> {
    let xi = x.round() as i64;
    let r = reach.round().max(1.0) as i64;
    let mut peak: Option<(f64, f64)> = None;
    for dx in -r..=r {
        if let Some(l) = at(luma, w, h, xi + dx, v) {
            if peak.is_none_or(|p| l > p.0) {
                peak = Some((l, (xi + dx) as f64));
            }
        }
    }
    let (p, px) = peak?;
    let mut base = Vec::new();
    let (b0, b1) = ((0.2 * lane).round() as i64, (0.4 * lane).round() as i64);
    for d in b0.max(r + 1)..=b1.max(r + 2) {
        base.extend(at(luma, w, h, xi - d, v));
        base.extend(at(luma, w, h, xi + d, v));
    }
    if base.len() < 4 {
        return None;
    }
    Some((p - median(&mut base), px))
}

/// Dashes on the image line from `near` towards the vanishing point `vp`:
/// rows where the line is brighter than the road beside it, grouped into
/// runs. The line is first re-aimed (through `vp`) at the markings found
/// within 0.3 lane widths of it, then followed within 0.08 lane widths
/// until a lane is narrower than 10 px.
fn dashes_on(
    luma: &[u8],
    w: usize,
    h: usize,
    vp: [f64; 2],
    near: [f64; 2],
    lane_px: &dyn Fn([f64; 2]) -> f64,
) -> Vec<[[f64; 2]; 2]> {
    let x_at = |slope: f64, v: f64| vp[0] + slope * (v - vp[1]);
    let dy = near[1] - vp[1];
    if dy < 1.0 {
        return Vec::new();
    }
    let slope0 = (near[0] - vp[0]) / dy;
    let rows = || {
        let start = near[1].min(h as f64 - 1.0).floor() as i64;
        (0..=start)
            .rev()
            .map(|v| v as f64)
            .take_while(move |&v| v > vp[1] + 1.0)
    };
    // Pass 1: where the markings are, across a wide reach.
    let mut found = Vec::new();
    let mut strengths = Vec::new();
    for v in rows() {
        let x = x_at(slope0, v);
        let lane = lane_px([x, v]);
        if lane < 10.0 {
            break;
        }
        if let Some((c, px)) = contrast(luma, w, h, x, v as i64, 0.3 * lane, lane) {
            strengths.push(c);
            found.push((c, (px - vp[0]) / (v - vp[1])));
        }
    }
    if found.len() < 8 {
        return Vec::new();
    }
    let thr = (0.5 * percentile(&mut strengths, 0.9)).max(10.0);
    let mut slopes: Vec<f64> = found
        .iter()
        .filter(|(c, _)| *c > thr)
        .map(|(_, s)| *s)
        .collect();
    if slopes.len() < 4 {
        return Vec::new();
    }
    let slope = median(&mut slopes);
    // Pass 2: along the re-aimed line, narrowly.
    let mut on = Vec::new(); // (row, marking?)
    let mut cs = Vec::new();
    for v in rows() {
        let x = x_at(slope, v);
        let lane = lane_px([x, v]);
        if lane < 10.0 {
            break;
        }
        match contrast(luma, w, h, x, v as i64, (0.08 * lane).max(1.5), lane) {
            Some((c, _)) => {
                cs.push(c);
                on.push((v, c));
            }
            None => break,
        }
    }
    if on.len() < 8 {
        return Vec::new();
    }
    let thr = (0.5 * percentile(&mut cs, 0.9)).max(10.0);
    // Runs of marked rows (a single unmarked row inside a run is noise),
    // nearest first; runs touching the ends of the search are cut off.
    let mut runs: Vec<(f64, f64)> = Vec::new(); // (near row, far row)
    let mut cur: Option<(f64, f64)> = None;
    let mut holes = 0;
    for (k, &(v, c)) in on.iter().enumerate() {
        if c > thr {
            cur = Some(cur.map_or((v, v), |(n, _)| (n, v)));
            holes = 0;
            if k == 0 {
                cur = Some((f64::INFINITY, v));
            }
        } else if let Some(r) = cur {
            holes += 1;
            if holes > 1 {
                runs.push(r);
                cur = None;
                holes = 0;
            }
        }
    }
    runs.retain(|&(n, f)| n.is_finite() && n - f >= 1.0);
    // Dashes must be separated by a real gap.
    let mut dashes = Vec::new();
    for (i, &(n, f)) in runs.iter().enumerate() {
        if i > 0 && runs[i - 1].1 - n < 2.0 {
            continue;
        }
        let (vn, vf) = (n + 0.5, f - 0.5);
        dashes.push([[x_at(slope, vn), vn], [x_at(slope, vf), vf]]);
    }
    dashes
}

fn percentile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// The dash cycle of `dashes` on the road of `homography`, metres: from
/// one dash's middle to the next, a missed dash counted as a double cycle;
/// `None` without two cycles that agree within 25 %.
fn dash_cycle(homography: &[[f64; 3]; 3], dashes: &Dashes) -> Option<f64> {
    let hinv = matrix(homography).try_inverse()?;
    let mut steps = Vec::new();
    for line in dashes {
        let mids: Vec<f64> = line
            .iter()
            .filter_map(|d| Some(0.5 * (to_road(&hinv, d[0])?[1] + to_road(&hinv, d[1])?[1])))
            .collect();
        steps.extend(mids.windows(2).map(|m| (m[1] - m[0]).abs()));
    }
    if steps.len() < 2 {
        return None;
    }
    let first = median(&mut steps.clone());
    let (mut sum, mut n) = (0.0, 0.0);
    for s in &steps {
        let k = (s / first).round().max(1.0);
        if (s / k / first - 1.0).abs() < 0.25 {
            sum += s;
            n += k;
        }
    }
    (n >= 2.0).then(|| sum / n)
}

/// The luma of `frame` (`width × height`): its first plane, or for RGB
/// `(77 R + 150 G + 29 B + 128) / 256`.
pub fn luma_of(frame: &crate::io::Frame) -> std::borrow::Cow<'_, [u8]> {
    use lanesprite_core::frame::Layout;
    match frame.layout {
        Layout::Mono | Layout::Yuv420 => std::borrow::Cow::Borrowed(&frame.planes[0]),
        Layout::Rgb => std::borrow::Cow::Owned(
            frame.planes[0]
                .iter()
                .zip(&frame.planes[1])
                .zip(&frame.planes[2])
                .map(|((&r, &g), &b)| {
                    ((77 * r as u32 + 150 * g as u32 + 29 * b as u32 + 128) >> 8) as u8
                })
                .collect(),
        ),
    }
}

/// Speeds that look like a road's, km/h: what `analyze` checks the median
/// observed speed against (a ground plane outside it is reported as
/// probably mis-scaled).
pub const PLAUSIBLE_SPEED_KMH: (f64, f64) = (20.0, 160.0);

/// Each lane member's mean speed over its observed frames through the
/// road's ground plane at `fps` frames per second, km/h, in lane order.
pub fn observed_speeds_kmh(vehicles: &[VehicleModel], road: &RoadModel, fps: f64) -> Vec<f64> {
    let Some(hinv) = matrix(&road.homography).try_inverse() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for l in &road.lanes {
        for &m in &l.members {
            let Some(v) = vehicles.get(m as usize) else {
                continue;
            };
            let a = body_anchor(v);
            let (t0, t1) = (v.observed.0 as f64, v.observed.1 as f64);
            let (Some(p0), Some(p1)) = (anchor_px(v, a, t0), anchor_px(v, a, t1)) else {
                continue;
            };
            let (Some(r0), Some(r1)) = (to_road(&hinv, p0), to_road(&hinv, p1)) else {
                continue;
            };
            if t1 > t0 {
                let d = ((r1[0] - r0[0]).powi(2) + (r1[1] - r0[1]).powi(2)).sqrt();
                out.push(d / (t1 - t0) * fps * 3.6);
            }
        }
    }
    out
}

/// The median of `speeds`, or `None` when there are none.
pub fn median_speed(speeds: &[f64]) -> Option<f64> {
    (!speeds.is_empty()).then(|| median(&mut speeds.to_vec()))
}
