//! How far the exact (libm) and approximate (micromath) builds drift apart:
//! both engines run one road side by side from the same seed. Arrivals are
//! drawn from integers, so both number the same vehicles alike; at each
//! checkpoint C = 10³, 10⁴, … the 1000 frames ending at C are compared
//! vehicle by vehicle (same serial, same lane): lane position, speed, and
//! the image box of the footprint (the label).
//!
//! cargo run --release -p lanesprite-traffic --features micromath --example drift -- [sample|lane|light] [MAX_FRAMES]
//!
//! `sample`: the four-lane sample road; `lane`: its first lane alone at
//! 0.25 arrivals/s, 90 km/h, a 20 s stop every 4 minutes and a 12 s closure
//! every 2 minutes; `light`: that lane at 0.1 arrivals/s with the stop only
//! (light enough to run 10⁹ frames of both engines in minutes).

#[cfg(feature = "micromath")]
fn main() {
    use lanesprite_traffic::math::{Libm, Micromath};
    use lanesprite_traffic::view::place;
    use lanesprite_traffic::{sample, Event, EventKind, LaneFlow, LaneSpec, Road, Traffic};
    use std::collections::HashMap;
    use std::time::Instant;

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
            every: 3000,
            kind: EventKind::Close {
                lane: 0,
                at_m: 250.0,
                duration: 300,
            },
        },
    ];
    let rate = if scene == "light" { 0.1 } else { 0.25 };
    let lane_flow = [LaneFlow {
        rate_per_s: rate,
        speed_kmh: 90.0,
    }];
    let events = if scene == "light" {
        &lane_events[..1]
    } else {
        &lane_events[..]
    };
    let sample_road = sample::road().expect("the sample road is valid");
    let (road, cfg) = match scene {
        "lane" | "light" => {
            let spec = [LaneSpec {
                points: &sample::LINES[0],
                direction: 0,
            }];
            let mut cfg = sample::config(1);
            cfg.flows = &lane_flow;
            cfg.events = events;
            (
                Road::new(&spec, *sample_road.homography()).expect("valid"),
                cfg,
            )
        }
        _ => (sample_road.clone(), sample::config(1)),
    };
    let mut a: Traffic<'_, Libm> = Traffic::new(&road, &cfg).expect("valid");
    let mut b: Traffic<'_, Micromath> = Traffic::new(&road, &cfg).expect("valid");
    println!("# scene {scene}");
    println!(
        "frames,vehicle_frames,unmatched,max_ds_m,median_ds_m,max_dv_kmh,max_box_px,identical_frames,libm_max_u_m,elapsed_s"
    );
    const WINDOW: u64 = 1_000;
    let start = Instant::now();
    let mut checkpoint = 1_000u64.min(max);
    let mut max_u = 0.0f32;
    let mut ds: Vec<f32> = Vec::new();
    let (mut dv, mut dbox, mut unmatched, mut same) = (0f32, 0f32, 0usize, 0u64);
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
        if f + WINDOW <= checkpoint {
            continue;
        }
        same += u64::from(a.state_hash() == b.state_hash());
        let bs: HashMap<u64, _> = b.vehicles().iter().map(|v| (v.id, *v)).collect();
        for va in a.vehicles() {
            let Some(vb) = bs.get(&va.id).filter(|vb| vb.lane == va.lane) else {
                unmatched += 1;
                continue;
            };
            let (pa, pb) = (place(&a, va), place(&b, vb));
            ds.push((pa.s_m - pb.s_m).abs());
            dv = dv.max((va.v.kmh(25.0) - vb.v.kmh(25.0)).abs());
            if let (Some(x), Some(y)) = (pa.image_box(&road), pb.image_box(&road)) {
                for k in 0..4 {
                    dbox = dbox.max((x[k] - y[k]).abs());
                }
            }
        }
        unmatched += b
            .vehicles()
            .iter()
            .filter(|v| !a.vehicles().iter().any(|w| w.id == v.id))
            .count();
        if f == checkpoint {
            ds.sort_by(f32::total_cmp);
            let med = ds.get(ds.len() / 2).copied().unwrap_or(0.0);
            let mx = ds.last().copied().unwrap_or(0.0);
            println!(
                "{f},{},{unmatched},{mx:.6},{med:.6},{dv:.4},{dbox:.3},{same},{max_u:.2},{:.1}",
                ds.len(),
                start.elapsed().as_secs_f64()
            );
            ds.clear();
            (dv, dbox, unmatched, same) = (0.0, 0.0, 0, 0);
            checkpoint = checkpoint.saturating_mul(10).min(max);
        }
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
