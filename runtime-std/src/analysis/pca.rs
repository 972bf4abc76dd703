//! PCA of a vehicle's per-frame appearance vectors by the Gram-matrix
//! method (Turk-Pentland, in Matusik's variant; METHOD.md "PCA").
//!
//! The data matrix D has one column per sample (frame): `N` samples of `V`
//! values, `V` up to ~2e5, `N` up to ~300, so the `N x N` Gram matrix is
//! decomposed instead of the `V x V` covariance.
//!
//! **Weights.** Polygon coordinates, pixels and shadow ratios have wildly
//! different scales, so the caller passes one weight per element. The PCA
//! runs on the weighted vectors `y = w ⊙ x`: mean `μ`, `Y0 = Y - w ⊙ μ`,
//! `G = Y0ᵀ Y0` (f64), eigenpairs sorted descending, components kept while
//! `λ > 1e-10 λ_max` (and at most `k_max`), `T = Y0 E Λ^(-1/2)`
//! (orthonormal in the weighted space), coefficients `X = Tᵀ Y0 = Λ^(1/2) Eᵀ`.
//! The returned basis is **unweighted**, `basis_k = T_k ⊘ w`, so that
//! `x ≈ mean + Σ_k c_k basis_k` holds in original units and
//! `Σ_v (w_v basis_kv)(w_v basis_lv) = δ_kl`. An element of weight 0 takes no
//! part: its basis entries are 0 and it reconstructs to its mean.
//!
//! **Sample weights** ([`pca_weighted`]): sample `j` may count `a_j` times
//! (a frame whose window is large shows its errors on more pixels): the
//! mean is the `a`-weighted mean, column `j` of `Y0` is scaled by `√a_j`
//! before the Gram matrix, and its coefficients are divided by `√a_j` again,
//! so they stay those of the unscaled sample.
//!
//! Eigenvalues are those of `G` (sums of squares over the samples, not
//! divided by `N`): `λ_k = Σ_j c_jk²`. Memory: `G` is `N² * 8` bytes, the
//! data is streamed in blocks of 4096 elements (`N * 4096 * 8` bytes
//! scratch); the result holds `(K + 1) * V` floats. Cost `O(N² V)`.

use nalgebra::{DMatrix, SymmetricEigen};
use thiserror::Error;

/// Relative eigenvalue floor: components with `λ <= EIG_EPS * λ_max` are dropped.
pub const EIG_EPS: f64 = 1e-10;
const BLOCK: usize = 4096;

/// Result of [`pca`].
#[derive(Clone, Debug, PartialEq)]
pub struct Pca {
    /// Mean sample (`V`), original units.
    pub mean: Vec<f32>,
    /// `K` basis vectors of length `V`, unweighted (see the module doc).
    pub basis: Vec<Vec<f32>>,
    /// The `K` kept eigenvalues of the weighted Gram matrix, descending.
    pub eigenvalues: Vec<f64>,
    /// Per sample (`N`), its `K` coefficients.
    pub coeffs: Vec<Vec<f32>>,
    /// Trace of the weighted Gram matrix (sum of *all* eigenvalues), for
    /// energy fractions that account for the dropped components.
    pub total_energy: f64,
}

impl Pca {
    /// `mean + Σ_k c_k basis_k` over the first `min(c.len(), K)` coefficients.
    pub fn reconstruct(&self, c: &[f32]) -> Vec<f32> {
        let mut out: Vec<f64> = self.mean.iter().map(|&m| f64::from(m)).collect();
        for (b, &ck) in self.basis.iter().zip(c) {
            for (o, &bv) in out.iter_mut().zip(b) {
                *o += f64::from(ck) * f64::from(bv);
            }
        }
        out.into_iter().map(|v| v as f32).collect()
    }
}

/// Why a PCA could not be computed.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum PcaError {
    /// No samples.
    #[error("no samples")]
    NoSamples,
    /// A sample's length differs from the weights' length.
    #[error("sample {index} has {len} values, expected {expected}")]
    LengthMismatch {
        /// Sample index.
        index: usize,
        /// Its length.
        len: usize,
        /// The weights' length.
        expected: usize,
    },
    /// A weight is negative or non-finite.
    #[error("weight {index} is negative or not finite")]
    BadWeight {
        /// Element index.
        index: usize,
    },
    /// A sample value is not finite.
    #[error("sample {index} contains a non-finite value")]
    NonFinite {
        /// Sample index.
        index: usize,
    },
}

/// PCA of `samples` (each of length `V == weights.len()`), keeping at most
/// `k_max` components. See the module doc for the weighting. `N = 1` or
/// identical samples give `K = 0` (mean only).
pub fn pca(samples: &[Vec<f32>], weights: &[f32], k_max: usize) -> Result<Pca, PcaError> {
    pca_weighted(samples, weights, None, k_max)
}

/// [`pca`] with a weight per sample (see the module doc): the basis
/// minimises the weighted sum of squared residuals, the coefficients stay
/// those of the unscaled samples (`x_j ≈ mean + Σ_k c_jk basis_k`). Weights
/// of the wrong count, or not all finite and positive, are ignored (all 1).
pub fn pca_weighted(
    samples: &[Vec<f32>],
    weights: &[f32],
    frame_weights: Option<&[f64]>,
    k_max: usize,
) -> Result<Pca, PcaError> {
    let n = samples.len();
    if n == 0 {
        return Err(PcaError::NoSamples);
    }
    let v = weights.len();
    if let Some(index) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
        return Err(PcaError::BadWeight { index });
    }
    for (index, s) in samples.iter().enumerate() {
        if s.len() != v {
            return Err(PcaError::LengthMismatch {
                index,
                len: s.len(),
                expected: v,
            });
        }
        if s.iter().any(|x| !x.is_finite()) {
            return Err(PcaError::NonFinite { index });
        }
    }
    // Mean in f64, stored in f32; centring uses the stored value so that
    // reconstruction is consistent with what is kept.
    let fw: Vec<f64> = match frame_weights {
        Some(f) if f.len() == n && f.iter().all(|x| x.is_finite() && *x > 0.0) => f.to_vec(),
        _ => vec![1.0; n],
    };
    let fw_sum: f64 = fw.iter().sum();
    let root: Vec<f64> = fw.iter().map(|x| x.sqrt()).collect();
    let mean: Vec<f32> = (0..v)
        .map(|e| {
            (samples
                .iter()
                .zip(&fw)
                .map(|(s, &a)| a * f64::from(s[e]))
                .sum::<f64>()
                / fw_sum) as f32
        })
        .collect();
    let fill_block = |start: usize, len: usize, yt: &mut DMatrix<f64>| {
        for j in 0..n {
            let s = &samples[j];
            for b in 0..len {
                let e = start + b;
                yt[(b, j)] =
                    root[j] * f64::from(weights[e]) * (f64::from(s[e]) - f64::from(mean[e]));
            }
        }
    };
    let mut g = DMatrix::<f64>::zeros(n, n);
    let mut start = 0;
    while start < v {
        let len = BLOCK.min(v - start);
        let mut yt = DMatrix::<f64>::zeros(len, n);
        fill_block(start, len, &mut yt);
        // Yᵀ Y via the blocked gemm (matrixmultiply) rather than dot products.
        let y = yt.transpose();
        g.gemm(1.0, &y, &yt, 1.0);
        start += len;
    }
    let total_energy = g.trace();
    let empty = |total_energy: f64| Pca {
        mean: mean.clone(),
        basis: Vec::new(),
        eigenvalues: Vec::new(),
        coeffs: vec![Vec::new(); n],
        total_energy,
    };
    if n < 2 || k_max == 0 || !(total_energy.is_finite() && total_energy > 0.0) {
        return Ok(empty(total_energy.max(0.0)));
    }
    let eig = SymmetricEigen::new(g);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let lmax = eig.eigenvalues[order[0]];
    let kept: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&i| {
            let l = eig.eigenvalues[i];
            l.is_finite() && l > 0.0 && l > EIG_EPS * lmax
        })
        .take(k_max)
        .collect();
    let k = kept.len();
    if k == 0 {
        return Ok(empty(total_energy));
    }
    let eigenvalues: Vec<f64> = kept.iter().map(|&i| eig.eigenvalues[i]).collect();
    // E_K Λ^(-1/2), N x K.
    let proj = DMatrix::from_fn(n, k, |j, c| {
        eig.eigenvectors[(j, kept[c])] / eigenvalues[c].sqrt()
    });
    let mut basis = vec![vec![0f32; v]; k];
    let mut start = 0;
    while start < v {
        let len = BLOCK.min(v - start);
        let mut yt = DMatrix::<f64>::zeros(len, n);
        fill_block(start, len, &mut yt);
        let t = &yt * &proj; // len x K, weighted orthonormal basis rows
        for (c, bvec) in basis.iter_mut().enumerate() {
            for b in 0..len {
                let w = f64::from(weights[start + b]);
                bvec[start + b] = if w > 0.0 { (t[(b, c)] / w) as f32 } else { 0.0 };
            }
        }
        start += len;
    }
    let coeffs = (0..n)
        .map(|j| {
            (0..k)
                .map(|c| (eigenvalues[c].sqrt() * eig.eigenvectors[(j, kept[c])] / root[j]) as f32)
                .collect()
        })
        .collect();
    Ok(Pca {
        mean,
        basis,
        eigenvalues,
        coeffs,
        total_energy,
    })
}

/// The smallest `K` whose leading eigenvalues hold at least `energy` (0..1)
/// of their sum, capped at `cap`. Zero total (or no eigenvalues) gives 0.
pub fn choose_k(eigenvalues: &[f64], energy: f64, cap: usize) -> usize {
    let total: f64 = eigenvalues
        .iter()
        .filter(|l| l.is_finite() && **l > 0.0)
        .sum();
    if total.is_nan() || total <= 0.0 {
        return 0;
    }
    let target = energy.clamp(0.0, 1.0) * total;
    let mut acc = 0.0;
    for (i, &l) in eigenvalues.iter().enumerate() {
        if i >= cap {
            return cap;
        }
        if acc >= target * (1.0 - 1e-12) {
            return i;
        }
        if l.is_finite() && l > 0.0 {
            acc += l;
        }
    }
    eigenvalues.len().min(cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: &mut u64) -> f32 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 40) as f32 / (1u64 << 24) as f32) - 0.5
    }

    fn data(n: usize, v: usize, seed: u64) -> (Vec<Vec<f32>>, Vec<f32>) {
        let mut s = seed;
        let samples = (0..n)
            .map(|_| (0..v).map(|_| 10.0 * rng(&mut s) + 3.0).collect())
            .collect();
        // Mixed scales: a few "polygon" elements weighted up, some zero.
        let weights = (0..v)
            .map(|e| {
                if e % 17 == 0 {
                    0.0
                } else if e < 5 {
                    20.0
                } else {
                    0.5
                }
            })
            .collect();
        (samples, weights)
    }

    #[test]
    fn full_reconstruction_and_orthonormality() {
        let (samples, weights) = data(9, 5000, 1);
        let p = pca(&samples, &weights, 100).unwrap();
        assert_eq!(p.basis.len(), 8); // N - 1 after centring
        let mut worst: f32 = 0.0;
        for (s, c) in samples.iter().zip(&p.coeffs) {
            let r = p.reconstruct(c);
            for e in 0..s.len() {
                let err = if weights[e] > 0.0 {
                    (r[e] - s[e]).abs()
                } else {
                    (r[e] - p.mean[e]).abs()
                };
                worst = worst.max(err);
            }
        }
        assert!(worst < 1e-3, "worst reconstruction error {worst}");
        for a in 0..p.basis.len() {
            for b in 0..p.basis.len() {
                let dot: f64 = (0..weights.len())
                    .map(|e| {
                        let w = f64::from(weights[e]);
                        w * w * f64::from(p.basis[a][e]) * f64::from(p.basis[b][e])
                    })
                    .sum();
                let want = if a == b { 1.0 } else { 0.0 };
                assert!((dot - want).abs() < 1e-5, "<{a},{b}> = {dot}");
            }
        }
        // Eigenvalues are sums of squared coefficients, and descending.
        for (k, &l) in p.eigenvalues.iter().enumerate() {
            let ss: f64 = p.coeffs.iter().map(|c| f64::from(c[k]).powi(2)).sum();
            assert!((ss - l).abs() < 1e-4 * l);
        }
        assert!(p.eigenvalues.windows(2).all(|w| w[0] >= w[1]));
        assert!((p.eigenvalues.iter().sum::<f64>() - p.total_energy).abs() < 1e-6 * p.total_energy);
    }

    /// A heavier sample pulls the mean towards it and is reconstructed at
    /// least as well by the first component; full rank still rebuilds every
    /// sample exactly, coefficients in the samples' own units.
    #[test]
    fn sample_weights() {
        let (samples, weights) = data(6, 400, 3);
        let w = [1.0, 1.0, 1.0, 1.0, 1.0, 50.0];
        let p = pca_weighted(&samples, &weights, Some(&w), 100).unwrap();
        let even = pca(&samples, &weights, 100).unwrap();
        let dist = |m: &[f32]| -> f64 {
            m.iter()
                .zip(&samples[5])
                .map(|(a, b)| f64::from(a - b).powi(2))
                .sum()
        };
        assert!(dist(&p.mean) < 0.2 * dist(&even.mean));
        for (s, c) in samples.iter().zip(&p.coeffs) {
            let r = p.reconstruct(c);
            for e in 0..s.len() {
                if weights[e] > 0.0 {
                    assert!((r[e] - s[e]).abs() < 1e-3);
                }
            }
        }
        let err1 = |q: &Pca| -> f64 {
            let r = q.reconstruct(&q.coeffs[5][..1]);
            (0..r.len())
                .map(|e| f64::from(weights[e]) * f64::from(r[e] - samples[5][e]).powi(2))
                .sum()
        };
        assert!(err1(&p) <= err1(&even));
        // Bad weights are ignored (all 1).
        let bad = pca_weighted(&samples, &weights, Some(&[1.0, 0.0]), 100).unwrap();
        assert_eq!(bad, even);
    }

    #[test]
    fn low_rank_recovered() {
        let (n, v) = (20, 3000);
        let mut s = 5u64;
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..v).map(|_| rng(&mut s)).collect())
            .collect();
        let samples: Vec<Vec<f32>> = (0..n)
            .map(|_| {
                let a: Vec<f32> = (0..3).map(|r| rng(&mut s) * (4.0 - r as f32)).collect();
                (0..v)
                    .map(|e| 7.0 + a[0] * u[0][e] + a[1] * u[1][e] + a[2] * u[2][e])
                    .collect()
            })
            .collect();
        let p = pca(&samples, &vec![1.0; v], 50).unwrap();
        assert_eq!(p.basis.len(), 3, "eigenvalues {:?}", p.eigenvalues);
        let capped = pca(&samples, &vec![1.0; v], 2).unwrap();
        assert_eq!(capped.basis.len(), 2);
    }

    #[test]
    fn degenerate_cases() {
        let one = vec![vec![1.0f32, 2.0, 3.0]];
        let p = pca(&one, &[1.0; 3], 10).unwrap();
        assert_eq!((p.basis.len(), p.coeffs.len()), (0, 1));
        assert_eq!(p.mean, vec![1.0, 2.0, 3.0]);
        let same = vec![vec![0.1f32, 0.7, 1e6]; 12];
        let p = pca(&same, &[1.0; 3], 10).unwrap();
        assert!(p.basis.is_empty() && p.eigenvalues.is_empty());
        assert!(p.mean.iter().all(|m| m.is_finite()));
        assert_eq!(p.coeffs, vec![Vec::<f32>::new(); 12]);
        assert_eq!(pca(&[], &[1.0], 3), Err(PcaError::NoSamples));
        assert!(matches!(
            pca(&[vec![1.0], vec![1.0, 2.0]], &[1.0], 3),
            Err(PcaError::LengthMismatch { index: 1, .. })
        ));
        assert_eq!(
            pca(&[vec![1.0]], &[-1.0], 3),
            Err(PcaError::BadWeight { index: 0 })
        );
        assert_eq!(
            pca(&[vec![f32::NAN]], &[1.0], 3),
            Err(PcaError::NonFinite { index: 0 })
        );
        let p = pca(&[vec![], vec![]], &[], 3).unwrap();
        assert!(p.basis.is_empty());
    }

    #[test]
    fn choose_k_by_energy() {
        let l = [4.0, 2.0, 1.0, 1.0];
        assert_eq!(choose_k(&l, 0.75, 10), 2);
        assert_eq!(choose_k(&l, 0.76, 10), 3);
        assert_eq!(choose_k(&l, 1.0, 10), 4);
        assert_eq!(choose_k(&l, 1.0, 2), 2);
        assert_eq!(choose_k(&l, 0.0, 10), 0);
        assert_eq!(choose_k(&[], 0.9, 10), 0);
        assert_eq!(choose_k(&[0.0, 0.0], 0.9, 10), 0);
    }
}
