//! Hidden-surface removal (`RenderOptions::cull_hidden`, on by default)
//! skips what a nearer vehicle paints over at full alpha; it must not
//! change a byte. The bench scene is a queue in four lanes, so most of
//! each vehicle is behind the next: every kernel, whole frames and bands,
//! at the LOD and pyramid settings, with the still cache serving half the
//! vehicles, against the same frames drawn without it.

use lanesprite::scene::writer::Precision;
use lanesprite_core::lod::Lod;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_core::still::StillCache;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, half_stopped, BenchSize};
use lanesprite_testkit::*;

#[test]
fn culling_hidden_pixels_changes_no_byte() {
    let model = bench_model(BenchSize::Pal);
    let bytes = pack_of(&model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = bench_instances(50);
    for (resample, band, lod) in [
        (Resample::Bilinear, pack.height(), None),
        (Resample::Bicubic, 16, None),
        (Resample::Nearest, 7, None),
        (Resample::Bilinear, 16, Some(1.25)),
    ] {
        let on = RenderOptions {
            levels: 20,
            resample,
            lod: lod.map(|l| Lod::new(l).unwrap()),
            ..Default::default()
        };
        let off = RenderOptions {
            cull_hidden: false,
            ..on
        };
        for f in [0, 31, 59] {
            let a = render_core(&pack, &inst, f, &on, band);
            let b = render_core(&pack, &inst, f, &off, band);
            assert!(
                a == b,
                "{resample:?}, band {band}, lod {lod:?}, frame {f}: differs"
            );
        }
    }
}

#[test]
fn culling_with_the_still_cache_changes_no_byte() {
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    // Every second vehicle stands still: served from the cache (not culled)
    // in front of and behind moving ones (culled).
    let inst = half_stopped(40);
    let on = RenderOptions {
        levels: 12,
        resample: Resample::Bilinear,
        ..Default::default()
    };
    let off = RenderOptions {
        cull_hidden: false,
        ..on
    };
    let slot = StillCache::slot_words_for(&pack, 200, 140);
    let mut cache = StillCache::new(slot, inst.len());
    let mut arena = vec![0i16; slot * inst.len()];
    for f in 0..4 {
        let a = render_core_with(&pack, &inst, f, &on, 16, Some((&mut cache, &mut arena)));
        let b = render_core(&pack, &inst, f, &off, pack.height());
        assert!(a == b, "frame {f}: differs");
    }
}
