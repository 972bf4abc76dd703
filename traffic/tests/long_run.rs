//! Numerical extremes: the state neither drifts nor grows over a run.
//!
//! Two properties together cover 10⁹ frames without simulating them all in
//! a test: (1) the dynamics do not depend on the frame number (a road run
//! from frame ~10⁹ evolves bit for bit as one run from 0), and (2) over
//! 2·10⁶ frames (22 hours of traffic at 25 fps) every quantity of the state stays within fixed bounds and the
//! traffic's statistics do not trend. `examples/drift.rs` runs the full
//! 10⁹ frames (docs/traffic.md has its figures).

mod common;

use common::{gaps, snapshot};
use lanesprite_traffic::engine::MAX_PENDING;
use lanesprite_traffic::{sample, Traffic, Travel};

#[test]
fn the_dynamics_do_not_depend_on_the_frame_number() {
    let road = sample::road().unwrap();
    let cfg = sample::config(7);
    // The sample's event periods (6000, 3000, 700, 6000 frames) repeat
    // every 42000 frames; start the second road at a multiple near 10⁹.
    let late = 23_809 * 42_000;
    let mut a: Traffic<'_> = Traffic::new(&road, &cfg).unwrap();
    let mut b: Traffic<'_> = Traffic::new(&road, &cfg).unwrap();
    b.set_frame(late);
    for k in 0..50_000u64 {
        a.step();
        b.step();
        assert_eq!(snapshot(&a), snapshot(&b), "frame {k}");
    }
    assert_eq!(a.stats(), b.stats());
    assert_eq!(b.frame(), late + 50_000);
    assert!(a.stats().exited > 1000);
}

#[test]
fn the_frame_counter_wraps_without_a_panic() {
    let road = sample::road().unwrap();
    let mut t: Traffic<'_> = Traffic::new(&road, &sample::config(7)).unwrap();
    t.set_frame(u64::MAX - 500);
    for _ in 0..1000 {
        t.step();
    }
    assert_eq!(t.frame(), 499);
}

#[test]
fn two_million_frames_stay_bounded_and_steady() {
    let road = sample::road().unwrap();
    let cfg = sample::config(3);
    let mut t: Traffic<'_> = Traffic::new(&road, &cfg).unwrap();
    let max_len = 16.5f32;
    let top = 120.0 * 1.1 / 3.6 / 25.0 * 1.001; // m/frame
    const WINDOW: u64 = 200_000;
    let mut windows = Vec::new();
    let (mut exited, mut speed_sum, mut samples) = (0u64, 0f64, 0u64);
    for f in 1..=10 * WINDOW {
        t.step();
        for v in t.vehicles() {
            let len = road.lanes()[v.lane as usize].length().m();
            let u = v.u.m();
            assert!(
                (0.0..=len + max_len + 0.01).contains(&u),
                "frame {f}: u {u}"
            );
            assert!(
                (0.0..=top).contains(&v.v.m_per_frame()),
                "frame {f}: v {:?}",
                v.v
            );
        }
        if f.is_multiple_of(64) {
            for (_, _, g) in gaps(t.vehicles()) {
                assert!(g >= 1.0, "frame {f}: gap {g}");
            }
            for v in t.vehicles().iter().filter(|v| v.travel == Travel::With) {
                speed_sum += v.v.kmh(25.0) as f64;
                samples += 1;
            }
        }
        for l in 0..4 {
            assert!(t.pending(l) <= MAX_PENDING);
        }
        if f.is_multiple_of(WINDOW) {
            let s = t.stats();
            windows.push((s.exited - exited, speed_sum / samples as f64));
            exited = s.exited;
            (speed_sum, samples) = (0.0, 0);
        }
    }
    let mean_exits = windows.iter().map(|w| w.0 as f64).sum::<f64>() / windows.len() as f64;
    let mean_speed = windows.iter().map(|w| w.1).sum::<f64>() / windows.len() as f64;
    for (k, &(e, s)) in windows.iter().enumerate() {
        // 1.5 arrivals/s over 40000 s: ±3 % is over 6 standard deviations.
        assert!(
            (e as f64 / mean_exits - 1.0).abs() < 0.03,
            "window {k}: {e} exits, mean {mean_exits}"
        );
        assert!(
            (s / mean_speed - 1.0).abs() < 0.02,
            "window {k}: {s} km/h, mean {mean_speed}"
        );
    }
    // The first and last windows agree: no trend.
    let (first, last) = (windows[0], windows[windows.len() - 1]);
    assert!(
        (first.1 - last.1).abs() / mean_speed < 0.02,
        "{first:?} {last:?}"
    );
}
