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
