//! The example scenarios render and their labels show the behaviour: the
//! stopped vehicle's box constant while stopped, the wrong-way vehicle moving
//! against its lane, no two boxes on one lane of the jam overlapping; plus
//! the scenario compiler's event kinds, and the demo end to end.

mod common;
use common::*;
use lanesprite::runtime::labels::{Event, Label};
use lanesprite::scenario;
use lanesprite_core::fixed::FRAME;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::SPEED_ONE;
use std::collections::BTreeMap;

/// Renders example `name` with labels; returns the labels and the compiled scenario.
fn run_example(name: &str) -> (Vec<Label>, scenario::Scenario, Vec<u8>) {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join(format!("{name}.y4m"));
    let csv = dir.path().join(format!("{name}.csv"));
    let o = render(&[
        "--scenario",
        example(name).to_str().expect("utf8"),
        "-o",
        out.to_str().expect("utf8"),
        "--labels",
        csv.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{name}: {}", stderr(&o));
    let text = std::fs::read_to_string(&csv).expect("labels");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(lanesprite::runtime::labels::HEADER));
    let labels: Vec<Label> = lines.map(|l| Label::parse(l).expect("row")).collect();
    let pack_bytes = std::fs::read(toy_pack()).expect("pack");
    let sc = {
        let pack = ScenePack::parse(&pack_bytes).expect("pack");
        let t = std::fs::read_to_string(example(name)).expect("toml");
        scenario::parse(&t, &pack).expect("scenario")
    };
    assert_eq!(y4m_frames(&out) as u64, sc.frames, "{name}");
    (labels, sc, pack_bytes)
}

fn iou(a: &Label, b: &Label) -> f64 {
    let ix = (a.x + a.w).min(b.x + b.w) - a.x.max(b.x);
    let iy = (a.y + a.h).min(b.y + b.h) - a.y.max(b.y);
    let i = ix.max(0.0) * iy.max(0.0);
    let u = a.w * a.h + b.w * b.h - i;
    if u > 0.0 {
        i / u
    } else {
        0.0
    }
}

#[test]
fn normal_traffic_keeps_moving_on_every_lane() {
    let (labels, sc, _) = run_example("normal");
    // The toy's vehicles are long for their lanes (a car length is most of a
    // path), so few fit at once: at least one per lane.
    assert!(sc.len() >= 3, "{} instances", sc.len());
    assert!(labels.iter().all(|l| l.event == Event::Moving));
    let frames: std::collections::BTreeSet<u64> = labels.iter().map(|l| l.frame).collect();
    assert!(
        frames.len() as u64 > sc.frames * 3 / 4,
        "traffic most of the time"
    );
    for l in &labels {
        assert!(
            l.x >= 0.0 && l.y >= 0.0 && l.x + l.w <= 64.001 && l.y + l.h <= 48.001,
            "{l:?}"
        );
        assert!((0.0..=1.0).contains(&l.visibility));
    }
}

#[test]
fn the_stopped_vehicle_keeps_its_box_while_stopped() {
    let (labels, _, _) = run_example("stopped");
    let stopped: Vec<&Label> = labels
        .iter()
        .filter(|l| l.event == Event::Stopped)
        .collect();
    // stopped.toml: at = 60, duration = 120.
    assert_eq!(stopped.len(), 120, "one vehicle stopped for 120 frames");
    assert_eq!(
        stopped[0].frame, 61,
        "frame 60 0-based, 61 in MOT numbering"
    );
    let first = stopped[0];
    for l in &stopped {
        assert_eq!(l.id, first.id);
        assert_eq!(
            (l.x, l.y, l.w, l.h),
            (first.x, first.y, first.w, first.h),
            "{l:?}"
        );
    }
    // It drives on afterwards.
    assert!(labels
        .iter()
        .any(|l| l.id == first.id && l.frame > 181 && l.event == Event::Moving));
    // Others carry on meanwhile.
    assert!(labels
        .iter()
        .any(|l| l.id != first.id && (61..181).contains(&l.frame) && l.event == Event::Moving));
}

#[test]
fn the_wrong_way_vehicle_moves_against_its_lane() {
    let (labels, sc, bytes) = run_example("wrong-way");
    let pack = ScenePack::parse(&bytes).expect("pack");
    let rev: Vec<&Label> = labels
        .iter()
        .filter(|l| l.event == Event::Reversing)
        .collect();
    assert!(rev.len() > 10, "{} reversing rows", rev.len());
    let id = rev[0].id;
    assert!(rev.iter().all(|l| l.id == id), "one wrong-way vehicle");
    // The lane's direction: where its own vehicle's window bottom goes.
    let lane = sc.every_instance()[id - 1].0.lane;
    let (p0, p1) = pack.vehicle(lane as usize).expect("lane").path();
    let b0 = scenario::window_at(&pack, lane, p0 as f64).expect("w")[3];
    let b1 = scenario::window_at(&pack, lane, p1 as f64).expect("w")[3];
    let lane_dir = (b1 - b0).signum();
    assert!(lane_dir != 0.0);
    for w in rev.windows(2) {
        let d = (w[1].y + w[1].h) - (w[0].y + w[0].h);
        assert!(
            d * lane_dir <= 1e-9,
            "bottom moves against the lane: {:?} -> {:?}",
            w[0],
            w[1]
        );
    }
    let (a, b) = (rev[0], rev[rev.len() - 1]);
    assert!(
        ((b.y + b.h) - (a.y + a.h)) * lane_dir < -2.0,
        "{a:?} -> {b:?}"
    );
}

#[test]
fn the_jam_queues_without_overlap_on_a_lane() {
    let (labels, sc, _) = run_example("jam");
    let queued = labels.iter().filter(|l| l.event == Event::Queued).count();
    assert!(queued > 50, "{queued} queued rows");
    // Stop and go: some vehicle is queued, then moving again, then queued.
    let mut by_id: BTreeMap<usize, Vec<&Label>> = BTreeMap::new();
    for l in &labels {
        by_id.entry(l.id).or_default().push(l);
    }
    assert!(
        by_id.values().any(|rows| {
            let q = rows.iter().position(|l| l.event == Event::Queued);
            q.is_some_and(|q| rows[q..].iter().any(|l| l.event == Event::Moving))
        }),
        "queued vehicles drive off again"
    );
    let mut by_frame: BTreeMap<u64, Vec<&Label>> = BTreeMap::new();
    for l in &labels {
        by_frame.entry(l.frame).or_default().push(l);
    }
    let all = sc.every_instance();
    let mut worst = 0f64;
    for rows in by_frame.values() {
        for (i, a) in rows.iter().enumerate() {
            for b in &rows[i + 1..] {
                if all[a.id - 1].0.lane == all[b.id - 1].0.lane {
                    worst = worst.max(iou(a, b));
                }
            }
        }
    }
    assert!(worst < 0.1, "two boxes on one lane overlap: IoU {worst}");
}

#[test]
fn named_events_compile_to_speeds() {
    let bytes = std::fs::read(toy_pack()).expect("pack");
    let pack = ScenePack::parse(&bytes).expect("pack");
    let text = r#"
frames = 200
fps = 25
[[instance]]
model = "toy-1"
lane = "toy-2"
start = 10
t0 = 3.5
speed = 0.5
offset = [1.5, -2]
events = [
  { at = 20, kind = "stop" },
  { at = 30, kind = "resume" },
  { at = 40, kind = "slow", speed = 0.25 },
  { at = 50, kind = "reverse" },
  { at = 60, speed = 2.0 },
]
"#;
    let sc = scenario::parse(text, &pack).expect("parse");
    assert_eq!((sc.frames, sc.fps), (200, Some((25, 1))));
    let i = &sc.instances[0];
    assert_eq!((i.model, i.lane, i.offset), (1, 2, (3 * 32768, -2 * 65536)));
    let t = &i.time;
    assert_eq!(t.source_time(9), None);
    assert_eq!(t.source_time(10), Some(7 * FRAME / 2));
    assert_eq!(t.speed(25), 0);
    assert_eq!(t.speed(35), SPEED_ONE / 2, "resume: back to the base speed");
    assert_eq!(t.speed(45), SPEED_ONE / 4);
    assert_eq!(t.speed(55), -SPEED_ONE / 2, "reverse: minus the base speed");
    assert_eq!(t.speed(65), 2 * SPEED_ONE);
    // Defaults: own lane, t0 = the lane's first path frame, speed 1.
    let sc = scenario::parse("frames = 5\n[[instance]]\nmodel = \"toy-3\"\n", &pack).expect("p");
    let i = &sc.instances[0];
    let p0 = pack.vehicle(3).expect("v").path_times().0;
    assert_eq!(
        (i.lane, i.time.source_time(0), i.time.speed(0)),
        (3, Some(p0), SPEED_ONE)
    );
    // replay: output frame f is input frame f, for every source frame.
    let r = scenario::replay(&pack);
    assert_eq!(r.frames, u64::from(pack.source_frames()));
    assert!(r
        .instances
        .iter()
        .all(|i| i.time.source_time(17) == Some(17 * FRAME)));
}

#[test]
fn generators_are_seeded_and_respect_listed_lanes() {
    let bytes = std::fs::read(toy_pack()).expect("pack");
    let pack = ScenePack::parse(&bytes).expect("pack");
    let t = std::fs::read_to_string(example("normal")).expect("toml");
    let a = scenario::parse(&t, &pack).expect("a");
    let b = scenario::parse(&t, &pack).expect("b");
    let (a, b) = (a.every_instance(), b.every_instance());
    assert_eq!(a, b, "same seed, same traffic");
    let c = scenario::parse(&t.replace("seed = 1", "seed = 99"), &pack).expect("c");
    assert_ne!(a, c.every_instance(), "another seed, other traffic");
    let one = "frames = 100\nlanes = [\"toy-1\"]\n[generate]\nkind = \"normal\"\n";
    let d = scenario::parse(one, &pack).expect("d").every_instance();
    assert!(!d.is_empty() && d.iter().all(|(i, _)| i.lane == 1));
    for (i, _) in &d {
        assert!(scenario::fits_lane(&pack, i.model, i.lane));
    }
}

#[test]
fn demo_writes_four_scenarios_with_labels_and_contact_sheets() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("demo");
    let o = bin()
        .args(["demo", "--quiet", "--output"])
        .arg(&out)
        .output()
        .expect("demo");
    let s = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(s.contains("ffplay"), "{s}");
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .expect("ls")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut want = Vec::new();
    for n in ["jam", "normal", "stopped", "wrong-way"] {
        want.push(format!("{n}-contact.png"));
        want.push(format!("{n}-labels.csv"));
        want.push(format!("{n}.y4m"));
    }
    want.sort();
    assert_eq!(names, want);
    for n in &names {
        assert!(
            std::fs::metadata(out.join(n)).expect("meta").len() > 100,
            "{n}"
        );
    }
    let sheet = lanesprite::io::read_png(&out.join("jam-contact.png")).expect("png");
    assert_eq!(sheet.layout, lanesprite::io::Layout::Rgb);
}

/// The engine's warm-up (windows of 1.5 × the longest lane at the slowest
/// flow's speed, in frames, until the occupancy settles) would be hundreds
/// of thousands of steps before the first frame at 1 km/h and 1000 fps; it
/// is capped, counted in steps.
#[test]
fn the_traffic_warm_up_is_bounded_whatever_the_speeds() {
    use lanesprite::scenario::traffic::MAX_WARM_UP;
    let bytes = std::fs::read(fixtures().join("demo/demo.lspk")).expect("demo pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let warm_up = |fps: u32, kmh: f64| {
        let text = format!(
            "frames = 100\nfps = {fps}\n[generate]\nkind = \"normal\"\nrate = 100\nspeed_kmh = {kmh}\n"
        );
        let sc = scenario::parse(&text, &pack).expect("compiles");
        sc.traffic.expect("the demo pack has a road").warm_up
    };
    let usual = warm_up(25, 90.0);
    assert!(usual > 0 && usual < MAX_WARM_UP, "{usual}");
    assert_eq!(warm_up(1000, 1.0), MAX_WARM_UP);
    // Slower still is no longer (the cap, not the speed, decides).
    assert_eq!(warm_up(1000, 0.001), MAX_WARM_UP);
}

/// Normal traffic fed faster than the entries admit it (0.8 arrivals/s
/// per lane on the demo pack) fills the road for thousands of frames after
/// one traversal; the warm-up runs until the road's occupancy has settled,
/// so frame 0 shows the steady road: the vehicles on the road over frames
/// 0-1000 average within 3 % of frames 15 000-16 000 (main before this
/// rule: 39 against 47.5), and every run steps the same warm-up.
#[test]
fn generated_traffic_starts_at_its_steady_occupancy() {
    let bytes = std::fs::read(fixtures().join("demo/demo.lspk")).expect("demo pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let text = "frames = 100000\nseed = 1\n[generate]\nkind = \"normal\"\nrate = 0.8\n";
    let sc = scenario::parse(text, &pack).expect("compiles");
    let t = sc.traffic.as_ref().expect("the demo pack has a road");
    assert!(
        t.warm_up > t.warm_up_window,
        "{} {}",
        t.warm_up,
        t.warm_up_window
    );
    let mut run = t.run();
    let mut mean = |from: u64| {
        let mut sum = 0usize;
        for f in from..from + 1000 {
            run.frame(f);
            sum += run.engine().vehicles().len();
        }
        sum as f64 / 1000.0
    };
    let (start, steady) = (mean(0), mean(15_000));
    assert!(
        (start - steady).abs() < 0.03 * steady,
        "{start} at frame 0, {steady} at 15 000"
    );
    let again = scenario::parse(text, &pack).expect("compiles");
    assert_eq!(again.traffic.expect("road").warm_up, t.warm_up);
}

/// A scenario's start-up cost is known before any work: the vehicles
/// normal traffic brings are estimated from the rate, the lanes and the
/// length, refused over the budget before a single headway is drawn, and
/// within it the work done (the counting walk and the on-screen peak's
/// walk: one headway per vehicle each) stays within twice the estimate.
#[test]
fn generated_traffic_costs_what_its_budget_says() {
    use lanesprite::scenario::{cost, parse_within, Budget};
    let bytes = std::fs::read(toy_pack()).expect("pack");
    let pack = ScenePack::parse(&bytes).expect("pack");
    let text = "frames = 4000000000\nseed = 2\n[generate]\nkind = \"normal\"\nrate = 0.00003\n";
    // The estimate, from the refusal under a budget of one vehicle.
    let tiny = Budget::default().divided_by(u32::MAX);
    let e = parse_within(text, &pack, tiny).expect_err("over a one-vehicle budget");
    let msg = e.to_string();
    let expected: f64 = msg
        .split("bring about ")
        .nth(1)
        .and_then(|t| t.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no estimate in {msg}"));
    assert!((5_000.0..50_000.0).contains(&expected), "{msg}");
    let budget = |most: f64| Budget {
        generated_vehicles: most,
        ..Budget::default()
    };
    let before = cost::so_far();
    let e = parse_within(text, &pack, budget(0.95 * expected)).expect_err("over budget");
    assert!(e.to_string().contains("MAX_GENERATED_VEHICLES"), "{e}");
    assert_eq!(
        cost::so_far().since(before).headways,
        0,
        "refused before any walk"
    );
    let before = cost::so_far();
    let sc = parse_within(text, &pack, budget(1.05 * expected)).expect("within budget");
    let work = cost::so_far().since(before);
    assert!(!sc.is_empty());
    assert!(
        work.headways as f64 <= 2.0 * 1.1 * expected,
        "{work:?} for about {expected} vehicles"
    );
}
