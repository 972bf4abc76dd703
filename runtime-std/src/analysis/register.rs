//! Sub-pixel registration of a vehicle's windows: each frame's window is
//! corrected so that the vehicle sits in it as it sits in its neighbours'
//! (METHOD.md "Registered sprites"), so that the PCA models appearance, not
//! jitter.
//!
//! A frame's luma is sampled on the common grid at its window moved by a
//! correction `δ = (dx0, dy0, dx1, dy1)` (the four window edges, frame
//! pixels: a shift and a scale per axis). The reference for frame `j` is the
//! running mean of its neighbours' grids (`j ± radius`, itself left out);
//! Gauss-Newton on
//!
//! ```text
//! Σ_g w_g (L_j(g; δ) (1 + a) + b − ref_j(g))²  +  λ |δ|²
//! ```
//!
//! over the grid samples `g` weighted by the body (`w`: the mask, widened a
//! little so that its edges, where the alignment information is, count),
//! with a gain `a` and offset `b` as nuisance (exposure). The Jacobian of a
//! grid sample at normalised position `(u, v)` is `(Ix (1 − u), Iy (1 − v),
//! Ix u, Iy v)` with the image gradient `(Ix, Iy)`. Outer iterations
//! resample every grid and rebuild the references. Corrections are clamped
//! to `max_shift` pixels.
//!
//! The running mean follows slow changes, so a correction is relative: it
//! removes frame-to-frame jitter, not a slow drift of the whole path (that is
//! the trajectory's, fixed at the keys). Its mean over the frames is removed
//! at the end so that registration does not move the path as a whole.

use nalgebra::{Matrix6, Vector6};

/// One frame to register.
pub struct RegFrame<'a> {
    /// Luma at frame position `(x, y)` (pixel `i` covers `[i, i + 1)`).
    pub luma: &'a dyn Fn(f64, f64) -> f64,
    /// Window `[x0, y0, x1, y1]` from the trajectory.
    pub window: [f64; 4],
    /// Per grid sample (`W × H`, row-major) weight of the alignment.
    pub weight: Vec<f32>,
}

/// Settings of [`register`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegParams {
    /// Common grid `(W, H)`.
    pub grid: (usize, usize),
    /// Neighbours on each side in the running mean.
    pub radius: usize,
    /// Outer iterations (resample, rebuild references, one Gauss-Newton step each).
    pub iterations: usize,
    /// Largest correction of a window edge, pixels.
    pub max_shift: f64,
    /// Ridge on the correction, relative to the mean diagonal of the normal
    /// equations' geometric part.
    pub lambda: f64,
}

impl Default for RegParams {
    fn default() -> Self {
        RegParams {
            grid: (1, 1),
            radius: 10,
            iterations: 6,
            max_shift: 3.0,
            lambda: 0.05,
        }
    }
}

/// Corrections `δ` per frame (see the module doc); all zero for fewer than
/// two frames or a flat picture.
pub fn register(frames: &[RegFrame<'_>], params: RegParams) -> Vec<[f64; 4]> {
    let n = frames.len();
    let mut delta = vec![[0.0f64; 4]; n];
    let (gw, gh) = params.grid;
    if n < 2 || gw == 0 || gh == 0 {
        return delta;
    }
    for _ in 0..params.iterations {
        let grids: Vec<Grid> = frames
            .iter()
            .zip(&delta)
            .map(|(f, d)| Grid::sample(f, *d, gw, gh))
            .collect();
        // Running sums over the frames: a neighbourhood's sum is a difference.
        let mut sums = vec![vec![0f64; gw * gh]; n + 1];
        for (i, g) in grids.iter().enumerate() {
            let (done, next) = sums.split_at_mut(i + 1);
            for ((s, &p), &v) in next[0].iter_mut().zip(&done[i]).zip(&g.value) {
                *s = p + v;
            }
        }
        let mut next = delta.clone();
        for j in 0..n {
            let lo = j.saturating_sub(params.radius);
            let hi = (j + params.radius + 1).min(n);
            let count = (hi - lo - 1) as f64;
            if count <= 0.0 {
                continue;
            }
            let g = &grids[j];
            let w = &frames[j].weight;
            let mut a = Matrix6::<f64>::zeros();
            let mut rhs = Vector6::<f64>::zeros();
            for y in 0..gh {
                let v = (y as f64 + 0.5) / gh as f64;
                for x in 0..gw {
                    let i = y * gw + x;
                    let wt = w[i] as f64;
                    if wt <= 0.0 {
                        continue;
                    }
                    let u = (x as f64 + 0.5) / gw as f64;
                    let r: f64 = (sums[hi][i] - sums[lo][i] - g.value[i]) / count;
                    let (ix, iy, l) = (g.dx[i], g.dy[i], g.value[i]);
                    let jac = Vector6::new(ix * (1.0 - u), iy * (1.0 - v), ix * u, iy * v, l, 1.0);
                    let res = r - l;
                    a += wt * jac * jac.transpose();
                    rhs += wt * res * jac;
                }
            }
            let geo = (a[(0, 0)] + a[(1, 1)] + a[(2, 2)] + a[(3, 3)]) / 4.0;
            if !(geo.is_finite() && geo > 0.0) {
                continue;
            }
            let ridge = params.lambda * geo;
            for k in 0..4 {
                a[(k, k)] += ridge;
                // Towards zero correction, not just a damped step.
                rhs[k] -= ridge * delta[j][k];
            }
            let scale = a[(4, 4)].max(1e-12);
            a[(4, 4)] += 1e-6 * scale;
            a[(5, 5)] += 1e-6 * a[(5, 5)].max(1e-12);
            if let Some(step) = a.lu().solve(&rhs) {
                for k in 0..4 {
                    if step[k].is_finite() {
                        next[j][k] =
                            (delta[j][k] + step[k]).clamp(-params.max_shift, params.max_shift);
                    }
                }
            }
        }
        delta = next;
    }
    for k in 0..4 {
        let m = delta.iter().map(|d| d[k]).sum::<f64>() / n as f64;
        delta.iter_mut().for_each(|d| d[k] -= m);
    }
    delta
}

/// A frame's luma and its gradient on the grid at a corrected window.
struct Grid {
    value: Vec<f64>,
    dx: Vec<f64>,
    dy: Vec<f64>,
}

impl Grid {
    fn sample(f: &RegFrame<'_>, d: [f64; 4], gw: usize, gh: usize) -> Grid {
        let win = [
            f.window[0] + d[0],
            f.window[1] + d[1],
            f.window[2] + d[2],
            f.window[3] + d[3],
        ];
        let mut g = Grid {
            value: Vec::with_capacity(gw * gh),
            dx: Vec::with_capacity(gw * gh),
            dy: Vec::with_capacity(gw * gh),
        };
        for y in 0..gh {
            let py = win[1] + (y as f64 + 0.5) * (win[3] - win[1]) / gh as f64;
            for x in 0..gw {
                let px = win[0] + (x as f64 + 0.5) * (win[2] - win[0]) / gw as f64;
                g.value.push((f.luma)(px, py));
                // The gradient only where this frame's alignment looks.
                if f.weight[y * gw + x] > 0.0 {
                    g.dx.push((f.luma)(px + 0.5, py) - (f.luma)(px - 0.5, py));
                    g.dy.push((f.luma)(px, py + 0.5) - (f.luma)(px, py - 0.5));
                } else {
                    g.dx.push(0.0);
                    g.dy.push(0.0);
                }
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured blob moving smoothly with a known jitter: registration
    /// recovers the jitter to a small fraction of a pixel.
    #[test]
    fn recovers_a_known_jitter() {
        let blob = |x: f64, y: f64| -> f64 {
            let (dx, dy) = (x - 30.0, y - 20.0);
            100.0
                + 80.0 * (-(dx * dx + dy * dy) / 60.0).exp()
                + 20.0 * (x * 0.9).sin() * (y * 0.7).cos() * (-(dx * dx + dy * dy) / 200.0).exp()
        };
        let n = 24;
        let jitter: Vec<f64> = (0..n)
            .map(|j| 0.6 * ((j * 7919) % 13) as f64 / 13.0 - 0.3)
            .collect();
        // The vehicle at frame j is the blob shifted by j*0.5 + jitter in x.
        let funcs: Vec<Box<dyn Fn(f64, f64) -> f64>> = (0..n)
            .map(|j| {
                let s = j as f64 * 0.5 + jitter[j];
                Box::new(move |x: f64, y: f64| blob(x - s, y)) as Box<dyn Fn(f64, f64) -> f64>
            })
            .collect();
        let (gw, gh) = (30, 24);
        let frames: Vec<RegFrame<'_>> = funcs
            .iter()
            .enumerate()
            .map(|(j, f)| {
                let s = j as f64 * 0.5;
                RegFrame {
                    luma: f.as_ref(),
                    window: [15.0 + s, 8.0, 45.0 + s, 32.0],
                    weight: vec![1.0; gw * gh],
                }
            })
            .collect();
        let d = register(
            &frames,
            RegParams {
                grid: (gw, gh),
                ..RegParams::default()
            },
        );
        let mean_j = jitter.iter().sum::<f64>() / n as f64;
        let mut worst: f64 = 0.0;
        for j in 2..n - 2 {
            let want = jitter[j] - mean_j;
            worst = worst
                .max((d[j][0] - want).abs())
                .max((d[j][2] - want).abs());
            assert!(d[j][1].abs() < 0.1 && d[j][3].abs() < 0.1, "{:?}", d[j]);
        }
        assert!(worst < 0.1, "worst x error {worst}");
    }
}
