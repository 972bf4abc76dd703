//! The still cache changes work, never bytes: stopped, stopping, moving and
//! occluded instances render the same with and without it, whole and in
//! bands, with every kernel; and it is actually used for stopped vehicles.

use lanesprite::io::Layout;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::{Instance, TimeMap};
use lanesprite_core::still::StillCache;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize};
use lanesprite_testkit::toy::toy_scene;
use lanesprite_testkit::*;

const KERNELS: [Resample; 3] = [Resample::Nearest, Resample::Bilinear, Resample::Bicubic];

/// Bench instances, every third stopped from the start, every third stopping
/// at frame 3 and going again at frame 9, the rest crawling on.
fn mixed(n: usize) -> Vec<Instance> {
    bench_instances(n)
        .into_iter()
        .enumerate()
        .map(|(i, mut inst)| {
            let t0 = inst.time.source_time(0).unwrap();
            let speed = inst.time.speed(0);
            inst.time = match i % 3 {
                0 => TimeMap::new(0, t0, 0, &[]).unwrap(),
                1 => TimeMap::new(0, t0, speed, &[(3, 0), (9, speed)]).unwrap(),
                _ => inst.time,
            };
            inst
        })
        .collect()
}

#[test]
fn still_cache_keeps_bytes_on_the_bench_scene() {
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = mixed(24);
    let slot = StillCache::slot_words_for(&pack, 200, 140);
    for resample in KERNELS {
        for band in [pack.height(), 16] {
            let opts = RenderOptions {
                levels: 20,
                resample,
                ..Default::default()
            };
            let mut arena = vec![0i16; slot * inst.len()];
            let mut cache = StillCache::new(slot, inst.len());
            for f in 0..14 {
                let plain = render_core_with(&pack, &inst, f, &opts, band, None);
                let cached =
                    render_core_with(&pack, &inst, f, &opts, band, Some((&mut cache, &mut arena)));
                assert!(
                    plain == cached,
                    "{resample:?} band {band} frame {f}: cached frame differs"
                );
            }
            // 8 stopped all along, 8 stopped for frames 3..9: rows were
            // composited from the cache.
            assert!(cache.hits() > 1000, "{resample:?}: {} hits", cache.hits());
        }
    }
}

#[test]
fn still_cache_keeps_bytes_for_every_layout_and_precision() {
    for layout in [Layout::Mono, Layout::Yuv420, Layout::Rgb] {
        let model = toy_scene(layout, 64, 48, 4, 3, 7);
        for precision in [Precision::I16, Precision::I8] {
            let bytes = pack_of(&model, precision);
            let pack = ScenePack::parse(&bytes).unwrap();
            // Every vehicle stopped at frame 10 of its replay, one moving.
            let mut inst = replay(&pack);
            let n = inst.len();
            for (i, it) in inst.iter_mut().enumerate().take(n - 1) {
                it.time =
                    TimeMap::new(0, 0, 1 << 16, &[(10 + i as u64, 0), (30, 1 << 16)]).unwrap();
            }
            for resample in KERNELS {
                let opts = RenderOptions {
                    resample,
                    ..Default::default()
                };
                let slot = StillCache::slot_words_for(&pack, 64, 48);
                let mut arena = vec![0i16; slot * n];
                let mut cache = StillCache::new(slot, n);
                for f in 0..40 {
                    for band in [48, 7] {
                        let plain = render_core_with(&pack, &inst, f, &opts, band, None);
                        let cached = render_core_with(
                            &pack,
                            &inst,
                            f,
                            &opts,
                            band,
                            Some((&mut cache, &mut arena)),
                        );
                        assert!(
                            plain == cached,
                            "{layout:?} {precision:?} {resample:?} frame {f} band {band}"
                        );
                    }
                }
                assert!(cache.hits() > 0, "{layout:?} {precision:?} {resample:?}");
            }
        }
    }
}

#[test]
fn still_cache_never_serves_another_pack_or_setting() {
    let model = toy_scene(Layout::Yuv420, 64, 48, 4, 3, 7);
    let (a, b) = (
        pack_of(&model, Precision::I16),
        pack_of(&model, Precision::I8),
    );
    let (pa, pb) = (ScenePack::parse(&a).unwrap(), ScenePack::parse(&b).unwrap());
    assert_ne!(pa.checksum(), pb.checksum());
    let mut inst = replay(&pa);
    for it in inst.iter_mut() {
        it.time = TimeMap::new(0, 20 << 16, 0, &[]).unwrap();
    }
    let slot = StillCache::slot_words_for(&pa, 64, 48);
    let mut arena = vec![0i16; slot * inst.len()];
    let mut cache = StillCache::new(slot, inst.len());
    let bilinear = RenderOptions {
        resample: Resample::Bilinear,
        ..Default::default()
    };
    let k1 = RenderOptions {
        levels: 1,
        ..Default::default()
    };
    // Warm the cache on pack a, then switch pack, kernel and K: every frame
    // still equals a fresh render.
    for (f, (pack, opts)) in [
        (&pa, RenderOptions::default()),
        (&pa, RenderOptions::default()),
        (&pa, RenderOptions::default()),
        (&pb, RenderOptions::default()),
        (&pa, bilinear),
        (&pa, k1),
        (&pa, RenderOptions::default()),
    ]
    .into_iter()
    .enumerate()
    {
        let f = f as u64;
        let plain = render_core_with(pack, &inst, f, &opts, 48, None);
        let cached = render_core_with(pack, &inst, f, &opts, 48, Some((&mut cache, &mut arena)));
        assert!(plain == cached, "{opts:?}");
    }
    assert!(cache.hits() > 0);
}

#[test]
fn a_slot_too_small_renders_uncached() {
    let bytes = pack_of(&bench_model(BenchSize::Qvga), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = mixed(6);
    let mut arena = vec![0i16; 64 * inst.len()];
    let mut cache = StillCache::new(64, inst.len());
    let opts = RenderOptions::default();
    for f in 0..6 {
        let plain = render_core_with(&pack, &inst, f, &opts, 240, None);
        let cached = render_core_with(&pack, &inst, f, &opts, 240, Some((&mut cache, &mut arena)));
        assert!(plain == cached);
    }
    assert_eq!(cache.hits(), 0, "64-word slots hold no window");
}
