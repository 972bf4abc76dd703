//! A long run: 10^6 frames of a looped scenario through the real render
//! loop into a sink that counts and hashes. Frame counters and time maps do
//! not wrap or drift — output frame 10^6 (the loop has 100 frames) equals
//! output frame 0 byte for byte — and memory stays flat.

use lanesprite::io::{Frame, FrameSink, VideoError};
use lanesprite::runtime::{run_job, Job, Pace, DEFAULT_STILL_MIB};
use lanesprite::scenario;
use lanesprite_core::checksum::Fnv64;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use std::sync::{Arc, Mutex};

#[derive(Default)]
struct Seen {
    frames: u64,
    first: Option<u64>,
    last: Option<u64>,
    rss_early: Option<u64>,
    drawn_any: bool,
}

struct Counting(Arc<Mutex<Seen>>, Vec<u8>);

fn fnv(planes: &[Vec<u8>]) -> u64 {
    let mut h = Fnv64::new();
    for p in planes {
        h.update(p);
    }
    h.finish()
}

/// Resident set size in bytes, from /proc/self/statm.
fn rss() -> u64 {
    let s = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    s.split_whitespace()
        .nth(1)
        .and_then(|v| v.parse::<u64>().ok())
        .unwrap_or(0)
        * 4096
}

impl FrameSink for Counting {
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
        let mut s = self.0.lock().unwrap();
        let h = fnv(&frame.planes);
        if s.frames == 0 {
            s.first = Some(h);
            self.1 = frame.planes.concat();
        } else if !s.drawn_any && frame.planes.concat() != self.1 {
            s.drawn_any = true;
        }
        if s.frames == 10_000 {
            s.rss_early = Some(rss());
        }
        s.last = Some(h);
        s.frames += 1;
        Ok(())
    }
    fn finish(self: Box<Self>) -> Result<(), VideoError> {
        Ok(())
    }
}

#[test]
fn a_million_frames_do_not_drift_or_grow() {
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fixtures/toy/toy-yuv420.lspk"
    ))
    .unwrap();
    let pack = ScenePack::parse(&bytes).unwrap();
    let mut sc = scenario::replay(&pack);
    sc.frames = 100;
    let seen = Arc::new(Mutex::new(Seen::default()));
    let job = Job {
        scenario: &sc,
        opts: RenderOptions::default(),
        band: 0,
        threads: 1,
        start: 0,
        count: Some(1_000_001),
        looping: true,
        fps: (30, 1),
        pace: Pace::Free,
        trigger: None,
        base: None,
        report_timing: false,
        still_bytes: DEFAULT_STILL_MIB << 20,
    };
    let t = std::time::Instant::now();
    let rss0 = rss();
    let summary = run_job(
        &pack,
        job,
        Box::new(Counting(seen.clone(), Vec::new())),
        None,
        |_, _| {},
    )
    .unwrap();
    let s = seen.lock().unwrap();
    let rss1 = rss();
    println!(
        "10^6 frames in {:.1} s; RSS {} KiB before, {} KiB after 10^4 frames, {} KiB at the end",
        t.elapsed().as_secs_f64(),
        rss0 / 1024,
        s.rss_early.unwrap_or(0) / 1024,
        rss1 / 1024
    );
    assert_eq!(summary.frames, 1_000_001);
    assert_eq!(s.frames, 1_000_001);
    assert!(s.drawn_any, "the loop draws vehicles");
    assert_eq!(
        s.last, s.first,
        "frame 10^6 of the 100-frame loop equals frame 0 byte for byte"
    );
    let early = s.rss_early.unwrap_or(0);
    assert!(
        rss1 <= early + 1024 * 1024,
        "memory grew from {early} to {rss1} bytes"
    );
}
