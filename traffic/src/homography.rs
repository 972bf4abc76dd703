//! The ground-plane homography: image pixels ↔ road metres.
//!
//! The road is a plane; a camera maps it to the image by a 3×3 projective
//! matrix `H` (homogeneous, defined up to scale): `[u v w]ᵀ = H [x y 1]ᵀ`,
//! pixel `(u/w, v/w)`. Road coordinates are metres in any orientation the
//! caller chooses (lanes give their polylines in them).

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Why a homography cannot be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum HomographyError {
    /// The matrix (or the correspondences' system) is singular: three
    /// points on a line, or a degenerate matrix.
    Singular,
    /// A coefficient is not finite.
    NotFinite,
}

impl core::fmt::Display for HomographyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            HomographyError::Singular => {
                f.write_str("singular homography (collinear or repeated points)")
            }
            HomographyError::NotFinite => f.write_str("homography has a non-finite coefficient"),
        }
    }
}

/// Road ↔ image mapping, both directions precomputed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Homography {
    road_to_image: Matrix3<f32>,
    image_to_road: Matrix3<f32>,
}

impl Homography {
    /// From the road → image matrix, rows first.
    pub fn from_road_to_image(m: [[f32; 3]; 3]) -> Result<Homography, HomographyError> {
        if m.iter().flatten().any(|v| !v.is_finite()) {
            return Err(HomographyError::NotFinite);
        }
        let h = Matrix3::from_fn(|r, c| m[r][c]);
        let h64: Matrix3<f64> = h.cast();
        let inv = h64.try_inverse().ok_or(HomographyError::Singular)?;
        let inv: Matrix3<f32> = inv.cast();
        if inv.iter().any(|v| !v.is_finite()) {
            return Err(HomographyError::Singular);
        }
        Ok(Homography {
            road_to_image: h,
            image_to_road: inv,
        })
    }

    /// A plain scale: `px_per_m` pixels per metre, road `(0, 0)` at pixel
    /// `origin` (a camera looking straight down; tests and synthetic scenes).
    pub fn scale(px_per_m: f32, origin: [f32; 2]) -> Homography {
        let m = [
            [px_per_m, 0.0, origin[0]],
            [0.0, px_per_m, origin[1]],
            [0.0, 0.0, 1.0],
        ];
        // A non-zero scale is never singular; zero gives the identity.
        Homography::from_road_to_image(m).unwrap_or(Homography {
            road_to_image: Matrix3::identity(),
            image_to_road: Matrix3::identity(),
        })
    }

    /// The homography taking each `road[i]` to `image[i]` (four points, no
    /// three collinear): the direct linear transform with `h33 = 1`, solved
    /// in f64 on points normalised to unit spread.
    pub fn from_points(
        road: &[[f32; 2]; 4],
        image: &[[f32; 2]; 4],
    ) -> Result<Homography, HomographyError> {
        let (nr, tr) = normalise(road);
        let (ni, ti) = normalise(image);
        let mut a = SMatrix::<f64, 8, 8>::zeros();
        let mut b = SVector::<f64, 8>::zeros();
        for k in 0..4 {
            let ([x, y], [u, v]) = (nr[k], ni[k]);
            let r = 2 * k;
            let row_u = [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y];
            let row_v = [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y];
            for c in 0..8 {
                a[(r, c)] = row_u[c];
                a[(r + 1, c)] = row_v[c];
            }
            b[r] = u;
            b[r + 1] = v;
        }
        let h = a.lu().solve(&b).ok_or(HomographyError::Singular)?;
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0);
        // Undo the normalisations: H = Ti⁻¹ · Hn · Tr.
        let ti_inv = ti.try_inverse().ok_or(HomographyError::Singular)?;
        let full = ti_inv * hn * tr;
        let s = full[(2, 2)];
        if s == 0.0 || !s.is_finite() {
            return Err(HomographyError::Singular);
        }
        let m = full / s;
        Homography::from_road_to_image([
            [m[(0, 0)] as f32, m[(0, 1)] as f32, m[(0, 2)] as f32],
            [m[(1, 0)] as f32, m[(1, 1)] as f32, m[(1, 2)] as f32],
            [m[(2, 0)] as f32, m[(2, 1)] as f32, m[(2, 2)] as f32],
        ])
    }

    /// The road → image matrix, rows first.
    pub fn matrix(&self) -> [[f32; 3]; 3] {
        let m = &self.road_to_image;
        [
            [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
            [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
            [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
        ]
    }

    /// Road point (m) → pixel; `None` on or behind the horizon (`w ≤ 0`).
    pub fn to_image(&self, p: [f32; 2]) -> Option<[f32; 2]> {
        apply(&self.road_to_image, p)
    }

    /// Pixel → road point (m); `None` on or above the horizon.
    pub fn to_road(&self, p: [f32; 2]) -> Option<[f32; 2]> {
        apply(&self.image_to_road, p)
    }
}

fn apply(m: &Matrix3<f32>, p: [f32; 2]) -> Option<[f32; 2]> {
    let q = m * Vector3::new(p[0], p[1], 1.0);
    // Sign convention: w > 0 in front of the camera. Callers' matrices are
    // scaled so (from_points divides by h33, the image of the road origin).
    if q.z.partial_cmp(&1e-9) != Some(core::cmp::Ordering::Greater) {
        return None;
    }
    let r = [q.x / q.z, q.y / q.z];
    (r[0].is_finite() && r[1].is_finite()).then_some(r)
}

/// Points moved to centroid 0 and mean distance √2, with that transform.
fn normalise(p: &[[f32; 2]; 4]) -> ([[f64; 2]; 4], Matrix3<f64>) {
    let (mut cx, mut cy) = (0.0f64, 0.0f64);
    for q in p {
        cx += q[0] as f64 / 4.0;
        cy += q[1] as f64 / 4.0;
    }
    let mut d = 0.0f64;
    for q in p {
        let (dx, dy) = (q[0] as f64 - cx, q[1] as f64 - cy);
        d += libm::sqrt(dx * dx + dy * dy) / 4.0;
    }
    let s = if d > 0.0 {
        core::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    let mut out = [[0.0; 2]; 4];
    for (o, q) in out.iter_mut().zip(p) {
        *o = [(q[0] as f64 - cx) * s, (q[1] as f64 - cy) * s];
    }
    let t = Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0);
    (out, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn four_points_give_back_a_known_perspective() {
        // A camera looking down a road: lines of constant y converge.
        let h = Homography::from_road_to_image([
            [40.0, 12.0, 640.0],
            [0.0, -6.0, 700.0],
            [0.0, 0.02, 1.0],
        ])
        .unwrap();
        let road = [[-5.0, 0.0], [5.0, 0.0], [5.0, 60.0], [-5.0, 60.0]];
        let image = road.map(|p| h.to_image(p).unwrap());
        let fit = Homography::from_points(&road, &image).unwrap();
        for p in [[0.0, 10.0], [-3.5, 45.0], [4.0, 80.0]] {
            let (a, b) = (h.to_image(p).unwrap(), fit.to_image(p).unwrap());
            assert!(
                (a[0] - b[0]).abs() < 0.01 && (a[1] - b[1]).abs() < 0.01,
                "{a:?} {b:?}"
            );
            let back = fit.to_road(b).unwrap();
            assert!((back[0] - p[0]).abs() < 0.01 && (back[1] - p[1]).abs() < 0.01);
        }
    }

    #[test]
    fn collinear_points_are_singular() {
        let road = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]];
        assert_eq!(
            Homography::from_points(&road, &road),
            Err(HomographyError::Singular)
        );
        assert_eq!(
            Homography::from_road_to_image([[0.0; 3]; 3]),
            Err(HomographyError::Singular)
        );
    }

    #[test]
    fn beyond_the_horizon_is_none() {
        let h =
            Homography::from_road_to_image([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.02, 1.0]])
                .unwrap();
        assert!(h.to_image([0.0, 10.0]).is_some());
        assert_eq!(h.to_image([0.0, -50.0]), None, "w = 0");
        assert_eq!(h.to_image([0.0, -80.0]), None, "behind");
    }
}
