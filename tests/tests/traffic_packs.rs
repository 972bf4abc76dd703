//! The shipped scenarios (normal, jam, stopped, wrong-way) run by the
//! traffic engine on the demo pack and on packs analysed from both footage
//! clips (read in place from ../shared/footage/; skipped, and said so, when
//! the footage or ffmpeg is missing), checked frame by frame from what is
//! drawn and labelled:
//! - consecutive drawn vehicles of one lane and direction keep at least the
//!   engine's hard floor `min_gap_m` (1 m) bumper to bumper, road metres;
//! - in free flow (normal) no two boxes overlap with IoU > 0.5;
//! - where two drawn windows overlap, the one whose footprint is nearer the
//!   camera (lower in the image, through the ground plane) is drawn later,
//!   in front;
//! - every drawn window lies within the sizes its model was observed at,
//!   widened by the scale extension (drawn only where plausible);
//! - a queue forms behind the stopped vehicle; the jam queues;
//! - the wrong-way driver takes a lane of the other direction when the pack
//!   has one, else its own lane reversed with a model of that lane.

use lanesprite::analysis::road::{find_road, RoadHints};
use lanesprite::analysis::{analyze, AnalyzeOptions};
use lanesprite::runtime::labels::{Described, Event, Label, Labeller};
use lanesprite::scenario;
use lanesprite::scenario::traffic::{EXTENT_EXTENSION, LEAD_IN_M, SCALE_EXTENSION};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::fixed::FRAME;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_testkit::pack_of;
use lanesprite_testkit::synth::truth::{truth_model, TruthOptions};
use lanesprite_testkit::synth::{SynthParams, SynthScene};
use lanesprite_traffic::view::place;
use std::collections::{HashMap, HashSet};
use std::path::PathBuf;

/// The engine's hard gap floor (`Idm::default().min_gap_m`), metres.
const MIN_GAP_M: f64 = 1.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scenario_text(name: &str) -> String {
    std::fs::read_to_string(root().join(format!("fixtures/scenarios/{name}.toml"))).unwrap()
}

/// A pack analysed from footage clip `video` with its fixture annotations,
/// or `None` (said) when the clip or ffmpeg is missing.
fn footage_pack(video: &str, ann: &str, fps: Option<(u32, u32)>) -> Option<Vec<u8>> {
    let path = lanesprite_testkit::shared_footage(video)?;
    let opts = AnalyzeOptions {
        fps,
        ..AnalyzeOptions::default()
    };
    let ann = root().join("fixtures/annotations").join(ann);
    let a = analyze(&path, &ann, &opts, &mut ()).unwrap();
    assert!(a.model.road.is_some(), "{video}: the analysis finds a road");
    Some(pack_bytes(&a.model, Precision::I16).unwrap())
}

/// What one scenario run showed.
#[derive(Debug, Default)]
struct Seen {
    rows: usize,
    smallest_gap_m: f64,
    worst_iou: f64,
    overlapping_pairs: usize,
    stopped_lane: Option<u8>,
    queued_behind_stop: HashSet<usize>,
    queued_rows: usize,
    /// (lane, label) rows of the wrong-way driver.
    reversing: Vec<(u8, Label)>,
    /// Every label row.
    labels: Vec<Label>,
}

fn iou(a: &Label, b: &Label) -> f64 {
    let ix = (a.x + a.w).min(b.x + b.w) - a.x.max(b.x);
    let iy = (a.y + a.h).min(b.y + b.h) - a.y.max(b.y);
    if ix <= 0.0 || iy <= 0.0 {
        return 0.0;
    }
    let i = ix * iy;
    i / (a.w * a.h + b.w * b.h - i)
}

/// Observed window sizes of each pack vehicle: (min w, max w, min h, max h).
fn observed_sizes(pack: &ScenePack<'_>) -> Vec<(f64, f64, f64, f64)> {
    (0..pack.vehicle_count())
        .map(|v| {
            let m = pack.vehicle(v).unwrap();
            let (o0, o1) = m.observed();
            let mut s = (f64::MAX, 0.0f64, f64::MAX, 0.0f64);
            for t in o0..=o1 {
                if let Some(w) = m.trajectory().window(t * FRAME) {
                    let ww = (w.x1 - w.x0) as f64 / 65536.0;
                    let wh = (w.y1 - w.y0) as f64 / 65536.0;
                    s = (s.0.min(ww), s.1.max(ww), s.2.min(wh), s.3.max(wh));
                }
            }
            s
        })
        .collect()
}

/// Runs scenario `name` on `pack` (for `frames` frames if given), checking
/// every frame; what it saw.
fn run(pack: &ScenePack<'_>, name: &str, frames: Option<u64>) -> Seen {
    let mut text = scenario_text(name);
    if let Some(n) = frames {
        let line = text
            .lines()
            .find(|l| l.starts_with("frames"))
            .unwrap()
            .to_string();
        text = text.replace(&line, &format!("frames = {n}"));
    }
    run_text(pack, name, &text)
}

/// Runs scenario `text` (called `name`) on `pack`, checking every frame.
fn run_text(pack: &ScenePack<'_>, name: &str, text: &str) -> Seen {
    let sc = scenario::parse(text, pack).unwrap();
    let t = sc.traffic.as_ref().expect("a road pack runs the engine");
    let sizes = observed_sizes(pack);
    let mut run = t.run();
    let mut lab = Labeller::new(pack, 20);
    let mut plan = FramePlan::<256>::new();
    let mut seen = Seen {
        smallest_gap_m: f64::INFINITY,
        ..Seen::default()
    };
    for f in 0..sc.frames {
        let (inst, road) = run.frame(f);
        let (inst, road) = (inst.to_vec(), road.to_vec());
        plan.update(pack, &inst, f).expect("plan");
        let mut rows = Vec::new();
        let what = Described {
            instances: &inst,
            ids: &[],
            queued: &[],
            engine_ids_from: 0,
            road: Some(&road),
        };
        lab.frame(pack, &plan, what, f + 1, &mut rows);
        seen.rows += rows.len();
        seen.labels.extend(rows.iter().cloned());
        let engine = run.engine();
        let h = *engine.road().homography();
        // Image row of each engine vehicle's footprint point nearest the
        // camera, by serial.
        let ground_y: HashMap<u64, f32> = engine
            .vehicles()
            .iter()
            .filter_map(|v| {
                let p = place(engine, v);
                let (a, b) = (h.to_image(p.front)?, h.to_image(p.rear)?);
                Some((v.id, a[1].max(b[1])))
            })
            .collect();
        // Drawn only at plausible sizes.
        for ip in plan.instances() {
            let w = ip.window();
            let (ww, wh) = (
                (w.x1 - w.x0) as f64 / 65536.0,
                (w.y1 - w.y0) as f64 / 65536.0,
            );
            let (w0, w1, h0, h1) = sizes[ip.model() as usize];
            let e = SCALE_EXTENSION * 1.001;
            assert!(
                ww >= w0 / e && ww <= w1 * e && wh >= h0 / e && wh <= h1 * e,
                "{name} frame {f}: window {ww:.1}x{wh:.1} outside {w0:.1}..{w1:.1} x {h0:.1}..{h1:.1}"
            );
        }
        // Nearer in front where windows overlap.
        let order: Vec<_> = plan.in_draw_order().collect();
        for (i, back) in order.iter().enumerate() {
            for front in &order[i + 1..] {
                let (a, b) = (back.window(), front.window());
                let overlap = a.x0.max(b.x0) < a.x1.min(b.x1) && a.y0.max(b.y0) < a.y1.min(b.y1);
                if !overlap {
                    continue;
                }
                seen.overlapping_pairs += 1;
                let ya = ground_y[&road[back.index()].id];
                let yb = ground_y[&road[front.index()].id];
                assert!(
                    yb >= ya,
                    "{name} frame {f}: vehicle {} (footprint at row {yb:.1}) drawn over {} (row {ya:.1})",
                    road[front.index()].id,
                    road[back.index()].id
                );
            }
        }
        // Drawn only within the lane's observed extent, widened by the
        // stated extension (engine metres count from 250 m before the
        // pack's lane).
        for r in &road {
            let ln = pack.road().unwrap().lane(r.lane as usize).unwrap();
            let (o0, o1) = ln.observed();
            let len: f32 = (1..ln.point_count())
                .map(|k| {
                    let (a, b) = (ln.point(k - 1), ln.point(k));
                    ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
                })
                .sum();
            let ext = EXTENT_EXTENSION * len as f64;
            let (d0, d1) = (
                o0 as f64 + LEAD_IN_M as f64 - ext,
                o1 as f64 + LEAD_IN_M as f64 + ext,
            );
            assert!(
                r.distance_m >= d0 - 1e-3 && r.distance_m <= d1 + 1e-3,
                "{name} frame {f}: vehicle {} drawn at {:.1} m, outside {d0:.1}..{d1:.1}",
                r.id,
                r.distance_m
            );
        }
        // Gaps, per lane and direction, between drawn vehicles.
        let mut by_lane: HashMap<u8, Vec<&lanesprite::scenario::traffic::RoadLabel>> =
            HashMap::new();
        for r in road
            .iter()
            .filter(|r| r.status != lanesprite_traffic::Status::WrongWay)
        {
            by_lane.entry(r.lane).or_default().push(r);
        }
        for lane in by_lane.values_mut() {
            lane.sort_by(|a, b| b.distance_m.total_cmp(&a.distance_m));
            for p in lane.windows(2) {
                let gap = p[0].distance_m - p[0].length_m - p[1].distance_m;
                assert!(
                    gap >= MIN_GAP_M - 1e-6,
                    "{name} frame {f} lane {}: {gap:.3} m between {} and {}",
                    p[0].lane,
                    p[0].id,
                    p[1].id
                );
                seen.smallest_gap_m = seen.smallest_gap_m.min(gap);
            }
        }
        for (i, a) in rows.iter().enumerate() {
            for b in &rows[i + 1..] {
                seen.worst_iou = seen.worst_iou.max(iou(a, b));
            }
        }
        // Queues behind the stopped vehicle.
        for r in &rows {
            let (lane, d, _) = r.road.flatten().expect("engine labels carry the road");
            match r.event {
                Event::Stopped => seen.stopped_lane = Some(lane),
                Event::Queued => seen.queued_rows += 1,
                Event::Reversing => seen.reversing.push((lane, r.clone())),
                Event::Moving => {}
            }
            if r.event == Event::Queued {
                let stop = rows.iter().find(|s| {
                    s.event == Event::Stopped && s.road.flatten().is_some_and(|x| x.0 == lane)
                });
                if stop.is_some_and(|s| s.road.flatten().unwrap().1 > d) {
                    seen.queued_behind_stop.insert(r.id);
                }
            }
        }
    }
    seen
}

/// The `at = N` of scenario `name`'s generator.
fn generator_at(name: &str) -> u64 {
    let text = scenario_text(name);
    let line = text.lines().find(|l| l.starts_with("at ")).unwrap();
    line.split('=')
        .nth(1)
        .unwrap()
        .split('#')
        .next()
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

/// Runs all four shipped scenarios, at their shipped lengths, on `pack` and
/// asserts that each shows its event in the labels: the jam's queue, the
/// stop and the queue behind it, and the wrong-way driver coming into view
/// within 1.5 s of its `at` (its entry is timed from the pack's road).
fn check_pack(what: &str, bytes: &[u8]) {
    let pack = ScenePack::parse(bytes).unwrap();
    let road = pack.road().expect("a pack with a road");
    let fps = pack.fps();
    let fps = fps.0 as f64 / fps.1 as f64;
    for name in ["normal", "jam", "stopped", "wrong-way"] {
        let s = run(&pack, name, None);
        eprintln!(
            "{what} {name}: {} rows, smallest gap {:.2} m, largest IoU {:.3}, {} overlapping pairs, {} queued rows, {} queued behind the stop",
            s.rows,
            s.smallest_gap_m,
            s.worst_iou,
            s.overlapping_pairs,
            s.queued_rows,
            s.queued_behind_stop.len()
        );
        assert!(s.rows > 0, "{what} {name}: something is drawn");
        match name {
            "normal" => assert!(s.worst_iou <= 0.5, "{what}: IoU {}", s.worst_iou),
            "jam" => assert!(s.queued_rows > 0, "{what}: the jam queues"),
            "stopped" => {
                assert!(s.stopped_lane.is_some(), "{what}: a vehicle stops");
                assert!(
                    !s.queued_behind_stop.is_empty(),
                    "{what}: a queue forms behind it"
                );
            }
            _ => {
                assert!(s.reversing.len() > 10, "{what}: the driver is seen");
                let (lane, first) = &s.reversing[0];
                let at = generator_at("wrong-way");
                eprintln!(
                    "{what} wrong-way: sent for frame {at}, first labelled at {}",
                    first.frame
                );
                assert!(
                    first.frame >= at && first.frame <= at + (1.5 * fps) as u64,
                    "{what}: the driver shows at {} for at = {at}",
                    first.frame
                );
                let dir = road.lane(*lane as usize).unwrap().direction();
                let two_way =
                    (0..road.lane_count()).any(|l| road.lane(l).unwrap().direction() != dir);
                // The lane its model was seen on.
                let model = pack.find(&first.model).unwrap() as u16;
                let own = (0..road.lane_count())
                    .find(|&l| {
                        let ln = road.lane(l).unwrap();
                        (0..ln.member_count()).any(|m| ln.member(m) == model)
                    })
                    .unwrap();
                let own_dir = road.lane(own).unwrap().direction();
                eprintln!(
                    "{what} wrong-way: {} rows on lane {lane}; {}",
                    s.reversing.len(),
                    if two_way {
                        "two directions: a model seen on the other direction"
                    } else {
                        "one direction: one of the lane's own models, reversed"
                    }
                );
                if two_way {
                    assert_ne!(own_dir, dir, "{what}: a model of the other direction");
                } else {
                    assert_eq!(own_dir, dir, "{what}: one of the lane's own models");
                }
                let ds: Vec<f64> = s
                    .reversing
                    .iter()
                    .map(|(_, r)| r.road.flatten().unwrap().1)
                    .collect();
                assert!(
                    ds.windows(2).all(|w| w[1] <= w[0]),
                    "{what}: drives from the exit towards the entry"
                );
            }
        }
    }
}

#[test]
fn the_demo_pack_keeps_gaps_order_and_queues() {
    let bytes = std::fs::read(root().join("fixtures/demo/demo.lspk")).unwrap();
    check_pack("demo", &bytes);
}

#[test]
fn the_cdnet_highway_pack_keeps_gaps_order_and_queues() {
    if let Some(b) = footage_pack("cdnet-highway.avi", "cdnet-highway.toml", Some((30, 1))) {
        check_pack("cdnet-highway", &b);
    }
}

#[test]
fn the_uk_motorway_pack_keeps_gaps_order_and_queues() {
    if let Some(b) = footage_pack("uk-motorway-cctv.avi", "uk-motorway-cctv.toml", None) {
        check_pack("uk-motorway", &b);
    }
}

/// The synthetic scene's model with the road the analysis finds (camera
/// declared), changed by `edit`, as a pack.
fn synth_pack_with(edit: impl Fn(&mut lanesprite::scene::road::RoadModel)) -> Vec<u8> {
    let scene = SynthScene::generate(&SynthParams::default());
    let mut model = truth_model(&scene, &TruthOptions::default());
    let (f, pp, _) = scene.camera();
    let hints = RoadHints {
        lane_width_m: Some(SynthScene::lane_geometry(0).0),
        focal_px: Some(f),
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    let mut road = find_road(&model.vehicles, model.width, model.height, hints)
        .unwrap()
        .0;
    edit(&mut road);
    model.road = Some(road);
    pack_of(&model, Precision::I16)
}

/// Free flow on `pack` at `rate` arrivals/s per lane for 600 frames: the
/// checks above, and how many lanes the engine had vehicles on.
fn flow(pack: &ScenePack<'_>, what: &str, rate: f64) -> (Seen, usize) {
    let text = format!(
        "frames = 600\nseed = 6\n[generate]\nkind = \"normal\"\nrate = {rate}\nspeed_kmh = 90\n"
    );
    let s = run_text(pack, what, &text);
    let sc = scenario::parse(&text, pack).unwrap();
    let t = sc.traffic.as_ref().unwrap();
    let mut r = t.run();
    let mut lanes = HashSet::new();
    for f in 0..600 {
        r.frame(f);
        let e = r.engine();
        assert!(e.vehicles().len() <= 128, "bounded");
        lanes.extend(e.vehicles().iter().map(|v| v.lane));
    }
    eprintln!(
        "{what} at {rate}/s: {} rows, smallest gap {:.2} m, largest IoU {:.3}, engine lanes used {}",
        s.rows,
        s.smallest_gap_m,
        s.worst_iou,
        lanes.len()
    );
    (s, lanes.len())
}

#[test]
fn one_lane_pack_at_rate_zero_and_at_saturation() {
    let bytes = synth_pack_with(|r| r.lanes.truncate(1));
    let pack = ScenePack::parse(&bytes).unwrap();
    assert_eq!(pack.road().unwrap().lane_count(), 1);
    let (s, lanes) = flow(&pack, "one lane", 0.0);
    assert_eq!((s.rows, lanes), (0, 0), "rate 0: an empty road");
    // Saturation: an arrival every frame; entries limited by the gaps.
    let (s, lanes) = flow(&pack, "one lane", 1000.0);
    assert!(s.rows > 100 && lanes == 1, "{} rows", s.rows);
    assert!(s.smallest_gap_m >= MIN_GAP_M);
}

#[test]
fn eight_lane_pack_runs_every_lane_within_bounds() {
    // The four synthetic lanes and four more beside them, a road width
    // further across (partly off the picture: drawn only where plausible).
    let bytes = synth_pack_with(|r| {
        let n = r.lanes.len();
        assert_eq!(n, 4, "the synthetic road has four lanes");
        let w = r.lane_width_m * n as f64;
        for i in 0..n {
            let mut l = r.lanes[i].clone();
            let (a, b) = (l.points[0], l.points[l.points.len() - 1]);
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let across = [-(b[1] - a[1]) / len, (b[0] - a[0]) / len];
            for p in l.points.iter_mut() {
                *p = [p[0] + across[0] * w, p[1] + across[1] * w];
            }
            l.members.clear();
            r.lanes.push(l);
        }
    });
    let pack = ScenePack::parse(&bytes).unwrap();
    assert_eq!(pack.road().unwrap().lane_count(), 8);
    let (s, lanes) = flow(&pack, "eight lanes", 0.5);
    assert!(s.rows > 100 && lanes == 8, "{} rows, {lanes} lanes", s.rows);
    assert!(s.worst_iou <= 0.5, "IoU {}", s.worst_iou);
    let (s, lanes) = flow(&pack, "eight lanes", 1000.0);
    assert!(s.rows > 100 && lanes == 8, "{} rows, {lanes} lanes", s.rows);
}

#[test]
fn a_lane_change_moves_a_vehicle_across_without_a_jump() {
    let bytes = std::fs::read(root().join("fixtures/demo/demo.lspk")).unwrap();
    let pack = ScenePack::parse(&bytes).unwrap();
    let road = pack.road().unwrap();
    // Two lanes of one direction.
    let n = road.lane_count();
    let (a, b) = (0..n)
        .flat_map(|a| (0..n).map(move |b| (a, b)))
        .find(|&(a, b)| {
            a != b && road.lane(a).unwrap().direction() == road.lane(b).unwrap().direction()
        })
        .expect("two lanes of one direction");
    // Given at the middle of the observed extent (the default `at_m`).
    let text = format!(
        "frames = 600\nseed = 8\n[generate]\nkind = \"normal\"\nrate = 0.5\n\
         events = [ {{ kind = \"lane-change\", at = 30, every = 90, lane = {a}, to = {b} }} ]\n"
    );
    let s = run_text(&pack, "lane-change", &text);
    let mut tracks: HashMap<usize, Vec<&Label>> = HashMap::new();
    for l in &s.labels {
        tracks.entry(l.id).or_default().push(l);
    }
    let lane = |l: &Label| l.road.flatten().unwrap().0 as usize;
    let mut changed = 0;
    let mut worst = 0.0f64;
    for t in tracks.values() {
        let from = t.iter().position(|l| lane(l) == a);
        let to = t.iter().rposition(|l| lane(l) == b);
        let (Some(i), Some(j)) = (from, to) else {
            continue;
        };
        if j <= i {
            continue;
        }
        changed += 1;
        // A jump to the other lane would move the box a lane width (about
        // two car widths) sideways in one frame; blended, it drifts.
        for w in t[i..=j].windows(2).filter(|w| w[1].frame == w[0].frame + 1) {
            let (c0, c1) = (w[0].x + w[0].w / 2.0, w[1].x + w[1].w / 2.0);
            let step = (c1 - c0).abs() / w[0].w.max(w[1].w);
            worst = worst.max(step);
        }
    }
    eprintln!("lane {a} -> {b}: {changed} vehicles seen changing, largest sideways step {worst:.3} box widths a frame");
    assert!(changed >= 1, "a vehicle changes lane in view");
    assert!(worst < 0.5, "sideways step {worst} box widths");
}

#[test]
fn gaps_are_given_in_metres_and_seconds() {
    // `jam_gap_m`: the standing queue's bumper-to-bumper gap. Behind a
    // stopped vehicle the queue packs to it, from the road labels.
    let bytes = synth_pack_with(|_| {});
    let pack = ScenePack::parse(&bytes).unwrap();
    let stopped = |extra: &str| {
        let text = format!(
            "frames = 600\nseed = 5\n[generate]\nkind = \"stopped\"\nrate = 0.5\nat = 30\nduration = 600\nposition = 0.8\n{extra}"
        );
        let s = run_text(&pack, "stopped", &text);
        assert!(
            s.queued_behind_stop.len() >= 2,
            "{extra}: a queue behind the stop"
        );
        s.smallest_gap_m
    };
    let (default, wide) = (stopped(""), stopped("jam_gap_m = 6.0\n"));
    eprintln!("smallest gap behind the stop: {default:.2} m by default (2 m jam gap), {wide:.2} m with jam_gap_m = 6");
    assert!(
        default < 4.0,
        "the default queue packs to about 2 m: {default}"
    );
    // IDM closes in on s0 from above with a small undershoot while it
    // brakes: at least 3/4 of it, and well apart from the default's.
    assert!(
        wide > 0.75 * 6.0 && wide > 2.0 * default,
        "a 6 m jam gap: {wide}"
    );
    // `headway_s`: at saturation one lane admits a vehicle only at its
    // equilibrium gap s0 + v T, so doubling T (1.5 -> 3 s) nearly doubles
    // the smallest gap of the flow ((2 + 25 m/s 3 s) / (2 + 25 m/s 1.5 s)
    // = 1.95 at 90 km/h).
    let one = synth_pack_with(|r| r.lanes.truncate(1));
    let pack = ScenePack::parse(&one).unwrap();
    let sat = |extra: &str| {
        let text = format!(
            "frames = 600\nseed = 6\n[generate]\nkind = \"normal\"\nrate = 1000\nspeed_kmh = 90\n{extra}"
        );
        run_text(&pack, "saturation", &text).smallest_gap_m
    };
    let (t15, t3) = (sat(""), sat("headway_s = 3.0\n"));
    eprintln!("smallest gap at saturation: {t15:.2} m at T = 1.5 s, {t3:.2} m at T = 3 s");
    assert!(t3 > 1.7 * t15, "{t3} vs {t15}");
    // Out of range: refused, naming the field and its line.
    for (bad, field) in [
        ("jam_gap_m = 0.5", "jam_gap_m"),
        ("jam_gap_m = nan", "jam_gap_m"),
        ("headway_s = -1", "headway_s"),
        ("headway_s = 11", "headway_s"),
    ] {
        let text = format!("frames = 10\n[generate]\nkind = \"normal\"\n{bad}\n");
        let msg = match scenario::parse(&text, &pack) {
            Ok(_) => panic!("{bad} accepted"),
            Err(e) => e.to_string(),
        };
        assert!(
            msg.contains(field) && msg.contains("line 4"),
            "{bad}: {msg}"
        );
    }
}
