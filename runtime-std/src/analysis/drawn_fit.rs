//! Per-frame PCA coefficients fitted to what the renderer draws, not to the
//! common grid.
//!
//! The PCA's own coefficients are projections in the grid's weighted space:
//! every grid sample counts. But a frame whose window is a third of the grid
//! is drawn through the renderer's resampling `R = R_y ⊗ R_x` (window pixels
//! × grid samples), which cannot show most of the grid's detail; a
//! projection spends the coefficients on detail that is never drawn and
//! leaves error in what is. Here the coefficients of frame `j` are the
//! least-squares solution in the drawn window instead: for the luma sprite
//! and the shadow map (the parts the picture shows at the window's
//! resolution)
//!
//! ```text
//! c_j = argmin Σ_blocks ‖R (w ⊙ (mean + B c − x_j))‖²  +  a_j Σ_rest w² (mean + B c − x_j)²
//! ```
//!
//! with `w` the PCA's element weights (how much an error shows) and the
//! rest (polygon, chroma) in the grid's metric scaled by the window's area
//! over the grid's, `a_j`, as the PCA weighs them. A `K × K` solve per frame.

use crate::analysis::crop::{render_matrix, ridge_inverse};
use lanesprite_core::resample::Resample;
use nalgebra::{DMatrix, DVector};

/// Where the drawn blocks sit in an appearance vector: the luma sprite's
/// offset and, when modelled, the shadow map's, each a `cw × ch` grid.
#[derive(Clone, Copy, Debug)]
pub struct DrawnBlocks {
    /// Offset of the luma sprite.
    pub luma: usize,
    /// Offset of the shadow map, if the vehicle has one.
    pub shadow: Option<usize>,
    /// Common grid `(cw, ch)`.
    pub grid: (usize, usize),
}

/// The first `k` coefficients of `sample` (length `V`) fitted in its drawn
/// `window` (luma plane pixels, the plane `plane` big), see the module doc;
/// `None` when the window covers no pixel or the system is singular.
#[allow(clippy::too_many_arguments)]
pub fn drawn_coefficients(
    sample: &[f32],
    mean: &[f32],
    basis: &[Vec<f32>],
    weights: &[f32],
    k: usize,
    blocks: DrawnBlocks,
    window: [f64; 4],
    plane: (usize, usize),
    kernel: Resample,
) -> Option<Vec<f32>> {
    let (cw, ch) = blocks.grid;
    let k = k.min(basis.len());
    if k == 0 {
        return Some(Vec::new());
    }
    let x0 = (window[0].floor().max(0.0) as i64).min(plane.0 as i64);
    let x1 = (window[2].ceil() as i64).clamp(x0, plane.0 as i64);
    let y0 = (window[1].floor().max(0.0) as i64).min(plane.1 as i64);
    let y1 = (window[3].ceil() as i64).clamp(y0, plane.1 as i64);
    let (ww, wh) = (window[2] - window[0], window[3] - window[1]);
    if x1 <= x0 || y1 <= y0 || !(ww > 0.0 && wh > 0.0) {
        return None;
    }
    let rx = render_matrix(x0, x1, window[0], ww, cw, kernel);
    let ry = render_matrix(y0, y1, window[1], wh, ch, kernel);
    let area = (ww * wh / (cw * ch) as f64).max(1e-3);
    let mut drawn = vec![false; sample.len()];
    let offsets: Vec<usize> = std::iter::once(blocks.luma).chain(blocks.shadow).collect();
    for &o in &offsets {
        drawn[o..o + cw * ch].iter_mut().for_each(|d| *d = true);
    }
    let mut a = DMatrix::<f64>::zeros(k, k);
    let mut rhs = DVector::<f64>::zeros(k);
    // The rest, in the grid's metric.
    for e in (0..sample.len()).filter(|&e| !drawn[e]) {
        let w2 = f64::from(weights[e]).powi(2) * area;
        if w2 == 0.0 {
            continue;
        }
        let d = f64::from(sample[e]) - f64::from(mean[e]);
        for i in 0..k {
            let bi = f64::from(basis[i][e]);
            rhs[i] += w2 * bi * d;
            for j in 0..=i {
                a[(i, j)] += w2 * bi * f64::from(basis[j][e]);
            }
        }
    }
    // The drawn blocks, in the window's pixels.
    let draw = |o: usize, v: &dyn Fn(usize) -> f64| -> DMatrix<f64> {
        let g = DMatrix::from_fn(ch, cw, |y, x| {
            let e = o + y * cw + x;
            f64::from(weights[e]) * v(e)
        });
        &ry * g * rx.transpose()
    };
    for &o in &offsets {
        let target = draw(o, &|e| f64::from(sample[e]) - f64::from(mean[e]));
        let imgs: Vec<DMatrix<f64>> = (0..k)
            .map(|i| draw(o, &|e| f64::from(basis[i][e])))
            .collect();
        for i in 0..k {
            rhs[i] += imgs[i].dot(&target);
            for j in 0..=i {
                a[(i, j)] += imgs[i].dot(&imgs[j]);
            }
        }
    }
    for i in 0..k {
        for j in 0..i {
            a[(j, i)] = a[(i, j)];
        }
    }
    let trace: f64 = (0..k).map(|i| a[(i, i)]).sum();
    for i in 0..k {
        a[(i, i)] += 1e-9 * trace / k as f64;
    }
    let c = a.cholesky()?.solve(&rhs);
    c.iter()
        .all(|v| v.is_finite())
        .then(|| c.iter().map(|&v| v as f32).collect())
}

/// Replace what the drawn `window` cannot show of `sample`'s drawn blocks
/// by the model's reconstruction `recon`: `x += d − A R d` with
/// `d = recon − x`, `R` the renderer's resampling into the window and `A`
/// its ridge inverse (`ε`). What the window's pixels pin down stays the
/// frame's; the rest (the detail a small window cannot show) is the
/// model's, so the next PCA does not spend components on it (EM for a PCA
/// observed through each frame's resampling). A window at least the grid's
/// size pins everything down and changes nothing.
#[allow(clippy::too_many_arguments)]
pub fn fill_undrawn(
    sample: &mut [f32],
    recon: &[f32],
    blocks: DrawnBlocks,
    window: [f64; 4],
    plane: (usize, usize),
    kernel: Resample,
    eps: f64,
) {
    let (cw, ch) = blocks.grid;
    let x0 = (window[0].floor().max(0.0) as i64).min(plane.0 as i64);
    let x1 = (window[2].ceil() as i64).clamp(x0, plane.0 as i64);
    let y0 = (window[1].floor().max(0.0) as i64).min(plane.1 as i64);
    let y1 = (window[3].ceil() as i64).clamp(y0, plane.1 as i64);
    let (ww, wh) = (window[2] - window[0], window[3] - window[1]);
    if x1 <= x0 || y1 <= y0 || !(ww > 0.0 && wh > 0.0) {
        return;
    }
    let rx = render_matrix(x0, x1, window[0], ww, cw, kernel);
    let ry = render_matrix(y0, y1, window[1], wh, ch, kernel);
    let (Some(ax), Some(ay)) = (ridge_inverse(&rx, eps), ridge_inverse(&ry, eps)) else {
        return;
    };
    let (px, py) = (&ax * &rx, &ay * &ry);
    for o in std::iter::once(blocks.luma).chain(blocks.shadow) {
        let d = DMatrix::from_fn(ch, cw, |y, x| {
            let e = o + y * cw + x;
            f64::from(recon[e]) - f64::from(sample[e])
        });
        let seen = &py * &d * px.transpose();
        for y in 0..ch {
            for x in 0..cw {
                sample[o + y * cw + x] += (d[(y, x)] - seen[(y, x)]) as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grid twice the window: the one component is a ramp plus the finest
    /// grid detail (a checkerboard, which an 8 × 8 window averages away),
    /// the sample the ramp alone. Drawn into the small window, the
    /// component times its norm is exactly the sample; the grid's
    /// projection is pulled short by the undrawn checkerboard. In a window
    /// the grid's size both agree.
    #[test]
    fn undrawn_detail_does_not_pull_the_coefficients() {
        let (cw, ch) = (16, 16);
        let v = cw * ch;
        let mean = vec![0f32; v];
        let ramp: Vec<f64> = (0..v).map(|e| (e % cw) as f64 / 4.0).collect();
        let check: Vec<f64> = (0..v)
            .map(|e| {
                if (e % cw + e / cw) % 2 == 0 {
                    1.0
                } else {
                    -1.0
                }
            })
            .collect();
        let comp: Vec<f64> = ramp.iter().zip(&check).map(|(r, c)| r + c).collect();
        let norm = comp.iter().map(|x| x * x).sum::<f64>().sqrt();
        let basis = vec![comp.iter().map(|x| (x / norm) as f32).collect::<Vec<_>>()];
        let sample: Vec<f32> = ramp.iter().map(|&x| x as f32).collect();
        let projection: f64 = ramp.iter().zip(&comp).map(|(r, c)| r * c).sum::<f64>() / norm;
        assert!((projection - norm).abs() > 1.0, "{projection} {norm}");
        let weights = vec![1f32; v];
        let blocks = DrawnBlocks {
            luma: 0,
            shadow: None,
            grid: (cw, ch),
        };
        let fit = |win: [f64; 4]| {
            drawn_coefficients(
                &sample,
                &mean,
                &basis,
                &weights,
                1,
                blocks,
                win,
                (64, 64),
                Resample::Bilinear,
            )
            .unwrap()[0] as f64
        };
        let small = fit([10.0, 10.0, 18.0, 18.0]);
        assert!((small - norm).abs() < 1e-3 * norm, "{small} vs {norm}");
        let full = fit([10.0, 10.0, 26.0, 26.0]);
        assert!(
            (full - projection).abs() < 1e-3 * norm,
            "{full} vs {projection}"
        );
    }
}
