//! The whole analysis on the public footage in `../shared/footage/` (read in
//! place), scored against the real frames: the accuracy ranges METHOD.md
//! says a correct implementation reaches, and extrapolation beating both
//! baselines. Skips (and says so) when the footage or ffmpeg is missing.

use lanesprite::analysis::ar::ArMethod;
use lanesprite::analysis::{analyze, Analysis, AnalyzeOptions};
use lanesprite::annotation;
use lanesprite::measure::eval::{evaluate, Score, Setting};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::resample::Resample;
use std::path::PathBuf;

struct Clip {
    video: PathBuf,
    annotations: PathBuf,
    fps: Option<(u32, u32)>,
}

fn clip(name: &str, ann: &str, fps: Option<(u32, u32)>) -> Option<Clip> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let video = lanesprite_testkit::shared_footage(name)?;
    Some(Clip {
        video,
        annotations: root.join("fixtures/annotations").join(ann),
        fps,
    })
}

fn between_keys(c: &Clip, a: &Analysis) -> Vec<Vec<i64>> {
    lanesprite::measure::eval::between_keys(&annotation::load(&c.annotations).unwrap(), a)
}

fn pooled(v: &[Score]) -> f64 {
    let mut s = Score::default();
    v.iter().for_each(|x| s.add(x));
    s.psnr()
}

fn levels(c: &Clip) {
    let opts = AnalyzeOptions {
        fps: c.fps,
        ..AnalyzeOptions::default()
    };
    let a = analyze(&c.video, &c.annotations, &opts, &mut ()).unwrap();
    let bytes = pack_bytes(&a.model, Precision::I16).unwrap();
    let frames = between_keys(c, &a);
    let ks = [0usize, 5, 10, 20];
    let settings: Vec<Setting> = ks
        .iter()
        .map(|&k| Setting {
            levels: k,
            resample: Resample::Bicubic,
            lod: None,
            margin_q4: None,
        })
        .collect();
    let e = evaluate(&bytes, &c.video, c.fps, &frames, &settings).unwrap();
    let bg = pooled(&e.background);
    let db: Vec<f64> = e.scores.iter().map(|s| pooled(s)).collect();
    println!(
        "{}: background {bg:.2} dB, K=0/5/10/20: {:.2} {:.2} {:.2} {:.2} dB",
        c.video.display(),
        db[0],
        db[1],
        db[2],
        db[3]
    );
    // METHOD.md: background 11–14 dB, K=0 17–20, K=5 23–31, K=10 27–35, K=20 30–39.
    assert!(db[0] >= 17.0 && db[0] > bg + 5.0, "K=0 {:.2}", db[0]);
    assert!(db[1] >= 23.0, "K=5 {:.2}", db[1]);
    assert!(db[2] >= 27.0, "K=10 {:.2}", db[2]);
    assert!(db[3] >= 30.0, "K=20 {:.2}", db[3]);
    assert!(
        db.windows(2).all(|w| w[1] > w[0]),
        "more levels, more accuracy: {db:?}"
    );
    let ssim20 = {
        let mut s = Score::default();
        e.scores[3].iter().for_each(|x| s.add(x));
        s.ssim()
    };
    assert!(ssim20 > 0.9, "SSIM at K=20 {ssim20:.3}");
}

fn extrapolation(c: &Clip) {
    let run = |m: ArMethod| {
        let opts = AnalyzeOptions {
            fps: c.fps,
            holdout: 0.2,
            extrapolation: m,
            ..AnalyzeOptions::default()
        };
        let a = analyze(&c.video, &c.annotations, &opts, &mut ()).unwrap();
        let bytes = pack_bytes(&a.model, Precision::I16).unwrap();
        let held: Vec<Vec<i64>> = a.vehicles.iter().map(|r| r.held_back.clone()).collect();
        let full = Setting {
            levels: usize::MAX,
            resample: Resample::Bicubic,
            lod: None,
            margin_q4: None,
        };
        pooled(
            &evaluate(&bytes, &c.video, c.fps, &held, &[full])
                .unwrap()
                .scores[0],
        )
    };
    let ours = run(AnalyzeOptions::default().extrapolation);
    let last = run(ArMethod::RepeatLast);
    let mean = run(ArMethod::Mean);
    println!(
        "{}: held-back 20 %: extrapolated {ours:.2} dB, repeat-last {last:.2}, mean {mean:.2}",
        c.video.display()
    );
    assert!(
        ours > last && ours > mean,
        "extrapolation must beat both baselines"
    );
}

fn clips() -> Vec<Clip> {
    [
        clip("cdnet-highway.avi", "cdnet-highway.toml", Some((30, 1))),
        clip("uk-motorway-cctv.avi", "uk-motorway-cctv.toml", None),
    ]
    .into_iter()
    .flatten()
    .collect()
}

#[test]
fn accuracy_per_level_on_real_footage() {
    for c in clips() {
        levels(&c);
    }
}

#[test]
fn extrapolation_beats_both_baselines_on_real_footage() {
    for c in clips() {
        extrapolation(&c);
    }
}
