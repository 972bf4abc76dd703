//! The analysis at its numerical extremes, on tiny clips made here: a
//! vehicle with a single usable frame (mean only), a clip whose frames are
//! identical (zero variance: K = 0, no NaN), windows touching the frame edge
//! on every key, keys without masks (proposed from the background
//! difference), and black / saturated background under a shadow.

use lanesprite::analysis::{analyze, AnalyzeOptions};
use std::path::{Path, PathBuf};

/// A mono clip `w × h` with a bright block `bw × bh` whose top-left is
/// `pos(f)` in frame `f`, on a dark textured road.
fn clip(
    dir: &Path,
    w: usize,
    h: usize,
    frames: usize,
    bw: i64,
    bh: i64,
    pos: impl Fn(usize) -> (i64, i64),
) -> PathBuf {
    let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 Cmono\n").into_bytes();
    for f in 0..frames {
        y4m.extend_from_slice(b"FRAME\n");
        let (bx, by) = pos(f);
        for y in 0..h as i64 {
            for x in 0..w as i64 {
                let inside = (bx..bx + bw).contains(&x) && (by..by + bh).contains(&y);
                y4m.push(if inside {
                    200 + ((x - bx) * 5 % 40) as u8
                } else {
                    50 + ((x * 7 + y * 3) % 11) as u8
                });
            }
        }
    }
    let p = dir.join("clip.y4m");
    std::fs::write(&p, y4m).unwrap();
    p
}

fn annotations(dir: &Path, keys: &[(usize, [f64; 4], bool)]) -> PathBuf {
    let ks: Vec<String> = keys
        .iter()
        .map(|(f, w, mask)| {
            let m = if *mask {
                format!(
                    ", mask = [[{}, {}], [{}, {}], [{}, {}], [{}, {}]]",
                    w[0] + 0.5,
                    w[1] + 0.5,
                    w[2] - 0.5,
                    w[1] + 0.5,
                    w[2] - 0.5,
                    w[3] - 0.5,
                    w[0] + 0.5,
                    w[3] - 0.5
                )
            } else {
                String::new()
            };
            format!(
                "{{ frame = {f}, window = [{}, {}, {}, {}]{m} }}",
                w[0], w[1], w[2], w[3]
            )
        })
        .collect();
    let p = dir.join("cars.toml");
    std::fs::write(
        &p,
        format!(
            "[[vehicle]]\nname = \"v\"\nkeys = [\n  {},\n]\n",
            ks.join(",\n  ")
        ),
    )
    .unwrap();
    p
}

fn finite(model: &lanesprite::scene::model::SceneModel) -> bool {
    model.vehicles.iter().all(|v| {
        v.mean
            .iter()
            .chain(v.basis.iter().flatten())
            .chain(v.coeffs.iter().flatten())
            .all(|x| x.is_finite())
            && v.traj.iter().flatten().all(|x| x.is_finite())
    })
}

#[test]
fn one_usable_frame_gives_the_mean_only() {
    let d = tempfile::tempdir().unwrap();
    // A 10 px block crossing a 16 px frame at 5 px a frame: inside only at frame 2.
    let video = clip(d.path(), 16, 12, 6, 10, 6, |f| (-6 + 5 * f as i64, 3));
    let win = |f: usize| [-6.0 + 5.0 * f as f64, 3.0, 4.0 + 5.0 * f as f64, 9.0];
    let ann = annotations(
        d.path(),
        &[(1, win(1), true), (2, win(2), true), (3, win(3), true)],
    );
    let a = analyze(&video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    let r = &a.vehicles[0];
    assert_eq!(r.used, 1, "exactly one usable frame");
    assert_eq!(r.k, 0, "one sample: the mean only");
    assert!(finite(&a.model));
    lanesprite::scene::writer::pack_bytes(&a.model, Default::default()).unwrap();
}

#[test]
fn identical_samples_have_zero_variance() {
    let d = tempfile::tempdir().unwrap();
    // The block slides 1 px a frame; window and mask are exactly the block,
    // so every frame's sprite on the common grid is the same: zero variance.
    let video = clip(d.path(), 40, 24, 16, 8, 6, |f| (4 + f as i64, 8));
    let w = |f: usize| [4.0 + f as f64, 8.0, 12.0 + f as f64, 14.0];
    let key = |f: usize| {
        let w = w(f);
        format!(
            "{{ frame = {f}, window = [{}, {}, {}, {}], mask = [[{0}, {1}], [{2}, {1}], [{2}, {3}], [{0}, {3}]] }}",
            w[0], w[1], w[2], w[3]
        )
    };
    let ann = d.path().join("cars.toml");
    std::fs::write(
        &ann,
        format!(
            "[[vehicle]]\nname = \"v\"\nkeys = [{}, {}, {}]\n",
            key(2),
            key(7),
            key(12)
        ),
    )
    .unwrap();
    // The key windows as drawn: a drawn margin would take in the textured
    // road beside the block, which slides under it (real variance).
    let opts = AnalyzeOptions {
        window_margin: 0.0,
        ..AnalyzeOptions::default()
    };
    let a = analyze(&video, &ann, &opts, &mut ()).unwrap();
    assert!(a.vehicles[0].used >= 10);
    assert_eq!(a.vehicles[0].k, 0, "no variance, no component");
    assert!(finite(&a.model));
    let v = &a.model.vehicles[0];
    for c in 0..4 {
        assert!(
            v.traj[c][2].abs() < 1e-9,
            "uniform motion: no perspective term, got {:?}",
            v.traj[c]
        );
    }
}

#[test]
fn windows_touching_the_frame_edge_on_every_key() {
    let d = tempfile::tempdir().unwrap();
    // The block runs down the left edge: x0 = 0 on every key.
    let video = clip(d.path(), 32, 40, 20, 8, 6, |f| (0, 2 + f as i64));
    let win = |f: usize| [0.0, 2.0 + f as f64, 8.0, 8.0 + f as f64];
    let ann = annotations(
        d.path(),
        &[(2, win(2), true), (9, win(9), true), (16, win(16), true)],
    );
    let a = analyze(&video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    assert!(
        a.vehicles[0].used >= 10,
        "frames at the edge are usable: {}",
        a.vehicles[0].used
    );
    let v = &a.model.vehicles[0];
    // The drawn window: the key's grown by the margin, past the frame's edge.
    let m = AnalyzeOptions::default().window_margin;
    for f in 2..=16 {
        let w = v.window(f as f64).unwrap();
        assert!(
            (w[0] + m).abs() < 1e-6 && (w[1] - (2.0 + f as f64 - m)).abs() < 1e-6,
            "frame {f}: {w:?}"
        );
    }
}

#[test]
fn keys_without_masks_get_proposed_ones() {
    let d = tempfile::tempdir().unwrap();
    let video = clip(d.path(), 48, 32, 24, 8, 6, |f| {
        (4 + f as i64, 4 + f as i64 / 2)
    });
    let win = |f: usize| {
        [
            2.0 + f as f64,
            2.0 + (f / 2) as f64,
            14.0 + f as f64,
            12.0 + (f / 2) as f64,
        ]
    };
    let ann = annotations(
        d.path(),
        &[
            (2, win(2), false),
            (10, win(10), false),
            (18, win(18), false),
        ],
    );
    let a = analyze(&video, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    let v = &a.model.vehicles[0];
    // The proposed polygon hugs the 8×6 block inside the 12×10 window.
    let poly: Vec<[f32; 2]> = (0..v.vertices)
        .map(|j| [v.mean[2 * j], v.mean[2 * j + 1]])
        .collect();
    let (x0, x1) = poly
        .iter()
        .fold((1f32, 0f32), |(a, b), p| (a.min(p[0]), b.max(p[0])));
    let (y0, y1) = poly
        .iter()
        .fold((1f32, 0f32), |(a, b), p| (a.min(p[1]), b.max(p[1])));
    assert!(
        (x0 - 2.0 / 12.0).abs() < 0.1 && (x1 - 10.0 / 12.0).abs() < 0.1,
        "x {x0}..{x1}"
    );
    assert!(
        (y0 - 2.0 / 10.0).abs() < 0.12 && (y1 - 8.0 / 10.0).abs() < 0.12,
        "y {y0}..{y1}"
    );
}

#[test]
fn colour_in_colour_out() {
    use lanesprite::io::{write_png, Frame, Layout};
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let (w, h) = (40usize, 24usize);
    for f in 0..16usize {
        let mut fr = Frame::filled(Layout::Rgb, w, h, [70, 75, 80]);
        for y in 8..14 {
            for x in 4 + f..12 + f {
                let i = y * w + x;
                fr.planes[0][i] = 200;
                fr.planes[1][i] = 40 + (x - f) as u8 * 9;
                fr.planes[2][i] = 30;
            }
        }
        write_png(&frames.join(format!("{f:04}.png")), &fr).unwrap();
    }
    let key = |f: usize| {
        let (x0, x1) = (3.0 + f as f64, 13.0 + f as f64);
        format!(
            "{{ frame = {f}, window = [{x0}, 7, {x1}, 15], mask = [[{0}, 8], [{1}, 8], [{1}, 14], [{0}, 14]] }}",
            x0 + 1.0,
            x1 - 1.0
        )
    };
    let ann = d.path().join("cars.toml");
    std::fs::write(
        &ann,
        format!(
            "[[vehicle]]\nname = \"red\"\nkeys = [{}, {}, {}]\n",
            key(2),
            key(7),
            key(12)
        ),
    )
    .unwrap();
    let a = analyze(&frames, &ann, &AnalyzeOptions::default(), &mut ()).unwrap();
    assert_eq!(
        a.model.layout,
        Layout::Rgb,
        "an RGB PNG folder gives an RGB pack"
    );
    let v = &a.model.vehicles[0];
    // The red channel of the sprite's mean is red, green and blue are not,
    // at the sprite's centre (inside the body).
    let r = v.plane_range(Layout::Rgb, 0);
    let b = v.plane_range(Layout::Rgb, 2);
    let (cw, ch) = v.common;
    let mid = |range: std::ops::Range<usize>| v.mean[range.start + (ch / 2) * cw + cw / 2];
    assert!(
        mid(r) > 180.0 && mid(b) < 60.0,
        "red {} blue {}",
        mid(v.plane_range(Layout::Rgb, 0)),
        mid(v.plane_range(Layout::Rgb, 2))
    );
    let bytes = lanesprite::scene::writer::pack_bytes(&a.model, Default::default()).unwrap();
    assert_eq!(
        lanesprite_core::pack::ScenePack::parse(&bytes)
            .unwrap()
            .layout(),
        Layout::Rgb
    );
}
