//! The seam a replayed vehicle leaves: the mean absolute luma step across
//! its window's border and across its mask edge, in the replay and in the
//! real frame. A replay without a box or an outline steps there as much as
//! the real frame does; the excess (replay − real, grey levels) is the seam.

use crate::io::VideoError;
use crate::measure::eval::{replay_instances, wanted_at, Replay};
use crate::scene::model::SceneModel;
use lanesprite_core::render::{place, RenderOptions};
use std::path::Path;

/// Accumulated steps of one vehicle at one kind of edge.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Steps {
    /// Pixel pairs measured.
    pub pairs: usize,
    /// Sum of |inside − outside| in the replay, grey levels.
    pub replay: f64,
    /// The same in the real frame.
    pub real: f64,
}

impl Steps {
    /// Mean step in the replay and in the real frame (NaN without pairs).
    pub fn means(&self) -> (f64, f64) {
        let n = self.pairs as f64;
        if self.pairs == 0 {
            (f64::NAN, f64::NAN)
        } else {
            (self.replay / n, self.real / n)
        }
    }

    /// Mean excess of the replay's step over the real frame's, grey levels.
    pub fn excess(&self) -> f64 {
        let (a, b) = self.means();
        a - b
    }

    /// Add another vehicle's or frame's steps.
    pub fn add(&mut self, o: &Steps) {
        self.pairs += o.pairs;
        self.replay += o.replay;
        self.real += o.real;
    }

    fn pair(&mut self, replay: &[u8], real: &[u8], a: usize, b: usize) {
        self.pairs += 1;
        self.replay += f64::from(replay[a].abs_diff(replay[b]));
        self.real += f64::from(real[a].abs_diff(real[b]));
    }
}

/// One vehicle's seam: at the window's border and along the mask edge.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Seam {
    /// Across the drawn window's border: the last pixel inside against the
    /// first outside, all four sides.
    pub border: Steps,
    /// Across the mask polygon: a pixel 1 px inside against one 1 px
    /// outside, every pixel along each polygon edge.
    pub mask: Steps,
}

/// The border pairs of whole-pixel box `b` (`[x0, y0, x1, y1)`) in a `w × h`
/// plane, as (inside, outside) indices; sides at the frame's edge have none.
pub fn border_pairs(b: [usize; 4], w: usize, h: usize) -> Vec<(usize, usize)> {
    let [x0, y0, x1, y1] = b;
    let mut out = Vec::new();
    if x1 <= x0 || y1 <= y0 {
        return out;
    }
    for x in x0..x1 {
        if y0 > 0 {
            out.push((y0 * w + x, (y0 - 1) * w + x));
        }
        if y1 < h {
            out.push(((y1 - 1) * w + x, y1 * w + x));
        }
    }
    for y in y0..y1 {
        if x0 > 0 {
            out.push((y * w + x0, y * w + x0 - 1));
        }
        if x1 < w {
            out.push((y * w + x1 - 1, y * w + x1));
        }
    }
    out
}

/// The pairs across polygon `poly` (pixel coordinates, closed): at every
/// pixel's length along each edge, the pixel 1 px to one side of the edge
/// against the pixel 1 px to the other; pairs leaving the plane are dropped.
pub fn mask_pairs(poly: &[[f64; 2]], w: usize, h: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let at = |x: f64, y: f64| -> Option<usize> {
        let (xi, yi) = (x.floor(), y.floor());
        (xi >= 0.0 && yi >= 0.0 && (xi as usize) < w && (yi as usize) < h)
            .then(|| yi as usize * w + xi as usize)
    };
    for (i, a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = (dx * dx + dy * dy).sqrt();
        if len.is_nan() || len < 1.0 {
            continue;
        }
        let (nx, ny) = (-dy / len, dx / len);
        let n = len.floor() as usize;
        for s in 0..n {
            let t = (s as f64 + 0.5) / n as f64;
            let (px, py) = (a[0] + t * dx, a[1] + t * dy);
            if let (Some(p), Some(q)) = (at(px + nx, py + ny), at(px - nx, py - ny)) {
                if p != q {
                    out.push((p, q));
                }
            }
        }
    }
    out
}

/// The seam of each vehicle of `model` (packed as `pack_bytes`) replayed
/// over `frames[v]` against `input`: the replay drawn with all stored
/// components at its source frames' exposure, luma.
pub fn seams(
    pack_bytes: &[u8],
    model: &SceneModel,
    input: &Path,
    fps: Option<(u32, u32)>,
    frames: &[Vec<i64>],
) -> Result<Vec<Seam>, VideoError> {
    let mut run = Replay::open(pack_bytes, input, fps)?;
    let pack = run.pack;
    let inst = replay_instances(&pack);
    let (n, w, h) = (inst.len(), pack.width(), pack.height());
    let mut out = vec![Seam::default(); n];
    let opts = RenderOptions {
        levels: usize::MAX,
        fill_background: true,
        ..RenderOptions::default()
    };
    let mut f = 0i64;
    while let Some(frame) = run.src.next_frame()? {
        let wanted = wanted_at(frames, n, f);
        let replay = if wanted.is_empty() {
            None
        } else {
            run.draw(&inst, f as u64, &opts)
        };
        if let Some(replay) = replay {
            let real = &frame.planes[0][..];
            for &v in &wanted {
                let Some(pl) = place(&pack, &inst[v], f as u64) else {
                    continue;
                };
                let fx = |q: i32| f64::from(q) / 65536.0;
                let win = [
                    fx(pl.window.x0),
                    fx(pl.window.y0),
                    fx(pl.window.x1),
                    fx(pl.window.y1),
                ];
                let b = [
                    (win[0].floor().max(0.0) as usize).min(w),
                    (win[1].floor().max(0.0) as usize).min(h),
                    (win[2].ceil().max(0.0) as usize).min(w),
                    (win[3].ceil().max(0.0) as usize).min(h),
                ];
                for (p, q) in border_pairs(b, w, h) {
                    out[v].border.pair(replay, real, p, q);
                }
                let vm = &model.vehicles[v];
                let rec = vm.reconstruct(&vm.coeffs_at(f as f64, usize::MAX));
                let poly: Vec<[f64; 2]> = (0..vm.vertices)
                    .map(|j| {
                        [
                            win[0] + rec[2 * j] * (win[2] - win[0]),
                            win[1] + rec[2 * j + 1] * (win[3] - win[1]),
                        ]
                    })
                    .collect();
                for (p, q) in mask_pairs(&poly, w, h) {
                    out[v].mask.pair(replay, real, p, q);
                }
            }
        }
        f += 1;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pasted_box_steps_at_its_border_and_a_true_copy_does_not() {
        let (w, h) = (40, 30);
        let real: Vec<u8> = (0..w * h)
            .map(|i| ((i % w) * 3 + (i / w) * 2) as u8)
            .collect();
        let b = [10, 8, 25, 20];
        let pairs = border_pairs(b, w, h);
        assert_eq!(pairs.len(), 2 * 15 + 2 * 12);
        // The replay: the real picture with the box 10 levels brighter.
        let mut replay = real.clone();
        for y in 8..20 {
            for x in 10..25 {
                replay[y * w + x] += 10;
            }
        }
        let mut s = Steps::default();
        for &(p, q) in &pairs {
            s.pair(&replay, &real, p, q);
        }
        let (a, r) = s.means();
        assert!((r - (30.0 * 2.0 + 24.0 * 3.0) / 54.0).abs() < 1e-9, "{r}");
        assert!(s.excess() > 7.0 && s.excess() <= 10.0, "{a} vs {r}");
        let mut same = Steps::default();
        for &(p, q) in &pairs {
            same.pair(&real, &real, p, q);
        }
        assert_eq!(same.excess(), 0.0);
        // A box at the frame's corner has only its two inner sides.
        assert_eq!(border_pairs([0, 0, 5, 4], w, h).len(), 5 + 4);
    }

    #[test]
    fn mask_pairs_straddle_each_edge() {
        let (w, h) = (40, 40);
        let square = [[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0]];
        let pairs = mask_pairs(&square, w, h);
        assert_eq!(pairs.len(), 80);
        let inside = |i: usize| (10..30).contains(&(i % w)) && (10..30).contains(&(i / w));
        for (p, q) in pairs {
            assert_ne!(inside(p), inside(q), "{p} {q}");
        }
    }
}
