//! Engine traffic checked from its labels, on the synthetic scene (road
//! found by the analysis with the camera declared; truth known) in normal,
//! jam and stopped, and with a wrong-way driver.

use lanesprite::analysis::road::{find_road, RoadHints};
use lanesprite::runtime::labels::{Described, Event, Label, Labeller};
use lanesprite::scenario;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_testkit::pack_of;
use lanesprite_testkit::synth::truth::{truth_model, TruthOptions};
use lanesprite_testkit::synth::{SynthParams, SynthScene};
use std::collections::HashMap;

fn synth_pack() -> Vec<u8> {
    let scene = SynthScene::generate(&SynthParams::default());
    let mut model = truth_model(&scene, &TruthOptions::default());
    let (f, pp, _) = scene.camera();
    let hints = RoadHints {
        lane_width_m: Some(SynthScene::lane_geometry(0).0),
        focal_px: Some(f),
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    model.road = find_road(&model.vehicles, model.width, model.height, hints).map(|r| r.0);
    assert!(model.road.is_some());
    pack_of(&model, Precision::I16)
}

/// Labels of every frame of `toml` on `pack`.
fn labels(pack: &ScenePack<'_>, toml: &str) -> Vec<Label> {
    let sc = scenario::parse(toml, pack).unwrap();
    let t = sc.traffic.as_ref().expect("a road pack runs the engine");
    let mut run = t.run();
    let mut lab = Labeller::new(pack, 20);
    let mut out = Vec::new();
    let mut plan = FramePlan::<256>::new();
    for f in 0..sc.frames {
        let (inst, road) = run.frame(f);
        let inst = inst.to_vec();
        let road = road.to_vec();
        plan.update(pack, &inst, f).expect("plan");
        let what = Described {
            instances: &inst,
            ids: &[],
            queued: &[],
            engine_ids_from: 0,
            road: Some(&road),
        };
        lab.frame(pack, &plan, what, f + 1, &mut out);
    }
    out
}

fn road_of(l: &Label) -> (u8, f64, f64) {
    l.road
        .flatten()
        .expect("engine labels carry lane, distance, speed")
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

#[test]
fn normal_traffic_keeps_its_gaps_speeds_and_boxes_apart() {
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let rows = labels(
        &pack,
        "frames = 1200\nseed = 3\n[generate]\nkind = \"normal\"\nrate = 0.1\nspeed_kmh = 80\nspeed_spread = 0.0\n",
    );
    assert!(rows.len() > 500, "{} rows", rows.len());
    let mut by_frame: HashMap<u64, Vec<&Label>> = HashMap::new();
    for r in &rows {
        by_frame.entry(r.frame).or_default().push(r);
    }
    let mut worst_iou = 0.0f64;
    for frame in by_frame.values() {
        for (i, a) in frame.iter().enumerate() {
            for b in &frame[i + 1..] {
                let (la, da, _) = road_of(a);
                let (lb, db, _) = road_of(b);
                if la == lb {
                    // Front to front at least one body (4.5 m cars) + 1 m.
                    assert!((da - db).abs() > 1.0, "frame {}: {da} {db}", a.frame);
                }
                worst_iou = worst_iou.max(iou(a, b));
            }
        }
    }
    eprintln!("free flow: largest IoU of two boxes {worst_iou:.3}");
    assert!(worst_iou <= 0.5, "IoU {worst_iou}");
    // What is drawn moves at the labelled speed: per vehicle, distance
    // over frames against the mean of its speed column, within 5 %; no
    // vehicle faster than the scenario's 80 km/h (no spread), and the
    // median within 10 % of it (the IDM drives followers below their
    // desired speed at finite gaps).
    let mut tracks: HashMap<usize, Vec<(u64, f64, f64)>> = HashMap::new();
    for r in &rows {
        let (_, d, v) = road_of(r);
        tracks.entry(r.id).or_default().push((r.frame, d, v));
    }
    let mut measured = 0;
    let mut speeds = Vec::new();
    for t in tracks.values().filter(|t| t.len() > 30) {
        let ((f0, d0, _), (f1, d1, _)) = (t[0], t[t.len() - 1]);
        let kmh = (d1 - d0) / (f1 - f0) as f64 * 30.0 * 3.6;
        let col = t.iter().map(|x| x.2).sum::<f64>() / t.len() as f64;
        assert!(
            (kmh / col - 1.0).abs() < 0.05,
            "{kmh} km/h drawn, {col} labelled"
        );
        assert!(kmh < 80.0 * 1.001, "{kmh} km/h");
        speeds.push(kmh);
        measured += 1;
    }
    speeds.sort_by(f64::total_cmp);
    let median = speeds[speeds.len() / 2];
    assert!(median > 72.0, "median {median} km/h");
    assert!(measured >= 4);
}

#[test]
fn a_queue_forms_behind_a_stopped_vehicle() {
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let rows = labels(
        &pack,
        "frames = 600\nseed = 5\n[generate]\nkind = \"stopped\"\nrate = 0.5\nat = 30\nduration = 600\nposition = 0.8\n",
    );
    let stopped: Vec<_> = rows.iter().filter(|r| r.event == Event::Stopped).collect();
    assert!(!stopped.is_empty(), "a vehicle stops");
    let lane = road_of(stopped[0]).0;
    let queued = rows
        .iter()
        .filter(|r| r.event == Event::Queued && road_of(r).0 == lane)
        .map(|r| r.id)
        .collect::<std::collections::HashSet<_>>();
    assert!(
        queued.len() >= 2,
        "{} vehicles queued behind it",
        queued.len()
    );
}

#[test]
fn a_jam_stops_and_goes() {
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let rows = labels(
        &pack,
        "frames = 600\nseed = 2\n[generate]\nkind = \"jam\"\nrate = 0.6\nqueue_at = 0.8\nfrom = 30\ncycle = 300\nred = 200\n",
    );
    let queued = rows.iter().filter(|r| r.event == Event::Queued).count();
    assert!(queued > 50, "{queued} queued rows");
    for r in &rows {
        assert!(r.w > 0.0 && r.h > 0.0);
    }
}

#[test]
fn a_wrong_way_driver_takes_a_lane_of_the_other_direction() {
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let road = pack.road().unwrap();
    let rows = labels(
        &pack,
        "frames = 900\nseed = 4\n[generate]\nkind = \"wrong-way\"\nrate = 0.3\nat = 10\n",
    );
    let ww: Vec<_> = rows
        .iter()
        .filter(|r| r.event == Event::Reversing)
        .collect();
    assert!(ww.len() > 20, "{} wrong-way rows", ww.len());
    let (lane, d0, _) = road_of(ww[0]);
    let (_, d1, _) = road_of(ww[ww.len() - 1]);
    assert!(d1 < d0, "drives from the lane's exit towards its entry");
    // Its model was seen on a lane of the other direction.
    let dir = road.lane(lane as usize).unwrap().direction();
    let model = pack.find(&ww[0].model).unwrap() as u16;
    let own = (0..road.lane_count())
        .find(|&l| {
            let ln = road.lane(l).unwrap();
            (0..ln.member_count()).any(|m| ln.member(m) == model)
        })
        .unwrap();
    assert_ne!(road.lane(own).unwrap().direction(), dir);
}

#[test]
fn instances_and_the_engine_over_what_is_drawn_are_refused_up_front() {
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let name = pack.vehicle(0).unwrap().name().to_string();
    let many = |n: usize| {
        "frames = 30\n[generate]\nkind = \"normal\"\n".to_string()
            + &format!("[[instance]]\nmodel = \"{name}\"\n").repeat(n)
    };
    // 128 of the scenario's own fit beside the engine's 128.
    assert!(scenario::parse(&many(128), &pack).is_ok());
    let msg = match scenario::parse(&many(129), &pack) {
        Ok(_) => panic!("129 instances beside the engine compiled"),
        Err(e) => e.to_string(),
    };
    assert!(
        msg.contains("129 vehicles are on their paths at once from frame 0, and the traffic engine drives up to 128 more; at most 256 are drawn"),
        "{msg}"
    );
}

#[test]
fn labelled_speeds_match_the_true_camera_within_5_percent() {
    // What is drawn, measured as a speed camera would on the real scene:
    // each drawn vehicle's anchor (its footprint point nearest the camera,
    // put in the image through the analysed homography) taken back to the
    // road through the synthetic scene's true camera, distance over frames,
    // against the mean of its labelled speed.
    let scene = SynthScene::generate(&SynthParams::default());
    let (f, pp, hc) = scene.camera();
    // The true camera: image (x, y) of camera ground point (X, Z) is
    // (cx + f X / Z, cy + f hc / Z); the road axes are turned by the
    // camera's yaw (tan 0.05) from the camera's.
    let n = (0.05f64 * 0.05 + 1.0).sqrt();
    let (sa, ca) = (0.05 / n, 1.0 / n);
    let true_road = |p: [f32; 2]| {
        let z = f * hc / (p[1] as f64 - pp[1]);
        let x = (p[0] as f64 - pp[0]) * z / f;
        [x * ca - z * sa, x * sa + z * ca]
    };
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let toml = "frames = 900\nseed = 3\n[generate]\nkind = \"normal\"\nrate = 0.2\nspeed_kmh = 80\nspeed_spread = 0.0\n";
    let sc = scenario::parse(toml, &pack).unwrap();
    let t = sc.traffic.as_ref().unwrap();
    let fps = pack.fps().0 as f64 / pack.fps().1 as f64;
    let mut run = t.run();
    // Per serial: (frame, true road point, labelled km/h).
    let mut tracks: HashMap<u64, Vec<(u64, [f64; 2], f64)>> = HashMap::new();
    for fr in 0..sc.frames {
        let (_, road) = run.frame(fr);
        let road = road.to_vec();
        let e = run.engine();
        let h = *e.road().homography();
        for r in &road {
            let v = e.vehicles().iter().find(|v| v.id == r.id).unwrap();
            let p = lanesprite_traffic::view::place(e, v);
            let (a, b) = (h.to_image(p.front).unwrap(), h.to_image(p.rear).unwrap());
            let img = if a[1] >= b[1] { a } else { b };
            tracks
                .entry(r.id)
                .or_default()
                .push((fr, true_road(img), r.speed_kmh));
        }
    }
    let mut measured = 0;
    let mut worst = 0.0f64;
    for tr in tracks.values().filter(|t| t.len() > 30) {
        // Approaching vehicles show their front, receding ones their rear:
        // either way one body point, so its motion is the vehicle's.
        let ((f0, p0, _), (f1, p1, _)) = (tr[0], tr[tr.len() - 1]);
        if f1 - f0 + 1 != tr.len() as u64 {
            continue; // left the view and came back: not one stretch
        }
        let d = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
        let kmh = d / (f1 - f0) as f64 * fps * 3.6;
        let label = tr.iter().map(|x| x.2).sum::<f64>() / tr.len() as f64;
        worst = worst.max((kmh / label - 1.0).abs());
        measured += 1;
    }
    eprintln!(
        "{measured} vehicles: true-camera speed within {:.2} % of the labels",
        100.0 * worst
    );
    assert!(measured >= 6, "{measured} vehicles measured");
    assert!(worst < 0.05, "{:.2} %", 100.0 * worst);
}

/// The synthetic scene's true camera, as road coordinates of image point
/// `p` (metres; the road axes turned by the camera's yaw, tan 0.05).
fn true_road(scene: &SynthScene) -> impl Fn([f64; 2]) -> [f64; 2] {
    let (f, pp, hc) = scene.camera();
    let n = (0.05f64 * 0.05 + 1.0).sqrt();
    let (sa, ca) = (0.05 / n, 1.0 / n);
    move |p: [f64; 2]| {
        let z = f * hc / (p[1] - pp[1]);
        let x = (p[0] - pp[0]) * z / f;
        [x * ca - z * sa, x * sa + z * ca]
    }
}

#[test]
fn free_vehicles_drive_the_scenarios_kmh_within_5_percent_measured_from_the_labels() {
    // The truth is the scenario's speed (80 km/h, no spread): a vehicle
    // with no vehicle within 150 m ahead drives it (the IDM's interaction
    // term at that gap is under 1.5 % of the speed). Measured as a speed
    // camera on the real road would: from each label box wholly inside
    // the picture, the model's body anchor (bottom centre of its mean
    // polygon, at the same fractions of the box as of its window) taken
    // back to the road through the scene's true camera; distance over
    // frames. The leader gap only selects which vehicles are free; the
    // measurement is the labels' boxes.
    use lanesprite::analysis::road::body_anchor_core;
    let scene = SynthScene::generate(&SynthParams::default());
    let to_road = true_road(&scene);
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let (pw, ph) = (pack.width() as f64, pack.height() as f64);
    let fps = pack.fps().0 as f64 / pack.fps().1 as f64;
    let kmh = 80.0;
    let toml = format!(
        "frames = 900\nseed = 9\n[generate]\nkind = \"normal\"\nrate = 0.1\nspeed_kmh = {kmh}\nspeed_spread = 0.0\n"
    );
    let sc = scenario::parse(&toml, &pack).unwrap();
    let t = sc.traffic.as_ref().unwrap();
    let mut run = t.run();
    let mut lab = Labeller::new(&pack, 20);
    let mut plan = FramePlan::<256>::new();
    // Per label id: (frame, true road point of the anchor, speed column).
    let mut tracks: HashMap<usize, Vec<(u64, [f64; 2], f64)>> = HashMap::new();
    // Per engine serial: the smallest gap to its leader while drawn.
    let mut lead_gap: HashMap<u64, f64> = HashMap::new();
    for f in 0..sc.frames {
        let (inst, road) = run.frame(f);
        let (inst, road) = (inst.to_vec(), road.to_vec());
        plan.update(&pack, &inst, f).expect("plan");
        let e = run.engine();
        for r in &road {
            let gap = e
                .vehicles()
                .iter()
                .filter(|o| o.lane == r.lane && o.id != r.id)
                .map(|o| {
                    let s = e.lane_position(o).m() as f64;
                    s - o.length().m() as f64 - r.distance_m
                })
                .filter(|g| *g > -1e-3)
                .fold(f64::INFINITY, f64::min);
            let g = lead_gap.entry(r.id).or_insert(f64::INFINITY);
            *g = g.min(gap);
        }
        let mut rows = Vec::new();
        let what = Described {
            instances: &inst,
            ids: &[],
            queued: &[],
            engine_ids_from: 0,
            road: Some(&road),
        };
        lab.frame(&pack, &plan, what, f + 1, &mut rows);
        for l in rows {
            let inside = l.x > 0.5 && l.y > 0.5 && l.x + l.w < pw - 0.5 && l.y + l.h < ph - 0.5;
            if !inside {
                continue;
            }
            let m = pack.vehicle(pack.find(&l.model).unwrap()).unwrap();
            let a = body_anchor_core(&m);
            let p = to_road([l.x + a[0] * l.w, l.y + a[1] * l.h]);
            tracks
                .entry(l.id)
                .or_default()
                .push((l.frame, p, road_of(&l).2));
        }
    }
    // Label ids are engine serials here (no explicit instances).
    let mut measured = Vec::new();
    let mut worst_label = 0.0f64;
    for (id, tr) in &tracks {
        if tr.len() < 30 || tr[tr.len() - 1].0 - tr[0].0 + 1 != tr.len() as u64 {
            continue;
        }
        let ((f0, p0, _), (f1, p1, _)) = (tr[0], tr[tr.len() - 1]);
        let d = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
        let v = d / (f1 - f0) as f64 * fps * 3.6;
        let col = tr.iter().map(|x| x.2).sum::<f64>() / tr.len() as f64;
        worst_label = worst_label.max((v / col - 1.0).abs());
        if lead_gap[&(*id as u64)] > 150.0 {
            measured.push(v);
        }
    }
    measured.sort_by(f64::total_cmp);
    let worst = measured
        .iter()
        .map(|v| (v / kmh - 1.0).abs())
        .fold(0.0, f64::max);
    eprintln!(
        "{} free vehicles measured from their label boxes through the true camera: {:.2}..{:.2} km/h for {kmh} (worst {:.2} %); every track within {:.2} % of its speed column",
        measured.len(),
        measured[0],
        measured[measured.len() - 1],
        100.0 * worst,
        100.0 * worst_label
    );
    assert!(measured.len() >= 6, "{} free vehicles", measured.len());
    assert!(worst < 0.05, "{:.2} % off {kmh} km/h", 100.0 * worst);
    assert!(
        worst_label < 0.05,
        "{:.2} % off the speed column",
        100.0 * worst_label
    );
}

#[test]
fn every_model_drives_any_lane_of_its_direction_centred_in_it() {
    // From the label boxes, through the synthetic scene's true camera: the
    // drawn body anchor (bottom centre of the body, on the footprint's
    // front or rear bumper centre) lies on the centre of the lane the label
    // names, also for models driving a lane they were never seen on. A
    // window centred on the shadow's extent, or a lane taken from another
    // vehicle's window, lands a metre or more aside.
    use lanesprite::analysis::road::body_anchor_core;
    let scene = SynthScene::generate(&SynthParams::default());
    let to_road = true_road(&scene);
    let bytes = synth_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    let road = pack.road().unwrap();
    let (pw, ph) = (pack.width() as f64, pack.height() as f64);
    let own_lane = |model: u16| {
        (0..road.lane_count()).find(|&l| {
            let ln = road.lane(l).unwrap();
            (0..ln.member_count()).any(|m| ln.member(m) == model)
        })
    };
    let rows = labels(
        &pack,
        "frames = 600\nseed = 11\n[generate]\nkind = \"normal\"\nrate = 0.4\nspeed_kmh = 80\n",
    );
    let (lane_w, _) = SynthScene::lane_geometry(0);
    let (mut checked, mut foreign, mut worst) = (0, 0, 0.0f64);
    let mut lanes_used = std::collections::HashSet::new();
    for l in &rows {
        let inside = l.x > 0.5 && l.y > 0.5 && l.x + l.w < pw - 0.5 && l.y + l.h < ph - 0.5;
        if !inside {
            continue;
        }
        let (lane, _, _) = road_of(l);
        let mi = pack.find(&l.model).unwrap();
        let a = body_anchor_core(&pack.vehicle(mi).unwrap());
        let p = to_road([l.x + a[0] * l.w, l.y + a[1] * l.h]);
        let (_, centre) = SynthScene::lane_geometry(lane as usize);
        let off = (p[0] - centre).abs();
        worst = worst.max(off);
        checked += 1;
        lanes_used.insert(lane);
        let own = own_lane(mi as u16).expect("every model was seen on a lane");
        if own != lane as usize {
            foreign += 1;
            // Of its direction.
            assert_eq!(
                road.lane(own).unwrap().direction(),
                road.lane(lane as usize).unwrap().direction(),
                "{}: a lane of the other direction in normal traffic",
                l.model
            );
        }
    }
    eprintln!(
        "{checked} boxes on {} lanes, {foreign} of models on a lane not their own: anchor at most {worst:.3} m from the true lane centre (lane {lane_w} m wide)",
        lanes_used.len()
    );
    assert!(checked > 200 && lanes_used.len() == road.lane_count());
    assert!(foreign > 50, "{foreign} rows of models on other lanes");
    assert!(worst < 0.15 * lane_w, "{worst:.2} m off the lane centre");
}
