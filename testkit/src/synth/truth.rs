//! A scene model built directly from the synthetic scene's exact truth —
//! windows, polygons, appearance, shadows — so the renderer can be tested
//! (and the demo shipped) without the analysis.

use super::SynthScene;
use lanesprite::analysis::pca::{choose_k, pca};
use lanesprite::scene::model::{SceneModel, VehicleModel};

/// How the truth model is built.
#[derive(Clone, Copy, Debug)]
pub struct TruthOptions {
    /// Most PCA components per vehicle.
    pub levels: usize,
    /// Largest common width or height.
    pub max_common: usize,
    /// Retained-energy fraction that picks K.
    pub energy: f64,
}

impl Default for TruthOptions {
    fn default() -> Self {
        TruthOptions {
            levels: 20,
            max_common: 128,
            energy: 0.99999,
        }
    }
}

/// The scene model of `scene` from its truth: exact trajectories, the true
/// appearance at every frame of each path (occluded frames included: the
/// truth is known there), PCA per vehicle.
pub fn truth_model(scene: &SynthScene, opts: &TruthOptions) -> SceneModel {
    let layout = scene.params.layout;
    let (w, h) = (scene.params.width, scene.params.height);
    let mut vehicles = Vec::new();
    for (v, veh) in scene.vehicles.iter().enumerate() {
        let (p0, p1) = veh.path;
        // Common size: the largest fully visible window, capped, even.
        let (mut cw, mut ch) = (0f64, 0f64);
        for f in p0.max(0)..=p1.min(scene.params.frames as i64 - 1) {
            if scene.fully_visible(v, f as usize) {
                let win = scene.window(v, f as f64);
                cw = cw.max(win[2] - win[0]);
                ch = ch.max(win[3] - win[1]);
            }
        }
        if cw == 0.0 {
            let win = scene.window(v, veh.t_ref);
            cw = win[2] - win[0];
            ch = win[3] - win[1];
        }
        let s = (opts.max_common as f64 / cw.max(ch)).min(1.0);
        let even = |x: f64| {
            let x = (x * s).round().max(4.0) as usize;
            x + (x & 1)
        };
        let (cw, ch) = (even(cw), even(ch));
        let nv = veh.polygon.len();
        let samples: Vec<Vec<f32>> = (p0..=p1)
            .map(|f| {
                let (app, shadow) = scene.appearance(v, f as f64, cw, ch);
                let mut x: Vec<f32> = veh
                    .polygon
                    .iter()
                    .flat_map(|q| [q[0] as f32, q[1] as f32])
                    .collect();
                for plane in &app.planes {
                    x.extend(plane.iter().map(|&b| b as f32));
                }
                x.extend(shadow);
                x
            })
            .collect();
        let n = samples[0].len();
        let mut weights = vec![1.0f32; n];
        weights[..2 * nv]
            .iter_mut()
            .for_each(|x| *x = 4.0 * cw as f32);
        weights[n - cw * ch..].iter_mut().for_each(|x| *x = 64.0);
        let p = pca(&samples, &weights, opts.levels).expect("truth samples are finite");
        let k = choose_k(&p.eigenvalues, opts.energy, opts.levels).min(p.basis.len());
        // Integer time origin: t = t' + d with d = t_ref_int − t_ref.
        let t_ref = veh.t_ref.round();
        let d = t_ref - veh.t_ref;
        let traj = veh.traj.map(|[pp, q, r]| {
            let den = 1.0 + r * d;
            [pp / den, (q + pp * d) / den, r / den]
        });
        vehicles.push(VehicleModel {
            name: veh.name.clone(),
            common: (cw, ch),
            vertices: nv,
            has_shadow: true,
            t_ref: t_ref as i64,
            traj,
            path: (p0, p1),
            observed: (p0, p1),
            track_first: p0,
            mean: p.mean,
            basis: p.basis[..k].to_vec(),
            eigenvalues: p.eigenvalues[..k].to_vec(),
            coeffs: p.coeffs.iter().map(|c| c[..k].to_vec()).collect(),
            corrections: vec![],
        });
    }
    SceneModel {
        layout,
        width: w,
        height: h,
        fps: scene.fps,
        source_frames: scene.params.frames as u32,
        background: scene.background.clone(),
        occlusion: Some(scene.occluder.clone()),
        vehicles,
        road: None,
        exposure: vec![],
    }
}
