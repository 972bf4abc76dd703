//! A tiny deterministic scene model for tests: small enough that a pack of it
//! can be truncated at every byte and flipped at every byte in a test, yet
//! with every feature the format has (shadow, occlusion, perspective,
//! several components, vehicles entering and leaving).

use lanesprite::io::{Frame, Layout};
use lanesprite::scene::model::{SceneModel, VehicleModel};

pub use lanesprite::scenario::rng::Lcg;

/// A `width × height` scene with `vehicles` vehicles of `k` components each.
pub fn toy_scene(
    layout: Layout,
    width: usize,
    height: usize,
    vehicles: usize,
    k: usize,
    seed: u64,
) -> SceneModel {
    let mut rng = Lcg(seed);
    let mut background = Frame::filled(layout, width, height, [90, 128, 128]);
    for (p, plane) in background.planes.iter_mut().enumerate() {
        let (pw, _) = layout.plane_size(p, width, height);
        for (i, v) in plane.iter_mut().enumerate() {
            let (x, y) = (i % pw, i / pw);
            *v = (*v as i32 + ((x * 7 + y * 13) % 23) as i32 - 11 + (rng.signed() * 4.0) as i32)
                .clamp(0, 255) as u8;
        }
    }
    // An occluder band (a gantry) across the frame.
    let band = (height * 2 / 5, height * 2 / 5 + height / 10 + 1);
    let occlusion: Vec<bool> = (0..width * height)
        .map(|i| (band.0..band.1).contains(&(i / width)))
        .collect();
    for (p, plane) in background.planes.iter_mut().enumerate() {
        let (pw, ph) = layout.plane_size(p, width, height);
        let s = layout.shift(p);
        for y in 0..ph {
            for x in 0..pw {
                if occlusion[(y << s).min(height - 1) * width + (x << s).min(width - 1)] {
                    plane[y * pw + x] = if p == 0 { 40 } else { 120 };
                }
            }
        }
    }
    let frames = 60i64;
    let vehicles = (0..vehicles)
        .map(|i| {
            let (cw, ch) = (12 + 2 * (i % 3), 8 + 2 * (i % 2));
            let vertices = 5 + i % 3;
            let has_shadow = i % 2 == 0;
            let mut v = VehicleModel {
                name: format!("toy-{i}"),
                common: (cw, ch),
                vertices,
                has_shadow,
                t_ref: 0,
                traj: [[0.0; 3]; 4],
                path: (0, frames - 1),
                observed: (5, frames - 6),
                track_first: 0,
                mean: vec![],
                basis: vec![],
                eigenvalues: vec![],
                coeffs: vec![],
                corrections: vec![],
            };
            // Approaching traffic: each corner moves away from the vanishing
            // point `vp` as the depth shrinks, c(t) = vp + (c0 - vp)/(1 + r t),
            // i.e. p = vp·r, q = c0 with r < 0.
            let vp = (width as f64 / 2.0, -(height as f64) / 4.0);
            let r = -0.011 - 0.001 * (i % 3) as f64;
            let lane = (i % 3) as f64 - 1.0;
            let (sw, sh) = (4.0 + (i % 2) as f64, 3.0 + (i % 3) as f64 * 0.5);
            let cx = vp.0 + lane * 5.0 + 0.3 * i as f64;
            let cy = vp.1 + 7.0 + 0.7 * i as f64;
            let c0 = [cx - sw, cy - sh, cx + sw, cy + sh];
            let vpc = [vp.0, vp.1, vp.0, vp.1];
            for c in 0..4 {
                v.traj[c] = [vpc[c] * r, c0[c], r];
            }
            let n = v.elements(layout);
            let mut mean = vec![0f32; n];
            for j in 0..vertices {
                let a = std::f64::consts::TAU * j as f64 / vertices as f64;
                mean[2 * j] = (0.5 + 0.4 * a.cos()) as f32;
                mean[2 * j + 1] = (0.55 + 0.4 * a.sin()) as f32;
            }
            let color = [
                60.0 + 40.0 * i as f64,
                100.0 + 20.0 * i as f64,
                160.0 - 30.0 * i as f64,
            ];
            for (p, &cp) in color.iter().enumerate().take(layout.planes()) {
                let c = if layout == Layout::Yuv420 && p > 0 {
                    128.0 + (cp - 128.0) * 0.5
                } else {
                    cp
                };
                for e in v.plane_range(layout, p) {
                    mean[e] = (c + 30.0 * rng.signed()).clamp(0.0, 255.0) as f32;
                }
            }
            if let Some(r) = v.shadow_range(layout) {
                for (j, e) in r.enumerate() {
                    let (x, y) = ((j % cw) as f64 / cw as f64, (j / cw) as f64 / ch as f64);
                    let d = ((x - 0.5).powi(2) + (y - 0.9).powi(2)).sqrt();
                    mean[e] = (1.0 - 0.5 * (-d * d * 20.0).exp()) as f32;
                }
            }
            v.mean = mean;
            for c in 0..k {
                let mut b: Vec<f32> = (0..n).map(|_| rng.signed() as f32).collect();
                // Keep the polygon and shadow components small.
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
                v.eigenvalues.push(1000.0 / (c + 1) as f64);
            }
            v.coeffs = (0..frames)
                .map(|f| {
                    (0..k)
                        .map(|c| {
                            (120.0 / (c + 1) as f64 * (f as f64 * 0.2 + c as f64).sin()) as f32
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
        fps: (30, 1),
        source_frames: frames as u32,
        background,
        occlusion: Some(occlusion),
        vehicles,
        road: None,
        exposure: vec![],
    }
}
