//! The fixed benchmark scenes: deterministic scene models sized like real
//! cameras, for the criterion benchmarks (`benches/render.rs`), the
//! instruction counter (`examples/frame_cost.rs`, `scripts/callgrind.sh`) and
//! the peer comparison (`scripts/peer-ffmpeg.sh`). Numbers in
//! `docs/performance.md` are measured on exactly these scenes; change them
//! and the tables there are stale.
//!
//! - [`BenchSize::Pal`]: 720×576 YUV 4:2:0, eight vehicle models with common
//!   sizes from 96×64 up to 192×128.
//! - [`BenchSize::Qvga`]: 320×240 Y only (the small-device target), the same
//!   eight models at half the common size (48×32 … 96×64).
//! - [`BenchSize::Hd1080`]: 1920×1080 YUV 4:2:0, the same eight models at
//!   5/2 of the PAL common size (240×160 … 480×320), about the PAL scene's
//!   vehicle-to-frame proportion.
//!
//! Every model stores [`BENCH_LEVELS`] = 20 random-but-deterministic PCA
//! components (unit-norm noise over the sprite, small on polygon and shadow
//! elements, as real bases are), a smooth coefficient track over its whole
//! path, a polygon of 8 vertices and (six models of eight) a shadow map.
//! Trajectories are perspective (`r < 0`, as in [`crate::toy`]): every lane
//! starts near the vanishing point at a tenth of the common size and ends at
//! the bottom of the frame at the common size, so an instance at source time
//! `t` is small when far (small `t`) and large when near.

use crate::toy::Lcg;
use lanesprite::io::{Frame, Layout};
use lanesprite::scene::model::{SceneModel, VehicleModel};
use lanesprite_core::fixed::FRAME;
use lanesprite_core::scenario::{Instance, TimeMap};

/// PCA components stored per model.
pub const BENCH_LEVELS: usize = 20;

/// Source frame at which every lane's window reaches the common size (the
/// near end, at the bottom of the frame).
pub const NEAR: i64 = 240;

/// Drawable path of every lane: input frames `0..=BENCH_PATH` (a little past
/// [`NEAR`]: the window leaves the frame at the bottom).
pub const BENCH_PATH: i64 = 250;

/// Output frames for which all [`bench_instances`] stay on their paths.
pub const BENCH_RUN: i64 = 60;

/// Models in each benchmark scene.
pub const BENCH_MODELS: usize = 8;

/// Which benchmark scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BenchSize {
    /// 720×576 YUV 4:2:0, common sizes up to 192×128.
    Pal,
    /// 320×240 Y only, common sizes up to 96×64.
    Qvga,
    /// 1920×1080 YUV 4:2:0, common sizes up to 480×320.
    Hd1080,
}

impl BenchSize {
    /// `(layout, width, height)` of frames.
    pub fn geometry(self) -> (Layout, usize, usize) {
        match self {
            BenchSize::Pal => (Layout::Yuv420, 720, 576),
            BenchSize::Qvga => (Layout::Mono, 320, 240),
            BenchSize::Hd1080 => (Layout::Yuv420, 1920, 1080),
        }
    }

    /// Parse `pal`, `qvga` or `1080p`.
    pub fn parse(s: &str) -> Option<BenchSize> {
        match s {
            "pal" => Some(BenchSize::Pal),
            "qvga" => Some(BenchSize::Qvga),
            "1080p" => Some(BenchSize::Hd1080),
            _ => None,
        }
    }
}

/// Common sizes of the eight models in the PAL scene (halved for QVGA,
/// × 5/2 for 1080p).
const COMMON: [(usize, usize); BENCH_MODELS] = [
    (192, 128),
    (160, 96),
    (128, 96),
    (176, 112),
    (96, 64),
    (144, 96),
    (112, 80),
    (192, 112),
];

/// Far-to-near scale of every lane: the far window is 1/`DEPTH` of the near one.
const DEPTH: f64 = 10.0;

/// The benchmark scene model of `size`, `BENCH_LEVELS` components per model.
pub fn bench_model(size: BenchSize) -> SceneModel {
    let (layout, width, height) = size.geometry();
    // Common sizes × num / den of the PAL ones.
    let (num, den) = match size {
        BenchSize::Pal => (1, 1),
        BenchSize::Qvga => (1, 2),
        BenchSize::Hd1080 => (5, 2),
    };
    let mut rng = Lcg(0x6c616e65_73707274);
    let (wf, hf) = (width as f64, height as f64);

    // Background: a road with lane markings and mild texture.
    let mut background = Frame::filled(layout, width, height, [96, 128, 128]);
    for (p, plane) in background.planes.iter_mut().enumerate() {
        let (pw, _) = layout.plane_size(p, width, height);
        for (i, v) in plane.iter_mut().enumerate() {
            let (x, y) = (i % pw, i / pw);
            let tex = ((x * 5 + y * 11) % 17) as f64 - 8.0 + 3.0 * rng.signed();
            let base = if p == 0 {
                96.0 + 40.0 * y as f64 / pw as f64
            } else {
                128.0
            };
            *v = (base + if p == 0 { tex } else { tex * 0.25 }).clamp(0.0, 255.0) as u8;
        }
    }
    // One lamp post in front of the road (an occluder), 1/90 of the width.
    let post = (width * 5 / 8, width * 5 / 8 + width / 90 + 1);
    let occlusion: Vec<bool> = (0..width * height)
        .map(|i| (post.0..post.1).contains(&(i % width)) && i / width > height / 4)
        .collect();
    for y in 0..height {
        for x in post.0..post.1 {
            if occlusion[y * width + x] {
                background.planes[0][y * width + x] = 50;
            }
        }
    }

    // Perspective: every corner c(t) = vp + (c0 − vp)/(1 + r t), r < 0.
    let vp = (wf / 2.0, hf * 0.05);
    let r = -(1.0 - 1.0 / DEPTH) / NEAR as f64;
    let lanes = [0.21, 0.40, 0.60, 0.79];
    let vehicles = (0..BENCH_MODELS)
        .map(|m| {
            let (cw, ch) = (COMMON[m].0 * num / den, COMMON[m].1 * num / den);
            let vertices = 8;
            let has_shadow = m % 4 != 3;
            let mut v = VehicleModel {
                name: format!("bench-{m}"),
                common: (cw, ch),
                vertices,
                has_shadow,
                t_ref: 0,
                traj: [[0.0; 3]; 4],
                path: (0, BENCH_PATH),
                observed: (0, BENCH_PATH),
                track_first: 0,
                mean: vec![],
                basis: vec![],
                eigenvalues: vec![],
                coeffs: vec![],
                corrections: vec![],
            };
            // Near window (s = DEPTH): common size, bottom 3% above the frame edge.
            let near_cx = lanes[m % 4] * wf;
            let near_y1 = hf * 0.97;
            let near = [
                near_cx - cw as f64 / 2.0,
                near_y1 - ch as f64,
                near_cx + cw as f64 / 2.0,
                near_y1,
            ];
            let vpc = [vp.0, vp.1, vp.0, vp.1];
            for c in 0..4 {
                let c0 = vpc[c] + (near[c] - vpc[c]) / DEPTH;
                v.traj[c] = [vpc[c] * r, c0, r];
            }

            let n = v.elements(layout);
            let mut mean = vec![0f32; n];
            // A car-like octagon in window-normalised coordinates.
            let poly = [
                (0.12, 0.30),
                (0.30, 0.06),
                (0.70, 0.06),
                (0.88, 0.30),
                (0.97, 0.62),
                (0.92, 0.94),
                (0.08, 0.94),
                (0.03, 0.62),
            ];
            for (j, &(x, y)) in poly.iter().enumerate() {
                mean[2 * j] = x;
                mean[2 * j + 1] = y;
            }
            let body = [
                40.0 + 25.0 * m as f64,
                90.0 + 12.0 * m as f64,
                170.0 - 11.0 * m as f64,
            ];
            for (p, &cp) in body.iter().enumerate().take(layout.planes()) {
                let (pw, ph) = layout.plane_size(p, cw, ch);
                for (j, e) in v.plane_range(layout, p).enumerate() {
                    let (x, y) = ((j % pw) as f64 / pw as f64, (j / pw) as f64 / ph as f64);
                    let glass = (0.25..0.45).contains(&y) && (0.2..0.8).contains(&x);
                    let c = if p == 0 {
                        if glass {
                            35.0
                        } else {
                            cp
                        }
                    } else {
                        128.0 + (cp - 128.0) * 0.4
                    };
                    mean[e] = (c + 12.0 * rng.signed()).clamp(0.0, 255.0) as f32;
                }
            }
            if let Some(rr) = v.shadow_range(layout) {
                for (j, e) in rr.enumerate() {
                    let (x, y) = ((j % cw) as f64 / cw as f64, (j / cw) as f64 / ch as f64);
                    let d = ((x - 0.5).powi(2) * 0.6 + (y - 1.0).powi(2)).sqrt();
                    mean[e] = (1.0 - 0.45 * (-d * d * 12.0).exp()) as f32;
                }
            }
            v.mean = mean;
            let sprite_rms = (n as f64).sqrt();
            for c in 0..BENCH_LEVELS {
                let mut b: Vec<f32> = (0..n).map(|_| rng.signed() as f32).collect();
                for (e, x) in b.iter_mut().enumerate() {
                    if e < 2 * vertices {
                        *x *= 0.002;
                    } else if v.shadow_range(layout).is_some_and(|r| r.contains(&e)) {
                        *x *= 0.003;
                    }
                }
                let norm = b.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt() as f32;
                b.iter_mut().for_each(|x| *x /= norm);
                v.basis.push(b);
                v.eigenvalues.push(1e6 / ((c + 1) * (c + 1)) as f64);
            }
            // Coefficients: a few grey levels per component, decaying with k.
            v.coeffs = (0..=BENCH_PATH)
                .map(|f| {
                    (0..BENCH_LEVELS)
                        .map(|c| {
                            let a = 6.0 * sprite_rms / (c + 1) as f64;
                            (a * (f as f64 * 0.07 + 1.3 * c as f64).sin()) as f32
                        })
                        .collect()
                })
                .collect();
            v
        })
        .collect();
    SceneModel {
        layout,
        width,
        height,
        fps: (25, 1),
        source_frames: BENCH_PATH as u32 + 1,
        background,
        occlusion: Some(occlusion),
        vehicles,
        road: None,
        exposure: vec![],
    }
}

/// Source frames per output frame of every benchmark instance: a crawling
/// queue (Q15.16, 0.1), so all of them stay on screen for [`BENCH_RUN`]
/// output frames.
pub const BENCH_SPEED: i32 = 6554;

/// `n` instances spread along the lanes like a queue: instance `i` shows
/// model `i mod 8` on its own lane at a start scale spread uniformly (by the
/// golden ratio, so any `n` mixes them) over 1…9 × the far size — uniform
/// down the screen, far ones small, near ones up to 0.9 × the common size —
/// crawling at [`BENCH_SPEED`]. All `n` are drawn for output frames
/// `0..BENCH_RUN`.
pub fn bench_instances(n: usize) -> Vec<Instance> {
    let r = (1.0 - 1.0 / DEPTH) / NEAR as f64;
    (0..n)
        .map(|i| {
            let u = ((i as f64 + 0.5) * 0.618_033_988_75).fract();
            let s = 1.0 + u * (0.9 * DEPTH - 1.0);
            let t0 = ((1.0 - 1.0 / s) / r * FRAME as f64) as i64;
            let time = TimeMap::new(0, t0, BENCH_SPEED, &[]).expect("no events");
            Instance {
                model: (i % BENCH_MODELS) as u16,
                lane: (i % BENCH_MODELS) as u16,
                time,
                offset: (0, 0),
                placed: None,
            }
        })
        .collect()
}

/// [`bench_instances`] with every second one standing still at its
/// frame-0 place (served by a still cache from its second frame on).
pub fn half_stopped(n: usize) -> Vec<Instance> {
    bench_instances(n)
        .into_iter()
        .enumerate()
        .map(|(i, mut inst)| {
            if i % 2 == 0 {
                let t0 = inst.time.source_time(0).expect("on its path at frame 0");
                inst.time = TimeMap::new(0, t0, 0, &[]).expect("no events");
            }
            inst
        })
        .collect()
}

/// The model with only the first `k` components kept (smaller packs for
/// measuring bytes per vehicle at each `K`).
pub fn truncated(model: &SceneModel, k: usize) -> SceneModel {
    let mut m = model.clone();
    for v in &mut m.vehicles {
        let k = k.min(v.basis.len());
        v.basis.truncate(k);
        v.eigenvalues.truncate(k);
        for c in &mut v.coeffs {
            c.truncate(k);
        }
    }
    m
}
