//! The analysis on the synthetic scene, against its exact truth: background,
//! occluder map, fitted windows, replay accuracy.

use lanesprite::analysis::occlusion::mask_iou;
use lanesprite::analysis::{analyze, AnalyzeOptions};
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_testkit::synth::{write_y4m, SynthParams, SynthScene};
use lanesprite_testkit::*;
use std::path::PathBuf;

#[test]
fn analysis_recovers_the_synthetic_truth() {
    let scene = SynthScene::generate(&SynthParams::default());
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("synth.y4m");
    write_y4m(&scene, &video).unwrap();
    let ann = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/synth/annotations.toml");
    let a = analyze(&video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    let model = &a.model;

    // Background within ±2 of truth on ≥ 99 % of pixels (every plane).
    let (mut ok, mut n) = (0usize, 0usize);
    for (p, q) in model.background.planes.iter().zip(&scene.background.planes) {
        for (&x, &y) in p.iter().zip(q) {
            n += 1;
            ok += ((x as i32 - y as i32).abs() <= 2) as usize;
        }
    }
    let frac = ok as f64 / n as f64;
    println!("background within ±2: {:.2} %", 100.0 * frac);
    assert!(frac >= 0.99);

    // Occluder mask IoU ≥ 0.95.
    // Compared where the map has an effect: where vehicle bodies pass.
    let stored = model.occlusion.clone().expect("the gantry is an occluder");
    let truth: Vec<bool> = scene
        .occluder
        .iter()
        .zip(&a.swept)
        .map(|(&t, &s)| t && s)
        .collect();
    let iou = mask_iou(&stored, &truth);
    println!("occlusion map IoU {iou:.3} (where vehicles pass)");
    save_png(
        &lanesprite::io::Frame {
            layout: lanesprite::io::Layout::Mono,
            width: model.width,
            height: model.height,
            planes: vec![stored
                .iter()
                .zip(&truth)
                .map(|(&s, &t)| {
                    if s && t {
                        255
                    } else if s {
                        160
                    } else if t {
                        80
                    } else {
                        0
                    }
                })
                .collect()],
        },
        "synth-occlusion.png",
        1,
    );
    assert!(iou >= 0.95);

    // Fitted windows within 1 px of truth on every frame of every path
    // (the drawn window: the truth's grown by the margin the shadow map
    // fades over).
    let margin = AnalyzeOptions::default().window_margin;
    let mut worst = 0f64;
    for vm in &model.vehicles {
        let v = scene
            .vehicles
            .iter()
            .position(|s| s.name == vm.name)
            .unwrap();
        for f in vm.path.0..=vm.path.1 {
            let got = vm.window(f as f64).unwrap();
            let t = scene.window(v, f as f64);
            let want = [t[0] - margin, t[1] - margin, t[2] + margin, t[3] + margin];
            let err = (0..4).map(|c| (got[c] - want[c]).abs()).fold(0.0, f64::max);
            worst = worst.max(err);
            assert!(
                err <= 1.0,
                "{} frame {f}: window {got:?} vs truth {want:?}",
                vm.name
            );
        }
    }
    println!("worst window error {worst:.3} px");

    // Replay ≥ 35 dB inside the vehicle windows against the input frames.
    let bytes = pack_of(model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = replay(&pack);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    let (mut xu, mut yu) = (Vec::new(), Vec::new());
    for f in 0..scene.params.frames as u64 {
        let core = render_core(&pack, &inst, f, &RenderOptions::default(), model.height);
        let input = scene.frame(f as usize).planes.concat();
        let (wa, wb) = window_samples(model, &inst, f, &core, &input);
        x.extend(wa);
        y.extend(wb);
        // Each vehicle over the frames its model was fitted on.
        for (v, r) in a.vehicles.iter().enumerate() {
            if r.usable.contains(&(f as i64)) {
                let (p, q) = vehicle_window_samples(model, v, f, &core, &input);
                xu.extend(p);
                yu.extend(q);
            }
        }
        if f == 60 {
            let fr = to_frame(model.layout, model.width, model.height, &core);
            save_png(
                &lanesprite::io::yuv420_to_rgb(&fr),
                "synth-analysed-replay.png",
                2,
            );
        }
    }
    let db_all = psnr(&x, &y);
    let db = psnr(&xu, &yu);
    for r in &a.vehicles {
        println!(
            "{}: used {} extrapolated {} K {} energy {:.5} shadow {} fit rms {:.3}",
            r.name, r.used, r.extrapolated, r.k, r.energy, r.shadow, r.fit_rms
        );
    }
    println!("replay vs input inside windows: {db:.2} dB over the usable frames, {db_all:.2} dB over every frame (extrapolated ones too)");
    assert!(db >= 35.0);
}

#[test]
fn repeated_frames_are_found_and_left_out() {
    // Every fourth frame shows the previous frame's picture again (what a
    // frame-rate conversion does); the timing stays the input's.
    let scene = SynthScene::generate(&SynthParams::default());
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("synth-repeats.y4m");
    let repeats = |f: usize| f % 4 == 2;
    lanesprite_testkit::synth::write_y4m_shown(
        &scene,
        &video,
        |f| {
            if repeats(f) {
                f - 1
            } else {
                f
            }
        },
    )
    .unwrap();
    let ann = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/synth/annotations.toml");
    let a = analyze(&video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    let want: Vec<usize> = (0..scene.params.frames).filter(|&f| repeats(f)).collect();
    assert_eq!(a.repeated, want);
    // The same clip without repeats: the usable frames are its own less the
    // repeats (up to a frame or two that the occlusion map, computed from a
    // clip with a quarter of its frames doubled, calls occluded).
    let clean_video = dir.path().join("synth.y4m");
    write_y4m(&scene, &clean_video).unwrap();
    let clean = analyze(&clean_video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    assert!(clean.repeated.is_empty());
    for (r, c) in a.vehicles.iter().zip(&clean.vehicles) {
        let expect: Vec<i64> = c
            .usable
            .iter()
            .copied()
            .filter(|&f| !repeats(f as usize))
            .collect();
        assert!(
            r.usable.iter().all(|f| expect.contains(f)),
            "{}: usable {:?}, the clean clip's less the repeats {expect:?}",
            r.name,
            r.usable
        );
        assert!(
            r.usable.len() * 10 >= expect.len() * 9,
            "{}: usable {:?}, the clean clip's less the repeats {expect:?}",
            r.name,
            r.usable
        );
        assert!(r.usable.len() < c.usable.len(), "{}", r.name);
        assert!(r.repeated > 0, "{}: no repeats between its keys", r.name);
    }
    // The model still replays the new pictures (frames it was fitted on)
    // as well as the clip without repeats does (≥ 35 dB).
    let model = &a.model;
    let bytes = pack_of(model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = replay(&pack);
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for f in 0..scene.params.frames as u64 {
        if repeats(f as usize) {
            continue;
        }
        let core = render_core(&pack, &inst, f, &RenderOptions::default(), model.height);
        let input = scene.frame(f as usize).planes.concat();
        for (v, r) in a.vehicles.iter().enumerate() {
            if r.usable.contains(&(f as i64)) {
                let (p, q) = vehicle_window_samples(model, v, f, &core, &input);
                x.extend(p);
                y.extend(q);
            }
        }
    }
    let db = psnr(&x, &y);
    println!(
        "{} repeated frames found; replay vs input over the usable frames {db:.2} dB",
        a.repeated.len()
    );
    assert!(db >= 35.0);
}
