//! The core renderer against the f64 reference, band equality, goldens.

use lanesprite::io::Layout;
use lanesprite::measure::reference;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_testkit::toy::toy_scene;
use lanesprite_testkit::*;

const KERNELS: [Resample; 3] = [Resample::Nearest, Resample::Bilinear, Resample::Bicubic];

#[test]
fn toy_render_matches_reference() {
    for layout in [Layout::Mono, Layout::Yuv420, Layout::Rgb] {
        let model = toy_scene(layout, 64, 48, 4, 3, 7);
        for precision in [Precision::I16, Precision::I8] {
            let bytes = pack_of(&model, precision);
            let pack = ScenePack::parse(&bytes).unwrap();
            let inst = replay(&pack);
            for resample in KERNELS {
                let opts = RenderOptions {
                    resample,
                    ..Default::default()
                };
                let (mut got, mut want) = (Vec::new(), Vec::new());
                for f in (0..60).step_by(3) {
                    let c = render_core(&pack, &inst, f, &opts, 48);
                    let r = reference::render(&model, &inst, f, usize::MAX, resample)
                        .planes
                        .concat();
                    let (a, b) = window_samples(&model, &inst, f, &c, &r);
                    got.extend(a);
                    want.extend(b);
                }
                let db = psnr(&got, &want);
                println!("{layout:?} {precision:?} {resample:?}: {db:.2} dB");
                if f64::is_finite(db)
                    && layout == Layout::Mono
                    && precision == Precision::I16
                    && resample == Resample::Bicubic
                {
                    let f = 45;
                    let c = render_core(&pack, &inst, f, &opts, 48);
                    save_png(&to_frame(layout, 64, 48, &c), "toy-core.png", 6);
                    save_png(
                        &reference::render(&model, &inst, f, usize::MAX, resample),
                        "toy-ref.png",
                        6,
                    );
                }
                let floor = if precision == Precision::I16 {
                    45.0
                } else {
                    38.0
                };
                assert!(
                    db >= floor,
                    "{layout:?} {precision:?} {resample:?}: {db:.2} dB < {floor}"
                );
            }
        }
    }
}

#[test]
fn bands_equal_whole_frames() {
    for layout in [Layout::Mono, Layout::Yuv420, Layout::Rgb] {
        let model = toy_scene(layout, 64, 48, 4, 3, 11);
        let bytes = pack_of(&model, Precision::I16);
        let pack = ScenePack::parse(&bytes).unwrap();
        let inst = replay(&pack);
        for resample in KERNELS {
            let opts = RenderOptions {
                resample,
                ..Default::default()
            };
            for f in [0, 17, 33, 52] {
                let whole = render_core(&pack, &inst, f, &opts, 48);
                for band in [1, 7, 16] {
                    assert_eq!(
                        render_core(&pack, &inst, f, &opts, band),
                        whole,
                        "{layout:?} {resample:?} f{f} band {band}"
                    );
                }
            }
        }
    }
}

#[test]
fn level_of_detail_drops_components_per_instance() {
    use lanesprite_core::lod::Lod;
    use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize};
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = bench_instances(20);
    let h = pack.height();
    let at = |levels: usize, lod: Option<f32>| RenderOptions {
        levels,
        resample: Resample::Bilinear,
        lod: lod.and_then(Lod::new),
        ..Default::default()
    };
    let full = render_core_with(&pack, &inst, 3, &at(20, None), h, None);
    let mean = render_core_with(&pack, &inst, 3, &at(0, None), h, None);
    // A threshold (grey levels) no tail reaches: the mean only; one every
    // non-zero tail passes: all 20 levels.
    let none = render_core_with(&pack, &inst, 3, &at(20, Some(f32::MAX)), h, None);
    let all = render_core_with(&pack, &inst, 3, &at(20, Some(f32::MIN_POSITIVE)), h, None);
    assert!(none == mean, "no component kept must be the mean");
    assert!(all == full, "every component kept must be K = 20");
    // In between, something else, and different from both.
    // The bench's component k adds about 6/(k+1) grey levels: 1 grey level
    // drops some.
    let mid = render_core_with(&pack, &inst, 3, &at(20, Some(1.0)), h, None);
    assert!(mid != full && mid != mean);
    // Bands give the same bytes with LOD on.
    let banded = render_core_with(&pack, &inst, 3, &at(20, Some(1.0)), 16, None);
    assert!(banded == mid);
}
