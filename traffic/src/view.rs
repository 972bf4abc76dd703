//! Where a vehicle is on the road and in the image.
//!
//! The footprint is the body's rectangle on the ground: from the front
//! bumper back `length` along the lane's centre line (so it bends with the
//! lane), `width` across. During a lane change every point is blended from
//! the old lane to the new by the change's progress.

use crate::math::Math;
use crate::road::Road;
use crate::units::Metres;
use crate::vehicle::{Travel, Vehicle};
use crate::Traffic;

/// A vehicle placed on the road.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Front bumper, lane metres from the lane's entry.
    pub s_m: f32,
    /// Front bumper centre, road metres.
    pub front: [f32; 2],
    /// Rear bumper centre, road metres.
    pub rear: [f32; 2],
    /// Footprint corners, road metres: front-left, front-right, rear-right,
    /// rear-left (left as seen driving).
    pub corners: [[f32; 2]; 4],
}

impl Placement {
    /// The footprint's bounding box in the image `[x0, y0, x1, y1]`, or
    /// `None` when a corner is beyond the horizon.
    pub fn image_box(&self, road: &Road) -> Option<[f32; 4]> {
        let mut b = [
            f32::INFINITY,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NEG_INFINITY,
        ];
        for c in self.corners {
            let p = road.to_image(c)?;
            b = [
                b[0].min(p[0]),
                b[1].min(p[1]),
                b[2].max(p[0]),
                b[3].max(p[1]),
            ];
        }
        Some(b)
    }
}

/// Centre-line point of travel position `u` (front-first coordinate) on
/// `lane`, and the unit heading of travel.
fn along(road: &Road, lane: usize, length: Metres, travel: Travel, u: f32) -> ([f32; 2], [f32; 2]) {
    let l = &road.lanes()[lane];
    match travel {
        Travel::With => l.point(u),
        Travel::Against => {
            let (p, d) = l.point(length.m() - u);
            (p, [-d[0], -d[1]])
        }
    }
}

/// Where `v` is: on its lane, or blended across a lane change.
pub fn place<M: Math, const N: usize>(t: &Traffic<'_, M, N>, v: &Vehicle) -> Placement {
    let road = t.road();
    let width = t.models()[v.model as usize].width_m;
    let len = v.length().m();
    let lane_len = road.lanes()[v.lane as usize].length();
    let end = |u: f32| -> ([f32; 2], [f32; 2]) {
        let (p, d) = along(road, v.lane as usize, lane_len, v.travel, u);
        match v.shift {
            Some(s) => {
                let from_len = road.lanes()[s.from as usize].length();
                let (q, e) = along(road, s.from as usize, from_len, v.travel, u + s.offset.m());
                let w = s.progress();
                let mix =
                    |a: [f32; 2], b: [f32; 2]| [b[0] + (a[0] - b[0]) * w, b[1] + (a[1] - b[1]) * w];
                (mix(p, q), normalise(mix(d, e)))
            }
            None => (p, d),
        }
    };
    let u = v.u.m();
    let (front, df) = end(u);
    let (rear, dr) = end(u - len);
    let h = width / 2.0;
    // Left of heading (dx, dy) is (-dy, dx) in a right-handed road frame.
    let side = |p: [f32; 2], d: [f32; 2], k: f32| [p[0] - d[1] * h * k, p[1] + d[0] * h * k];
    Placement {
        s_m: t.lane_position(v).m(),
        front,
        rear,
        corners: [
            side(front, df, 1.0),
            side(front, df, -1.0),
            side(rear, dr, -1.0),
            side(rear, dr, 1.0),
        ],
    }
}

fn normalise(d: [f32; 2]) -> [f32; 2] {
    let n = libm::sqrtf(d[0] * d[0] + d[1] * d[1]);
    if n > 0.0 {
        [d[0] / n, d[1] / n]
    } else {
        [1.0, 0.0]
    }
}
