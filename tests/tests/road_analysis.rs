//! The road analysis on the synthetic scene, whose camera and lanes are
//! known exactly: lanes, directions, lateral positions and metric speeds.

use lanesprite::analysis::road::{anchor_px, body_anchor, find_road, RoadHints};
use lanesprite_testkit::synth::truth::{truth_model, TruthOptions};
use lanesprite_testkit::synth::{SynthParams, SynthScene};
use lanesprite_traffic::Homography;

#[test]
fn the_synthetic_road_is_found_with_metric_scale() {
    let scene = SynthScene::generate(&SynthParams::default());
    let model = truth_model(&scene, &TruthOptions::default());
    let (f, pp, _) = scene.camera();
    let (lane_w, _) = SynthScene::lane_geometry(0);
    let hints = RoadHints {
        lane_width_m: Some(lane_w),
        focal_px: Some(f),
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    let (road, report) = find_road(&model.vehicles, model.width, model.height, hints).unwrap();
    eprintln!("{report:?}");
    for l in &road.lanes {
        eprintln!(
            "lane dir {} points {:?} observed {:?} members {:?}",
            l.direction, l.points, l.observed, l.members
        );
    }
    assert_eq!(road.lanes.len(), 4, "four lanes");
    let dirs: Vec<u8> = road.lanes.iter().map(|l| l.direction).collect();
    assert_eq!(dirs, [1, 1, 0, 0], "left two approach, right two recede");
    for (i, l) in road.lanes.iter().enumerate() {
        let (_, centre) = SynthScene::lane_geometry(i);
        assert!(
            (l.points[0][0] - centre).abs() < 0.25,
            "lane {i}: x {} vs {centre}",
            l.points[0][0]
        );
        for &m in &l.members {
            assert_eq!(scene.vehicles[m as usize].lane, i, "vehicle {m}");
        }
    }
    // Speeds measured through the homography match the truth.
    let h = road.homography.map(|r| r.map(|v| v as f32));
    let h = Homography::from_road_to_image(h).unwrap();
    for (v, veh) in model.vehicles.iter().enumerate() {
        let a = body_anchor(veh);
        let (t0, t1) = (veh.observed.0 as f64, veh.observed.1 as f64);
        let (p0, p1) = (
            anchor_px(veh, a, t0).unwrap(),
            anchor_px(veh, a, t1).unwrap(),
        );
        let r0 = h.to_road([p0[0] as f32, p0[1] as f32]).unwrap();
        let r1 = h.to_road([p1[0] as f32, p1[1] as f32]).unwrap();
        let d = (((r1[0] - r0[0]).powi(2) + (r1[1] - r0[1]).powi(2)) as f64).sqrt();
        let speed = d / (t1 - t0);
        let truth = scene.vehicles[v].speed;
        assert!(
            (speed / truth - 1.0).abs() < 0.02,
            "vehicle {v}: {speed} vs {truth} m/frame"
        );
    }
}

/// Speeds of the synthetic vehicles through `road` against the truth: the
/// largest relative error.
fn worst_speed_error(
    scene: &SynthScene,
    vehicles: &[lanesprite::scene::model::VehicleModel],
    road: &lanesprite::scene::road::RoadModel,
) -> f64 {
    let h = road.homography.map(|r| r.map(|v| v as f32));
    let h = Homography::from_road_to_image(h).unwrap();
    let mut worst = 0.0f64;
    for (v, veh) in vehicles.iter().enumerate() {
        let a = body_anchor(veh);
        let (t0, t1) = (veh.observed.0 as f64, veh.observed.1 as f64);
        let (p0, p1) = (
            anchor_px(veh, a, t0).unwrap(),
            anchor_px(veh, a, t1).unwrap(),
        );
        let r0 = h.to_road([p0[0] as f32, p0[1] as f32]).unwrap();
        let r1 = h.to_road([p1[0] as f32, p1[1] as f32]).unwrap();
        let d = (((r1[0] - r0[0]).powi(2) + (r1[1] - r0[1]).powi(2)) as f64).sqrt();
        worst = worst.max((d / (t1 - t0) / scene.vehicles[v].speed - 1.0).abs());
    }
    worst
}

/// With no focal length declared, the lane lines' dashes (12 m cycles in
/// the synthetic road, as assumed) give it: within 2 % of the true camera's
/// (the old assumption f = frame width is 4.8 % off here, and 5× off on
/// cdnet-highway), and the speeds within 2 %. A declared cycle twice as long
/// doubles every distance along the road.
#[test]
fn the_focal_length_comes_from_the_lane_dashes() {
    use lanesprite::analysis::road::{find_road_on, luma_of};
    let scene = SynthScene::generate(&SynthParams::default());
    let model = truth_model(&scene, &TruthOptions::default());
    let (f, pp, _) = scene.camera();
    let hints = RoadHints {
        lane_width_m: Some(SynthScene::lane_geometry(0).0),
        focal_px: None,
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    let luma = luma_of(&model.background);
    let (w, h) = (model.width, model.height);
    let (road, report) = find_road_on(&model.vehicles, Some(&luma), w, h, hints).unwrap();
    eprintln!(
        "true f {f}, found {} ({})",
        road.focal_px, report.focal_from
    );
    assert!(
        report.focal_from.contains("lane dashes"),
        "{}",
        report.focal_from
    );
    assert!(
        (road.focal_px / f - 1.0).abs() < 0.02,
        "f {} vs {f}",
        road.focal_px
    );
    let err = worst_speed_error(&scene, &model.vehicles, &road);
    assert!(err < 0.02, "speed error {err}");
    // Without the background: the assumption, and said so.
    let (assumed, rep) = find_road_on(&model.vehicles, None, w, h, hints).unwrap();
    assert_eq!(assumed.focal_px, w as f64);
    assert!(rep.focal_from.contains("assumed"), "{}", rep.focal_from);
    // A declared cycle of 24 m: twice the focal length.
    let long = RoadHints {
        dash_cycle_m: Some(24.0),
        ..hints
    };
    let (doubled, _) = find_road_on(&model.vehicles, Some(&luma), w, h, long).unwrap();
    assert!(
        (doubled.focal_px / road.focal_px - 2.0).abs() < 0.04,
        "{} vs {}",
        doubled.focal_px,
        road.focal_px
    );
}

/// The median observed speed of a footage pack's vehicles, km/h, or `None`
/// (said) when the clip or ffmpeg is missing.
fn footage_median_kmh(video: &str, ann: &str, fps: Option<(u32, u32)>) -> Option<(f64, String)> {
    use lanesprite::analysis::road::{median_speed, observed_speeds_kmh};
    use lanesprite::analysis::{analyze, AnalyzeOptions};
    let root = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let path = lanesprite_testkit::shared_footage(video)?;
    let opts = AnalyzeOptions {
        fps,
        ..AnalyzeOptions::default()
    };
    let a = analyze(
        &path,
        &root.join("fixtures/annotations").join(ann),
        &opts,
        &mut (),
    )
    .unwrap();
    let road = a.model.road.as_ref().expect("a road");
    let rate = a.model.fps.0 as f64 / a.model.fps.1 as f64;
    let speeds = observed_speeds_kmh(&a.model.vehicles, road, rate);
    eprintln!(
        "{video}: f {} px ({}), speeds {speeds:?}",
        road.focal_px,
        a.road.unwrap().focal_from
    );
    Some((median_speed(&speeds).unwrap(), video.to_string()))
}

/// On footage the ground plane gives road speeds: cdnet-highway (nothing
/// declared; a two-lane parkway) median within 60..130 km/h, where the old
/// f = frame width gave 16 km/h; uk-motorway-cctv (dash cycle declared, see
/// its annotations) within 60..160 km/h. Both inside what `analyze` calls
/// plausible.
#[test]
fn footage_speeds_are_road_speeds() {
    use lanesprite::analysis::road::PLAUSIBLE_SPEED_KMH;
    for (video, ann, fps, range) in [
        (
            "cdnet-highway.avi",
            "cdnet-highway.toml",
            Some((30, 1)),
            (60.0, 130.0),
        ),
        (
            "uk-motorway-cctv.avi",
            "uk-motorway-cctv.toml",
            None,
            (60.0, 160.0),
        ),
    ] {
        let Some((median, _)) = footage_median_kmh(video, ann, fps) else {
            continue;
        };
        assert!(
            (range.0..=range.1).contains(&median),
            "{video}: median {median} km/h outside {range:?}"
        );
        assert!((PLAUSIBLE_SPEED_KMH.0..=PLAUSIBLE_SPEED_KMH.1).contains(&median));
    }
}

/// The scale comes from the lane width, declared or assumed (3.5 m), and
/// the report says which; every road distance scales with it.
#[test]
fn the_lane_width_is_declared_or_assumed_and_the_report_says_which() {
    let scene = SynthScene::generate(&SynthParams::default());
    let model = truth_model(&scene, &TruthOptions::default());
    let (f, pp, _) = scene.camera();
    let hints = |w: Option<f64>| RoadHints {
        lane_width_m: w,
        focal_px: Some(f),
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    let find = |w| find_road(&model.vehicles, model.width, model.height, hints(w)).unwrap();
    let (declared, rep_d) = find(Some(4.2));
    let (assumed, rep_a) = find(None);
    eprintln!("{} / {}", rep_d.scale_from, rep_a.scale_from);
    assert!(
        rep_d.scale_from.contains("4.2 m") && rep_d.scale_from.contains("declared"),
        "{}",
        rep_d.scale_from
    );
    assert!(
        rep_a.scale_from.contains("3.5 m") && rep_a.scale_from.contains("assumed"),
        "{}",
        rep_a.scale_from
    );
    assert_eq!((declared.lane_width_m, assumed.lane_width_m), (4.2, 3.5));
    // Lane centres across the road scale by 4.2 / 3.5.
    let spread = |r: &lanesprite::scene::road::RoadModel| {
        let xs: Vec<f64> = r.lanes.iter().map(|l| l.points[0][0]).collect();
        xs.iter().copied().fold(f64::MIN, f64::max) - xs.iter().copied().fold(f64::MAX, f64::min)
    };
    let ratio = spread(&declared) / spread(&assumed);
    assert!((ratio / (4.2 / 3.5) - 1.0).abs() < 0.01, "ratio {ratio}");
}
