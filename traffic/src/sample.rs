//! A sample road and its traffic, for benchmarks, the drift measurement and
//! the no_std demo: four 400 m lanes of a dual carriageway (two each way,
//! 3.5 m apart) seen by a camera in perspective, cars and trucks, a
//! periodic stop, closure, lane change and wrong-way driver.

use crate::config::{Config, Idm, LaneFlow, ModelSpec};
use crate::draw::{window, Look, Seen};
use crate::event::{Event, EventKind};
use crate::homography::Homography;
use crate::road::{LaneSpec, Road, RoadError};
use crate::view::place;
use crate::Traffic;

/// Lane centre lines, road metres (x across, y along; direction 0 drives
/// up y, direction 1 down).
pub const LINES: [[[f32; 2]; 3]; 4] = [
    [[-5.25, 0.0], [-5.25, 200.0], [-4.75, 400.0]],
    [[-1.75, 0.0], [-1.75, 200.0], [-1.25, 400.0]],
    [[1.75, 400.0], [1.25, 200.0], [1.75, 0.0]],
    [[5.25, 400.0], [4.75, 200.0], [5.25, 0.0]],
];

/// Road → image of a 1280×720 camera looking along the road: road y = 0 at
/// image row 700, the horizon at row 150, 60 px per metre across at y = 0.
pub const H: [[f32; 3]; 3] = [[60.0, 19.2, 640.0], [0.0, 4.5, 700.0], [0.0, 0.03, 1.0]];

/// Car, van, truck per direction.
pub const MODELS: [ModelSpec; 6] = [
    ModelSpec {
        length_m: 4.5,
        width_m: 1.8,
        direction: 0,
    },
    ModelSpec {
        length_m: 6.0,
        width_m: 2.1,
        direction: 0,
    },
    ModelSpec {
        length_m: 16.5,
        width_m: 2.5,
        direction: 0,
    },
    ModelSpec {
        length_m: 4.5,
        width_m: 1.8,
        direction: 1,
    },
    ModelSpec {
        length_m: 6.0,
        width_m: 2.1,
        direction: 1,
    },
    ModelSpec {
        length_m: 16.5,
        width_m: 2.5,
        direction: 1,
    },
];

/// Per lane: slow lane busier.
pub const FLOWS: [LaneFlow; 4] = [
    LaneFlow {
        rate_per_s: 0.45,
        speed_kmh: 90.0,
    },
    LaneFlow {
        rate_per_s: 0.3,
        speed_kmh: 120.0,
    },
    LaneFlow {
        rate_per_s: 0.3,
        speed_kmh: 120.0,
    },
    LaneFlow {
        rate_per_s: 0.45,
        speed_kmh: 90.0,
    },
];

/// Incidents that repeat every 2 to 4 minutes at 25 fps: a 20 s stop, a
/// 12 s closure, a lane change every 28 s, a wrong-way driver.
pub const EVENTS: [Event; 4] = [
    Event {
        at: 200,
        every: 6000,
        kind: EventKind::Stop {
            lane: 0,
            at_m: 300.0,
            duration: 500,
        },
    },
    Event {
        at: 900,
        every: 3000,
        kind: EventKind::Close {
            lane: 3,
            at_m: 250.0,
            duration: 300,
        },
    },
    Event {
        at: 100,
        every: 700,
        kind: EventKind::LaneChange {
            lane: 0,
            to: 1,
            at_m: 150.0,
        },
    },
    Event {
        at: 2000,
        every: 6000,
        kind: EventKind::WrongWay {
            lane: 2,
            model: None,
            leave_m: 0.0,
        },
    },
];

/// The sample road (always `Ok`: the sample is valid, see its test).
pub fn road() -> Result<Road, RoadError> {
    let specs = [
        LaneSpec {
            points: &LINES[0],
            direction: 0,
        },
        LaneSpec {
            points: &LINES[1],
            direction: 0,
        },
        LaneSpec {
            points: &LINES[2],
            direction: 1,
        },
        LaneSpec {
            points: &LINES[3],
            direction: 1,
        },
    ];
    let h = Homography::from_road_to_image(H).map_err(|_| RoadError::NoLanes)?;
    Road::new(&specs, h)
}

/// The sample traffic at 25 fps with `seed`.
pub fn config(seed: u64) -> Config<'static> {
    Config {
        fps: 25.0,
        seed,
        idm: Idm::default(),
        flows: &FLOWS,
        models: &MODELS,
        events: &EVENTS,
    }
}

/// Where the sample's one look was "observed": a window 2.4 × 2 body
/// metres at 6, 20 and 60 px per metre (the sample camera's far to near
/// scales), frames 0, 1, 2.
pub const SEEN: [Seen; 3] = [
    Seen {
        scale: 6.0,
        frame: 0,
        w: 14.4,
        h: 12.0,
    },
    Seen {
        scale: 20.0,
        frame: 1,
        w: 48.0,
        h: 40.0,
    },
    Seen {
        scale: 60.0,
        frame: 2,
        w: 144.0,
        h: 120.0,
    },
];

/// The windows the sample traffic `t` is drawn at now (every model with
/// the look of [`SEEN`], anchored at the bottom centre, on its whole lane,
/// 1.25× beyond the observed scales): how many, and an FNV-1a hash of
/// their coordinates' bits and frames, the same on every build.
pub fn drawn_hash<M: crate::math::Math, const N: usize>(t: &Traffic<'_, M, N>) -> (usize, u64) {
    let look = Look {
        anchor: [0.5, 1.0],
        seen: &SEEN,
    };
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut n = 0;
    let road = t.road();
    for v in t.vehicles() {
        let pl = place(t, v);
        let len = road.lanes()[v.lane as usize].length().m();
        let Some(d) = window(road.homography(), &pl, &look, (0.0, len), 1.25) else {
            continue;
        };
        n += 1;
        for x in [
            d.x0.to_bits(),
            d.y0.to_bits(),
            d.w.to_bits(),
            d.h.to_bits(),
            d.frame as u64,
        ] {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        }
    }
    (n, h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Traffic;

    #[test]
    fn the_sample_is_valid_and_in_view() {
        let h = Homography::from_road_to_image(H).unwrap();
        let r = road().unwrap();
        assert_eq!(r.lanes().len(), 4);
        let t: Result<Traffic<'_>, _> = Traffic::new(&r, &config(1));
        assert!(t.is_ok());
        // The lanes' ends are inside a 1280×720 frame.
        for line in &LINES {
            for p in line {
                let q = h.to_image(*p).unwrap();
                assert!(
                    (0.0..1280.0).contains(&q[0]) && (0.0..720.0).contains(&q[1]),
                    "{q:?}"
                );
            }
        }
    }
}
