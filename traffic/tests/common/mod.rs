//! Shared road builders for the engine tests.
#![allow(dead_code)]

use lanesprite_traffic::{
    Config, Event, Homography, Idm, LaneFlow, LaneSpec, ModelSpec, Road, Traffic, Vehicle,
};

/// Centre lines of `n` straight parallel lanes `len` metres long, 3.5 m
/// apart, all one direction.
pub fn straight(n: usize, len: f32) -> Vec<[[f32; 2]; 2]> {
    (0..n)
        .map(|i| [[0.0, i as f32 * 3.5], [len, i as f32 * 3.5]])
        .collect()
}

/// A road from centre lines, directions per lane, 10 px per metre.
pub fn road(lines: &[[[f32; 2]; 2]], directions: &[u8]) -> Road {
    let specs: Vec<LaneSpec<'_>> = lines
        .iter()
        .zip(directions)
        .map(|(p, &d)| LaneSpec {
            points: p,
            direction: d,
        })
        .collect();
    Road::new(&specs, Homography::scale(10.0, [0.0, 0.0])).unwrap()
}

/// A car (4.5 m) and a truck (12 m) per direction in `dirs`.
pub fn models(dirs: &[u8]) -> Vec<ModelSpec> {
    dirs.iter()
        .flat_map(|&d| {
            [
                ModelSpec {
                    length_m: 4.5,
                    width_m: 1.8,
                    direction: d,
                },
                ModelSpec {
                    length_m: 12.0,
                    width_m: 2.5,
                    direction: d,
                },
            ]
        })
        .collect()
}

/// `rate` arrivals/s at `kmh` on each of `n` lanes.
pub fn flows(n: usize, rate: f32, kmh: f32) -> Vec<LaneFlow> {
    vec![
        LaneFlow {
            rate_per_s: rate,
            speed_kmh: kmh,
        };
        n
    ]
}

/// A configuration at 25 fps with default IDM.
pub fn config<'a>(
    seed: u64,
    flows: &'a [LaneFlow],
    models: &'a [ModelSpec],
    events: &'a [Event],
) -> Config<'a> {
    Config {
        fps: 25.0,
        seed,
        idm: Idm::default(),
        flows,
        models,
        events,
    }
}

/// Bumper-to-bumper gaps between consecutive vehicles of one lane driving
/// the same way, metres: `(lane, follower id, gap)`.
pub fn gaps(vs: &[Vehicle]) -> Vec<(u8, u64, f64)> {
    vs.windows(2)
        .filter(|w| w[0].lane == w[1].lane && w[0].travel == w[1].travel)
        .map(|w| {
            let g = w[0].u.0 - w[0].length().0 - w[1].u.0;
            (w[1].lane, w[1].id, g as f64 / 4_294_967_296.0)
        })
        .collect()
}

/// Every vehicle's (id, lane, u raw, v raw), for comparing states.
pub fn snapshot<M: lanesprite_traffic::math::Math, const N: usize>(
    t: &Traffic<'_, M, N>,
) -> Vec<(u64, u8, i64, i64)> {
    t.vehicles()
        .iter()
        .map(|v| (v.id, v.lane, v.u.0, v.v.0))
        .collect()
}
