//! Lanes on the ground plane: polylines in road metres, their arc length,
//! and the homography that puts them in the image.
//!
//! A lane is given from its entry to its exit in its direction of travel;
//! position `s` along it is arc length from the entry. Before the entry and
//! past the exit the first and last segments extend straight, so a vehicle
//! half in the lane still has a place for its rear or its front.

use crate::homography::Homography;
use crate::units::{Metres, MAX_LANE_M};
use heapless::Vec;

/// Most lanes in a road.
pub const MAX_LANES: usize = 8;

/// Most points in one lane's polyline.
pub const MAX_POINTS: usize = 32;

/// A lane as the caller gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneSpec<'a> {
    /// Centre line in road metres, entry first (at least two points).
    pub points: &'a [[f32; 2]],
    /// Direction of travel (any label; lanes with the same one carry traffic
    /// the same way, and vehicles may change between them).
    pub direction: u8,
}

/// Why a road cannot be made.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum RoadError {
    /// No lanes.
    NoLanes,
    /// More than [`MAX_LANES`].
    TooManyLanes(usize),
    /// Fewer than two or more than [`MAX_POINTS`] points.
    Points {
        /// Lane index.
        lane: usize,
        /// How many it has.
        count: usize,
    },
    /// A point is not finite.
    NotFinite {
        /// Lane index.
        lane: usize,
    },
    /// A repeated point (zero-length segment).
    ZeroSegment {
        /// Lane index.
        lane: usize,
    },
    /// Longer than [`MAX_LANE_M`].
    TooLong {
        /// Lane index.
        lane: usize,
    },
}

impl core::fmt::Display for RoadError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            RoadError::NoLanes => f.write_str("the road has no lanes"),
            RoadError::TooManyLanes(n) => write!(f, "{n} lanes, at most {MAX_LANES}"),
            RoadError::Points { lane, count } => {
                write!(f, "lane {lane}: {count} points, need 2 to {MAX_POINTS}")
            }
            RoadError::NotFinite { lane } => write!(f, "lane {lane}: a point is not finite"),
            RoadError::ZeroSegment { lane } => write!(f, "lane {lane}: a point is repeated"),
            RoadError::TooLong { lane } => {
                write!(f, "lane {lane}: longer than {MAX_LANE_M} m")
            }
        }
    }
}

/// One lane's centre line with its arc length table.
#[derive(Clone, Debug, PartialEq)]
pub struct Lane {
    points: Vec<[f32; 2], MAX_POINTS>,
    /// Arc length at each point, metres (`cum[0] = 0`).
    cum: Vec<f32, MAX_POINTS>,
    length: Metres,
    direction: u8,
}

impl Lane {
    /// Length from entry to exit.
    pub fn length(&self) -> Metres {
        self.length
    }

    /// Direction-of-travel label.
    pub fn direction(&self) -> u8 {
        self.direction
    }

    /// The centre-line points, road metres.
    pub fn points(&self) -> &[[f32; 2]] {
        &self.points
    }

    /// Point at arc length `s` metres and the unit tangent there (direction
    /// of travel), extending the end segments straight beyond the ends.
    pub fn point(&self, s: f32) -> ([f32; 2], [f32; 2]) {
        let n = self.points.len();
        // Segment k spans cum[k]..cum[k+1]; clamp to the first/last one.
        let mut k = 0;
        while k + 2 < n && self.cum[k + 1] < s {
            k += 1;
        }
        let (a, b) = (self.points[k], self.points[k + 1]);
        let len = self.cum[k + 1] - self.cum[k];
        let t = (s - self.cum[k]) / len;
        let dir = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        ([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t], dir)
    }

    /// Arc length of the point of the (extended) centre line nearest to `p`.
    pub fn project(&self, p: [f32; 2]) -> f32 {
        let n = self.points.len();
        let mut best = (f32::INFINITY, 0.0f32);
        for k in 0..n - 1 {
            let (a, b) = (self.points[k], self.points[k + 1]);
            let len = self.cum[k + 1] - self.cum[k];
            let (dx, dy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
            let mut t = (p[0] - a[0]) * dx + (p[1] - a[1]) * dy;
            // Inner ends clamp; the first and last segments extend outwards.
            if k > 0 {
                t = t.max(0.0);
            }
            if k + 2 < n {
                t = t.min(len);
            }
            let (qx, qy) = (a[0] + dx * t, a[1] + dy * t);
            let d = (p[0] - qx) * (p[0] - qx) + (p[1] - qy) * (p[1] - qy);
            if d < best.0 {
                best = (d, self.cum[k] + t);
            }
        }
        best.1
    }
}

/// The lanes of one camera's road and its ground-plane homography.
#[derive(Clone, Debug, PartialEq)]
pub struct Road {
    lanes: Vec<Lane, MAX_LANES>,
    homography: Homography,
}

impl Road {
    /// Validates `lanes` (count, points, lengths) and builds their tables.
    pub fn new(lanes: &[LaneSpec<'_>], homography: Homography) -> Result<Road, RoadError> {
        if lanes.is_empty() {
            return Err(RoadError::NoLanes);
        }
        if lanes.len() > MAX_LANES {
            return Err(RoadError::TooManyLanes(lanes.len()));
        }
        let mut out = Vec::new();
        for (i, spec) in lanes.iter().enumerate() {
            let count = spec.points.len();
            if !(2..=MAX_POINTS).contains(&count) {
                return Err(RoadError::Points { lane: i, count });
            }
            if spec.points.iter().flatten().any(|v| !v.is_finite()) {
                return Err(RoadError::NotFinite { lane: i });
            }
            let mut points = Vec::new();
            let mut cum = Vec::new();
            let mut total = 0.0f32;
            for (k, &p) in spec.points.iter().enumerate() {
                if k > 0 {
                    let q = spec.points[k - 1];
                    let d =
                        libm::sqrtf((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]));
                    if d.is_nan() || d <= 0.0 {
                        return Err(RoadError::ZeroSegment { lane: i });
                    }
                    total += d;
                }
                // Capacity MAX_POINTS, count checked above.
                let _ = points.push(p);
                let _ = cum.push(total);
            }
            if total.is_nan() || total > MAX_LANE_M {
                return Err(RoadError::TooLong { lane: i });
            }
            let _ = out.push(Lane {
                points,
                cum,
                length: Metres::from_m(total),
                direction: spec.direction,
            });
        }
        Ok(Road {
            lanes: out,
            homography,
        })
    }

    /// The lanes, in the caller's order.
    pub fn lanes(&self) -> &[Lane] {
        &self.lanes
    }

    /// The image ↔ road mapping.
    pub fn homography(&self) -> &Homography {
        &self.homography
    }

    /// Road point → pixel (`None` beyond the horizon).
    pub fn to_image(&self, p: [f32; 2]) -> Option<[f32; 2]> {
        self.homography.to_image(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn road(points: &[[f32; 2]]) -> Road {
        Road::new(
            &[LaneSpec {
                points,
                direction: 0,
            }],
            Homography::scale(10.0, [0.0, 0.0]),
        )
        .unwrap()
    }

    #[test]
    fn arc_length_points_and_projection() {
        let r = road(&[[0.0, 0.0], [30.0, 0.0], [30.0, 40.0]]);
        let lane = &r.lanes()[0];
        assert_eq!(lane.length(), Metres::from_m(70.0));
        assert_eq!(lane.point(10.0), ([10.0, 0.0], [1.0, 0.0]));
        assert_eq!(lane.point(50.0), ([30.0, 20.0], [0.0, 1.0]));
        assert_eq!(lane.point(-5.0).0, [-5.0, 0.0], "extended before the entry");
        assert_eq!(lane.point(80.0).0, [30.0, 50.0], "extended past the exit");
        assert_eq!(lane.project([12.0, 3.0]), 12.0);
        assert_eq!(lane.project([33.0, 25.0]), 55.0);
        assert_eq!(lane.project([-4.0, 1.0]), -4.0);
    }

    #[test]
    fn bad_lanes_are_refused() {
        let h = Homography::scale(1.0, [0.0, 0.0]);
        assert_eq!(Road::new(&[], h), Err(RoadError::NoLanes));
        let one = [[0.0, 0.0]];
        assert_eq!(
            Road::new(
                &[LaneSpec {
                    points: &one,
                    direction: 0
                }],
                h
            ),
            Err(RoadError::Points { lane: 0, count: 1 })
        );
        let rep = [[0.0, 0.0], [0.0, 0.0]];
        assert_eq!(
            Road::new(
                &[LaneSpec {
                    points: &rep,
                    direction: 0
                }],
                h
            ),
            Err(RoadError::ZeroSegment { lane: 0 })
        );
        let long = [[0.0, 0.0], [9000.0, 0.0]];
        assert_eq!(
            Road::new(
                &[LaneSpec {
                    points: &long,
                    direction: 0
                }],
                h
            ),
            Err(RoadError::TooLong { lane: 0 })
        );
        let nan = [[0.0, 0.0], [f32::NAN, 0.0]];
        assert_eq!(
            Road::new(
                &[LaneSpec {
                    points: &nan,
                    direction: 0
                }],
                h
            ),
            Err(RoadError::NotFinite { lane: 0 })
        );
        let lane = LaneSpec {
            points: &[[0.0, 0.0], [1.0, 0.0]],
            direction: 0,
        };
        assert_eq!(Road::new(&[lane; 9], h), Err(RoadError::TooManyLanes(9)));
    }
}
