//! Where the sample road's arrivals go: with each of its incidents alone
//! and all together, how many arrived, entered and were dropped at a full
//! entry queue, and the longest entry queue seen per lane.
//!
//! cargo run --release -p lanesprite-traffic --example entry_queue -- [FRAMES]

use lanesprite_traffic::{sample, Traffic};

fn main() {
    let frames: u64 = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(600_000);
    let road = sample::road().expect("the sample road is valid");
    let all = sample::EVENTS;
    let names = ["stop", "close", "lane-change", "wrong-way"];
    println!("incident,arrivals,entered,dropped,dropped_pct,longest_queue_per_lane");
    for k in 0..=all.len() + 1 {
        let events: Vec<_> = match k {
            0 => Vec::new(),
            k if k <= all.len() => vec![all[k - 1]],
            _ => all.to_vec(),
        };
        let mut cfg = sample::config(1);
        cfg.events = &events;
        let mut t: Traffic<'_> = Traffic::new(&road, &cfg).expect("valid");
        let mut longest = [0usize; 4];
        for _ in 0..frames {
            t.step();
            for (l, m) in longest.iter_mut().enumerate() {
                *m = (*m).max(t.pending(l));
            }
        }
        let s = t.stats();
        println!(
            "{},{},{},{},{:.2},{:?}",
            match k {
                0 => "none",
                k if k <= all.len() => names[k - 1],
                _ => "all",
            },
            s.arrivals,
            s.entered,
            s.dropped,
            100.0 * s.dropped as f64 / s.arrivals.max(1) as f64,
            longest
        );
    }
}
