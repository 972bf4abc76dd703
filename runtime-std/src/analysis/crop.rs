//! Sampling a window of a frame onto the common sprite grid, and the fill
//! that blurs the surroundings out of a sprite.
//!
//! The geometry is the renderer's, inverted: common sample `i` of `n` has its
//! centre at window position `x0 + (i + ½)·ww/n`, so render(analyse(x)) is a
//! resampling round trip with no half-pixel drift. [`fit_to_window`] then
//! corrects a grid so that the round trip gives the window's pixels back.

use lanesprite_core::resample::Resample;
use nalgebra::DMatrix;

/// A rectangle of one plane, copied out of a frame: `data` holds
/// `w × h` samples whose top-left is plane pixel `(x0, y0)`; the plane is
/// `pw × ph`.
#[derive(Clone, Debug)]
pub struct Crop {
    /// Left column in the plane.
    pub x0: usize,
    /// Top row in the plane.
    pub y0: usize,
    /// Width.
    pub w: usize,
    /// Height.
    pub h: usize,
    /// Plane width.
    pub pw: usize,
    /// Plane height.
    pub ph: usize,
    /// Samples.
    pub data: Vec<u8>,
}

impl Crop {
    /// Copy the rectangle covering `win` (plane pixels) plus `margin` pixels
    /// from a `pw × ph` plane, clamped to the plane.
    pub fn take(plane: &[u8], pw: usize, ph: usize, win: [f64; 4], margin: f64) -> Crop {
        let x0 = (win[0] - margin).floor().clamp(0.0, pw as f64 - 1.0) as usize;
        let y0 = (win[1] - margin).floor().clamp(0.0, ph as f64 - 1.0) as usize;
        let x1 = ((win[2] + margin).ceil().clamp(1.0, pw as f64) as usize).max(x0 + 1);
        let y1 = ((win[3] + margin).ceil().clamp(1.0, ph as f64) as usize).max(y0 + 1);
        let (w, h) = (x1 - x0, y1 - y0);
        let mut data = Vec::with_capacity(w * h);
        for y in y0..y1 {
            data.extend_from_slice(&plane[y * pw + x0..y * pw + x1]);
        }
        Crop {
            x0,
            y0,
            w,
            h,
            pw,
            ph,
            data,
        }
    }

    /// The sample at plane pixel `(x, y)`, clamped to the plane edge, then to
    /// the crop (which covers everything the window's taps reach).
    #[inline]
    pub fn at(&self, x: i64, y: i64) -> f64 {
        let x = x
            .clamp(0, self.pw as i64 - 1)
            .clamp(self.x0 as i64, (self.x0 + self.w - 1) as i64) as usize;
        let y = y
            .clamp(0, self.ph as i64 - 1)
            .clamp(self.y0 as i64, (self.y0 + self.h - 1) as i64) as usize;
        self.data[(y - self.y0) * self.w + (x - self.x0)] as f64
    }

    /// Interpolated sample at plane index coordinate `(sx, sy)`.
    pub fn sample(&self, sx: f64, sy: f64, kernel: Resample) -> f64 {
        let taps = |s: f64| -> ([f64; 4], i64, usize) {
            match kernel {
                Resample::Nearest => ([1.0, 0.0, 0.0, 0.0], (s + 0.5).floor() as i64, 1),
                Resample::Bilinear => {
                    let i = s.floor();
                    let f = s - i;
                    ([1.0 - f, f, 0.0, 0.0], i as i64, 2)
                }
                Resample::Bicubic => {
                    let i = s.floor();
                    let f = s - i;
                    (
                        [
                            (-f * f * f + 2.0 * f * f - f) / 2.0,
                            (3.0 * f * f * f - 5.0 * f * f + 2.0) / 2.0,
                            (-3.0 * f * f * f + 4.0 * f * f + f) / 2.0,
                            (f * f * f - f * f) / 2.0,
                        ],
                        i as i64 - 1,
                        4,
                    )
                }
            }
        };
        let (wx, fx, nx) = taps(sx);
        let (wy, fy, ny) = taps(sy);
        let mut acc = 0.0;
        // Every tap inside the crop (and so the plane): no clamping.
        let (cx, cy) = (fx - self.x0 as i64, fy - self.y0 as i64);
        if cx >= 0 && cy >= 0 && cx as usize + nx <= self.w && cy as usize + ny <= self.h {
            let (cx, cy) = (cx as usize, cy as usize);
            for j in 0..ny {
                let row = &self.data[(cy + j) * self.w + cx..][..nx];
                let mut r = 0.0;
                for i in 0..nx {
                    r += wx[i] * row[i] as f64;
                }
                acc += wy[j] * r;
            }
            return acc;
        }
        for j in 0..ny {
            let mut row = 0.0;
            for i in 0..nx {
                row += wx[i] * self.at(fx + i as i64, fy + j as i64);
            }
            acc += wy[j] * row;
        }
        acc
    }
}

/// Sample `win` (plane pixels) of `crop` onto an `n × m` grid. When the window
/// is larger than the grid, each grid sample averages a `s × s` block of
/// interpolated samples (`s = ceil(window / grid)`) so distant detail does not
/// alias.
pub fn to_grid(crop: &Crop, win: [f64; 4], n: usize, m: usize, kernel: Resample) -> Vec<f32> {
    let (ww, wh) = (win[2] - win[0], win[3] - win[1]);
    let sx = (ww / n as f64).ceil().max(1.0) as usize;
    let sy = (wh / m as f64).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(n * m);
    for j in 0..m {
        for i in 0..n {
            let mut acc = 0.0;
            for b in 0..sy {
                for a in 0..sx {
                    let u = (i as f64 + (a as f64 + 0.5) / sx as f64) * ww / n as f64;
                    let v = (j as f64 + (b as f64 + 0.5) / sy as f64) * wh / m as f64;
                    acc += crop.sample(win[0] + u - 0.5, win[1] + v - 0.5, kernel);
                }
            }
            out.push((acc / (sx * sy) as f64) as f32);
        }
    }
    out
}

/// Weights of `kernel` at grid coordinate `s` over `n` samples, as the
/// renderer's (taps past an end repeat the end sample): `(index, weight)`.
fn kernel_taps(kernel: Resample, s: f64, n: usize) -> Vec<(usize, f64)> {
    let last = n as i64 - 1;
    let clamp = |i: i64| i.clamp(0, last) as usize;
    match kernel {
        Resample::Nearest => vec![(clamp((s + 0.5).floor() as i64), 1.0)],
        Resample::Bilinear => {
            let i = s.floor();
            let f = s - i;
            vec![(clamp(i as i64), 1.0 - f), (clamp(i as i64 + 1), f)]
        }
        Resample::Bicubic => {
            let i = s.floor();
            let f = s - i;
            let w = [
                (-f * f * f + 2.0 * f * f - f) / 2.0,
                (3.0 * f * f * f - 5.0 * f * f + 2.0) / 2.0,
                (-3.0 * f * f * f + 4.0 * f * f + f) / 2.0,
                (f * f * f - f * f) / 2.0,
            ];
            (0..4)
                .map(|k| (clamp(i as i64 - 1 + k as i64), w[k]))
                .collect()
        }
    }
}

/// The renderer's resampling along one axis as a matrix: row `i` holds the
/// weights pixel `p0 + i` of a window starting at `x0`, `len` long, gives
/// its `n` grid samples (pixel centre `p + ½` ↦ grid coordinate
/// `(p + ½ − x0)·n/len − ½`, the core's `resample::mapping`).
pub(crate) fn render_matrix(
    p0: i64,
    p1: i64,
    x0: f64,
    len: f64,
    n: usize,
    kernel: Resample,
) -> DMatrix<f64> {
    let rows = (p1 - p0).max(0) as usize;
    let mut m = DMatrix::<f64>::zeros(rows, n);
    for i in 0..rows {
        let s = ((p0 + i as i64) as f64 + 0.5 - x0) * n as f64 / len - 0.5;
        for (j, wt) in kernel_taps(kernel, s, n) {
            m[(i, j)] += wt;
        }
    }
    m
}

/// `Rᵀ (R Rᵀ + ε I)⁻¹`, the ridge inverse of a render matrix; `None` when
/// it cannot be formed.
pub(crate) fn ridge_inverse(r: &DMatrix<f64>, eps: f64) -> Option<DMatrix<f64>> {
    let mut g = r * r.transpose();
    for i in 0..g.nrows() {
        g[(i, i)] += eps;
    }
    let chol = g.cholesky()?;
    Some(r.transpose() * chol.inverse())
}

/// Correct `grid` (`n × m`, row-major) so that drawing it into `win` with
/// `kernel`, as the renderer does, gives back `target(x, y)` on the pixels
/// the renderer draws there (the window's whole-pixel cover, clipped to the
/// `plane`): `G += A_y (T − R_y G R_xᵀ) A_xᵀ`, `R` the renderer's resampling
/// per axis ([`render_matrix`]) and `A = Rᵀ (R Rᵀ + ε I)⁻¹` its ridge
/// inverse. A grid resampled forward has lost what the two interpolations
/// (into the grid, back out of it) both smear, the finest detail; this puts
/// back what the pixels pin down, the ridge `ε` keeping the correction
/// small where they do not. Nothing happens when the window covers no pixel.
#[allow(clippy::too_many_arguments)]
pub fn fit_to_window(
    grid: &mut [f32],
    n: usize,
    m: usize,
    win: [f64; 4],
    plane: (usize, usize),
    kernel: Resample,
    eps: f64,
    target: impl Fn(usize, usize) -> f64,
) {
    let x0 = (win[0].floor().max(0.0) as i64).min(plane.0 as i64);
    let x1 = (win[2].ceil() as i64).clamp(x0, plane.0 as i64);
    let y0 = (win[1].floor().max(0.0) as i64).min(plane.1 as i64);
    let y1 = (win[3].ceil() as i64).clamp(y0, plane.1 as i64);
    let (ww, wh) = (win[2] - win[0], win[3] - win[1]);
    if x1 <= x0 || y1 <= y0 || !(ww > 0.0 && wh > 0.0) || n == 0 || m == 0 || grid.len() != n * m {
        return;
    }
    let rx = render_matrix(x0, x1, win[0], ww, n, kernel);
    let ry = render_matrix(y0, y1, win[1], wh, m, kernel);
    let (Some(ax), Some(ay)) = (ridge_inverse(&rx, eps), ridge_inverse(&ry, eps)) else {
        return;
    };
    let g = DMatrix::from_fn(m, n, |j, i| grid[j * n + i] as f64);
    let drawn = &ry * &g * rx.transpose();
    let res = DMatrix::from_fn(drawn.nrows(), drawn.ncols(), |j, i| {
        target(x0 as usize + i, y0 as usize + j) - drawn[(j, i)]
    });
    let corr = ay * res * ax.transpose();
    for j in 0..m {
        for i in 0..n {
            grid[j * n + i] += corr[(j, i)] as f32;
        }
    }
}

/// Replace what the weights `alpha` (0..1) do not keep by a smooth fill
/// spread from what they keep (normalised box blur of `alpha · img`), so the
/// old background does not travel with the sprite:
/// `img' = α·img + (1 − α)·fill`.
pub fn blur_out(img: &mut [f32], alpha: &[f32], w: usize, h: usize) {
    let inside: f64 = alpha.iter().map(|&a| a as f64).sum();
    if inside <= 0.0 {
        return;
    }
    let mean = img
        .iter()
        .zip(alpha)
        .map(|(&v, &a)| v as f64 * a as f64)
        .sum::<f64>()
        / inside;
    let mut num: Vec<f64> = img
        .iter()
        .zip(alpha)
        .map(|(&v, &a)| v as f64 * a as f64)
        .collect();
    let mut den: Vec<f64> = alpha.iter().map(|&a| a as f64).collect();
    let r = (w.max(h) / 8).max(2);
    for _ in 0..3 {
        num = box_blur(&num, w, h, r);
        den = box_blur(&den, w, h, r);
    }
    for i in 0..img.len() {
        let fill = if den[i] > 1e-6 { num[i] / den[i] } else { mean };
        let a = alpha[i] as f64;
        img[i] = (a * img[i] as f64 + (1.0 - a) * fill) as f32;
    }
}

/// Box blur of radius `r` (the sum over the `(2r+1)²` square inside the
/// map, divided by its full size), by running sums: `O(w·h)` whatever `r`.
pub(crate) fn box_blur(v: &[f64], w: usize, h: usize, r: usize) -> Vec<f64> {
    let norm = (2 * r + 1) as f64;
    let mut tmp = vec![0.0; v.len()];
    let mut pre = vec![0.0; w.max(h) + 1];
    for y in 0..h {
        for x in 0..w {
            pre[x + 1] = pre[x] + v[y * w + x];
        }
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r + 1).min(w));
            tmp[y * w + x] = (pre[b] - pre[a]) / norm;
        }
    }
    let mut out = vec![0.0; v.len()];
    for x in 0..w {
        for y in 0..h {
            pre[y + 1] = pre[y] + tmp[y * w + x];
        }
        for y in 0..h {
            let (a, b) = (y.saturating_sub(r), (y + r + 1).min(h));
            out[y * w + x] = (pre[b] - pre[a]) / norm;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_of_an_aligned_window_reproduces_pixels() {
        let plane: Vec<u8> = (0..100).map(|i| (i * 2) as u8).collect();
        let crop = Crop::take(&plane, 10, 10, [2.0, 3.0, 6.0, 7.0], 3.0);
        for k in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
            let g = to_grid(&crop, [2.0, 3.0, 6.0, 7.0], 4, 4, k);
            for j in 0..4 {
                for i in 0..4 {
                    assert!(
                        (g[j * 4 + i] - plane[(3 + j) * 10 + 2 + i] as f32).abs() < 1e-4,
                        "{k:?}"
                    );
                }
            }
        }
    }

    /// A detailed plane, a fractional window smaller than the grid: drawn
    /// back by the renderer's resampling, the fitted grid gives the window's
    /// pixels back more than 4 dB closer than the forward-resampled one.
    #[test]
    fn fitted_grid_draws_back_the_window() {
        let (pw, ph) = (40, 30);
        let mut seed = 7u64;
        let noise: Vec<f64> = (0..pw * ph)
            .map(|_| {
                seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
                (seed >> 56) as f64
            })
            .collect();
        // Detail near the pixel scale, like a vehicle's edges: noise
        // averaged with its right and lower neighbours.
        let plane: Vec<u8> = (0..pw * ph)
            .map(|i| {
                let (x, y) = (i % pw, i / pw);
                let r = noise[y * pw + (x + 1).min(pw - 1)];
                let d = noise[(y + 1).min(ph - 1) * pw + x];
                ((noise[i] + r + d) / 3.0).round() as u8
            })
            .collect();
        let win = [5.3, 4.6, 27.9, 22.2];
        let crop = Crop::take(&plane, pw, ph, win, 3.0);
        let (n, m) = (31, 25);
        let forward = to_grid(&crop, win, n, m, Resample::Bicubic);
        let mut fitted = forward.clone();
        fit_to_window(
            &mut fitted,
            n,
            m,
            win,
            (pw, ph),
            Resample::Bicubic,
            0.3,
            |x, y| plane[y * pw + x] as f64,
        );
        let rx = render_matrix(5, 28, win[0], win[2] - win[0], n, Resample::Bicubic);
        let ry = render_matrix(4, 23, win[1], win[3] - win[1], m, Resample::Bicubic);
        let err = |g: &[f32]| {
            let gm = DMatrix::from_fn(m, n, |j, i| g[j * n + i] as f64);
            let d = &ry * gm * rx.transpose();
            let mut sse = 0.0;
            for j in 0..d.nrows() {
                for i in 0..d.ncols() {
                    sse += (d[(j, i)] - plane[(4 + j) * pw + 5 + i] as f64).powi(2);
                }
            }
            sse / (d.nrows() * d.ncols()) as f64
        };
        let (before, after) = (err(&forward), err(&fitted));
        assert!(after < 0.4 * before, "mse {before} -> {after}");
        // Nothing to fit: an empty window leaves the grid alone.
        let mut same = forward.clone();
        fit_to_window(
            &mut same,
            n,
            m,
            [50.0, 0.0, 60.0, 5.0],
            (pw, ph),
            Resample::Bicubic,
            0.3,
            |_, _| 0.0,
        );
        assert_eq!(same, forward);
    }

    #[test]
    fn blur_out_keeps_the_inside_and_smooths_the_outside() {
        let (w, h) = (16, 8);
        let mut img: Vec<f32> = (0..w * h)
            .map(|i| if i % 2 == 0 { 0.0 } else { 255.0 })
            .collect();
        let alpha: Vec<f32> = (0..w * h)
            .map(|i| if (i % w) < 8 { 1.0 } else { 0.0 })
            .collect();
        for i in 0..w * h {
            if i % w < 8 {
                img[i] = 100.0;
            }
        }
        blur_out(&mut img, &alpha, w, h);
        assert!(img
            .iter()
            .enumerate()
            .filter(|(i, _)| i % w < 8)
            .all(|(_, &v)| v == 100.0));
        assert!(
            img.iter().all(|&v| (v - 100.0).abs() < 1e-3),
            "outside filled from inside"
        );
    }
}
