//! How far the exact (libm) and approximate (micromath) builds drift apart:
//! both engines run the sample road side by side from the same seed, and at
//! frames 10³, 10⁴, … up to the limit the vehicles they both have (same
//! serial numbers: arrivals are integer-drawn, the same in both) are
//! compared by lane position, speed and image box of their footprint.
//!
//! cargo run --release -p lanesprite-traffic --features micromath --example drift -- [sample|lane] [MAX_FRAMES]
//!
//! `sample`: the four-lane sample road; `lane`: its first lane alone at
//! 0.25 arrivals/s, 90 km/h, a 20 s stop every 4 minutes and a 12 s closure
//! every 2 minutes (light enough to run 10⁹ frames of both engines in
//! under an hour on one core).

#[cfg(feature = "micromath")]
fn main() {
    use lanesprite_traffic::math::{Libm, Micromath};
    use lanesprite_traffic::view::place;
    use lanesprite_traffic::{sample, Traffic};
    use std::collections::HashMap;
    use std::time::Instant;

    use lanesprite_traffic::{Event, EventKind, LaneSpec, Road};
    let args: Vec<String> = std::env::args().collect();
    let scene = args.get(1).map_or("sample", |s| s.as_str());
    let max: u64 = args
        .get(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let lane_events = [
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
            every: 1500,
            kind: EventKind::Close {
                lane: 0,
                at_m: 250.0,
                duration: 400,
            },
        },
    ];
    let lane_flow = [lanesprite_traffic::LaneFlow {
        rate_per_s: 0.25,
        speed_kmh: 90.0,
    }];
    let (road, cfg) = match scene {
        "lane" => {
            let spec = [LaneSpec {
                points: &sample::LINES[0],
                direction: 0,
            }];
            let h = *sample::road().expect("valid").homography();
            let mut cfg = sample::config(1);
            cfg.flows = &lane_flow;
            cfg.events = &lane_events;
            (Road::new(&spec, h).expect("valid"), cfg)
        }
        _ => (
            sample::road().expect("the sample road is valid"),
            sample::config(1),
        ),
    };
    println!("# scene {scene}");
    let mut a: Traffic<'_, Libm> = Traffic::new(&road, &cfg).expect("valid");
    let mut b: Traffic<'_, Micromath> = Traffic::new(&road, &cfg).expect("valid");
    println!(
        "frames,libm_vehicles,micromath_vehicles,common,only_one,max_ds_m,median_ds_m,max_dv_kmh,max_box_px,lane_differs,libm_max_u_m,elapsed_s"
    );
    let start = Instant::now();
    let mut next = 1_000u64;
    let mut max_u = 0.0f32;
    let mut f = 0u64;
    while f < max {
        a.step();
        b.step();
        f += 1;
        if f.is_multiple_of(1024) {
            for v in a.vehicles() {
                max_u = max_u.max(v.u.m());
            }
        }
        if f != next {
            continue;
        }
        next = next.saturating_mul(10).min(max.max(next + 1));
        if f > max {
            break;
        }
        let bs: HashMap<u64, _> = b.vehicles().iter().map(|v| (v.id, *v)).collect();
        let mut ds = Vec::new();
        let (mut dv, mut dbox, mut lanes, mut only) = (0f32, 0f32, 0usize, 0usize);
        for va in a.vehicles() {
            let Some(vb) = bs.get(&va.id) else {
                only += 1;
                continue;
            };
            if va.lane != vb.lane {
                lanes += 1;
                continue;
            }
            let (pa, pb) = (place(&a, va), place(&b, vb));
            ds.push((pa.s_m - pb.s_m).abs());
            dv = dv.max((va.v.kmh(25.0) - vb.v.kmh(25.0)).abs());
            if let (Some(x), Some(y)) = (pa.image_box(&road), pb.image_box(&road)) {
                for k in 0..4 {
                    dbox = dbox.max((x[k] - y[k]).abs());
                }
            }
        }
        only += b
            .vehicles()
            .iter()
            .filter(|v| !a.vehicles().iter().any(|w| w.id == v.id))
            .count();
        ds.sort_by(f32::total_cmp);
        let med = ds.get(ds.len() / 2).copied().unwrap_or(0.0);
        let mx = ds.last().copied().unwrap_or(0.0);
        println!(
            "{f},{},{},{},{only},{mx:.6},{med:.6},{dv:.4},{dbox:.3},{lanes},{max_u:.2},{:.1}",
            a.vehicles().len(),
            b.vehicles().len(),
            ds.len() + lanes,
            start.elapsed().as_secs_f64()
        );
    }
    eprintln!(
        "libm stats {:?}\nmicromath stats {:?}",
        a.stats(),
        b.stats()
    );
    eprintln!(
        "state: {} bytes per engine (fixed)",
        core::mem::size_of::<Traffic<'_, Libm>>()
    );
}

#[cfg(not(feature = "micromath"))]
fn main() {
    eprintln!("build with --features micromath to compare the two backends");
}
