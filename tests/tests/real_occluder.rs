//! The occlusion map on a real occluder: `../shared/footage/intersection-poles.mp4`
//! (read in place), whose traffic-light poles and pollarded tree stand in
//! front of the traffic. The computed map is scored against the hand mask
//! `fixtures/annotations/intersection-poles-occluders.png`, and the replay
//! must draw the poles over the vehicles that pass behind them. Skips (and
//! says so) when the footage or ffmpeg is missing.

use lanesprite::analysis::occlusion::{mask_iou, OcclusionParams};
use lanesprite::analysis::{analyze, read_occlusion_png, AnalyzeOptions};
use lanesprite::io::{yuv420_to_rgb, Frame, Layout};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_testkit::{render_core, replay, save_png};
use std::path::PathBuf;

/// The occlusion rule's contrast floor (`--static-contrast`): without it
/// (the default) this clip's codec drift hides the poles (IoU 0.008).
const CONTRAST: f64 = 1.5;

/// Smallest IoU of the stored map against the hand mask where the vehicle
/// bodies pass. Measured 0.454 (see docs/accuracy.md "A real occluder");
/// this leaves a margin for decoder differences, not for a worse map.
const MIN_IOU_SWEPT: f64 = 0.40;

/// Smallest share of the hand-masked pole pixels under a replayed vehicle
/// body that the replay leaves equal to the background. Measured 0.686.
const MIN_KEPT: f64 = 0.60;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn footage() -> Option<PathBuf> {
    lanesprite_testkit::shared_footage("intersection-poles.mp4")
}

/// Even-odd point-in-polygon test.
fn inside(poly: &[[f64; 2]], x: f64, y: f64) -> bool {
    let mut c = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let ([xi, yi], [xj, yj]) = (poly[i], poly[j]);
        if (yi > y) != (yj > y) && x < (xj - xi) * (y - yi) / (yj - yi) + xi {
            c = !c;
        }
        j = i;
    }
    c
}

fn grey(w: usize, h: usize, v: Vec<u8>) -> Frame {
    Frame {
        layout: Layout::Mono,
        width: w,
        height: h,
        planes: vec![v],
    }
}

#[test]
fn occlusion_map_keeps_the_poles_in_front() {
    let Some(video) = footage() else { return };
    let ann = root().join("fixtures/annotations/intersection-poles.toml");
    let defaults = AnalyzeOptions::default();
    let opts = AnalyzeOptions {
        occlusion: OcclusionParams {
            contrast: CONTRAST,
            ..defaults.occlusion
        },
        ..defaults
    };
    let a = analyze(&video, &ann, &opts, &mut ()).unwrap();
    let m = &a.model;
    let (w, h) = (m.width, m.height);
    let hand = read_occlusion_png(
        &root().join("fixtures/annotations/intersection-poles-occluders.png"),
        w,
        h,
    )
    .unwrap();

    // The map against the hand mask where the bodies pass (where it has an
    // effect), and over the whole frame.
    let stored = m.occlusion.clone().expect("the poles are occluders");
    let truth: Vec<bool> = hand.iter().zip(&a.swept).map(|(&t, &s)| t && s).collect();
    let iou_swept = mask_iou(&stored, &truth);
    let iou_frame = mask_iou(&a.occlusion, &hand);
    let count = |v: &[bool]| v.iter().filter(|&&b| b).count();
    let hit = stored.iter().zip(&truth).filter(|(&s, &t)| s && t).count();
    println!(
        "occlusion map vs hand mask: IoU {iou_swept:.3} where bodies pass \
         ({} hand px there, {} stored, {hit} both), IoU {iou_frame:.3} whole frame \
         ({} static px, {} hand px); noise threshold {:?}",
        count(&truth),
        count(&stored),
        count(&a.occlusion),
        count(&hand),
        a.occlusion_threshold
    );
    let picture: Vec<u8> = (0..w * h)
        .map(|i| match (stored[i], truth[i], a.swept[i]) {
            (true, true, _) => 255,
            (true, false, _) => 170,
            (false, true, _) => 110,
            (false, false, true) => 40,
            _ => 0,
        })
        .collect();
    save_png(&grey(w, h, picture), "poles-occlusion.png", 1);
    assert!(
        iou_swept >= MIN_IOU_SWEPT,
        "IoU {iou_swept:.3} where bodies pass"
    );

    // The replay: every hand-masked pole pixel under a vehicle body is a
    // candidate; the map's static pixels there must be exactly the
    // background, and most candidates must be kept.
    let bytes = pack_bytes(m, Precision::I16).unwrap();
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = replay(&pack);
    let bg = &m.background.planes[0];
    let (mut under, mut kept, mut static_changed) = (0usize, 0usize, 0usize);
    let mut best: Option<(usize, u64)> = None;
    for vm in &m.vehicles {
        for f in vm.path.0.max(0)..=vm.path.1.min(m.source_frames as i64 - 1) {
            let Some(win) = vm.window(f as f64) else {
                continue;
            };
            let rec = vm.reconstruct(&vm.coeffs_at(f as f64, 0));
            let poly: Vec<[f64; 2]> = (0..vm.vertices)
                .map(|j| {
                    [
                        win[0] + rec[2 * j] * (win[2] - win[0]),
                        win[1] + rec[2 * j + 1] * (win[3] - win[1]),
                    ]
                })
                .collect();
            let (x0, x1) = (win[0].max(0.0) as usize, (win[2].ceil() as usize).min(w));
            let (y0, y1) = (win[1].max(0.0) as usize, (win[3].ceil() as usize).min(h));
            let cand: Vec<usize> = (y0..y1)
                .flat_map(|y| (x0..x1).map(move |x| (x, y)))
                .filter(|&(x, y)| hand[y * w + x] && inside(&poly, x as f64 + 0.5, y as f64 + 0.5))
                .map(|(x, y)| y * w + x)
                .collect();
            if cand.is_empty() {
                continue;
            }
            let frame = render_core(&pack, &inst, f as u64, &RenderOptions::default(), 64);
            for &i in &cand {
                under += 1;
                kept += usize::from(frame[i] == bg[i]);
                static_changed += usize::from(stored[i] && frame[i] != bg[i]);
            }
            if best.is_none_or(|(n, _)| cand.len() > n) {
                best = Some((cand.len(), f as u64));
            }
        }
    }
    let share = kept as f64 / under.max(1) as f64;
    println!(
        "replay: {under} pole px under vehicle bodies, {kept} kept equal to the background \
         ({:.3}); most in frame {:?}",
        share,
        best.map(|b| b.1)
    );
    if let Some((_, f)) = best {
        let frame = render_core(&pack, &inst, f, &RenderOptions::default(), 64);
        let mut planes = Vec::new();
        let mut at = 0;
        for p in 0..m.layout.planes() {
            let (pw, ph) = m.layout.plane_size(p, w, h);
            planes.push(frame[at..at + pw * ph].to_vec());
            at += pw * ph;
        }
        let rendered = Frame {
            layout: m.layout,
            width: w,
            height: h,
            planes,
        };
        save_png(&yuv420_to_rgb(&rendered), "poles-replay.png", 1);
    }
    assert_eq!(static_changed, 0, "static pole pixels the replay changed");
    assert!(
        under > 1000,
        "only {under} pole pixels under vehicle bodies"
    );
    assert!(share >= MIN_KEPT, "only {share:.3} of the pole pixels kept");
}
