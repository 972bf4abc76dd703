//! Lanes and kinds of the kept tracks, and the quotas that choose how many
//! of them to model ("model only what a scene requires": enough vehicles
//! per lane and per kind, not every car in the clip).
//!
//! Two tracks share a lane when they move the same way and the bottom
//! centre of each one's window runs along the other's path: the median
//! distance from one's path points to the other's path, where the two
//! overlap, is at most [`SAME_LANE`] of the vehicle's window width, both
//! ways (where both are defined); lanes are the groups this links (single
//! linkage).
//! Lanes are numbered left to right by the mean x of their paths. A
//! vehicle is *large* when its window, at the lane's middle row, is more
//! than [`LARGE`] times the lane's median width.

use super::select::Candidate;

/// Most distance between paths of one lane, in window widths.
pub const SAME_LANE: f64 = 0.3;
/// Least width ratio of a large vehicle.
pub const LARGE: f64 = 1.3;

/// Points sampled along each path.
const SAMPLES: usize = 12;

/// A vehicle's kind, by size within its lane.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Kind {
    /// An ordinary vehicle of its lane.
    Car,
    /// A large one (van, lorry, bus).
    Large,
}

impl Kind {
    /// The word used in names.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Car => "car",
            Kind::Large => "large",
        }
    }
}

/// Path samples: bottom centre and window width.
fn path(c: &Candidate) -> Vec<([f64; 2], f64)> {
    let (a, b) = (f64::from(c.first), f64::from(c.last));
    (0..SAMPLES)
        .filter_map(|i| {
            let t = a + (b - a) * i as f64 / (SAMPLES - 1) as f64;
            let w = c.fit.window(t)?;
            Some(([0.5 * (w[0] + w[2]), w[3]], (w[2] - w[0]).max(1.0)))
        })
        .collect()
}

/// Distance from point `p` to the polyline `q` when `p` projects onto it
/// (within half a width of its ends), else `None`.
fn to_path(p: [f64; 2], q: &[([f64; 2], f64)], width: f64) -> Option<f64> {
    let mut best: Option<f64> = None;
    for (k, s) in q.windows(2).enumerate() {
        let (a, b) = (s[0].0, s[1].0);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len2 = d[0] * d[0] + d[1] * d[1];
        if len2 <= 0.0 {
            continue;
        }
        let len = len2.sqrt();
        let u = ((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2;
        let slack = 0.5 * width / len;
        let lo = if k == 0 { -slack } else { 0.0 };
        let hi = if k + 2 == q.len() { 1.0 + slack } else { 1.0 };
        if u < lo || u > hi {
            continue;
        }
        let u = u.clamp(0.0, 1.0);
        let e = [a[0] + u * d[0] - p[0], a[1] + u * d[1] - p[1]];
        let dist = (e[0] * e[0] + e[1] * e[1]).sqrt();
        best = Some(best.map_or(dist, |b: f64| b.min(dist)));
    }
    best
}

/// Median distance of `a`'s points to `b`'s path, in `a`'s widths, over
/// the points that project onto it (at least three), else `None`.
fn one_sided(a: &[([f64; 2], f64)], b: &[([f64; 2], f64)]) -> Option<f64> {
    let mut d: Vec<f64> = a
        .iter()
        .filter_map(|&(p, w)| to_path(p, b, w).map(|x| x / w))
        .collect();
    if d.len() < 3 {
        return None;
    }
    d.sort_by(f64::total_cmp);
    Some(d[d.len() / 2])
}

fn direction(p: &[([f64; 2], f64)]) -> [f64; 2] {
    match (p.first(), p.last()) {
        (Some(a), Some(b)) => [b.0[0] - a.0[0], b.0[1] - a.0[1]],
        _ => [0.0, 0.0],
    }
}

/// Lane (1-based, left to right) and kind of every candidate.
pub fn lanes(cands: &[Candidate]) -> Vec<(usize, Kind)> {
    let n = cands.len();
    let paths: Vec<_> = cands.iter().map(path).collect();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for i in 0..n {
        for j in i + 1..n {
            let (di, dj) = (direction(&paths[i]), direction(&paths[j]));
            if di[0] * dj[0] + di[1] * dj[1] <= 0.0 {
                continue;
            }
            let d = [
                one_sided(&paths[i], &paths[j]),
                one_sided(&paths[j], &paths[i]),
            ];
            let far = d.iter().flatten().fold(f64::NEG_INFINITY, |a, &b| a.max(b));
            if far.is_finite() && far <= SAME_LANE {
                let (a, b) = (find(&mut parent, i), find(&mut parent, j));
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let roots: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
    let mut groups: Vec<usize> = roots.clone();
    groups.sort_unstable();
    groups.dedup();
    let mean_x = |g: usize| {
        let pts: Vec<f64> = (0..n)
            .filter(|&i| roots[i] == g)
            .flat_map(|i| paths[i].iter().map(|p| p.0[0]))
            .collect();
        pts.iter().sum::<f64>() / pts.len().max(1) as f64
    };
    groups.sort_by(|&a, &b| mean_x(a).total_cmp(&mean_x(b)));
    let mut out = vec![(0usize, Kind::Car); n];
    for (li, &g) in groups.iter().enumerate() {
        let members: Vec<usize> = (0..n).filter(|&i| roots[i] == g).collect();
        // Width at the lane's middle row (nearest sample of each member).
        let mut ys: Vec<f64> = members
            .iter()
            .flat_map(|&i| paths[i].iter().map(|p| p.0[1]))
            .collect();
        ys.sort_by(f64::total_cmp);
        let y_ref = ys.get(ys.len() / 2).copied().unwrap_or(0.0);
        let width = |i: usize| {
            paths[i]
                .iter()
                .min_by(|a, b| (a.0[1] - y_ref).abs().total_cmp(&(b.0[1] - y_ref).abs()))
                .map_or(1.0, |p| p.1)
        };
        let mut widths: Vec<f64> = members.iter().map(|&i| width(i)).collect();
        widths.sort_by(f64::total_cmp);
        let median = widths[widths.len() / 2];
        for &i in &members {
            let kind = if members.len() >= 3 && width(i) > LARGE * median {
                Kind::Large
            } else {
                Kind::Car
            };
            out[i] = (li + 1, kind);
        }
    }
    out
}

/// How many vehicles to model.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Quota {
    /// At most this many in all.
    pub max_vehicles: Option<usize>,
    /// At most this many per lane and kind.
    pub per_lane: Option<usize>,
}

/// The candidates to model (indices, best first within each lane/kind),
/// chosen by score: at most `per_lane` of each lane and kind, then, while
/// more than `max_vehicles` remain, round robin over the lane/kind groups
/// (best group first) so that every lane is covered before any gets a
/// second vehicle.
pub fn choose(cands: &[Candidate], lanes: &[(usize, Kind)], quota: &Quota) -> Vec<usize> {
    let mut groups: std::collections::BTreeMap<(usize, Kind), Vec<usize>> = Default::default();
    for (i, &lk) in lanes.iter().enumerate() {
        groups.entry(lk).or_default().push(i);
    }
    let mut lists: Vec<Vec<usize>> = groups
        .into_values()
        .map(|mut v| {
            v.sort_by(|&a, &b| cands[b].score.total_cmp(&cands[a].score));
            if let Some(q) = quota.per_lane {
                v.truncate(q);
            }
            v
        })
        .collect();
    lists.sort_by(|a, b| cands[b[0]].score.total_cmp(&cands[a[0]].score));
    let total: usize = lists.iter().map(Vec::len).sum();
    let cap = quota.max_vehicles.unwrap_or(total).min(total);
    let mut out = Vec::with_capacity(cap);
    let mut round = 0;
    while out.len() < cap {
        for l in &lists {
            if out.len() < cap {
                if let Some(&i) = l.get(round) {
                    out.push(i);
                }
            }
        }
        round += 1;
    }
    out
}
