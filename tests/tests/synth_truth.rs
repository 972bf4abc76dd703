//! The fixed-point core against the f64 reference on the synthetic scene's
//! ground-truth pack: every resampler, i16 and i8 bases, full K, PSNR inside
//! the vehicle windows. Writes the pictures to target/test-pictures/.

use lanesprite::measure::reference;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_testkit::synth::truth::{truth_model, TruthOptions};
use lanesprite_testkit::synth::{SynthParams, SynthScene};
use lanesprite_testkit::*;

#[test]
fn core_matches_reference_on_the_synthetic_truth_pack() {
    let scene = SynthScene::generate(&SynthParams::default());
    let model = truth_model(&scene, &TruthOptions::default());
    let frames: Vec<u64> = (0..150).step_by(10).collect();
    for precision in [Precision::I16, Precision::I8] {
        let bytes = pack_of(&model, precision);
        let pack = ScenePack::parse(&bytes).unwrap();
        let inst = replay(&pack);
        for resample in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
            let opts = RenderOptions {
                resample,
                ..Default::default()
            };
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for &f in &frames {
                let core = render_core(&pack, &inst, f, &opts, 16);
                let refr = reference::render(&model, &inst, f, usize::MAX, resample);
                let (x, y) = window_samples(&model, &inst, f, &core, &refr.planes.concat());
                a.extend(x);
                b.extend(y);
                if f == 60 && precision == Precision::I16 && resample == Resample::Bicubic {
                    let (w, h) = (model.width, model.height);
                    save_png(
                        &lanesprite::io::yuv420_to_rgb(&to_frame(model.layout, w, h, &core)),
                        "synth-core.png",
                        2,
                    );
                    save_png(&lanesprite::io::yuv420_to_rgb(&refr), "synth-ref.png", 2);
                    save_png(
                        &lanesprite::io::yuv420_to_rgb(&scene.frame(60)),
                        "synth-input.png",
                        2,
                    );
                }
            }
            let db = psnr(&a, &b);
            println!("synthetic truth pack, {precision:?} {resample:?}: core vs f64 reference {db:.2} dB over {} samples", a.len());
            let floor = match precision {
                Precision::I16 => 45.0,
                Precision::I8 => 35.0,
            };
            assert!(
                db >= floor,
                "{precision:?} {resample:?}: {db:.2} dB < {floor}"
            );
        }
    }
}
