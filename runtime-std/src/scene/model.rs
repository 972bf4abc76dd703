//! The unquantised scene model on the std side: what the analysis (or the
//! synthetic generator) produces, what the pack writer quantises, and what
//! the f64 reference renderer draws.
//!
//! Units of the appearance vector, element by element (the same order as
//! the pack, see `lanesprite_core::pack`): polygon vertices normalised to the
//! window (0..1 across it), sprite samples in grey levels (0..255), shadow
//! ratios (1.0 = no change).

use crate::io::{Frame, Layout};

/// A whole scene: background, occluders, vehicle models.
#[derive(Clone, Debug)]
pub struct SceneModel {
    /// Frame layout of the camera.
    pub layout: Layout,
    /// Frame width.
    pub width: usize,
    /// Frame height.
    pub height: usize,
    /// Frame rate `(num, den)`.
    pub fps: (u32, u32),
    /// Frames in the analysed input.
    pub source_frames: u32,
    /// Background frame.
    pub background: Frame,
    /// Occlusion map at luma resolution, `true` = static, drawn on top;
    /// `None` when the scene has no occluders.
    pub occlusion: Option<Vec<bool>>,
    /// Vehicle models.
    pub vehicles: Vec<VehicleModel>,
    /// Lanes and ground plane, when the analysis found them.
    pub road: Option<crate::scene::road::RoadModel>,
    /// Per input frame, the camera's exposure gain against the background
    /// (a replay of frame `f` is drawn at exposure `exposure[f]`); empty
    /// when not measured.
    pub exposure: Vec<f32>,
}

/// One vehicle's model in real units.
#[derive(Clone, Debug)]
pub struct VehicleModel {
    /// Name (at most 24 bytes of UTF-8).
    pub name: String,
    /// Common sprite size `(W, H)`.
    pub common: (usize, usize),
    /// Polygon vertex count.
    pub vertices: usize,
    /// Whether the appearance carries a shadow map.
    pub has_shadow: bool,
    /// Input frame of trajectory time 0.
    pub t_ref: i64,
    /// `(p, q, r)` of `x0, y0, x1, y1`: `x(t) = (p t + q) / (1 + r t)`, `t` in frames from `t_ref`.
    pub traj: [[f64; 3]; 4],
    /// Drawable path, first and last frame (inclusive).
    pub path: (i64, i64),
    /// Observed frames, first and last (inclusive).
    pub observed: (i64, i64),
    /// First frame of the coefficient track.
    pub track_first: i64,
    /// Mean appearance vector.
    pub mean: Vec<f32>,
    /// Basis vectors, `K` of `V` elements, in real units.
    pub basis: Vec<Vec<f32>>,
    /// Eigenvalues, descending, `K` of them.
    pub eigenvalues: Vec<f64>,
    /// Coefficients per track frame (`K` each).
    pub coeffs: Vec<Vec<f32>>,
    /// Per track frame (as `coeffs`), the registration's correction of the
    /// window's edges `x0, y0, x1, y1` in pixels, added to the trajectory's
    /// window where this model is drawn; empty when there is none.
    pub corrections: Vec<[f32; 4]>,
}

/// Which part of the appearance vector an element is in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PartKind {
    /// Polygon vertex coordinate.
    Polygon,
    /// Sprite sample of a plane.
    Sprite,
    /// Shadow ratio.
    Shadow,
}

impl VehicleModel {
    /// Elements of sprite plane `p` and the range of them in the vector.
    pub fn plane_range(&self, layout: Layout, p: usize) -> std::ops::Range<usize> {
        let mut start = 2 * self.vertices;
        for q in 0..p {
            let (w, h) = layout.plane_size(q, self.common.0, self.common.1);
            start += w * h;
        }
        let (w, h) = layout.plane_size(p, self.common.0, self.common.1);
        start..start + w * h
    }

    /// The range of the shadow map part, if present.
    pub fn shadow_range(&self, layout: Layout) -> Option<std::ops::Range<usize>> {
        if !self.has_shadow {
            return None;
        }
        let start = self.plane_range(layout, layout.planes() - 1).end;
        Some(start..start + self.common.0 * self.common.1)
    }

    /// Appearance vector length.
    pub fn elements(&self, layout: Layout) -> usize {
        self.shadow_range(layout)
            .map_or(self.plane_range(layout, layout.planes() - 1).end, |r| r.end)
    }

    /// The kind of element `e`.
    pub fn kind(&self, layout: Layout, e: usize) -> PartKind {
        if e < 2 * self.vertices {
            PartKind::Polygon
        } else if self.shadow_range(layout).is_some_and(|r| r.contains(&e)) {
            PartKind::Shadow
        } else {
            PartKind::Sprite
        }
    }

    /// Number of PCA components.
    pub fn components(&self) -> usize {
        self.basis.len()
    }

    /// Window at fractional frame `t` (absolute), `None` at or past a pole.
    pub fn window(&self, t: f64) -> Option<[f64; 4]> {
        let rel = t - self.t_ref as f64;
        let mut w = [0.0; 4];
        for (c, out) in w.iter_mut().enumerate() {
            let [p, q, r] = self.traj[c];
            let d = 1.0 + r * rel;
            if d < 1.0 / 1024.0 {
                return None;
            }
            *out = (p * rel + q) / d;
        }
        Some(w)
    }

    /// The window correction at fractional frame `t` (absolute), linear
    /// between track frames, held at the ends; zero without corrections.
    pub fn correction_at(&self, t: f64) -> [f64; 4] {
        if self.corrections.is_empty() {
            return [0.0; 4];
        }
        let last = (self.corrections.len() - 1) as f64;
        let rel = (t - self.track_first as f64).clamp(0.0, last);
        let i = rel.floor() as usize;
        let f = rel - i as f64;
        let j = (i + 1).min(self.corrections.len() - 1);
        let (a, b) = (self.corrections[i], self.corrections[j]);
        std::array::from_fn(|c| a[c] as f64 * (1.0 - f) + b[c] as f64 * f)
    }

    /// Coefficients at fractional frame `t`, linear between track frames,
    /// held at the ends, first `levels` only.
    pub fn coeffs_at(&self, t: f64, levels: usize) -> Vec<f64> {
        let k = levels.min(self.components());
        if self.coeffs.is_empty() {
            return vec![0.0; k];
        }
        let last = (self.coeffs.len() - 1) as f64;
        let rel = (t - self.track_first as f64).clamp(0.0, last);
        let i = rel.floor() as usize;
        let f = rel - i as f64;
        let j = (i + 1).min(self.coeffs.len() - 1);
        (0..k)
            .map(|c| self.coeffs[i][c] as f64 * (1.0 - f) + self.coeffs[j][c] as f64 * f)
            .collect()
    }

    /// The appearance vector `mean + Σ c_k basis_k` for the given coefficients.
    pub fn reconstruct(&self, c: &[f64]) -> Vec<f64> {
        let mut v: Vec<f64> = self.mean.iter().map(|&m| m as f64).collect();
        for (k, &ck) in c.iter().enumerate() {
            for (o, &b) in v.iter_mut().zip(&self.basis[k]) {
                *o += ck * b as f64;
            }
        }
        v
    }
}
