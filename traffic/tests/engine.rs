//! Behaviour of the traffic engine: determinism, bounded memory, gaps,
//! queues, wrong-way drivers, lane changes, extremes of rate and geometry.

mod common;

use common::*;
use lanesprite_traffic::engine::MAX_PENDING;
use lanesprite_traffic::{Event, EventKind, Metres, Status, Traffic, Travel};

type T<'a> = Traffic<'a>;

#[test]
fn same_seed_same_traffic_other_seed_other_traffic() {
    let r = road(&straight(3, 300.0), &[0, 0, 0]);
    let (m, f) = (models(&[0]), flows(3, 0.5, 100.0));
    let ev = [Event {
        at: 500,
        every: 0,
        kind: EventKind::Stop {
            lane: 1,
            at_m: 200.0,
            duration: 300,
        },
    }];
    let run = |seed| {
        let mut t = T::new(&r, &config(seed, &f, &m, &ev)).unwrap();
        for _ in 0..3000 {
            t.step();
        }
        snapshot(&t)
    };
    let a = run(5);
    assert!(a.len() > 10, "{} vehicles", a.len());
    assert_eq!(a, run(5));
    assert_ne!(a, run(6));
}

#[test]
fn gaps_never_close_below_the_floor_through_stops_closures_and_lane_changes() {
    let r = road(&straight(2, 400.0), &[0, 0]);
    let (m, f) = (models(&[0]), flows(2, 0.6, 110.0));
    let ev = [
        Event {
            at: 100,
            every: 1500,
            kind: EventKind::Stop {
                lane: 0,
                at_m: 300.0,
                duration: 400,
            },
        },
        Event {
            at: 300,
            every: 700,
            kind: EventKind::Close {
                lane: 1,
                at_m: 250.0,
                duration: 300,
            },
        },
        Event {
            at: 50,
            every: 200,
            kind: EventKind::LaneChange {
                lane: 0,
                to: 1,
                at_m: 150.0,
            },
        },
    ];
    let cfg = config(11, &f, &m, &ev);
    let mut t = T::new(&r, &cfg).unwrap();
    let floor = Metres::from_m(cfg.idm.min_gap_m).0 as f64 / 4_294_967_296.0;
    let mut smallest = f64::INFINITY;
    let mut changed = 0;
    for _ in 0..60_000 {
        t.step();
        for (lane, id, g) in gaps(t.vehicles()) {
            assert!(
                g >= floor,
                "frame {} lane {lane} id {id}: gap {g} m",
                t.frame()
            );
            smallest = smallest.min(g);
        }
        changed += t.vehicles().iter().filter(|v| v.shift.is_some()).count();
    }
    assert!(changed > 0, "some lane changes happened");
    // Queues close up to about the jam gap (2 m), not far above the floor.
    assert!(smallest < 2.5, "smallest gap {smallest} m");
}

#[test]
fn a_queue_forms_behind_a_stopped_vehicle_and_dissolves_after() {
    let r = road(&straight(1, 500.0), &[0]);
    let (m, f) = (models(&[0]), flows(1, 0.4, 90.0));
    let ev = [Event {
        at: 0,
        every: 0,
        kind: EventKind::Stop {
            lane: 0,
            at_m: 400.0,
            duration: 3000,
        },
    }];
    let mut t = T::new(&r, &config(3, &f, &m, &ev)).unwrap();
    t.warm_up(1000);
    let mut most_queued = 0;
    let mut stopped_at = None;
    for _ in 0..3000 {
        t.step();
        let q = t
            .vehicles()
            .iter()
            .filter(|v| v.status() == Status::Queued)
            .count();
        most_queued = most_queued.max(q);
        if let Some(v) = t.vehicles().iter().find(|v| v.status() == Status::Stopped) {
            stopped_at.get_or_insert(v.u.m());
        }
    }
    let s = stopped_at.expect("a vehicle stopped");
    assert!(
        (397.0..=398.1).contains(&s),
        "stopped with its front at {s} m, line 400 m"
    );
    assert!(most_queued >= 8, "{most_queued} queued behind it");
    // The standing queue packs to the jam gap.
    let standing: Vec<_> = gaps(t.vehicles())
        .into_iter()
        .filter(|&(_, id, _)| t.vehicles().iter().any(|v| v.id == id && v.v.0 == 0))
        .collect();
    assert!(standing.len() >= 5);
    for (_, _, g) in &standing {
        assert!((1.0..2.6).contains(g), "standing gap {g}");
    }
    // After the stop ends the queue drains.
    for _ in 0..4000 {
        t.step();
    }
    let st: Vec<_> = t
        .vehicles()
        .iter()
        .map(|v| (v.u.m(), v.v.kmh(25.0), v.status()))
        .collect();
    assert!(
        t.vehicles()
            .iter()
            .all(|v| v.v.0 > 0 && v.status() != Status::Stopped),
        "{st:?}"
    );
}

#[test]
fn wrong_way_driver_waits_for_an_empty_lane_and_drives_it_exit_to_entry() {
    let r = road(&straight(2, 250.0), &[0, 1]);
    let (m, f) = (models(&[0, 1]), flows(2, 0.5, 80.0));
    let ev = [Event {
        at: 100,
        every: 0,
        kind: EventKind::WrongWay {
            lane: 0,
            model: None,
            leave_m: 0.0,
        },
    }];
    let mut t = T::new(&r, &config(9, &f, &m, &ev)).unwrap();
    t.warm_up(800);
    let mut track = Vec::new();
    for _ in 0..3000 {
        t.step();
        if let Some(w) = t.vehicles().iter().find(|v| v.travel == Travel::Against) {
            assert_eq!(w.lane, 0);
            assert_eq!(w.status(), Status::WrongWay);
            // A model seen on the other direction drives it.
            assert_eq!(t.models()[w.model as usize].direction, 1);
            let others = t
                .vehicles()
                .iter()
                .filter(|v| v.lane == 0 && v.travel == Travel::With)
                .count();
            assert_eq!(others, 0, "lane 0 is kept clear while it is there");
            track.push(t.lane_position(w).m());
        }
    }
    assert!(track.len() > 100, "it drove for {} frames", track.len());
    assert!(track[0] > 249.0, "enters at the exit: {}", track[0]);
    assert!(*track.last().unwrap() < 5.0, "leaves at the entry");
    assert!(track.windows(2).all(|w| w[1] < w[0]), "lane position falls");
    // The entry opened again afterwards.
    assert!(t
        .vehicles()
        .iter()
        .any(|v| v.lane == 0 && v.travel == Travel::With));
}

/// A wrong-way driver that leaves at `leave_m` on a 250 m lane with `rate`
/// arrivals/s: (frames it drove, its first lane position, its last,
/// the most vehicles queued at the closure while it drove, vehicles of the
/// lane after it left). Asserts every frame that no vehicle of the lane is
/// past the closure while the driver is on it.
fn wrong_way_leaving_at(leave_m: f32, rate: f32) -> (usize, f32, f32, usize, usize) {
    let r = road(&straight(2, 250.0), &[0, 1]);
    let (m, f) = (models(&[0, 1]), flows(2, rate, 80.0));
    let ev = [Event {
        at: 100,
        every: 0,
        kind: EventKind::WrongWay {
            lane: 0,
            model: None,
            leave_m,
        },
    }];
    let mut t = T::new(&r, &config(9, &f, &m, &ev)).unwrap();
    t.warm_up(800);
    let (mut track, mut most) = (Vec::new(), 0);
    for _ in 0..3000 {
        t.step();
        let Some(w) = t.vehicles().iter().find(|v| v.travel == Travel::Against) else {
            continue;
        };
        let front = t.lane_position(w).m();
        let with: Vec<_> = t
            .vehicles()
            .iter()
            .filter(|v| v.lane == 0 && v.travel == Travel::With)
            .collect();
        for v in &with {
            let u = t.lane_position(v).m();
            assert!(
                u <= leave_m + 1e-3,
                "frame {}: {u} m past the closure",
                t.frame()
            );
            assert!(
                u < front,
                "frame {}: overlaps the wrong-way driver",
                t.frame()
            );
        }
        most = most.max(with.iter().filter(|v| v.status() == Status::Queued).count());
        track.push(front);
    }
    let after = t.vehicles().iter().filter(|v| v.lane == 0).count();
    let (first, last) = (track[0], *track.last().unwrap());
    (track.len(), first, last, most, after)
}

#[test]
fn a_wrong_way_driver_leaving_before_the_entry_holds_a_queue_at_its_closure() {
    let (frames, first, last, queued, after) = wrong_way_leaving_at(120.0, 0.5);
    assert!(frames > 100, "it drove for {frames} frames");
    assert!(first > 249.0, "enters at the exit: {first}");
    // It leaves a jam gap (2 m) short of the closure at 120 m.
    assert!(last > 120.0 && last < 124.0, "leaves at {last} m");
    assert!(queued >= 2, "{queued} queued at the closure");
    assert!(after > 0, "the lane drives again");
}

#[test]
fn a_closure_closer_to_the_entry_than_a_stop_still_holds_every_entrant() {
    // 20 m: less than 80 km/h needs to stop at 9 m/s² (27 m); light
    // traffic, so vehicles enter an empty lane at full speed.
    let (frames, _, last, queued, _) = wrong_way_leaving_at(20.0, 0.15);
    assert!(
        frames > 100 && last < 24.0,
        "{frames} frames, left at {last} m"
    );
    assert!(queued >= 1, "{queued} queued");
}

#[test]
fn wrong_way_on_a_one_direction_road_reverses_an_own_model() {
    let r = road(&straight(1, 200.0), &[0]);
    let (m, f) = (models(&[0]), flows(1, 0.3, 80.0));
    let ev = [Event {
        at: 0,
        every: 0,
        kind: EventKind::WrongWay {
            lane: 0,
            model: None,
            leave_m: 0.0,
        },
    }];
    let mut t = T::new(&r, &config(2, &f, &m, &ev)).unwrap();
    let mut seen = false;
    for _ in 0..2000 {
        t.step();
        if let Some(w) = t.vehicles().iter().find(|v| v.travel == Travel::Against) {
            assert_eq!(t.models()[w.model as usize].direction, 0);
            seen = true;
        }
    }
    assert!(seen);
}

#[test]
fn arrival_rate_zero_gives_an_empty_road() {
    let r = road(&straight(2, 200.0), &[0, 0]);
    let (m, f) = (models(&[0]), flows(2, 0.0, 100.0));
    let mut t = T::new(&r, &config(1, &f, &m, &[])).unwrap();
    for _ in 0..10_000 {
        t.step();
    }
    assert!(t.vehicles().is_empty());
    assert_eq!(t.stats().arrivals, 0);
}

#[test]
fn saturation_fills_lanes_at_capacity_with_bounded_memory() {
    // Eight lanes, arrivals every frame, a store of 64 vehicles.
    let r = road(&straight(8, 600.0), &[0; 8]);
    let (m, f) = (models(&[0]), flows(8, 1000.0, 100.0));
    let mut t: Traffic<'_, lanesprite_traffic::math::Libm, 64> =
        Traffic::new(&r, &config(4, &f, &m, &[])).unwrap();
    let mut most = 0;
    for _ in 0..20_000 {
        t.step();
        most = most.max(t.vehicles().len());
        for l in 0..8 {
            assert!(t.pending(l) <= MAX_PENDING);
        }
        for (_, _, g) in gaps(t.vehicles()) {
            assert!(g >= 1.0);
        }
    }
    assert_eq!(most, 64, "the store fills");
    let s = t.stats();
    assert_eq!(s.arrivals, 8 * 20_000, "one arrival per lane per frame");
    assert!(s.dropped > s.entered, "{s:?}");
    // Entries are limited by the gap, not the rate: the flow per lane is at
    // most one vehicle per (s0 + v T + length) / v.
    assert!(s.exited > 100);
}

#[test]
fn one_lane_saturation_flows_near_the_idm_capacity() {
    let r = road(&straight(1, 800.0), &[0]);
    let m = [lanesprite_traffic::ModelSpec {
        length_m: 5.0,
        width_m: 1.8,
        direction: 0,
    }];
    let f = flows(1, 1000.0, 108.0);
    let cfg = config(4, &f, &m, &[]);
    let mut t = T::new(&r, &cfg).unwrap();
    t.warm_up(5000);
    let before = t.stats().exited;
    for _ in 0..25_000 {
        t.step();
    }
    let per_hour = (t.stats().exited - before) as f64 / (25_000.0 / 25.0) * 3600.0;
    // Equilibrium at the lane speed v (±10 %): one vehicle per
    // (s0 + vT + l)/v. At 30 m/s: 30 / (2 + 45 + 5) = 0.577/s = 2077/h.
    assert!(
        (1700.0..2400.0).contains(&per_hour),
        "{per_hour} vehicles/h"
    );
}

#[test]
fn a_vehicle_longer_than_the_lane_enters_and_leaves() {
    let r = road(&straight(1, 10.0), &[0]);
    let m = [lanesprite_traffic::ModelSpec {
        length_m: 18.0,
        width_m: 2.5,
        direction: 0,
    }];
    let f = flows(1, 0.5, 60.0);
    let mut t = T::new(&r, &config(8, &f, &m, &[])).unwrap();
    let mut max_alive = 0u64;
    let mut alive: std::collections::HashMap<u64, u64> = Default::default();
    for _ in 0..20_000 {
        t.step();
        for v in t.vehicles() {
            *alive.entry(v.id).or_default() += 1;
            assert!(v.u.m() <= 10.0 + 18.0 + 1.0);
        }
        max_alive = max_alive.max(t.vehicles().len() as u64);
    }
    let s = t.stats();
    assert!(s.exited > 100, "{s:?}");
    // (10 + 18) m at 60 km/h ± 10 %: about 1.7 s = 42 frames on the lane.
    let longest = alive.values().max().copied().unwrap();
    assert!(
        (38..=50).contains(&longest),
        "longest stay {longest} frames"
    );
    assert!(max_alive <= 2);
}

#[test]
fn free_flow_settles_at_the_desired_speed_which_spreads_per_vehicle() {
    let r = road(&straight(1, 2000.0), &[0]);
    let (m, f) = (models(&[0]), flows(1, 0.03, 100.0));
    // Without spread every vehicle with the road to itself (IDM slows
    // followers even at 100 m) reaches the lane's 100 km/h.
    let mut cfg = config(21, &f, &m, &[]);
    cfg.idm.speed_spread = 0.0;
    let mut t = T::new(&r, &cfg).unwrap();
    t.warm_up(3000);
    let mut seen = 0;
    for _ in 0..2000 {
        t.step();
        let vs = t.vehicles();
        // Alone: the leader is 600 m ahead (the front vehicle's former
        // leader left at 2000 m, so it counts while it is below 1300 m).
        let alone = |i: usize| {
            if i == 0 {
                vs[0].u.m() < 1300.0
            } else {
                vs[i - 1].u.m() - vs[i].u.m() > 600.0
            }
        };
        for (_, v) in vs
            .iter()
            .enumerate()
            .filter(|&(i, v)| alone(i) && v.u.m() > 500.0)
        {
            let kmh = v.v.kmh(25.0);
            assert!((kmh - 100.0).abs() < 0.5, "{kmh} km/h at {} m", v.u.m());
            seen += 1;
        }
    }
    assert!(seen > 500, "{seen}");
    // With the default ±10 %, desired speeds spread over 90..110 km/h.
    let f = flows(1, 0.3, 100.0);
    let mut t = T::new(&r, &config(21, &f, &m, &[])).unwrap();
    t.warm_up(3000);
    let want: Vec<f32> = t.vehicles().iter().map(|v| v.desired().kmh(25.0)).collect();
    assert!(want.len() > 10);
    assert!(want.iter().all(|w| (89.99..110.01).contains(w)), "{want:?}");
    let (lo, hi) = want
        .iter()
        .fold((f32::MAX, f32::MIN), |a, &w| (a.0.min(w), a.1.max(w)));
    assert!(hi - lo > 8.0, "{lo}..{hi}");
}

#[test]
fn slow_and_resume_change_one_vehicles_speed() {
    let r = road(&straight(1, 2000.0), &[0]);
    let (m, f) = (models(&[0]), flows(1, 0.02, 100.0));
    let ev = [
        Event {
            at: 0,
            every: 0,
            kind: EventKind::Slow {
                lane: 0,
                at_m: 2000.0,
                speed_kmh: 40.0,
                duration: 0,
            },
        },
        Event {
            at: 1500,
            every: 0,
            kind: EventKind::Resume { lane: 0 },
        },
    ];
    let mut t = T::new(&r, &config(5, &f, &m, &ev)).unwrap();
    t.warm_up(600);
    let front = t.vehicles()[0].id;
    for _ in 0..1400 {
        t.step();
    }
    let v = *t.vehicles().iter().find(|v| v.id == front).unwrap();
    assert!((v.v.kmh(25.0) - 40.0).abs() < 1.0, "{}", v.v.kmh(25.0));
    for _ in 0..600 {
        t.step();
    }
    let v = *t.vehicles().iter().find(|v| v.id == front).unwrap();
    assert!(v.v.kmh(25.0) > 80.0, "resumed: {}", v.v.kmh(25.0));
}

#[test]
fn a_lane_change_moves_the_vehicle_across_over_its_duration() {
    let r = road(&straight(2, 600.0), &[0, 0]);
    let (m, f) = (
        models(&[0]),
        [flows(1, 0.2, 90.0)[0], flows(1, 0.0, 90.0)[0]],
    );
    let ev = [Event {
        at: 0,
        every: 0,
        kind: EventKind::LaneChange {
            lane: 0,
            to: 1,
            at_m: 600.0,
        },
    }];
    let mut t = T::new(&r, &config(5, &f, &m, &ev)).unwrap();
    t.warm_up(400);
    let id = t.vehicles()[0].id;
    let mut ys = Vec::new();
    for _ in 0..200 {
        t.step();
        if let Some(v) = t.vehicles().iter().find(|v| v.id == id) {
            let p = lanesprite_traffic::view::place(&t, v);
            ys.push((v.lane, v.shift.is_some(), p.front[1]));
        }
    }
    assert_eq!(ys[0].0, 1, "in its new lane from the first frame");
    assert!(ys[0].2 < 0.5, "but drawn in the old one: y = {}", ys[0].2);
    assert!(
        ys.windows(2).all(|w| w[1].2 >= w[0].2),
        "moves across steadily"
    );
    let done = ys.iter().position(|y| !y.1).unwrap();
    assert_eq!(done, 74, "3 s at 25 fps");
    assert!((ys[done].2 - 3.5).abs() < 1e-3);
}

#[test]
fn periodic_closures_make_stop_and_go_queues() {
    let r = road(&straight(1, 400.0), &[0]);
    let (m, f) = (models(&[0]), flows(1, 0.5, 90.0));
    let ev = [Event {
        at: 0,
        every: 1000,
        kind: EventKind::Close {
            lane: 0,
            at_m: 320.0,
            duration: 500,
        },
    }];
    let mut t = T::new(&r, &config(2, &f, &m, &ev)).unwrap();
    t.warm_up(500);
    let (mut queued_frames, mut free_frames) = (0, 0);
    for _ in 0..6000 {
        t.step();
        let stand = t.vehicles().iter().any(|v| v.v.0 == 0 && v.u.m() < 320.0);
        if stand {
            queued_frames += 1;
        } else {
            free_frames += 1;
        }
        assert!(t.vehicles().iter().all(|v| v.status() != Status::Stopped));
    }
    assert!(
        queued_frames > 1000 && free_frames > 100,
        "{queued_frames} {free_frames}"
    );
}

#[test]
fn bad_configurations_are_refused() {
    use lanesprite_traffic::ConfigError;
    let r = road(&straight(2, 100.0), &[0, 1]);
    let m = models(&[0]);
    let f = flows(2, 0.5, 90.0);
    let err = |c| T::new(&r, &c).err();
    assert_eq!(
        err(config(1, &f, &m, &[])),
        Some(ConfigError::NoModel { lane: 1 })
    );
    let m2 = models(&[0, 1]);
    assert_eq!(
        err(config(1, &f[..1], &m2, &[])),
        Some(ConfigError::Flows { lanes: 2, flows: 1 })
    );
    let mut c = config(1, &f, &m2, &[]);
    c.fps = 0.0;
    assert_eq!(err(c), Some(ConfigError::Fps));
    let across = [Event {
        at: 0,
        every: 0,
        kind: EventKind::LaneChange {
            lane: 0,
            to: 1,
            at_m: 10.0,
        },
    }];
    assert_eq!(
        err(config(1, &f, &m2, &across)),
        Some(ConfigError::Event { event: 0 })
    );
    let mut c = config(1, &f, &m2, &[]);
    c.idm.min_gap_m = 3.0;
    assert_eq!(err(c), Some(ConfigError::Idm("min_gap_m")));
}

/// The settling warm-up: an entry fed above what it admits fills for many
/// traversals, and the warm-up runs until a window's occupancy no longer
/// rises (so the next window holds as many vehicles), within its bound;
/// it leaves the state a fixed warm-up of as many frames leaves.
#[test]
fn the_settling_warm_up_runs_until_the_occupancy_stops_rising_and_is_bounded() {
    let r = road(&straight(2, 360.0), &[0, 0]);
    let (m, f) = (models(&[0]), flows(2, 0.8, 90.0));
    let cfg = config(1, &f, &m, &[]);
    let window = 650; // 1.5 × 360 m at 90 km/h, 30 fps
    let mut t = T::new(&r, &cfg).unwrap();
    let steps = t.warm_up_settled(window, 50_000);
    assert!(steps >= 2 * window && steps < 50_000, "{steps}");
    assert_eq!(t.frame(), 0);
    let mut fixed = T::new(&r, &cfg).unwrap();
    fixed.warm_up(steps);
    assert_eq!(fixed.state_hash(), t.state_hash());
    // One traversal is not enough here: the road keeps filling after it.
    let mut short = T::new(&r, &cfg).unwrap();
    short.warm_up(window);
    let occupancy = |t: &mut T<'_>| {
        let mut n = 0;
        for _ in 0..window {
            t.step();
            n += t.vehicles().len();
        }
        n as f64 / window as f64
    };
    let (settled, after_one) = (occupancy(&mut t), occupancy(&mut short));
    assert!(after_one < 0.95 * settled, "{after_one} vs {settled}");
    // The bound holds, whatever the window.
    let mut capped = T::new(&r, &cfg).unwrap();
    assert_eq!(capped.warm_up_settled(window, 1000), 1000);
}
