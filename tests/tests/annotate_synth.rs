//! The automatic key proposer on the synthetic scene, against its exact
//! truth: every proposed vehicle is a real one, keyed only where it is
//! whole in view and clear of the gantry, with windows that hold vehicle
//! and shadow and masks that hold the body; the vehicles that are cleanly
//! in view long enough are found; the proposals load as annotations.

use lanesprite::analysis::detect::compare::polygon_iou;
use lanesprite::analysis::detect::{detect, DetectOptions};
use lanesprite::analysis::mask::rasterize_soft;
use lanesprite::analysis::polygon::denormalize;
use lanesprite::annotation;
use lanesprite_testkit::synth::{write_y4m, SynthParams, SynthScene};

/// Least IoU of a key window with the true window for its vehicle to count
/// as found (the recall criterion of the footage scorer).
const WINDOW_IOU: f64 = 0.7;

fn box_iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    // Boxes [x0, y0, x1, y1].
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let i = iw * ih;
    i / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i)
}

/// How far (pixels) a billboard may reach past the picture edge and still
/// count as whole in view: its outer rim is the faintest part of the soft
/// cast shadow. The same tolerance bounds windows beyond the billboard.
const RIM: f64 = 2.0;

/// Whether vehicle `v` is modellable at frame `f` in the analysis' sense:
/// its window inside the picture (to [`RIM`]) and at most 1 % of its body
/// over the occluder (the shadow margin of its window may touch the gantry).
fn usable(scene: &SynthScene, v: usize, f: usize) -> bool {
    let win = scene.window(v, f as f64);
    let (w, h) = (scene.params.width as f64, scene.params.height as f64);
    if !scene.visible(v, f)
        || win[0] < -RIM
        || win[1] < -RIM
        || win[2] > w + RIM
        || win[3] > h + RIM
    {
        return false;
    }
    hidden_fraction(scene, v, f) <= 0.01
}

/// The fraction of vehicle `v`'s body over the occluder at frame `f`.
fn hidden_fraction(scene: &SynthScene, v: usize, f: usize) -> f64 {
    let win = scene.window(v, f as f64);
    let (w, h) = (scene.params.width, scene.params.height);
    let body = denormalize(&scene.vehicles[v].polygon, win);
    let cover = rasterize_soft(&body, w, h);
    let (mut hidden, mut area) = (0.0, 0.0);
    for (i, &c) in cover.iter().enumerate() {
        area += f64::from(c);
        if scene.occluder[i] {
            hidden += f64::from(c);
        }
    }
    hidden / area.max(1e-9)
}

/// The frames of the longest run in which `v` is [`usable`] and overlaps no
/// other vehicle's window.
fn clean_run(scene: &SynthScene, v: usize) -> usize {
    let (mut best, mut cur) = (0, 0);
    for f in 0..scene.params.frames {
        let alone = (0..scene.vehicles.len()).all(|u| {
            u == v
                || !scene.visible(u, f)
                || box_iou(scene.window(u, f as f64), scene.window(v, f as f64)) == 0.0
        });
        if usable(scene, v, f) && alone {
            cur += 1;
            best = best.max(cur);
        } else {
            cur = 0;
        }
    }
    best
}

#[test]
fn proposals_match_the_synthetic_truth() {
    let params = SynthParams::default();
    let scene = SynthScene::generate(&params);
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("synth.y4m");
    write_y4m(&scene, &video).unwrap();
    // The scene is short (150 frames): vehicles are cleanly in view for
    // 12 to 23 frames, so stretches of 8 frames are asked for.
    let mut opts = DetectOptions::default();
    opts.select.min_frames = 8;
    let d = detect(&video, &opts, &mut ()).unwrap();
    assert_eq!(
        (d.width, d.height, d.frames),
        (params.width, params.height, params.frames)
    );
    println!(
        "{} tracks, {} proposed, {} rejected",
        d.tracks.len(),
        d.proposals.len(),
        d.rejected.len()
    );
    for r in &d.rejected {
        println!("rejected {:?}: {}", r.frames, r.reason);
    }
    for p in &d.proposals {
        let t = &d.tracks[p.candidate.track];
        let flags: Vec<String> = t
            .dets
            .iter()
            .map(|d| format!("{}:{}", d.frame, d.flags))
            .collect();
        println!("{} track {}: {}", p.name, p.track, flags.join(" "));
    }
    let mut found = vec![false; scene.vehicles.len()];
    let mut spans: Vec<(usize, u32, u32)> = Vec::new();
    let (mut mask_sum, mut mask_n) = (0.0, 0usize);
    for v in &d.annotations.vehicles {
        // The true vehicle this proposal follows: the best mean body IoU of
        // its key masks.
        let body = |t: usize, f: u32| {
            denormalize(&scene.vehicles[t].polygon, scene.window(t, f64::from(f)))
        };
        let score = |t: usize| -> f64 {
            v.keys
                .iter()
                .map(|k| {
                    if scene.visible(t, k.frame as usize) {
                        polygon_iou(
                            k.mask.as_ref().expect("every key has a mask"),
                            &body(t, k.frame),
                        )
                    } else {
                        0.0
                    }
                })
                .sum::<f64>()
                / v.keys.len() as f64
        };
        let truth = (0..scene.vehicles.len())
            .max_by(|&a, &b| score(a).total_cmp(&score(b)))
            .unwrap();
        let sv = &scene.vehicles[truth];
        println!(
            "{} -> {} (mean mask IoU {:.3})",
            v.name,
            sv.name,
            score(truth)
        );
        // One vehicle may be proposed once before and once after the gantry
        // (two stretches of it), never twice over the same frames.
        let span = (v.keys[0].frame, v.keys[v.keys.len() - 1].frame);
        for &(t, a, b) in &spans {
            assert!(
                t != truth || b < span.0 || a > span.1,
                "{} proposed twice over frames {:?} and {:?}",
                sv.name,
                (a, b),
                span
            );
        }
        spans.push((truth, span.0, span.1));
        let mut matched = true;
        for k in &v.keys {
            let f = k.frame as usize;
            assert!(
                usable(&scene, truth, f),
                "{} keyed at frame {f} (window {:?}) where {} is cut by the edge or the gantry (billboard {:?}, {:.3} of its body over the gantry)",
                v.name,
                k.window,
                sv.name,
                scene.window(truth, f as f64),
                hidden_fraction(&scene, truth, f)
            );
            // The window holds the body, and little beyond the billboard
            // (body and shadow).
            let w = k.window;
            let rect = |w: [f64; 4]| vec![[w[0], w[1]], [w[2], w[1]], [w[2], w[3]], [w[0], w[3]]];
            let b = body(truth, k.frame);
            let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
            for p in &b {
                for c in 0..2 {
                    lo[c] = lo[c].min(p[c]);
                    hi[c] = hi[c].max(p[c]);
                }
            }
            let body_box = [lo[0], lo[1], hi[0], hi[1]];
            let inside = |inner: [f64; 4], outer: [f64; 4]| {
                let iw = (inner[2].min(outer[2]) - inner[0].max(outer[0])).max(0.0);
                let ih = (inner[3].min(outer[3]) - inner[1].max(outer[1])).max(0.0);
                iw * ih / ((inner[2] - inner[0]) * (inner[3] - inner[1]))
            };
            let billboard = scene.window(truth, f64::from(k.frame));
            let grown = [
                billboard[0] - RIM,
                billboard[1] - RIM,
                billboard[2] + RIM,
                billboard[3] + RIM,
            ];
            let (held, within) = (inside(body_box, w), inside(w, grown));
            let win_iou = box_iou(w, billboard);
            let iou = polygon_iou(k.mask.as_ref().unwrap(), &b);
            println!(
                "  frame {f}: body in window {held:.3}, window in billboard {within:.3}, window IoU {win_iou:.3}, mask IoU {iou:.3}"
            );
            matched &= win_iou >= WINDOW_IOU;
            assert!(
                held >= 0.97,
                "{} frame {f}: window {:?} misses the body {:?}",
                v.name,
                w,
                body_box
            );
            assert!(
                within >= 0.95,
                "{} frame {f}: window {:?} beyond the billboard {:?}",
                v.name,
                w,
                rect(billboard)
            );
            mask_sum += iou;
            mask_n += 1;
        }
        // Found, as the footage scorer counts it: every key window reaches
        // IoU 0.7 with the true window at its frame.
        found[truth] |= matched;
    }
    let mean_mask = mask_sum / mask_n.max(1) as f64;
    println!("mean mask IoU against the true bodies {mean_mask:.3} over {mask_n} keys");
    assert!(mean_mask >= 0.7, "mean mask IoU {mean_mask:.3}");
    // Every vehicle cleanly in view for twice the minimum is found.
    for (v, sv) in scene.vehicles.iter().enumerate() {
        let run = clean_run(&scene, v);
        println!("{}: clean run {run} frames, found {}", sv.name, found[v]);
        if run >= 2 * opts.select.min_frames {
            assert!(found[v], "{} was cleanly in view for {run} frames but not found (proposed with key windows at IoU >= {WINDOW_IOU} with the truth)", sv.name);
        }
    }
    // The proposals are a valid annotation file for this video.
    let text = d.annotations.to_toml_string();
    annotation::from_toml_str(&text, std::path::Path::new("proposed.toml"))
        .unwrap()
        .check_against_video(d.frames, d.width, d.height)
        .unwrap();
}
