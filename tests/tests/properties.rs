//! Property tests (proptest) of the numerical core against f64 models, and of
//! the runtime's writer and renderer over random scenes. Case counts are set
//! per property (`cases`); the whole file runs in well under a minute in
//! release. Stated bounds:
//!
//! - `Rational::eval` (Q15.16 result of Q15.16 `p`, `q`, Q1.30 `r`, Q47.16
//!   `t`): within `1 LSB + |x| · 2^-30 / d` of the f64 rational, where `d =
//!   1 + r·t` (the denominator is truncated to Q1.30); `None` exactly where
//!   `d < MIN_DENOMINATOR` (to the same 2^-30); clamped to ±COORD_LIMIT. With
//!   `r = 0` within ½ LSB.
//! - `mul_q16`, `div_q16`, `round_shift*`: within ½ LSB of the f64 value or
//!   saturated.
//! - `coverage_row` summed over rows: within `Σ|Δx| / 16 + touched / 512`
//!   px² of the shoelace area (16 sub-scanlines: about 1/16 px of area per px
//!   of an edge's horizontal extent, plus ½/256 alpha rounding a pixel).
//! - Fits of exact rational data recover the windows to 1e-6 px.

#![allow(clippy::needless_range_loop)] // the four window coordinates, side by side

use lanesprite::analysis::trajectory_fit::{fit_independent, fit_joint, TimedWindow};
use lanesprite::io::Layout;
use lanesprite::scene::model::SceneModel;
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::fixed::{
    div_q16, div_round_i128, mul_q16, round_shift, round_shift_i64, sat_u8, Time,
};
use lanesprite_core::pack::{ScenePack, MIN_DENOMINATOR};
use lanesprite_core::raster::coverage_row;
use lanesprite_core::render::{place, render_frame, scratch_words, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::{Instance, TimeMap};
use lanesprite_core::trajectory::{Rational, COORD_LIMIT};
use lanesprite_testkit::render_core;
use lanesprite_testkit::toy::toy_scene;
use proptest::prelude::*;

const Q16: f64 = 65536.0;
const Q30: f64 = (1u64 << 30) as f64;

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// Checks `Rational::eval` at `t` against the f64 rational.
fn check_eval(rat: Rational, t: Time) -> Result<(), TestCaseError> {
    let (p, q, r, tf) = (
        rat.p as f64 / Q16,
        rat.q as f64 / Q16,
        rat.r as f64 / Q30,
        t as f64 / Q16,
    );
    let d = 1.0 + r * tf;
    let dmin = MIN_DENOMINATOR as f64 / Q30;
    let slack = 2.0 / Q30 + d.abs() * 1e-15;
    match rat.eval(t) {
        None => prop_assert!(d < dmin + slack, "None at d = {d}"),
        Some(x) => {
            prop_assert!(d >= dmin - slack, "Some at d = {d} below the guard");
            prop_assert!((x as i64).abs() <= COORD_LIMIT);
            let exact = (p * tf + q) / d * Q16; // Q16 units
            let limit = COORD_LIMIT as f64;
            let bound = 1.0 + exact.abs() * (1.0 / Q30) / d + exact.abs() * 1e-12;
            if exact.abs() <= limit - bound {
                prop_assert!(
                    (x as f64 - exact).abs() <= bound,
                    "x = {x}, exact = {exact}, bound {bound}"
                );
            } else if exact.abs() >= limit + bound {
                prop_assert_eq!(x as i64, exact.signum() as i64 * COORD_LIMIT, "clamped");
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(cfg(1000))]

    #[test]
    fn rational_eval_matches_f64(
        p in any::<i32>(), q in any::<i32>(), r in any::<i32>(),
        t in -(1i64 << 41)..(1i64 << 41),
    ) {
        check_eval(Rational { p, q, r }, t)?;
    }

    #[test]
    fn rational_eval_in_the_usual_ranges(
        p in -(200 << 16)..(200i32 << 16), q in -(5000 << 16)..(5000i32 << 16),
        r in -(1i32 << 25)..(1i32 << 25), t in -(5000i64 << 16)..(5000i64 << 16),
    ) {
        check_eval(Rational { p, q, r }, t)?;
    }

    /// Times within a few 1/1024 of the pole `t = -1/r`, both sides.
    #[test]
    fn rational_eval_near_the_pole(
        p in any::<i32>(), q in any::<i32>(),
        r in prop_oneof![(1i32 << 18)..i32::MAX, i32::MIN..-(1i32 << 18)],
        dd in -8.0f64..8.0,
    ) {
        // d(t) = 1 + r t = dd / 1024  →  t = (dd/1024 - 1) / r
        let rf = r as f64 / Q30;
        let t = ((dd / 1024.0 - 1.0) / rf * Q16).round() as i64;
        check_eval(Rational { p, q, r }, t)?;
    }

    #[test]
    fn rational_without_perspective_is_within_half_an_lsb(
        p in any::<i32>(), q in any::<i32>(), t in -(1i64 << 41)..(1i64 << 41),
    ) {
        let x = Rational { p, q, r: 0 }.eval(t).unwrap() as f64;
        let exact = p as f64 * t as f64 / Q16 + q as f64;
        let limit = COORD_LIMIT as f64;
        if exact.abs() < limit {
            prop_assert!((x - exact).abs() <= 0.5 + exact.abs() * 1e-15, "{x} vs {exact}");
        } else {
            prop_assert_eq!(x, exact.signum() * limit);
        }
    }

    #[test]
    fn mul_q16_within_half_an_lsb(a in any::<i32>(), b in any::<i32>()) {
        let exact = a as f64 * b as f64 / Q16;
        let got = mul_q16(a, b) as f64;
        if exact > i32::MAX as f64 {
            prop_assert_eq!(got, i32::MAX as f64);
        } else if exact < i32::MIN as f64 {
            prop_assert_eq!(got, i32::MIN as f64);
        } else {
            prop_assert!((got - exact).abs() <= 0.5 + exact.abs() * 1e-15, "{a}*{b}: {got} vs {exact}");
        }
    }

    #[test]
    fn div_q16_within_half_an_lsb(a in any::<i32>(), b in any::<i32>()) {
        match div_q16(a, b) {
            None => prop_assert_eq!(b, 0),
            Some(got) => {
                let exact = a as f64 * Q16 / b as f64;
                let got = got as f64;
                if exact > i32::MAX as f64 {
                    prop_assert_eq!(got, i32::MAX as f64);
                } else if exact < i32::MIN as f64 {
                    prop_assert_eq!(got, i32::MIN as f64);
                } else {
                    prop_assert!((got - exact).abs() <= 0.5 + exact.abs() * 1e-15, "{a}/{b}: {got} vs {exact}");
                }
            }
        }
    }

    #[test]
    fn rounding_shifts_round_to_nearest_ties_up(
        v in -(1i64 << 61)..(1i64 << 61), s in 1u32..=60,
        v32 in -(1i32 << 29)..(1i32 << 29), s32 in 1u32..=29,
        n in any::<i64>(), d in 1i64..i64::MAX,
    ) {
        let exact = v as f64 / (1u64 << s) as f64;
        let got = round_shift_i64(v, s) as f64;
        prop_assert!((got - exact).abs() <= 0.5 + exact.abs() * 1e-15);
        // Ties go up (exactly representable in the integer domain).
        let tie = (v >> s << s) + (1 << (s - 1));
        prop_assert_eq!(round_shift_i64(tie, s), (v >> s) + 1);
        let e32 = v32 as f64 / (1u64 << s32) as f64;
        prop_assert!((round_shift(v32, s32) as f64 - e32).abs() <= 0.5);
        let q = div_round_i128(n as i128, d as i128) as f64;
        prop_assert!((q - n as f64 / d as f64).abs() <= 0.5 + (n as f64 / d as f64).abs() * 1e-15 + 1e-9);
        prop_assert_eq!(sat_u8(v32) as i32, v32.clamp(0, 255));
    }
}

/// A simple (star-shaped) polygon: vertices by increasing angle around a
/// centre, Q16 px.
fn star(cx: f64, cy: f64, radii: &[(f64, f64)]) -> Vec<(i32, i32)> {
    let n = radii.len();
    radii
        .iter()
        .enumerate()
        .map(|(i, &(r, jitter))| {
            let a = std::f64::consts::TAU * (i as f64 + 0.8 * jitter) / n as f64;
            (
                ((cx + r * a.cos()) * Q16).round() as i32,
                ((cy + r * a.sin()) * Q16).round() as i32,
            )
        })
        .collect()
}

proptest! {
    #![proptest_config(cfg(500))]

    #[test]
    fn coverage_sums_to_the_shoelace_area(
        cx in -5.0f64..45.0, cy in -5.0f64..35.0,
        radii in prop::collection::vec((0.2f64..20.0, 0.0f64..1.0), 3..=16),
    ) {
        let poly = star(cx, cy, &radii);
        let xs: Vec<f64> = poly.iter().map(|v| v.0 as f64 / Q16).collect();
        let ys: Vec<f64> = poly.iter().map(|v| v.1 as f64 / Q16).collect();
        let n = poly.len();
        let area = 0.5 * (0..n).map(|i| {
            let j = (i + 1) % n;
            xs[i] * ys[j] - xs[j] * ys[i]
        }).sum::<f64>().abs();
        let dx: f64 = (0..n).map(|i| (xs[(i + 1) % n] - xs[i]).abs()).sum();
        let x0 = xs.iter().cloned().fold(f64::INFINITY, f64::min).floor() as i64 - 1;
        let x1 = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil() as i64 + 1;
        let y0 = ys.iter().cloned().fold(f64::INFINITY, f64::min).floor() as i64 - 1;
        let y1 = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max).ceil() as i64 + 1;
        let mut row = vec![0i32; (x1 - x0) as usize];
        let (mut total, mut touched) = (0i64, 0usize);
        for y in y0..y1 {
            coverage_row(&poly, y, x0, &mut row);
            for &a in &row {
                prop_assert!((0..=256).contains(&a));
                total += a as i64;
                touched += (a != 0) as usize;
            }
        }
        let got = total as f64 / 256.0;
        let tol = dx / 16.0 + touched as f64 / 512.0 + 1e-6;
        prop_assert!((got - area).abs() <= tol, "coverage {got}, shoelace {area}, tolerance {tol}");
    }
}

/// Exact windows of a rational trajectory with a shared denominator.
fn windows(num: &[(f64, f64); 4], r: f64, t: f64) -> [f64; 4] {
    std::array::from_fn(|c| (num[c].0 * t + num[c].1) / (1.0 + r * t))
}

proptest! {
    #![proptest_config(cfg(256))]

    #[test]
    fn fits_recover_exact_rational_windows(
        x0 in 0.0f64..300.0, y0 in 0.0f64..200.0, w in 5.0f64..80.0, h in 5.0f64..60.0,
        vx in -3.0f64..3.0, vy in -3.0f64..3.0, dw in -0.1f64..0.1, dh in -0.1f64..0.1,
        r in prop_oneof![Just(0.0), -0.01f64..0.01],
        frames in prop::collection::btree_set(0u32..200, 3..8),
    ) {
        let num = [(vx, x0), (vy, y0), (vx + dw, x0 + w), (vy + dh, y0 + h)];
        let frames: Vec<f64> = frames.into_iter().map(f64::from).collect();
        let (t0, t1) = (frames[0], frames[frames.len() - 1]);
        // Keep the pole well away and the windows non-degenerate on the keys.
        prop_assume!((1.0 + r * t0).min(1.0 + r * t1) > 0.2);
        let keys: Vec<TimedWindow> = frames.iter().map(|&t| TimedWindow { t, window: windows(&num, r, t) }).collect();
        prop_assume!(keys.iter().all(|k| k.window[2] > k.window[0] + 1.0 && k.window[3] > k.window[1] + 1.0));
        let joint = fit_joint(&keys, (t0, t1), 5).expect("joint fit");
        for t in (t0 as i64..=t1 as i64).map(|f| f as f64) {
            let want = windows(&num, r, t);
            let got = joint.window(t).expect("no pole on the path");
            for c in 0..4 {
                prop_assert!((got[c] - want[c]).abs() <= 1e-6 * (1.0 + want[c].abs()),
                    "joint t={t} c={c}: {} vs {}", got[c], want[c]);
            }
        }
        prop_assert!(joint.rms_residual < 1e-6);
        // The independent fit on three keys is exact per coordinate.
        let three = [keys[0], keys[keys.len() / 2], keys[keys.len() - 1]];
        let ind = fit_independent(&three, (t0, t1)).expect("independent fit");
        for k in &three {
            let got = ind.window(k.t).expect("defined at the keys");
            for c in 0..4 {
                prop_assert!((got[c] - k.window[c]).abs() <= 1e-6 * (1.0 + k.window[c].abs()),
                    "independent t={} c={c}: {} vs {}", k.t, got[c], k.window[c]);
            }
        }
    }
}

fn layout_of(i: u8) -> Layout {
    [Layout::Mono, Layout::Yuv420, Layout::Rgb][i as usize % 3]
}

fn resample_of(i: u8) -> Resample {
    [Resample::Nearest, Resample::Bilinear, Resample::Bicubic][i as usize % 3]
}

fn toy(layout: u8, w: usize, h: usize, n: usize, k: usize, seed: u64) -> SceneModel {
    toy_scene(layout_of(layout), w, h, n, k, seed)
}

proptest! {
    #![proptest_config(cfg(1000))]

    #[test]
    fn bands_equal_the_whole_frame(
        layout in 0u8..3, w in 8usize..48, h in 6usize..40, n in 1usize..4, k in 0usize..4,
        seed in any::<u64>(), frame in 0u64..64, band in 1usize..16,
        levels in prop_oneof![0usize..6, Just(usize::MAX)], resample in 0u8..3,
    ) {
        let bytes = pack_bytes(&toy(layout, w, h, n, k, seed), Precision::I16).unwrap();
        let pack = ScenePack::parse(&bytes).unwrap();
        let inst: Vec<Instance> = (0..n as u16).map(|v| Instance::replay(v, 0, 0)).collect();
        let opts = RenderOptions { levels, resample: resample_of(resample), ..RenderOptions::default() };
        let mut whole = vec![0u8; pack.layout().frame_bytes(w, h)];
        let mut scratch = vec![0i32; scratch_words(&pack)];
        render_frame(&pack, &inst, frame, &opts, &mut whole, &mut scratch).unwrap();
        prop_assert_eq!(render_core(&pack, &inst, frame, &opts, band), whole);
    }

    #[test]
    fn pack_round_trip_reads_back_every_field(
        layout in 0u8..3, w in 8usize..40, h in 6usize..32, n in 1usize..4, k in 0usize..5,
        seed in any::<u64>(), i8_basis in any::<bool>(), fps in (1u32..100_000, 1u32..1001),
        source_frames in any::<u32>(), occlusion in any::<bool>(),
        names in prop::collection::vec("[a-z0-9é-]{1,12}", 4),
        t_ref in -15i64..1000, // toy poles are ≥ 76 frames past t_ref; its path ends at 59
        exposure in any::<bool>(), corrected in any::<bool>(),
    ) {
        let mut m = toy(layout, w, h, n, k, seed);
        m.fps = fps;
        // An exposure track has a gain per input frame.
        let source_frames = if exposure { source_frames % 300 } else { source_frames };
        m.source_frames = source_frames;
        if exposure {
            m.exposure = (0..source_frames).map(|f| (f % 17) as f32 * 0.21).collect();
        }
        if corrected {
            for v in m.vehicles.iter_mut() {
                v.corrections = (0..v.coeffs.len())
                    .map(|f| std::array::from_fn(|c| ((f * 7 + c * 3) % 23) as f32 * 0.13 - 1.4))
                    .collect();
            }
        }
        if !occlusion {
            m.occlusion = None;
        }
        for (v, name) in m.vehicles.iter_mut().zip(&names) {
            v.name = name.clone();
            v.t_ref = t_ref;
        }
        prop_assume!(names[..n].iter().collect::<std::collections::HashSet<_>>().len() == n);
        let precision = if i8_basis { Precision::I8 } else { Precision::I16 };
        let bytes = pack_bytes(&m, precision).unwrap();
        let pack = ScenePack::parse(&bytes).unwrap();
        prop_assert_eq!((pack.layout(), pack.width(), pack.height()), (m.layout, w, h));
        prop_assert_eq!(pack.fps(), fps);
        prop_assert_eq!(pack.source_frames(), source_frames);
        prop_assert_eq!(pack.vehicle_count(), n);
        for p in 0..m.layout.planes() {
            prop_assert_eq!(pack.background(p), &m.background.planes[p][..]);
        }
        prop_assert_eq!(pack.has_occlusion(), occlusion);
        prop_assert_eq!(pack.exposure(0).is_some(), exposure && source_frames > 0);
        for (f, &g) in m.exposure.iter().enumerate() {
            let want = (g as f64 * 8192.0).round().min(32767.0);
            prop_assert_eq!(pack.exposure(f as u64).map(f64::from), Some(want));
        }
        prop_assert_eq!(pack.exposure(u64::from(source_frames)), None);
        if let Some(map) = &m.occlusion {
            for y in 0..h {
                for x in 0..w {
                    prop_assert_eq!(pack.is_static(x, y), map[y * w + x]);
                }
            }
        }
        let (qmax, gain) = if i8_basis { (127.0, 128.0) } else { (32767.0, 32768.0) };
        for (i, v) in m.vehicles.iter().enumerate() {
            let pv = pack.vehicle(i).unwrap();
            prop_assert_eq!(pv.name(), v.name.as_str());
            prop_assert_eq!(pack.find(&v.name), Some(i));
            prop_assert_eq!(pv.common_size(), v.common);
            prop_assert_eq!(pv.vertices(), v.vertices);
            prop_assert_eq!(pv.components(), k);
            prop_assert_eq!(pv.has_shadow(), v.has_shadow);
            prop_assert_eq!(pv.basis_is_i8(), i8_basis);
            prop_assert_eq!(pv.path(), v.path);
            prop_assert_eq!(pv.observed(), v.observed);
            prop_assert_eq!(pv.track_range(), (v.track_first, v.coeffs.len()));
            prop_assert_eq!(pv.has_corrections(), corrected);
            for (f, c) in v.corrections.iter().enumerate() {
                let at = pv.correction_at((v.track_first + f as i64) << 16);
                for e in 0..4 {
                    let want = (c[e] as f64 * 256.0).round();
                    prop_assert_eq!(pv.correction(f, e) as f64, want);
                    prop_assert_eq!(at[e] as f64, want * 256.0);
                }
            }
            let tr = pv.trajectory();
            prop_assert_eq!(tr.t_ref, t_ref << 16);
            for c in 0..4 {
                let [p, q, r] = v.traj[c];
                let got = tr.coords[c];
                prop_assert!((got.p as f64 / Q16 - p).abs() <= 0.5 / Q16);
                prop_assert!((got.q as f64 / Q16 - q).abs() <= 0.5 / Q16);
                prop_assert!((got.r as f64 / Q30 - r).abs() <= 0.5 / Q30);
            }
            let units: Vec<f64> = (0..v.elements(m.layout))
                .map(|e| match v.kind(m.layout, e) {
                    lanesprite::scene::model::PartKind::Sprite => 128.0,
                    _ => 8192.0,
                })
                .collect();
            prop_assert_eq!(pv.elements(), units.len());
            for (e, &mean) in v.mean.iter().enumerate() {
                let want = (mean as f64 * units[e]).clamp(-32768.0, 32767.0);
                prop_assert!((pv.mean(e) as f64 - want).abs() <= 0.5, "mean {e}");
            }
            for kk in 0..k {
                let beta = pv.scale(kk) as f64;
                prop_assert_eq!(pv.eigenvalue(kk), v.eigenvalues[kk] as f32);
                for (e, &b) in v.basis[kk].iter().enumerate() {
                    let stored = pv.basis(kk, e) as f64;
                    prop_assert!(stored.abs() <= qmax);
                    // Quantised to ½ step of the component's scale (f32 scale: + rel. 1e-6).
                    let want = b as f64 * units[e];
                    prop_assert!((stored * beta - want).abs() <= beta * (0.5 + 1e-6 * qmax) + 1e-9,
                        "basis {kk},{e}: {} vs {want}", stored * beta);
                }
                for (f, c) in v.coeffs.iter().enumerate() {
                    let want = c[kk] as f64 * beta * gain;
                    let got = pv.weight(f, kk) as f64;
                    // Rounded, saturated to i16 (the f32 scale read back: + rel. 1e-6).
                    let sat = want.clamp(-32768.0, 32767.0);
                    prop_assert!((got - sat).abs() <= 0.5 + want.abs() * 1e-6, "weight {f},{kk}: {got} vs {want}");
                }
            }
        }
    }

    /// Random instances — any model and lane, any start, source time and
    /// speeds (reversing, stopped, huge), offsets far off screen, windows
    /// huge and tiny from random trajectories, any K — render without error,
    /// and every luma pixel outside all placed windows keeps its background.
    #[test]
    fn random_instances_render_and_touch_only_their_windows(
        layout in 0u8..3, w in 8usize..40, h in 6usize..32, n in 1usize..4, k in 0usize..4,
        seed in any::<u64>(),
        trajs in prop::collection::vec(
            (
                (-300.0f64..300.0, prop_oneof![-60.0f64..60.0, -20000.0f64..20000.0]),
                (-400.0f64..400.0, prop_oneof![-40.0f64..40.0, -4000.0f64..4000.0]),
                prop_oneof![Just(0.0), -0.05f64..0.05],
            ),
            4),
        instances in prop::collection::vec((
            0u16..4, 0u16..4, 0u64..20,
            prop_oneof![3 => 0i64..(60 << 16), 1 => -(1i64 << 44)..(1i64 << 44)],
            prop_oneof![3 => -(2i32 << 16)..(2 << 16), 1 => any::<i32>()],
            prop::collection::vec((0u64..40, prop_oneof![3 => -(2i32 << 16)..(2 << 16), 1 => any::<i32>()]), 0..4),
            prop_oneof![3 => Just((0i32, 0i32)), 1 => any::<(i32, i32)>(), 2 => (-(64i32 << 16)..(64 << 16), -(64i32 << 16)..(64 << 16))],
        ), 1..8),
        frame in prop_oneof![4 => 0u64..60, 1 => any::<u64>()],
        levels in prop_oneof![0usize..6, any::<usize>()], resample in 0u8..3, fill in any::<bool>(),
    ) {
        let mut m = toy(layout, w, h, n, k, seed);
        for (v, &((p0, q0), (p1, q1), r)) in m.vehicles.iter_mut().zip(&trajs).skip(1) {
            // Vehicle 0 keeps the toy path; the others get random ones.
            v.traj = [[p0, q0, r], [p1, q1, r], [p0 + 1.5, q0 + 300.0, r], [p1 + 0.5, q1 + 20.0, r]];
        }
        let bytes = pack_bytes(&m, Precision::I16).unwrap();
        let Ok(pack) = ScenePack::parse(&bytes) else {
            // A random trajectory with its pole on the path: refused, fine.
            return Ok(());
        };
        let inst: Vec<Instance> = instances
            .iter()
            .filter_map(|(model, lane, start, t0, speed, events, offset)| {
                let mut at = *start;
                let ev: Vec<(u64, i32)> = events.iter().map(|&(d, s)| { at += d; (at, s) }).collect();
                Some(Instance {
                    model: model % n as u16,
                    lane: lane % n as u16,
                    time: TimeMap::new(*start, *t0, *speed, &ev).ok()?,
                    offset: *offset,
                    placed: None,
                })
            })
            .collect();
        let opts = RenderOptions { levels, resample: resample_of(resample), fill_background: fill, lod: None, cull_hidden: true, group_models: true };
        let mut buf = vec![77u8; pack.layout().frame_bytes(w, h)];
        let before = buf.clone();
        let mut scratch = vec![0i32; scratch_words(&pack)];
        let drawn = render_frame(&pack, &inst, frame, &opts, &mut buf, &mut scratch).unwrap();
        // Skipping what nearer instances cover changes no byte.
        let mut every = before.clone();
        let all = RenderOptions { cull_hidden: false, ..opts };
        render_frame(&pack, &inst, frame, &all, &mut every, &mut scratch).unwrap();
        prop_assert!(buf == every, "hidden-surface removal changed the frame");
        // Nor does drawing one model's instances together: back to front
        // only, with and without hidden-surface removal.
        for cull_hidden in [true, false] {
            let mut plain = before.clone();
            let depth = RenderOptions { group_models: false, cull_hidden, ..opts };
            render_frame(&pack, &inst, frame, &depth, &mut plain, &mut scratch).unwrap();
            prop_assert!(buf == plain, "grouping models changed the frame (cull {})", cull_hidden);
        }
        let windows: Vec<_> = inst.iter().filter_map(|i| place(&pack, i, frame)).map(|p| p.window).collect();
        prop_assert_eq!(drawn, windows.len());
        let bg = if fill { pack.background(0).to_vec() } else { before[..w * h].to_vec() };
        for y in 0..h {
            for x in 0..w {
                let (px, py) = ((x as i64) << 16, (y as i64) << 16);
                let inside = windows.iter().any(|win| {
                    px + (1 << 16) > win.x0 as i64 && px < win.x1 as i64
                        && py + (1 << 16) > win.y0 as i64 && py < win.y1 as i64
                });
                if !inside {
                    prop_assert_eq!(buf[y * w + x], bg[y * w + x], "pixel ({}, {}) outside every window", x, y);
                }
            }
        }
    }
}
