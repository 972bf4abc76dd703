//! Rational trajectory of a vehicle window, fitted to key windows.
//!
//! METHOD.md "Trajectory": each window coordinate follows
//! `x(t) = (p t + q) / (1 + r t)`, `t` relative to a reference time `t_ref`
//! (the middle of the keys' time span). `r = 0` is uniform motion without
//! perspective. Two fits:
//!
//! * [`fit_independent`] (the paper's): each coordinate its own `(p, q, r)`
//!   from the linearised equations `p t_i + q - r t_i x_i = x_i`; exact for
//!   three keys, least squares for more.
//! * [`fit_joint`]: one shared `r` (a point moving uniformly in 3-D seen by a
//!   pinhole camera has one denominator for all image coordinates): 9
//!   unknowns, linear least squares of the linearised equations, then
//!   Gauss-Newton on the true residual.
//!
//! Numerics: times are scaled to `s = (t - t_ref) / span` (|s| <= 1/2 on
//! the keys) and the columns of each system are equilibrated before an SVD
//! solve; a system whose smallest singular value is below `1e-10` of the
//! largest (a stationary coordinate makes `r` unidentifiable) falls back to
//! `r = 0`. The pole `t = -1/r` must stay outside the path: the independent
//! fit refits an offending coordinate with `r = 0` and reports it in
//! [`TrajectoryFit::refitted`]; the joint fit falls back to `r = 0` for all
//! four coordinates.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// `1 + r t` must exceed this for `x(t)` to be defined.
pub const POLE_EPS: f64 = 1e-6;

/// Smallest denominator `1 + r t` on a drawable path: twice the pack
/// reader's [`lanesprite_core::trajectory::MIN_DENOMINATOR`] (Q2.30), so
/// that a path the analysis extends towards a pole always parses. With one
/// denominator (the joint fit) the window has left the picture long before;
/// with parted ones (the keyed fit) one edge can run to infinity while the
/// window still overlaps the picture.
pub const DRAWABLE_DENOMINATOR: f64 =
    2.0 * lanesprite_core::trajectory::MIN_DENOMINATOR as f64 / (1u64 << 30) as f64;
/// Relative singular-value floor below which a system counts as singular.
const RCOND: f64 = 1e-10;

/// One key: time (frame number) and window `[x0, y0, x1, y1]` in pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TimedWindow {
    /// Time in frames.
    pub t: f64,
    /// Window `[x0, y0, x1, y1]`, x1/y1 exclusive.
    pub window: [f64; 4],
}

/// `x(t) = (p t + q) / (1 + r t)` with `t` relative to the fit's `t_ref`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CoordinateFit {
    /// Numerator slope.
    pub p: f64,
    /// Value at `t = 0`.
    pub q: f64,
    /// Denominator slope (0: no perspective).
    pub r: f64,
}

impl CoordinateFit {
    /// Value at relative time `t`; `None` when `1 + r t <= 1e-6` (at or past the pole).
    pub fn eval(&self, t: f64) -> Option<f64> {
        let d = 1.0 + self.r * t;
        if d > POLE_EPS {
            let v = (self.p * t + self.q) / d;
            v.is_finite().then_some(v)
        } else {
            None
        }
    }

    /// The pole `-1/r` (relative time), if `r != 0`.
    pub fn pole(&self) -> Option<f64> {
        (self.r != 0.0).then(|| -1.0 / self.r)
    }

    /// Whether `1 + r t` changes sign or drops below [`POLE_EPS`] on
    /// `[t_lo, t_hi]` (relative times; it is linear, so the ends decide).
    pub fn pole_inside(&self, t_lo: f64, t_hi: f64) -> bool {
        let d = (1.0 + self.r * t_lo).min(1.0 + self.r * t_hi);
        d.is_nan() || d < POLE_EPS
    }
}

/// A fitted trajectory: four coordinates `[x0, y0, x1, y1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryFit {
    /// Per coordinate, in relative time `t - t_ref`.
    pub coords: [CoordinateFit; 4],
    /// RMS of the true (non-linearised) residual over keys and coordinates, pixels.
    pub rms_residual: f64,
    /// Reference time (absolute frames) the rationals are relative to.
    pub t_ref: f64,
    /// Coordinates that were refitted with `r = 0` (pole in path or singular system).
    pub refitted: [bool; 4],
}

impl TrajectoryFit {
    /// Window at absolute time `t`, `None` at or past a pole.
    pub fn window(&self, t: f64) -> Option<[f64; 4]> {
        let tr = t - self.t_ref;
        Some([
            self.coords[0].eval(tr)?,
            self.coords[1].eval(tr)?,
            self.coords[2].eval(tr)?,
            self.coords[3].eval(tr)?,
        ])
    }

    /// Whether any coordinate's pole lies in `[t_lo, t_hi]` (absolute times).
    pub fn pole_inside(&self, t_lo: f64, t_hi: f64) -> bool {
        let (a, b) = (t_lo - self.t_ref, t_hi - self.t_ref);
        self.coords.iter().any(|c| c.pole_inside(a, b))
    }

    /// The inclusive range of integer frames during which the window is
    /// drawable: clear of the pole by twice the pack reader's margin (every
    /// coordinate's `1 + r t` at least [`DRAWABLE_DENOMINATOR`]), at most
    /// twice the frame in each dimension, non-degenerate (`x1 > x0`,
    /// `y1 > y0`) and intersecting `[0, frame_w) x [0, frame_h)`. Every frame
    /// in `[key_lo, key_hi]` must be drawable (else `None`); the range then
    /// grows outward from there one frame at a time, at most `cap` frames
    /// each way. This is the path including entry and exit at the edges.
    pub fn extent_range(
        &self,
        frame_w: f64,
        frame_h: f64,
        key_lo: i64,
        key_hi: i64,
        cap: u32,
    ) -> Option<(i64, i64)> {
        if key_lo > key_hi {
            return None;
        }
        let clear = |f: i64| {
            let t = f as f64 - self.t_ref;
            self.coords
                .iter()
                .all(|c| 1.0 + c.r * t >= DRAWABLE_DENOMINATOR)
        };
        let ok = |f: i64| -> bool {
            match self.window(f as f64) {
                Some([x0, y0, x1, y1]) => {
                    clear(f)
                        && x1 > x0
                        && y1 > y0
                        && x1 - x0 <= 2.0 * frame_w
                        && y1 - y0 <= 2.0 * frame_h
                        && x1 > 0.0
                        && x0 < frame_w
                        && y1 > 0.0
                        && y0 < frame_h
                }
                None => false,
            }
        };
        if !(key_lo..=key_hi).all(ok) {
            return None;
        }
        let mut lo = key_lo;
        while key_lo - lo < i64::from(cap) && ok(lo - 1) {
            lo -= 1;
        }
        let mut hi = key_hi;
        while hi - key_hi < i64::from(cap) && ok(hi + 1) {
            hi += 1;
        }
        Some((lo, hi))
    }
}

/// How far a fitted window passes from one key: the largest distance of
/// its four edges from the key's, pixels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyResidual {
    /// Index of the key (in the order given to the fit).
    pub key: usize,
    /// The key's time (frames).
    pub t: f64,
    /// Largest edge distance, pixels (infinite at a pole).
    pub distance: f64,
}

impl TrajectoryFit {
    /// Each key's residual: how far the fitted window's farthest edge passes
    /// from the key's (the RMS hides one bad key among many good ones).
    pub fn key_residuals(&self, keys: &[TimedWindow]) -> Vec<KeyResidual> {
        keys.iter()
            .enumerate()
            .map(|(key, k)| KeyResidual {
                key,
                t: k.t,
                distance: match self.window(k.t) {
                    Some(w) => (0..4)
                        .map(|c| (w[c] - k.window[c]).abs())
                        .fold(0.0, f64::max),
                    None => f64::INFINITY,
                },
            })
            .collect()
    }

    /// The key the fit passes farthest from (`None` without keys).
    pub fn worst_key(&self, keys: &[TimedWindow]) -> Option<KeyResidual> {
        self.key_residuals(keys)
            .into_iter()
            .max_by(|a, b| a.distance.total_cmp(&b.distance))
    }
}

/// Why a trajectory could not be fitted.
#[derive(Debug, Error, Clone, Copy, PartialEq)]
pub enum FitError {
    /// Fewer than three keys.
    #[error("need at least 3 keys, got {got}")]
    TooFewKeys {
        /// Keys given.
        got: usize,
    },
    /// A key time or coordinate is NaN or infinite.
    #[error("key {index} has a non-finite time or coordinate")]
    NonFinite {
        /// Index of the key.
        index: usize,
    },
    /// Fewer than two distinct key times: not even a linear fit exists.
    #[error("key times do not span an interval")]
    Degenerate,
    /// The fitted window is not drawable in the picture on every frame
    /// between the first and last key (a pole, a degenerate or huge window,
    /// or one outside the picture).
    #[error("the fitted window is not drawable between the keys")]
    Undrawable,
    /// The keyed fit departs from the joint fit beyond the keys by more
    /// than its allowance (`crate::analysis::track::STRAY_SHARE`).
    #[error("the keyed fit strays {px:.1} px from the joint fit at frame {frame} (allowed {allowed:.1})")]
    Strays {
        /// Frame of the largest departure found first.
        frame: i64,
        /// Departure, pixels.
        px: f64,
        /// Allowed departure there, pixels.
        allowed: f64,
    },
    /// The pole of coordinate `coord` lies inside the path even after refitting.
    #[error("pole of coordinate {coord} at t = {t_pole} lies inside the path")]
    PoleInPath {
        /// Coordinate index 0..4 (`x0, y0, x1, y1`).
        coord: usize,
        /// Pole time (absolute frames).
        t_pole: f64,
    },
}

/// Validated, scaled problem.
struct Prep {
    t_ref: f64,
    span: f64,
    s: Vec<f64>,
    x: [Vec<f64>; 4],
    /// Relative path `[lo, hi]` (path given by the caller united with the keys).
    path_rel: (f64, f64),
}

fn prepare(keys: &[TimedWindow], path: (f64, f64)) -> Result<Prep, FitError> {
    if keys.len() < 3 {
        return Err(FitError::TooFewKeys { got: keys.len() });
    }
    for (index, k) in keys.iter().enumerate() {
        if !k.t.is_finite() || k.window.iter().any(|v| !v.is_finite()) {
            return Err(FitError::NonFinite { index });
        }
    }
    let t_min = keys.iter().map(|k| k.t).fold(f64::INFINITY, f64::min);
    let t_max = keys.iter().map(|k| k.t).fold(f64::NEG_INFINITY, f64::max);
    let span = t_max - t_min;
    if span.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(FitError::Degenerate);
    }
    let t_ref = 0.5 * (t_min + t_max);
    let s = keys.iter().map(|k| (k.t - t_ref) / span).collect();
    let x = std::array::from_fn(|c| keys.iter().map(|k| k.window[c]).collect());
    let lo = if path.0.is_finite() {
        path.0.min(t_min)
    } else {
        t_min
    };
    let hi = if path.1.is_finite() {
        path.1.max(t_max)
    } else {
        t_max
    };
    Ok(Prep {
        t_ref,
        span,
        s,
        x,
        path_rel: (lo - t_ref, hi - t_ref),
    })
}

/// Least squares `a x = b` with column equilibration; `None` if singular
/// (smallest singular value below `RCOND` of the largest) or non-finite.
fn lstsq(mut a: DMatrix<f64>, b: &DVector<f64>) -> Option<DVector<f64>> {
    let mut scale = vec![1.0; a.ncols()];
    for (j, sc) in scale.iter_mut().enumerate() {
        let n = a.column(j).norm();
        if !(n > 0.0 && n.is_finite()) {
            return None;
        }
        *sc = n;
        a.column_mut(j).scale_mut(1.0 / n);
    }
    let svd = a.svd(true, true);
    let sv = &svd.singular_values;
    let max = sv.max();
    let min = sv.min();
    if max.is_nan() || max <= 0.0 || min < RCOND * max {
        return None;
    }
    let y = svd.solve(b, 0.0).ok()?;
    let x = DVector::from_iterator(y.len(), y.iter().zip(&scale).map(|(v, s)| v / s));
    x.iter().all(|v| v.is_finite()).then_some(x)
}

/// Linear (`r = 0`) least squares of one coordinate in scaled time: `(p', q)`.
fn fit_linear(s: &[f64], x: &[f64]) -> Option<(f64, f64)> {
    let n = s.len();
    let a = DMatrix::from_fn(n, 2, |i, j| if j == 0 { s[i] } else { 1.0 });
    let sol = lstsq(a, &DVector::from_column_slice(x))?;
    Some((sol[0], sol[1]))
}

/// Converts scaled-time parameters to relative-time ones.
fn unscale(p_s: f64, q: f64, r_s: f64, span: f64) -> CoordinateFit {
    CoordinateFit {
        p: p_s / span,
        q,
        r: r_s / span,
    }
}

fn rms(fit: &[CoordinateFit; 4], prep: &Prep) -> f64 {
    let mut sum = 0.0;
    let mut n = 0usize;
    for (c, rat) in fit.iter().enumerate() {
        for (i, &s) in prep.s.iter().enumerate() {
            let e = match rat.eval(s * prep.span) {
                Some(v) => v - prep.x[c][i],
                None => f64::INFINITY,
            };
            sum += e * e;
            n += 1;
        }
    }
    (sum / n.max(1) as f64).sqrt()
}

/// The paper's fit: each coordinate its own `(p, q, r)`. `path` is the
/// absolute time range the vehicle will be drawn over (united with the keys'
/// span); a coordinate whose pole falls inside it, or whose system is
/// singular, is refitted with `r = 0` and flagged in `refitted`.
pub fn fit_independent(keys: &[TimedWindow], path: (f64, f64)) -> Result<TrajectoryFit, FitError> {
    let prep = prepare(keys, path)?;
    let n = prep.s.len();
    let mut coords = [CoordinateFit {
        p: 0.0,
        q: 0.0,
        r: 0.0,
    }; 4];
    let mut refitted = [false; 4];
    for c in 0..4 {
        let x = &prep.x[c];
        let a = DMatrix::from_fn(n, 3, |i, j| match j {
            0 => prep.s[i],
            1 => 1.0,
            _ => -prep.s[i] * x[i],
        });
        let full = lstsq(a, &DVector::from_column_slice(x))
            .map(|v| unscale(v[0], v[1], v[2], prep.span))
            .filter(|rat| !rat.pole_inside(prep.path_rel.0, prep.path_rel.1));
        coords[c] = match full {
            Some(rat) => rat,
            None => {
                refitted[c] = true;
                let (p, q) = fit_linear(&prep.s, x).ok_or(FitError::Degenerate)?;
                unscale(p, q, 0.0, prep.span)
            }
        };
    }
    let rms_residual = rms(&coords, &prep);
    Ok(TrajectoryFit {
        coords,
        rms_residual,
        t_ref: prep.t_ref,
        refitted,
    })
}

/// The joint fit: one shared `r`, then up to `refine_iters` Gauss-Newton
/// steps on the true residual (each accepted only if it lowers the cost and
/// keeps the pole out of the path). If the shared pole still falls inside
/// the path (or `r` is unidentifiable), all four coordinates fall back to
/// `r = 0`; an error only if even that fails.
pub fn fit_joint(
    keys: &[TimedWindow],
    path: (f64, f64),
    refine_iters: usize,
) -> Result<TrajectoryFit, FitError> {
    let prep = prepare(keys, path)?;
    let n = prep.s.len();
    // Unknowns in scaled time: [p0, q0, p1, q1, p2, q2, p3, q3, r].
    let a = DMatrix::from_fn(4 * n, 9, |row, j| {
        let (c, i) = (row / n, row % n);
        match j {
            8 => -prep.s[i] * prep.x[c][i],
            j if j == 2 * c => prep.s[i],
            j if j == 2 * c + 1 => 1.0,
            _ => 0.0,
        }
    });
    let b = DVector::from_fn(4 * n, |row, _| prep.x[row / n][row % n]);
    // Scaled-path bounds for the pole check during refinement.
    let (plo, phi) = (prep.path_rel.0 / prep.span, prep.path_rel.1 / prep.span);
    let pole_ok = |r: f64| (1.0 + r * plo).min(1.0 + r * phi) >= POLE_EPS;
    let cost = |th: &DVector<f64>| -> f64 {
        let mut c2 = 0.0;
        for row in 0..4 * n {
            let (c, i) = (row / n, row % n);
            let s = prep.s[i];
            let e = (th[2 * c] * s + th[2 * c + 1]) / (1.0 + th[8] * s) - prep.x[c][i];
            c2 += e * e;
        }
        c2
    };
    let mut theta = lstsq(a, &b).filter(|th| pole_ok(th[8]));
    if let Some(th) = theta.as_mut() {
        let mut cur = cost(th);
        for _ in 0..refine_iters {
            let mut jac = DMatrix::zeros(4 * n, 9);
            let mut res = DVector::zeros(4 * n);
            for row in 0..4 * n {
                let (c, i) = (row / n, row % n);
                let s = prep.s[i];
                let d = 1.0 + th[8] * s;
                let num = th[2 * c] * s + th[2 * c + 1];
                res[row] = prep.x[c][i] - num / d;
                jac[(row, 2 * c)] = s / d;
                jac[(row, 2 * c + 1)] = 1.0 / d;
                jac[(row, 8)] = -s * num / (d * d);
            }
            let Some(delta) = lstsq(jac, &res) else { break };
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..12 {
                let cand = &*th + &delta * step;
                let cc = cost(&cand);
                if pole_ok(cand[8]) && cc.is_finite() && cc < cur {
                    let gain = cur - cc;
                    *th = cand;
                    accepted = gain > 1e-14 * cur.max(1e-300);
                    cur = cc;
                    break;
                }
                step *= 0.5;
            }
            if !accepted {
                break;
            }
        }
    }
    let (coords, refitted) = match theta {
        Some(th) => (
            std::array::from_fn(|c| unscale(th[2 * c], th[2 * c + 1], th[8], prep.span)),
            [false; 4],
        ),
        None => {
            let mut coords = [CoordinateFit {
                p: 0.0,
                q: 0.0,
                r: 0.0,
            }; 4];
            for (c, rat) in coords.iter_mut().enumerate() {
                let (p, q) = fit_linear(&prep.s, &prep.x[c]).ok_or(FitError::Degenerate)?;
                *rat = unscale(p, q, 0.0, prep.span);
            }
            (coords, [true; 4])
        }
    };
    let fit = TrajectoryFit {
        coords,
        rms_residual: 0.0,
        t_ref: prep.t_ref,
        refitted,
    };
    if let Some((coord, c)) = fit
        .coords
        .iter()
        .enumerate()
        .find(|(_, c)| c.pole_inside(prep.path_rel.0, prep.path_rel.1))
    {
        return Err(FitError::PoleInPath {
            coord,
            t_pole: c.pole().unwrap_or(0.0) + prep.t_ref,
        });
    }
    Ok(TrajectoryFit {
        rms_residual: rms(&fit.coords, &prep),
        ..fit
    })
}

/// Weight of the spread of the four denominators in [`fit_joint_keyed`]:
/// a spread of 0.001 in scaled-time `r` (about 0.1 px over the keys) costs
/// as much as a 1 px residual.
const R_SPREAD_WEIGHT: f64 = 1e6;

/// The joint fit held to the keys. Least squares over the keys with each
/// coordinate's denominator pulled hard towards their mean (the joint
/// model: a uniformly moving box seen by a pinhole camera has one), subject
/// to every fitted edge passing within `tol` pixels of its key's. Solved as
/// a penalty problem (Gauss-Newton on the residuals, `sqrt(w)` times each
/// denominator's departure from the mean, and `sqrt(mu)` times each
/// residual's excess over the tolerance, `mu` growing tenfold from 10 to
/// 1e9) started from [`fit_joint`]: where the joint fit already passes
/// within `tol` it is returned unchanged, otherwise the denominators part
/// only as far as the violated keys need. Hand keys carry about a pixel of
/// noise that one shared denominator cannot always meet (12 numbers, 9
/// unknowns for 3 keys), and the paper's per-coordinate fit follows all of
/// it. When no fit within `tol` is found the nearest one is returned (its
/// [`TrajectoryFit::worst_key`] says how near).
pub fn fit_joint_keyed(
    keys: &[TimedWindow],
    path: (f64, f64),
    refine_iters: usize,
    tol: f64,
) -> Result<TrajectoryFit, FitError> {
    keyed_from(fit_joint(keys, path, refine_iters)?, keys, path, tol)
}

/// [`fit_joint_keyed`] started from the joint fit `start` of the same keys.
pub fn keyed_from(
    start: TrajectoryFit,
    keys: &[TimedWindow],
    path: (f64, f64),
    tol: f64,
) -> Result<TrajectoryFit, FitError> {
    let worst = |f: &TrajectoryFit| f.worst_key(keys).map_or(f64::INFINITY, |w| w.distance);
    if worst(&start) <= tol || start.refitted.iter().any(|&r| r) {
        return Ok(start);
    }
    let prep = prepare(keys, path)?;
    let n = prep.s.len();
    let span = prep.span;
    // Scaled-time unknowns [p0, q0, r0, p1, q1, r1, ...]: (p, q, r) per coordinate.
    let mut th = DVector::from_fn(12, |j, _| {
        let c = start.coords[j / 3];
        match j % 3 {
            0 => c.p * span,
            1 => c.q,
            _ => c.r * span,
        }
    });
    let (plo, phi) = (prep.path_rel.0 / span, prep.path_rel.1 / span);
    let pole_ok = |th: &DVector<f64>| {
        (0..4).all(|c| (1.0 + th[3 * c + 2] * plo).min(1.0 + th[3 * c + 2] * phi) >= POLE_EPS)
    };
    // Aim a little inside the tolerance so that the finite penalty lands within it.
    let aim = 0.98 * tol;
    let resid = |th: &DVector<f64>, row: usize| -> f64 {
        let (c, i) = (row / n, row % n);
        let s = prep.s[i];
        (th[3 * c] * s + th[3 * c + 1]) / (1.0 + th[3 * c + 2] * s) - prep.x[c][i]
    };
    let r_mean = |th: &DVector<f64>| (0..4).map(|c| th[3 * c + 2]).sum::<f64>() / 4.0;
    let excess = |e: f64| (e.abs() - aim).max(0.0) * e.signum();
    let cost = |th: &DVector<f64>, mu: f64| -> f64 {
        let m = r_mean(th);
        let spread: f64 = (0..4).map(|c| (th[3 * c + 2] - m).powi(2)).sum();
        R_SPREAD_WEIGHT * spread
            + (0..4 * n)
                .map(|row| {
                    let e = resid(th, row);
                    e * e + mu * excess(e).powi(2)
                })
                .sum::<f64>()
    };
    let sw = R_SPREAD_WEIGHT.sqrt();
    let mut mu: f64 = 10.0;
    while mu <= 1e9 {
        let sq = mu.sqrt();
        let mut cur = cost(&th, mu);
        for _ in 0..50 {
            // Rows: residuals, denominator spread, then the violated keys' excess.
            let mut rows: Vec<([f64; 12], f64)> = Vec::with_capacity(8 * n + 4);
            let mut excess_rows = Vec::new();
            for row in 0..4 * n {
                let (c, i) = (row / n, row % n);
                let s = prep.s[i];
                let d = 1.0 + th[3 * c + 2] * s;
                let num = th[3 * c] * s + th[3 * c + 1];
                let e = num / d - prep.x[c][i];
                let mut g = [0.0; 12];
                g[3 * c] = s / d;
                g[3 * c + 1] = 1.0 / d;
                g[3 * c + 2] = -s * num / (d * d);
                rows.push((g, -e));
                let ex = excess(e);
                if ex != 0.0 {
                    excess_rows.push((g.map(|v| v * sq), -sq * ex));
                }
            }
            let m = r_mean(&th);
            for c in 0..4 {
                let mut g = [0.0; 12];
                for k in 0..4 {
                    g[3 * k + 2] = sw * (if k == c { 1.0 } else { 0.0 } - 0.25);
                }
                rows.push((g, -sw * (th[3 * c + 2] - m)));
            }
            rows.extend(excess_rows);
            let jac = DMatrix::from_fn(rows.len(), 12, |r, j| rows[r].0[j]);
            let res = DVector::from_fn(rows.len(), |r, _| rows[r].1);
            let Some(delta) = lstsq(jac, &res) else { break };
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..20 {
                let cand = &th + &delta * step;
                let cc = cost(&cand, mu);
                if pole_ok(&cand) && cc.is_finite() && cc < cur {
                    accepted = cur - cc > 1e-13 * cur.max(1e-300);
                    th = cand;
                    cur = cc;
                    break;
                }
                step *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        let most = (0..4 * n)
            .map(|row| resid(&th, row).abs())
            .fold(0.0, f64::max);
        if most <= tol {
            break;
        }
        mu *= 10.0;
    }
    let coords = std::array::from_fn(|c| unscale(th[3 * c], th[3 * c + 1], th[3 * c + 2], span));
    let fit = TrajectoryFit {
        coords,
        rms_residual: rms(&coords, &prep),
        t_ref: prep.t_ref,
        refitted: [false; 4],
    };
    let inside = fit.pole_inside(prep.path_rel.0 + prep.t_ref, prep.path_rel.1 + prep.t_ref);
    Ok(if !inside && worst(&fit) < worst(&start) {
        fit
    } else {
        start
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fronto-parallel box moving uniformly in 3-D, pinhole camera.
    fn projective_window(t: f64) -> [f64; 4] {
        let (f, cx, cy) = (500.0, 160.0, 120.0);
        let z = 60.0 - 0.3 * t;
        let (x, y) = (-2.0 + 0.05 * t, 1.0 + 0.02 * t);
        [
            f * x / z + cx,
            f * y / z + cy,
            f * (x + 2.0) / z + cx,
            f * (y + 1.5) / z + cy,
        ]
    }

    fn keys_at(times: &[f64], win: impl Fn(f64) -> [f64; 4]) -> Vec<TimedWindow> {
        times
            .iter()
            .map(|&t| TimedWindow { t, window: win(t) })
            .collect()
    }

    fn max_err(fit: &TrajectoryFit, truth: impl Fn(f64) -> [f64; 4], t0: i32, t1: i32) -> f64 {
        let mut m: f64 = 0.0;
        for t in t0..=t1 {
            let w = fit.window(f64::from(t)).expect("defined");
            let g = truth(f64::from(t));
            for c in 0..4 {
                m = m.max((w[c] - g[c]).abs());
            }
        }
        m
    }

    #[test]
    fn projective_motion_recovered_by_both() {
        for times in [
            &[10.0, 50.0, 90.0][..],
            &[5.0, 20.0, 41.0, 63.0, 77.0, 95.0][..],
        ] {
            let keys = keys_at(times, projective_window);
            let ind = fit_independent(&keys, (0.0, 100.0)).unwrap();
            let joint = fit_joint(&keys, (0.0, 100.0), 5).unwrap();
            let (ei, ej) = (
                max_err(&ind, projective_window, 0, 100),
                max_err(&joint, projective_window, 0, 100),
            );
            assert!(ei < 1e-6 && ej < 1e-6, "errors {ei} {ej}");
            assert_eq!(ind.refitted, [false; 4]);
            assert!(joint.rms_residual < 1e-8);
            // Shared r = Vz / Z0 relative to t_ref.
            let z_ref = 60.0 - 0.3 * joint.t_ref;
            assert!((joint.coords[0].r - (-0.3 / z_ref)).abs() < 1e-9);
        }
    }

    #[test]
    fn uniform_motion_gives_zero_r() {
        let win = |t: f64| [100.0 + 2.0 * t, 50.0, 130.0 + 2.5 * t, 80.0 - 0.25 * t];
        for times in [&[0.0, 10.0, 30.0][..], &[0.0, 7.0, 15.0, 22.0, 40.0][..]] {
            let keys = keys_at(times, win);
            let ind = fit_independent(&keys, (0.0, 60.0)).unwrap();
            let joint = fit_joint(&keys, (0.0, 60.0), 5).unwrap();
            for f in [&ind, &joint] {
                for c in &f.coords {
                    assert!(c.r.abs() < 1e-9, "r {}", c.r);
                }
                assert!(max_err(f, win, 0, 60) < 1e-9);
            }
        }
    }

    #[test]
    fn rising_and_falling_coordinate_pole_refitted() {
        // METHOD.md: x0 = 281, 289, 288 over three keys.
        let keys = vec![
            TimedWindow {
                t: 12.0,
                window: [281.0, 40.0, 330.0, 62.0],
            },
            TimedWindow {
                t: 40.0,
                window: [289.0, 90.0, 330.0, 130.0],
            },
            TimedWindow {
                t: 70.0,
                window: [288.0, 190.0, 320.0, 260.0],
            },
        ];
        // The raw exact solve of x0 alone has its pole between the keys.
        let prep = prepare(&keys, (12.0, 70.0)).unwrap();
        let a = DMatrix::from_fn(3, 3, |i, j| match j {
            0 => prep.s[i],
            1 => 1.0,
            _ => -prep.s[i] * prep.x[0][i],
        });
        let v = lstsq(a, &DVector::from_column_slice(&prep.x[0])).unwrap();
        let raw = unscale(v[0], v[1], v[2], prep.span);
        let pole = raw.pole().unwrap() + prep.t_ref;
        assert!((12.0..=70.0).contains(&pole), "raw pole {pole}");
        let ind = fit_independent(&keys, (12.0, 70.0)).unwrap();
        assert!(ind.refitted[0]);
        assert!(!ind.pole_inside(12.0, 70.0));
        let joint = fit_joint(&keys, (12.0, 70.0), 5).unwrap();
        assert!(!joint.pole_inside(12.0, 70.0));
        println!(
            "281/289/288: raw pole at t={pole:.2}; independent refitted {:?} rms {:.3}; \
             joint r={:.3e} refitted {:?} rms {:.3}",
            ind.refitted, ind.rms_residual, joint.coords[0].r, joint.refitted, joint.rms_residual
        );
        let ext = joint.extent_range(352.0, 288.0, 12, 70, 500);
        assert!(ext.is_some());
        println!("joint extent on 352x288: {ext:?}");
    }

    #[test]
    fn noisy_keys_joint_vs_independent() {
        let times = [10.0, 25.0, 40.0, 55.0, 70.0, 85.0];
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let (mut si, mut sj, mut cnt) = (0.0, 0.0, 0usize);
        let (mut si_keys, mut sj_keys) = (0.0, 0.0);
        let trials = 200;
        for _ in 0..trials {
            let keys: Vec<TimedWindow> = times
                .iter()
                .map(|&t| {
                    let w = projective_window(t);
                    TimedWindow {
                        t,
                        window: std::array::from_fn(|c| w[c] + rnd()),
                    }
                })
                .collect();
            let ind = fit_independent(&keys, (0.0, 100.0)).unwrap();
            let joint = fit_joint(&keys, (0.0, 100.0), 5).unwrap();
            for t in 0..=100 {
                let g = projective_window(f64::from(t));
                let (wi, wj) = (
                    ind.window(f64::from(t)).unwrap(),
                    joint.window(f64::from(t)).unwrap(),
                );
                for c in 0..4 {
                    let (ei, ej) = ((wi[c] - g[c]).powi(2), (wj[c] - g[c]).powi(2));
                    si += ei;
                    sj += ej;
                    if (10..=85).contains(&t) {
                        si_keys += ei;
                        sj_keys += ej;
                    }
                    cnt += 1;
                }
            }
        }
        let n = cnt as f64;
        let n_keys = n * 76.0 / 101.0;
        let (ri, rj) = ((si / n).sqrt(), (sj / n).sqrt());
        println!(
            "noisy keys (6 keys, +-0.5 px, {trials} trials): RMS window error over path 0..100: \
             independent {ri:.4} px, joint {rj:.4} px; between keys: independent {:.4}, joint {:.4}",
            (si_keys / n_keys).sqrt(),
            (sj_keys / n_keys).sqrt()
        );
        assert!(rj < ri, "joint {rj} should beat independent {ri}");
    }

    /// Three keys of a pinhole view of uniform motion, each edge off by up
    /// to 1.5 px (hand keys): the joint fit misses a key by over 1 px, the
    /// keyed fit passes within 1 px of every key, its denominators part far
    /// less than the per-coordinate fit's, and over 0..100 it stays near the
    /// true path (within twice the joint fit's error, well inside the
    /// independent fit's). Far beyond the keys the parted poles diverge;
    /// `track::choose_fit` does not keep such a fit.
    #[test]
    fn keyed_fit_meets_noisy_keys_and_stays_physical() {
        let times = [10.0, 45.0, 90.0];
        let noise = [
            [1.5, -1.2, -1.4, 1.3],
            [-1.5, 1.4, 1.2, -1.5],
            [1.2, -1.5, -1.5, 1.4],
        ];
        let keys: Vec<TimedWindow> = times
            .iter()
            .zip(noise)
            .map(|(&t, n)| {
                let w = projective_window(t);
                TimedWindow {
                    t,
                    window: std::array::from_fn(|c| w[c] + n[c]),
                }
            })
            .collect();
        let joint = fit_joint(&keys, (0.0, 100.0), 5).unwrap();
        let keyed = fit_joint_keyed(&keys, (0.0, 100.0), 5, 1.0).unwrap();
        let jw = joint.worst_key(&keys).unwrap().distance;
        let kw = keyed.worst_key(&keys).unwrap().distance;
        assert!(jw > 1.0, "joint passes within {jw}: the test needs a miss");
        assert!(kw <= 1.0, "keyed misses by {kw}");
        let rs: Vec<f64> = keyed.coords.iter().map(|c| c.r).collect();
        let mean = rs.iter().sum::<f64>() / 4.0;
        let spread = rs.iter().map(|r| (r - mean).abs()).fold(0.0, f64::max);
        // The keys' noise parts the denominators (measured: ±0.0013 about
        // -0.0068, ±19 %), far less than the per-coordinate fit's (±0.0046).
        let ri: Vec<f64> = fit_independent(&keys, (0.0, 100.0))
            .unwrap()
            .coords
            .iter()
            .map(|c| c.r)
            .collect();
        let mi = ri.iter().sum::<f64>() / 4.0;
        let si = ri.iter().map(|r| (r - mi).abs()).fold(0.0, f64::max);
        assert!(
            spread < si / 3.0,
            "denominators {rs:?} part nearly as far as the independent fit's {ri:?}"
        );
        let ind = fit_independent(&keys, (0.0, 100.0)).unwrap();
        let (ej, ek, ei) = (
            max_err(&joint, projective_window, 0, 100),
            max_err(&keyed, projective_window, 0, 100),
            max_err(&ind, projective_window, 0, 100),
        );
        println!("max error over 0..100: joint {ej:.2} keyed {ek:.2} independent {ei:.2} px");
        assert!(
            ek < ei,
            "keyed {ek} should stay nearer the truth than independent {ei}"
        );
        // Measured 1.73 against joint's 1.17: the 1 px hold costs a little.
        assert!(ek < 2.0 * ej, "keyed {ek} strays far from joint {ej}");
    }

    #[test]
    fn keyed_fit_is_the_joint_fit_when_that_meets_the_keys() {
        let keys = keys_at(&[5.0, 40.0, 80.0], projective_window);
        let joint = fit_joint(&keys, (0.0, 100.0), 5).unwrap();
        let keyed = fit_joint_keyed(&keys, (0.0, 100.0), 5, 1.0).unwrap();
        assert_eq!(joint, keyed);
    }

    /// Parted denominators (the keyed fit's): x0 alone has a pole at
    /// t = 100 and runs to -infinity while x1 stays in the picture. The
    /// drawable extent stops where the window grows past twice the frame,
    /// before the pack reader's denominator margin, so the pack parses.
    #[test]
    fn extent_stops_short_of_one_edges_pole() {
        let flat = |q: f64| CoordinateFit { p: 0.0, q, r: 0.0 };
        let fit = TrajectoryFit {
            coords: [
                CoordinateFit {
                    p: -1.0,
                    q: 50.0,
                    r: -0.01,
                },
                flat(50.0),
                flat(200.0),
                flat(90.0),
            ],
            rms_residual: 0.0,
            t_ref: 0.0,
            refitted: [false; 4],
        };
        let (w, h) = (320.0, 240.0);
        let (lo, hi) = fit.extent_range(w, h, 0, 10, 1500).unwrap();
        assert_eq!(lo, -1500, "no pole backwards");
        for f in [hi, hi + 1] {
            let d = 1.0 - 0.01 * f as f64;
            let win = fit.window(f as f64).unwrap();
            let drawable = d >= DRAWABLE_DENOMINATOR && win[2] - win[0] <= 2.0 * w;
            assert_eq!(drawable, f == hi, "frame {f}: d {d}, window {win:?}");
        }
        // x0 = (50 - t) / (1 - 0.01 t) < -440 from t = 90.7 on.
        assert_eq!(hi, 90);
        // The same edge without the width bound: the denominator margin.
        let narrow = TrajectoryFit {
            coords: [
                CoordinateFit {
                    p: 1.0,
                    q: -100.0,
                    r: -0.01,
                },
                flat(50.0),
                flat(200.0),
                flat(90.0),
            ],
            ..fit
        };
        // x0 = (t - 100) / (1 - 0.01 t) = -100: a constant edge, but a
        // denominator that reaches the pack's margin at t ~ 99.8.
        let (_, hi) = narrow.extent_range(w, h, 0, 10, 1500).unwrap();
        // (1 - 0.01 t >= DRAWABLE_DENOMINATOR ~ 0.00195 up to t = 99.8.)
        assert_eq!(hi, 99);
    }

    #[test]
    fn errors_and_degenerate() {
        let k = |t: f64| TimedWindow {
            t,
            window: [0.0, 0.0, 10.0, 10.0],
        };
        assert_eq!(
            fit_independent(&[k(0.0), k(1.0)], (0.0, 1.0)),
            Err(FitError::TooFewKeys { got: 2 })
        );
        assert_eq!(
            fit_joint(&[k(1.0), k(1.0), k(1.0)], (0.0, 1.0), 3),
            Err(FitError::Degenerate)
        );
        let mut bad = vec![k(0.0), k(1.0), k(2.0)];
        bad[1].window[2] = f64::NAN;
        assert_eq!(
            fit_joint(&bad, (0.0, 2.0), 3),
            Err(FitError::NonFinite { index: 1 })
        );
        // A stationary window: r unidentifiable, falls back to r = 0 exactly.
        let still = [k(0.0), k(5.0), k(9.0)];
        let j = fit_joint(&still, (0.0, 9.0), 3).unwrap();
        let i = fit_independent(&still, (0.0, 9.0)).unwrap();
        assert!(j.coords.iter().chain(&i.coords).all(|c| c.r == 0.0));
        let w = j.window(100.0).unwrap();
        assert!(w
            .iter()
            .zip([0.0, 0.0, 10.0, 10.0])
            .all(|(a, b)| (a - b).abs() < 1e-9));
        // Two keys at the same time among three distinct-enough ones still fit linearly.
        let dup = [k(0.0), k(0.0), k(4.0)];
        assert!(fit_independent(&dup, (0.0, 4.0)).is_ok());
    }

    #[test]
    fn rational_eval_and_pole() {
        let r = CoordinateFit {
            p: 1.0,
            q: 0.0,
            r: -0.1,
        };
        assert_eq!(r.pole(), Some(10.0));
        assert!(r.eval(10.0).is_none());
        assert!(r.eval(11.0).is_none());
        assert!(r.eval(5.0).is_some());
        assert!(r.pole_inside(0.0, 20.0));
        assert!(r.pole_inside(0.0, 10.0));
        assert!(!r.pole_inside(-5.0, 9.0));
    }

    #[test]
    fn extent_enters_and_leaves() {
        // Moving right 2 px/frame, 20 px wide, frame 100 px wide: drawable
        // while x1 > 0 and x0 < 100: t in (10.25, 70.25).
        let win = |t: f64| [2.0 * t - 40.5, 10.0, 2.0 * t - 20.5, 30.0];
        let keys = keys_at(&[30.0, 40.0, 50.0], win);
        let fit = fit_joint(&keys, (30.0, 50.0), 3).unwrap();
        assert_eq!(fit.extent_range(100.0, 100.0, 30, 50, 1000), Some((11, 70)));
        assert_eq!(fit.extent_range(100.0, 100.0, 30, 50, 5), Some((25, 55)));
        assert_eq!(fit.extent_range(100.0, 100.0, 80, 90, 5), None);
    }
}
