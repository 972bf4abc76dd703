//! Lanes as the generators see them: each vehicle's trajectory is a lane;
//! its geometry in pixels and source frames, which paths are distinct, and
//! which models fit a lane's perspective.

use crate::fixed::{SourceTime, Q16};
use lanesprite_core::pack::ScenePack;

/// A lane's geometry in float pixels and source frames, for the generators.
#[derive(Clone, Copy, Debug)]
pub struct LaneGeometry {
    /// The vehicle whose trajectory the lane is.
    pub vehicle: u16,
    /// First and last drawable source frame.
    pub path: (f64, f64),
    /// A vehicle length on this lane in source frames (how long the window
    /// takes to move by its own extent along the motion).
    pub length: f64,
    /// Window size `(w, h)` in pixels halfway along the path.
    pub mid_size: (f64, f64),
    /// First and last source frame whose window centre is inside the frame
    /// (the path when it never is): where positions along the lane refer to.
    pub visible: (f64, f64),
}

impl LaneGeometry {
    /// Path length in source frames.
    pub fn span(&self) -> f64 {
        self.path.1 - self.path.0
    }
}

/// The window of vehicle `v`'s trajectory at source frame `t`, float pixels.
pub fn window_at(pack: &ScenePack<'_>, v: u16, t: f64) -> Option<[f64; 4]> {
    super::cost::window();
    let m = pack.vehicle(v as usize)?;
    let w = m.trajectory().window(SourceTime::from_frames(t)?.0)?;
    let px = |q: i32| Q16(q).to_f64();
    Some([px(w.x0), px(w.y0), px(w.x1), px(w.y1)])
}

/// Most windows [`lane_geometry`] evaluates to find a lane's visible part.
pub const VISIBLE_SAMPLES: u64 = 4096;

/// The geometry of the lane of vehicle `v`.
pub fn lane_geometry(pack: &ScenePack<'_>, v: u16) -> Option<LaneGeometry> {
    let m = pack.vehicle(v as usize)?;
    let (p0, p1) = m.path();
    let (p0, p1) = (p0 as f64, p1 as f64);
    let mid = 0.5 * (p0 + p1);
    let w = window_at(pack, v, mid)?;
    let (a, b) = (
        window_at(pack, v, mid - 1.0)?,
        window_at(pack, v, mid + 1.0)?,
    );
    let centre = |w: &[f64; 4]| (0.5 * (w[0] + w[2]), 0.5 * (w[1] + w[3]));
    let (ca, cb) = (centre(&a), centre(&b));
    let (dx, dy) = ((cb.0 - ca.0) / 2.0, (cb.1 - ca.1) / 2.0);
    let speed = (dx * dx + dy * dy).sqrt();
    let (ww, wh) = (w[2] - w[0], w[3] - w[1]);
    let length = if speed > 1e-6 {
        ((dx.abs() * ww + dy.abs() * wh) / speed) / speed
    } else {
        p1 - p0
    };
    let (fw, fh) = (pack.width() as f64, pack.height() as f64);
    // Every frame of the path, or at most VISIBLE_SAMPLES evenly spaced
    // ones for a longer path (a hostile pack's, which would otherwise cost
    // millions of windows per lane).
    let stride = ((p1 - p0) as u64 / VISIBLE_SAMPLES).max(1) as usize;
    let inside: Vec<f64> = (p0 as i64..=p1 as i64)
        .step_by(stride)
        .map(|t| t as f64)
        .filter(|&t| {
            window_at(pack, v, t).is_some_and(|w| {
                let (cx, cy) = centre(&w);
                (0.0..fw).contains(&cx) && (0.0..fh).contains(&cy)
            })
        })
        .collect();
    let visible = match (inside.first(), inside.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => (p0, p1),
    };
    Some(LaneGeometry {
        vehicle: v,
        visible,
        path: (p0, p1),
        length: length.clamp(1.0, (p1 - p0).max(1.0)),
        mid_size: (ww, wh),
    })
}

/// One lane per distinct path: a vehicle whose windows at a quarter, half
/// and three quarters of its path lie within half a window of an earlier
/// vehicle's at the same fractions drives the same lane and is left out.
pub fn distinct_lanes(pack: &ScenePack<'_>) -> Vec<u16> {
    let samples = |v: u16| -> Option<Vec<[f64; 4]>> {
        let g = lane_geometry(pack, v)?;
        [0.25, 0.5, 0.75]
            .iter()
            .map(|f| window_at(pack, v, g.path.0 + f * g.span()))
            .collect()
    };
    let mut kept: Vec<(u16, Vec<[f64; 4]>)> = Vec::new();
    for v in 0..pack.vehicle_count() as u16 {
        let Some(s) = samples(v) else { continue };
        let same = kept.iter().any(|(_, k)| {
            k.iter().zip(&s).all(|(a, b)| {
                let (cax, cay) = (0.5 * (a[0] + a[2]), 0.5 * (a[1] + a[3]));
                let (cbx, cby) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
                (cax - cbx).abs() < 0.5 * (a[2] - a[0]).max(b[2] - b[0])
                    && (cay - cby).abs() < 0.5 * (a[3] - a[1]).max(b[3] - b[1])
            })
        });
        if !same {
            kept.push((v, s));
        }
    }
    kept.into_iter().map(|(v, _)| v).collect()
}

/// Whether model `m`'s windows are similar in size to lane `l`'s (area
/// within a factor of two halfway along both paths): perspective fits.
pub fn fits_lane(pack: &ScenePack<'_>, m: u16, l: u16) -> bool {
    if m == l {
        return true;
    }
    match (lane_geometry(pack, m), lane_geometry(pack, l)) {
        (Some(a), Some(b)) => {
            let (aa, ab) = (a.mid_size.0 * a.mid_size.1, b.mid_size.0 * b.mid_size.1);
            aa > 0.0 && ab > 0.0 && (0.5..=2.0).contains(&(aa / ab))
        }
        _ => false,
    }
}
