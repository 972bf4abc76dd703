//! The project's generated fixtures are current: regenerate them in memory
//! and compare byte for byte. `LANESPRITE_REGEN=1 cargo test -p
//! lanesprite-tests --test fixtures_current` rewrites them.

use lanesprite::analysis::road::{find_road, RoadHints};
use lanesprite::io::Layout;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_testkit::synth::truth::{truth_model, TruthOptions};
use lanesprite_testkit::synth::{SynthParams, SynthScene};
use lanesprite_testkit::toy::toy_scene;
use lanesprite_testkit::{fnv64, pack_of, render_core, replay};
use std::path::PathBuf;

fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/toy")
}

/// The toy pack the no_std binary embeds, and the golden hashes of its
/// replay frames that the binary must reproduce.
fn generate() -> Vec<(String, Vec<u8>)> {
    let bytes = pack_of(&toy_scene(Layout::Yuv420, 64, 48, 4, 3, 7), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = replay(&pack);
    let mut hashes =
        String::from("# frame fnv64 of the replay of toy-yuv420.lspk, bicubic, full K\n");
    for f in [0u64, 20, 40, 59] {
        let frame = render_core(&pack, &inst, f, &RenderOptions::default(), 48);
        hashes.push_str(&format!("{f} {:016x}\n", fnv64(&frame)));
    }
    vec![
        ("toy-yuv420.lspk".into(), bytes),
        ("toy-yuv420.hashes".into(), hashes.into_bytes()),
    ]
}

/// The demo's built-in pack: the synthetic scene's truth model, 4:2:0,
/// with the road the analysis finds from its paths when told the camera's
/// focal length, principal row and lane width (so `lanesprite demo` runs the
/// traffic engine).
fn generate_demo() -> Vec<(String, Vec<u8>)> {
    let scene = SynthScene::generate(&SynthParams::default());
    let opts = TruthOptions {
        levels: 8,
        max_common: 96,
        ..TruthOptions::default()
    };
    let mut model = truth_model(&scene, &opts);
    let (f, pp, _) = scene.camera();
    let hints = RoadHints {
        lane_width_m: Some(SynthScene::lane_geometry(0).0),
        focal_px: Some(f),
        principal_y: Some(pp[1]),
        dash_cycle_m: None,
    };
    let road = find_road(&model.vehicles, model.width, model.height, hints);
    model.road = Some(
        road.expect("the synthetic paths meet in a vanishing point")
            .0,
    );
    let bytes = pack_of(&model, Precision::I16);
    vec![("demo.lspk".into(), bytes)]
}

fn check(dir: &std::path::Path, files: Vec<(String, Vec<u8>)>, test: &str) {
    let regen = std::env::var_os("LANESPRITE_REGEN").is_some();
    for (name, bytes) in files {
        let path = dir.join(&name);
        if regen {
            std::fs::create_dir_all(dir).unwrap();
            std::fs::write(&path, &bytes).unwrap();
            continue;
        }
        let have = std::fs::read(&path).unwrap_or_default();
        assert!(
            have == bytes,
            "{} is stale: run LANESPRITE_REGEN=1 cargo test --release -p lanesprite-tests --test fixtures_current {test}",
            path.display()
        );
    }
}

#[test]
fn demo_pack_is_current() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/demo");
    check(&dir, generate_demo(), "demo_pack_is_current");
}

#[test]
fn toy_fixtures_are_current() {
    check(&fixtures(), generate(), "toy_fixtures_are_current");
}
