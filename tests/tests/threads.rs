//! `--threads N` changes who renders a row, never its bytes: the runtime's
//! renderer on 1 thread and on several, whole frames and in bands, with and
//! without the still cache and a base frame, gives the same frames as the
//! core's own whole-frame render.

use lanesprite::runtime::{Renderer, MAX_THREADS};
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_testkit::benchscene::{bench_model, half_stopped, BenchSize};
use lanesprite_testkit::*;

/// The frame's planes, concatenated.
fn bytes_of(r: &Renderer<'_>) -> Vec<u8> {
    r.frame().planes.concat()
}

#[test]
fn threads_give_the_bytes_of_one_thread() {
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = half_stopped(30);
    let opts = RenderOptions {
        levels: 20,
        resample: Resample::Bilinear,
        ..Default::default()
    };
    for (band, threads, still) in [
        (pack.height(), 2, 0),
        (pack.height(), 3, 8 << 20),
        (16, 2, 8 << 20),
        (7, 5, 0),
        (pack.height(), MAX_THREADS, 0),
    ] {
        let mut one = Renderer::new(pack, opts, band, 1, still);
        let mut many = Renderer::new(pack, opts, band, threads, still);
        for f in 0..6 {
            let want = render_core_with(&pack, &inst, f, &opts, pack.height(), None);
            one.render(&inst, f).unwrap();
            many.render(&inst, f).unwrap();
            assert!(bytes_of(&one) == want, "band {band}, 1 thread, frame {f}");
            assert!(
                bytes_of(&many) == want,
                "band {band}, {threads} threads, still {still}, frame {f}: differs"
            );
        }
    }
}

#[test]
fn threads_keep_a_base_frame_outside_the_vehicles() {
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = half_stopped(12);
    let opts = RenderOptions {
        levels: 5,
        resample: Resample::Bicubic,
        fill_background: false,
        ..Default::default()
    };
    let mut got = Vec::new();
    for threads in [1, 4] {
        let mut r = Renderer::new(pack, opts, 32, threads, 0);
        let mut frames = Vec::new();
        for f in 0..3 {
            // A base frame whose every byte depends on its place.
            for (p, plane) in r.frame_mut().planes.iter_mut().enumerate() {
                for (i, b) in plane.iter_mut().enumerate() {
                    *b = (i * 7 + p * 31 + f as usize * 13) as u8;
                }
            }
            r.render(&inst, f).unwrap();
            frames.push(bytes_of(&r));
        }
        got.push(frames);
    }
    assert!(got[0] == got[1], "4 threads differ from 1 on a base frame");
    // Not the base any more where vehicles are, the base elsewhere.
    let base0: Vec<u8> = {
        let mut r = Renderer::new(pack, opts, 32, 1, 0);
        for (p, plane) in r.frame_mut().planes.iter_mut().enumerate() {
            for (i, b) in plane.iter_mut().enumerate() {
                *b = (i * 7 + p * 31) as u8;
            }
        }
        bytes_of(&r)
    };
    let changed = got[1][0].iter().zip(&base0).filter(|(a, b)| a != b).count();
    assert!(
        changed > 0 && changed < base0.len() / 2,
        "{changed} bytes changed"
    );
}
