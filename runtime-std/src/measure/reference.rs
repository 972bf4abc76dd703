//! The floating-point reference renderer: the core's maths in `f64` on the
//! unquantised [`SceneModel`], with exact-area polygon coverage and
//! continuous resampling fractions. Tests and the accuracy benchmarks measure
//! the fixed-point core against it.

use crate::fixed::{SourceTime, Q16};
use crate::io::Frame;
use crate::scene::model::{SceneModel, VehicleModel};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;

/// Shadow ratios are clamped to `[0, SHADOW_MAX]` as in the core (Q2.13 i16).
const SHADOW_MAX: f64 = 32767.0 / 8192.0;

/// Render output frame `frame` of `instances` over the model's background.
pub fn render(
    model: &SceneModel,
    instances: &[Instance],
    frame: u64,
    levels: usize,
    resample: Resample,
) -> Frame {
    let mut out = model.background.clone();
    render_onto(model, instances, frame, levels, resample, &mut out);
    out
}

/// A frame's brightness planes (luma, or every RGB channel) multiplied by
/// the exposure `gain`, rounded and clamped: a replay drawn at the
/// camera's exposure of its source frame.
pub fn expose(frame: &mut Frame, gain: f64) {
    let planes = if frame.layout == crate::io::Layout::Rgb {
        3
    } else {
        1
    };
    for p in frame.planes.iter_mut().take(planes) {
        for v in p.iter_mut() {
            *v = (*v as f64 * gain).round().clamp(0.0, 255.0) as u8;
        }
    }
}

/// Where an instance is: window and model time, as `lanesprite_core::render::place`.
pub fn place(model: &SceneModel, inst: &Instance, frame: u64) -> Option<([f64; 4], f64)> {
    let lane = model.vehicles.get(inst.lane as usize)?;
    let vm = model.vehicles.get(inst.model as usize)?;
    let t = inst.time.source_time(frame)?;
    let (p0, p1) = (lane.path.0 << 16, lane.path.1 << 16);
    if t < p0 || t > p1 {
        return None;
    }
    let tf = SourceTime(t).frames();
    let mut w = lane.window(tf)?;
    let mt = if inst.model == inst.lane {
        tf
    } else {
        let span = (lane.path.1 - lane.path.0).max(1) as f64;
        vm.path.0 as f64 + (tf - lane.path.0 as f64) * (vm.path.1 - vm.path.0) as f64 / span
    };
    // The model's registration: where its sprite sits against the window.
    let c = vm.correction_at(mt);
    let (dx, dy) = (Q16(inst.offset.0).to_f64(), Q16(inst.offset.1).to_f64());
    w[0] += dx + c[0];
    w[2] += dx + c[2];
    w[1] += dy + c[1];
    w[3] += dy + c[3];
    if !(w[2] > w[0] && w[3] > w[1] && w[2] > 0.0 && w[3] > 0.0)
        || w[0] >= model.width as f64
        || w[1] >= model.height as f64
    {
        return None;
    }
    Some((w, mt))
}

/// Render onto `out` (a base frame of the model's geometry).
pub fn render_onto(
    model: &SceneModel,
    instances: &[Instance],
    frame: u64,
    levels: usize,
    resample: Resample,
    out: &mut Frame,
) {
    let mut order: Vec<(f64, usize, [f64; 4], f64)> = instances
        .iter()
        .enumerate()
        .filter_map(|(i, inst)| place(model, inst, frame).map(|(w, mt)| (w[3], i, w, mt)))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for (_, i, win, mt) in order {
        draw(
            model,
            instances[i].model as usize,
            win,
            mt,
            levels,
            resample,
            out,
        );
    }
}

fn kernel(resample: Resample, s: f64) -> Vec<(i64, f64)> {
    match resample {
        Resample::Nearest => vec![((s + 0.5).floor() as i64, 1.0)],
        Resample::Bilinear => {
            let i = s.floor();
            let f = s - i;
            vec![(i as i64, 1.0 - f), (i as i64 + 1, f)]
        }
        Resample::Bicubic => {
            let i = s.floor();
            let f = s - i;
            let w0 = (-f * f * f + 2.0 * f * f - f) / 2.0;
            let w1 = (3.0 * f * f * f - 5.0 * f * f + 2.0) / 2.0;
            let w2 = (-3.0 * f * f * f + 4.0 * f * f + f) / 2.0;
            let w3 = (f * f * f - f * f) / 2.0;
            let i = i as i64;
            vec![(i - 1, w0), (i, w1), (i + 1, w2), (i + 2, w3)]
        }
    }
}

fn sample(img: &[f64], w: usize, h: usize, sx: f64, sy: f64, resample: Resample) -> f64 {
    let kx = kernel(resample, sx);
    let ky = kernel(resample, sy);
    let mut acc = 0.0;
    for &(j, wy) in &ky {
        let r = j.clamp(0, h as i64 - 1) as usize;
        let mut hsum = 0.0;
        for &(i, wx) in &kx {
            let c = i.clamp(0, w as i64 - 1) as usize;
            hsum += img[r * w + c] * wx;
        }
        acc += hsum * wy;
    }
    acc
}

/// Exact area of `poly` inside the unit pixel square at `(x, y)`.
pub fn pixel_coverage(poly: &[[f64; 2]], x: f64, y: f64) -> f64 {
    let mut p: Vec<[f64; 2]> = poly.to_vec();
    let clip = |p: Vec<[f64; 2]>, inside: &dyn Fn([f64; 2]) -> f64| -> Vec<[f64; 2]> {
        let mut out = Vec::with_capacity(p.len() + 4);
        for i in 0..p.len() {
            let a = p[i];
            let b = p[(i + 1) % p.len()];
            let (da, db) = (inside(a), inside(b));
            if da >= 0.0 {
                out.push(a);
            }
            if (da >= 0.0) != (db >= 0.0) {
                let t = da / (da - db);
                out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
            }
        }
        out
    };
    p = clip(p, &|q| q[0] - x);
    p = clip(p, &|q| x + 1.0 - q[0]);
    p = clip(p, &|q| q[1] - y);
    p = clip(p, &|q| y + 1.0 - q[1]);
    let mut a = 0.0;
    for i in 0..p.len() {
        let (u, v) = (p[i], p[(i + 1) % p.len()]);
        a += u[0] * v[1] - v[0] * u[1];
    }
    (a / 2.0).abs().min(1.0)
}

fn draw(
    model: &SceneModel,
    v: usize,
    win: [f64; 4],
    t: f64,
    levels: usize,
    resample: Resample,
    out: &mut Frame,
) {
    let vm = &model.vehicles[v];
    let c = vm.coeffs_at(t, levels);
    let rec = vm.reconstruct(&c);
    draw_vector(model, vm, &rec, win, resample, out);
}

/// Draw one appearance vector `rec` of `vm` (polygon, sprite planes, shadow
/// map, real units) at window `win` onto `out`, as the core composites it:
/// the last step of [`render`], for measuring a vector that did not come
/// from the PCA (a frame's own sample, say).
pub fn draw_vector(
    model: &SceneModel,
    vm: &VehicleModel,
    rec: &[f64],
    win: [f64; 4],
    resample: Resample,
    out: &mut Frame,
) {
    let layout = model.layout;
    let (cw, ch) = vm.common;
    for p in 0..layout.planes() {
        let scale = (1u32 << layout.shift(p)) as f64;
        let (pw, ph) = layout.plane_size(p, model.width, model.height);
        let (x0, y0) = (win[0] / scale, win[1] / scale);
        let (ww, wh) = ((win[2] - win[0]) / scale, (win[3] - win[1]) / scale);
        let poly: Vec<[f64; 2]> = (0..vm.vertices)
            .map(|j| [x0 + rec[2 * j] * ww, y0 + rec[2 * j + 1] * wh])
            .collect();
        let (sw, sh) = layout.plane_size(p, cw, ch);
        let sprite: Vec<f64> = rec[vm.plane_range(layout, p)]
            .iter()
            .map(|&s| s.clamp(0.0, 255.0))
            .collect();
        let shadow: Option<Vec<f64>> = if layout.shadowed(p) {
            vm.shadow_range(layout)
                .map(|r| rec[r].iter().map(|&s| s.clamp(0.0, SHADOW_MAX)).collect())
        } else {
            None
        };
        let cx0 = x0.floor().max(0.0) as usize;
        let cx1 = ((x0 + ww).ceil().min(pw as f64)).max(0.0) as usize;
        let cy0 = y0.floor().max(0.0) as usize;
        let cy1 = ((y0 + wh).ceil().min(ph as f64)).max(0.0) as usize;
        for y in cy0..cy1 {
            let sy = (y as f64 + 0.5 - y0) * sh as f64 / wh - 0.5;
            for x in cx0..cx1 {
                let (lx, ly) = (x << layout.shift(p), y << layout.shift(p));
                if model
                    .occlusion
                    .as_ref()
                    .is_some_and(|o| o[ly * model.width + lx])
                {
                    continue;
                }
                let sx = (x as f64 + 0.5 - x0) * sw as f64 / ww - 0.5;
                let a = pixel_coverage(&poly, x as f64, y as f64);
                let px = &mut out.planes[p][y * pw + x];
                let mut under = *px as f64;
                if let Some(s) = &shadow {
                    under = (under * sample(s, sw, sh, sx, sy, resample).clamp(0.0, SHADOW_MAX))
                        .min(255.0);
                }
                let val = if a > 0.0 {
                    let s = sample(&sprite, sw, sh, sx, sy, resample).clamp(0.0, 255.0);
                    s * a + under * (1.0 - a)
                } else {
                    under
                };
                *px = val.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
}
