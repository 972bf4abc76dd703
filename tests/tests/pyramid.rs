//! The mip pyramid (pack version 4, `analyze --pyramid N`): the writer's
//! levels read back, a hidden or unused pyramid renders the same bytes as
//! none, a level reconstructs the area-downsampled full-size model within
//! the stated bound, and hostile pyramid fields are refused without a
//! panic.

use lanesprite::io::Layout;
use lanesprite::scene::model::SceneModel;
use lanesprite::scene::writer::{pack_bytes, pack_bytes_with, Precision};
use lanesprite_core::appearance::{reconstruct, Weights};
use lanesprite_core::checksum::crc32;
use lanesprite_core::pack::layout::{header as hd, table as tb, vehicle as vh};
use lanesprite_core::pack::{PackError, ScenePack, VehicleView, VERSION};
use lanesprite_core::plan::FramePlan;
use lanesprite_core::pyramid::{level_elements, level_size};
use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize};
use lanesprite_testkit::replay;
use lanesprite_testkit::toy::toy_scene;

fn bench(levels: usize, precision: Precision) -> (SceneModel, Vec<u8>) {
    let m = bench_model(BenchSize::Qvga);
    let b = pack_bytes_with(&m, precision, levels).expect("pack");
    (m, b)
}

fn frame(pack: &ScenePack<'_>, inst: &[Instance], f: u64) -> Vec<u8> {
    let mut buf = vec![0u8; pack.layout().frame_bytes(pack.width(), pack.height())];
    let mut scratch = vec![0i32; scratch_words(pack)];
    let opts = RenderOptions {
        resample: Resample::Bilinear,
        ..RenderOptions::default()
    };
    render_frame(pack, inst, f, &opts, &mut buf, &mut scratch).expect("renders");
    buf
}

#[test]
fn the_writer_stores_levels_that_read_back() {
    for precision in [Precision::I16, Precision::I8] {
        let m = bench_model(BenchSize::Qvga);
        let plain = pack_bytes(&m, precision).expect("pack");
        assert_eq!(pack_bytes_with(&m, precision, 0).expect("pack"), plain);
        let p0 = ScenePack::parse(&plain).expect("parses");
        assert!(!p0.has_pyramid());
        // Both are version 5 (a basis of 20 components is stored in pairs);
        // only the vehicle flag says which has levels.
        assert_eq!(
            u16::from_le_bytes([plain[hd::VERSION], plain[hd::VERSION + 1]]),
            VERSION
        );
        let (_, bytes) = bench(3, precision);
        assert_eq!(
            u16::from_le_bytes([bytes[hd::VERSION], bytes[hd::VERSION + 1]]),
            VERSION
        );
        let pack = ScenePack::parse(&bytes).expect("parses");
        assert!(pack.has_pyramid() && !pack.without_pyramid().has_pyramid());
        assert!(bytes.len() > plain.len());
        for v in 0..pack.vehicle_count() {
            let full = pack.vehicle(v).unwrap();
            let flat = p0.vehicle(v).unwrap();
            let levels = full.pyramid_levels();
            assert!((1..=3).contains(&levels));
            assert!(pack.vehicle_level(v, levels + 1).is_none());
            // Level 0 is the pack without a pyramid, element for element.
            for e in 0..full.elements() {
                assert_eq!(full.mean(e), flat.mean(e));
            }
            assert_eq!(full.basis_all(), flat.basis_all());
            let (w, h) = full.common_size();
            for l in 1..=levels {
                let lv = pack.vehicle_level(v, l).unwrap();
                assert_eq!(lv.level(), l);
                assert_eq!(lv.common_size(), level_size(w, h, l));
                assert_eq!(
                    lv.elements(),
                    level_elements(pack.layout(), (w, h), full.vertices(), full.has_shadow(), l)
                );
                assert_eq!(lv.components(), full.components());
                assert_eq!(lv.track_range(), full.track_range());
                assert_eq!(lv.basis_is_i8(), full.basis_is_i8());
                for e in 0..2 * full.vertices() {
                    assert_eq!(lv.mean(e), full.mean(e), "polygon copied");
                    assert_eq!(lv.basis(0, e), full.basis(0, e));
                }
                // The luma plane's mean: the area average of level 0's.
                let (a, b) = (full.plane_part(0), lv.plane_part(0));
                let ratio = |j: usize, big: usize, small: usize| {
                    (
                        j as f64 * big as f64 / small as f64,
                        (j + 1) as f64 * big as f64 / small as f64,
                    )
                };
                for r in 0..b.height {
                    for j in 0..b.width {
                        let want = area_mean(
                            &|x, y| full.mean(a.start + y * a.width + x) as f64,
                            ratio(j, a.width, b.width),
                            ratio(r, a.height, b.height),
                        );
                        let got = lv.mean(b.start + r * b.width + j) as f64;
                        assert!(
                            (got - want).abs() <= 0.5 + 1e-9,
                            "v{v} L{l} ({j},{r}): {got} vs {want}"
                        );
                    }
                }
            }
        }
    }
}

/// The area mean of `f` over `[x0, x1) × [y0, y1)` (pixel edges), f64.
fn area_mean(f: &dyn Fn(usize, usize) -> f64, (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> f64 {
    let mut sum = 0.0;
    for y in y0.floor() as usize..y1.ceil() as usize {
        let oy = (y1.min(y as f64 + 1.0) - y0.max(y as f64)).max(0.0);
        for x in x0.floor() as usize..x1.ceil() as usize {
            let ox = (x1.min(x as f64 + 1.0) - x0.max(x as f64)).max(0.0);
            sum += f(x, y) * ox * oy;
        }
    }
    sum / ((x1 - x0) * (y1 - y0))
}

/// Every element of `view` (unclamped), with `w`.
fn rebuilt(view: &VehicleView<'_>, w: &Weights) -> Vec<i32> {
    let mut out = vec![0i32; view.elements()];
    reconstruct(view, 0, w, &mut out);
    out
}

/// Level `L`'s reconstruction against the area-downsampled level-0
/// reconstruction, every element of every part: within `1.5 + ½·Σ|w_k| /
/// 2^S` element units (½ for rounding the level's mean, ½ for each stored
/// level basis value times its weight, ½ for the level-0 sums' rounding
/// averaged, ½ for the level's own rounding; S = 15 or 7).
#[test]
fn a_level_reconstructs_the_downsampled_full_model_within_the_bound() {
    for precision in [Precision::I16, Precision::I8] {
        let (_, bytes) = bench(3, precision);
        let pack = ScenePack::parse(&bytes).expect("parses");
        let layout = pack.layout();
        let shift = if precision == Precision::I8 { 7 } else { 15 };
        let mut worst: f64 = 0.0;
        let mut checked = 0usize;
        for v in 0..pack.vehicle_count() {
            let full = pack.vehicle(v).unwrap();
            let (first, len) = full.track_range();
            for i in [0, len / 3, len - 1] {
                let t = (first + i as i64) << 16;
                let w = Weights::at(&full, t, usize::MAX);
                let bound = 1.5
                    + 0.5 * w.as_slice().iter().map(|&x| (x as f64).abs()).sum::<f64>()
                        / (1u64 << shift) as f64;
                let r0 = rebuilt(&full, &w);
                for l in 1..=full.pyramid_levels() {
                    let lv = pack.vehicle_level(v, l).unwrap();
                    let rl = rebuilt(&lv, &w);
                    let mut parts: Vec<_> = (0..layout.planes())
                        .map(|p| (full.plane_part(p), lv.plane_part(p)))
                        .collect();
                    if let (Some(a), Some(b)) = (full.shadow_part(), lv.shadow_part()) {
                        parts.push((a, b));
                    }
                    for (a, b) in parts {
                        for r in 0..b.height {
                            for j in 0..b.width {
                                let fx = j as f64 * a.width as f64 / b.width as f64;
                                let fx1 = (j + 1) as f64 * a.width as f64 / b.width as f64;
                                let fy = r as f64 * a.height as f64 / b.height as f64;
                                let fy1 = (r + 1) as f64 * a.height as f64 / b.height as f64;
                                let want = area_mean(
                                    &|x, y| r0[a.start + y * a.width + x] as f64,
                                    (fx, fx1),
                                    (fy, fy1),
                                );
                                let d = (rl[b.start + r * b.width + j] as f64 - want).abs();
                                assert!(d <= bound + 1e-9, "v{v} L{l}: {d} > {bound}");
                                worst = worst.max(d / bound);
                                checked += 1;
                            }
                        }
                    }
                }
            }
        }
        println!("{precision:?}: {checked} level elements, worst error {worst:.3} of the bound");
        assert!(checked > 1000);
    }
}

/// A pack with a pyramid, hidden, renders the bytes of the pack without
/// one; an instance the plan puts at level 0 renders the same from either;
/// and some instances do use a level.
#[test]
fn level_zero_renders_what_no_pyramid_renders() {
    let (m, bytes) = bench(3, Precision::I16);
    let plain = pack_bytes(&m, Precision::I16).expect("pack");
    let (pyr, flat) = (
        ScenePack::parse(&bytes).unwrap(),
        ScenePack::parse(&plain).unwrap(),
    );
    let inst = bench_instances(10);
    let (mut at0, mut above) = (0, 0);
    for f in [0u64, 9, 40, 77] {
        assert_eq!(
            frame(&pyr.without_pyramid(), &inst, f),
            frame(&flat, &inst, f)
        );
        let plan = FramePlan::<64>::of(&pyr, &inst, f).expect("plan");
        for ip in plan.in_draw_order() {
            let one = [inst[ip.index()].clone()];
            let (a, b) = (frame(&pyr, &one, f), frame(&flat, &one, f));
            if ip.pyramid_level() == 0 {
                assert_eq!(a, b, "frame {f} instance {}", ip.index());
                at0 += 1;
            } else {
                assert_ne!(a, b, "a level is drawn from its own model");
                above += 1;
            }
        }
    }
    assert!(at0 > 0 && above > 0, "{at0} at level 0, {above} above");
}

/// The toy pack with a 2-level pyramid.
fn small_pyramid() -> Vec<u8> {
    let m = toy_scene(Layout::Yuv420, 16, 12, 2, 3, 5);
    pack_bytes_with(&m, Precision::I16, 2).expect("pack")
}

fn reseal(bytes: &mut [u8]) {
    bytes[hd::CRC..hd::CRC + 4].fill(0);
    let c = crc32(bytes);
    bytes[hd::CRC..hd::CRC + 4].copy_from_slice(&c.to_le_bytes());
}

fn record(bytes: &[u8], v: usize) -> usize {
    let e = u32::from_le_bytes(bytes[hd::TABLE..hd::TABLE + 4].try_into().unwrap()) as usize
        + v * tb::BYTES;
    u32::from_le_bytes(bytes[e..e + 4].try_into().unwrap()) as usize
}

fn patched(bytes: &[u8], f: impl Fn(&mut Vec<u8>)) -> Result<(), PackError> {
    let mut b = bytes.to_vec();
    f(&mut b);
    reseal(&mut b);
    ScenePack::parse(&b).map(|_| ())
}

#[test]
fn hostile_pyramid_fields_are_refused() {
    let bytes = small_pyramid();
    let pack = ScenePack::parse(&bytes).expect("parses");
    let levels = pack.vehicle(0).unwrap().pyramid_levels();
    assert_eq!(levels, 2);
    let r = record(&bytes, 0);
    let set_levels = |n: u16| {
        move |b: &mut Vec<u8>| {
            b[r + vh::PYRAMID_LEVELS..r + vh::PYRAMID_LEVELS + 2].copy_from_slice(&n.to_le_bytes())
        }
    };
    // More levels than the format allows; fewer or more than stored.
    assert!(matches!(
        patched(&bytes, set_levels(9)),
        Err(PackError::TooLarge {
            what: "pyramid levels",
            ..
        })
    ));
    for n in [1, 3, 8, u16::MAX] {
        assert!(patched(&bytes, set_levels(n)).is_err(), "{n} levels");
    }
    assert!(matches!(
        patched(&bytes, set_levels(0)),
        Err(PackError::Invalid {
            field: "pyramid levels",
            ..
        })
    ));
    // Levels without the flag, and the flag in a version-3 pack.
    assert!(matches!(
        patched(&bytes, |b| b[r + vh::FLAGS] &= !8),
        Err(PackError::Invalid {
            field: "pyramid levels",
            ..
        })
    ));
    assert!(matches!(
        patched(&bytes, |b| b[hd::VERSION] = 3),
        Err(PackError::Invalid {
            field: "vehicle flags",
            ..
        })
    ));
}

/// The accumulator bound covers the levels: the full-size basis zeroed
/// and every weight at its largest, a level's basis at its largest makes
/// the vehicle summed in `i64`; the same pack with the level zeroed too
/// does not. Both render without a panic.
#[test]
fn the_overflow_bound_holds_for_every_level() {
    let bytes = small_pyramid();
    let pack = ScenePack::parse(&bytes).unwrap();
    let m = pack.vehicle(0).unwrap();
    let (n, k, (_, len)) = (m.elements(), m.components(), m.track_range());
    let n1 = pack.vehicle_level(0, 1).unwrap().elements();
    let r = record(&bytes, 0);
    let basis = r + vh::ARRAYS + 2 * n;
    let track = basis + 2 * k * n + 8 * k;
    let corrections = if m.has_corrections() { 8 * len } else { 0 };
    let level1_basis = track + 2 * len * k + corrections + 2 * n1;
    let attack = |level: i16| {
        move |b: &mut Vec<u8>| {
            b[basis..basis + 2 * k * n].fill(0);
            for w in b[track..track + 2 * len * k].chunks_exact_mut(2) {
                w.copy_from_slice(&i16::MAX.to_le_bytes());
            }
            for x in b[level1_basis..level1_basis + 2 * k * n1].chunks_exact_mut(2) {
                x.copy_from_slice(&level.to_le_bytes());
            }
        }
    };
    for (level, wide) in [(i16::MAX, true), (0, false)] {
        let mut b = bytes.clone();
        attack(level)(&mut b);
        reseal(&mut b);
        let p = ScenePack::parse(&b).expect("a large basis is data, not an error");
        assert_eq!(
            p.vehicle(0).unwrap().wide_sum(),
            wide,
            "level basis {level}"
        );
        let inst = replay(&p);
        for f in [0, 5, 11] {
            frame(&p, &inst, f);
        }
    }
}

#[test]
fn flipped_pyramid_bytes_parse_or_err_without_panic() {
    let bytes = small_pyramid();
    let (mut ok, mut err) = (0, 0);
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0xFF;
        reseal(&mut b);
        match ScenePack::parse(&b) {
            Ok(p) => {
                let inst = replay(&p);
                frame(&p, &inst, 3);
                ok += 1;
            }
            Err(_) => err += 1,
        }
    }
    assert!(ok > 0 && err > 0);
}
