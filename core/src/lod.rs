//! Level of detail: how many PCA levels an instance's window needs. A
//! component whose stored eigenvalue (its variance over the common-size
//! model), scaled by the window's area over the common area (the share of
//! that variance the window's pixels can show), is below a threshold is
//! dropped, with every later one (eigenvalues are stored descending). Off
//! unless asked for: it changes bytes.

use crate::pack::VehicleView;
use crate::trajectory::Window;

/// A level-of-detail threshold in the pack's eigenvalue unit, kept as the
/// `f32`'s bits so that render options stay comparable (`Eq`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Lod(u32);

impl Lod {
    /// The threshold `t`; `None` unless finite and positive.
    pub fn new(t: f32) -> Option<Lod> {
        (t.is_finite() && t > 0.0).then(|| Lod(t.to_bits()))
    }

    /// The threshold.
    pub fn threshold(self) -> f32 {
        f32::from_bits(self.0)
    }

    /// Levels (at most `levels`) to draw `model` with in window `win`:
    /// the leading components with `λ_k · A_win ≥ t · A_common`, `A_win` in
    /// whole luma pixels (Q15.16 sizes truncated, at least 1) and `A_common`
    /// the common size's area. `f32` products, IEEE-rounded: the same
    /// result on every target.
    pub fn levels(self, model: &VehicleView<'_>, win: &Window, levels: usize) -> usize {
        let (cw, ch) = model.common_size();
        let area = ((win.width() >> 16).max(1) as f32) * ((win.height() >> 16).max(1) as f32);
        let need = self.threshold() * (cw * ch) as f32;
        let k = levels.min(model.components());
        (0..k)
            .position(|j| model.eigenvalue(j) * area < need)
            .unwrap_or(k)
    }
}

/// The PCA levels an instance of `model` in `win` is drawn with: `levels`
/// (at most what the model stores), fewer under level of detail `lod`.
/// The renderer and the labeller both ask here, so that a label describes
/// the polygon that was drawn.
pub fn drawn_levels(
    lod: Option<Lod>,
    model: &VehicleView<'_>,
    win: &Window,
    levels: usize,
) -> usize {
    match lod {
        Some(lod) => lod.levels(model, win, levels),
        None => levels.min(model.components()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixed::PIXEL;
    use crate::frame::Layout;
    use crate::testpack::{build, scene};

    /// A window of `w × h` whole pixels.
    fn window(w: i32, h: i32) -> Window {
        Window {
            x0: 10 * PIXEL,
            y0: 20 * PIXEL,
            x1: (10 + w) * PIXEL,
            y1: (20 + h) * PIXEL,
        }
    }

    #[test]
    fn levels_follow_eigenvalue_times_area_share() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let m = pack.vehicle(0).expect("vehicle");
        let (cw, ch) = m.common_size();
        let k = m.components();
        assert!(k >= 2, "the test pack stores several components");
        // Every eigenvalue λ_j, at the common size: keep exactly the j with
        // λ_j ≥ t.
        let full = window(cw as i32, ch as i32);
        for j in 0..k {
            let t = m.eigenvalue(j);
            let lod = Lod::new(t).expect("positive");
            assert_eq!(lod.levels(&m, &full, usize::MAX), j + 1, "t = λ_{j}");
            assert_eq!(lod.levels(&m, &full, j), j, "capped by levels");
        }
        // A quarter of the area needs four times the eigenvalue.
        let t = m.eigenvalue(1) / 4.0;
        let lod = Lod::new(t).expect("positive");
        let quarter = window(cw as i32 / 2, ch as i32 / 2);
        let want = (0..k)
            .take_while(|&j| m.eigenvalue(j) * ((cw / 2) * (ch / 2)) as f32 >= t * (cw * ch) as f32)
            .count();
        assert_eq!(lod.levels(&m, &quarter, usize::MAX), want);
        assert!(lod.levels(&m, &quarter, usize::MAX) < lod.levels(&m, &full, usize::MAX));
        // Huge thresholds keep nothing; no threshold is not a setting.
        assert_eq!(Lod::new(f32::MAX).unwrap().levels(&m, &full, 9), 0);
        assert!(Lod::new(0.0).is_none() && Lod::new(f32::NAN).is_none());
        assert!(Lod::new(-1.0).is_none() && Lod::new(f32::INFINITY).is_none());
    }
}
