use super::output;
use super::*;
use std::path::PathBuf;

fn scene() -> SynthScene {
    SynthScene::generate(&SynthParams::default())
}

fn rational(c: &[f64; 3], tau: f64) -> f64 {
    (c[0] * tau + c[1]) / (1.0 + c[2] * tau)
}

#[test]
fn trajectory_is_exactly_rational() {
    let s = scene();
    for (vi, v) in s.vehicles.iter().enumerate() {
        let (a, b) = v.path;
        assert!(a <= b, "{} never visible", v.name);
        for k in 0..=200 {
            let t = a as f64 - 5.0 + (b - a + 10) as f64 * k as f64 / 200.0;
            let w = s.window(vi, t);
            for (c, (&wc, traj)) in w.iter().zip(&v.traj).enumerate() {
                let r = rational(traj, t - v.t_ref);
                assert!(
                    (wc - r).abs() < 1e-9,
                    "{} coord {c} at t={t}: {wc} vs {r}",
                    v.name
                );
            }
            // Shared denominator, r = V / Z0, pole outside the path.
            for c in 0..4 {
                assert_eq!(v.traj[c][2], v.depth[1] / v.depth[0]);
            }
            assert!(v.depth[0] + v.depth[1] * (t - v.t_ref) > 1.0);
        }
    }
}

#[test]
fn vehicles_are_varied_and_enter_and_leave_at_edges() {
    for seed in 1..=4 {
        check_vehicles(&SynthScene::generate(&SynthParams {
            seed,
            ..SynthParams::default()
        }));
    }
}

fn check_vehicles(s: &SynthScene) {
    let (w, h) = (s.params.width as f64, s.params.height as f64);
    assert!(s.vehicles.len() >= 6);
    let kinds: std::collections::BTreeSet<_> = s.vehicles.iter().map(|v| v.kind).collect();
    assert!(kinds.len() >= 5, "{kinds:?}");
    let lanes: std::collections::BTreeSet<_> = s.vehicles.iter().map(|v| v.lane).collect();
    assert!(lanes.len() >= 3);
    let mut complete = 0;
    for (vi, v) in s.vehicles.iter().enumerate() {
        assert!((6..=12).contains(&v.polygon.len()), "{}", v.name);
        assert!(v
            .polygon
            .iter()
            .all(|p| (0.0..=1.0).contains(&p[0]) && (0.0..=1.0).contains(&p[1])));
        let (a, b) = v.path;
        let meets = |t: i64| s.meets(&s.window(vi, t as f64));
        assert!(
            meets(a) && meets(b) && !meets(a - 1) && !meets(b + 1),
            "{}",
            v.name
        );
        let crosses = |t: i64| {
            let win = s.window(vi, t as f64);
            win[0] < 0.0 || win[1] < 0.0 || win[2] > w || win[3] > h
        };
        assert!(
            crosses(a) && crosses(b),
            "{} does not cross an edge",
            v.name
        );
        assert!(
            output::key_frames(s, vi).len() >= 3,
            "{} has too few key frames",
            v.name
        );
        if a > 0 && b < s.params.frames as i64 - 1 {
            complete += 1;
        }
    }
    assert!(
        complete * 2 > s.vehicles.len(),
        "most vehicles enter and leave within the clip"
    );
    assert!(
        s.vehicles.iter().any(|v| v.path.0 < 0),
        "one already in view at frame 0"
    );
    assert!(
        s.vehicles
            .iter()
            .any(|v| v.path.1 >= s.params.frames as i64),
        "one still in view at the end"
    );
}

#[test]
fn some_vehicle_passes_under_the_occluder() {
    let s = scene();
    assert!(s.occluder.iter().any(|&o| o));
    let n = s.params.frames;
    let under = (0..s.vehicles.len()).filter(|&v| {
        let hidden: Vec<usize> = (0..n).filter(|&f| s.occluded(v, f)).collect();
        let (Some(&first), Some(&last)) = (hidden.first(), hidden.last()) else {
            return false;
        };
        (0..first).any(|f| s.fully_visible(v, f)) && (last..n).any(|f| s.fully_visible(v, f))
    });
    assert!(under.count() >= 1);
}

#[test]
fn occluder_on_top_and_values_in_range() {
    for layout in [Layout::Yuv420, Layout::Mono, Layout::Rgb] {
        let p = SynthParams {
            layout,
            frames: 150,
            ..SynthParams::default()
        };
        let s = SynthScene::generate(&p);
        for f in (0..p.frames).step_by(7) {
            let fr = s.frame(f);
            assert_eq!(fr.layout, layout);
            for (k, plane) in fr.planes.iter().enumerate() {
                assert_eq!(plane.len(), fr.plane_size(k).0 * fr.plane_size(k).1);
                if layout == Layout::Yuv420 {
                    let (lo, hi) = if k == 0 { (16, 235) } else { (16, 240) };
                    assert!(plane.iter().all(|&x| (lo..=hi).contains(&x)));
                }
                if k == 0 || layout == Layout::Rgb {
                    for (i, &o) in s.occluder.iter().enumerate() {
                        if o {
                            assert_eq!(
                                plane[i], s.background.planes[k][i],
                                "frame {f} plane {k} pixel {i}"
                            );
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn deterministic_in_the_seed() {
    let a = SynthScene::generate(&SynthParams::default());
    let b = SynthScene::generate(&SynthParams::default());
    let c = SynthScene::generate(&SynthParams {
        seed: 2,
        ..SynthParams::default()
    });
    for f in [0, 60, 149] {
        assert_eq!(a.frame(f), b.frame(f));
        assert_ne!(a.frame(f), c.frame(f));
    }
    assert_eq!(a.background, b.background);
    assert_ne!(a.background, c.background);
}

#[test]
fn draw_order_is_far_to_near() {
    let s = scene();
    for f in 0..s.params.frames {
        let order = s.draw_order(f);
        let z: Vec<f64> = order
            .iter()
            .map(|&v| {
                let veh = &s.vehicles[v];
                veh.depth[0] + veh.depth[1] * (f as f64 - veh.t_ref)
            })
            .collect();
        assert!(z.windows(2).all(|p| p[0] >= p[1]));
        assert_eq!(
            order.len(),
            (0..s.vehicles.len()).filter(|&v| s.visible(v, f)).count()
        );
    }
}

#[test]
fn appearance_and_alpha_agree() {
    let s = scene();
    for v in 0..s.vehicles.len() {
        let (cw, ch) = (48, 64);
        let alpha = s.body_alpha(v, cw, ch);
        let (sprite, shadow) = s.appearance(v, s.vehicles[v].t_ref, cw, ch);
        assert_eq!((sprite.width, sprite.height), (cw, ch));
        assert_eq!(shadow.len(), cw * ch);
        for i in 0..cw * ch {
            assert!((0.0..=1.0).contains(&alpha[i]));
            assert!((0.45..=1.0).contains(&shadow[i]), "{}", shadow[i]);
            if alpha[i] == 1.0 {
                assert_eq!(shadow[i], 1.0);
            }
        }
        // Area of the polygon equals the summed coverage.
        let area: f64 = alpha.iter().map(|&a| a as f64).sum::<f64>() / (cw * ch) as f64;
        let poly = &s.vehicles[v].polygon;
        let exact = super::clipped_area(poly, -1.0, 2.0, -1.0, 2.0);
        assert!((area - exact).abs() < 1e-5, "{area} vs {exact}");
        assert!(shadow.iter().any(|&x| x < 0.8), "a visible shadow");
    }
}

#[test]
fn y4m_holds_every_frame() {
    let p = SynthParams {
        frames: 3,
        ..SynthParams::default()
    };
    let s = SynthScene::generate(&p);
    let tmp = tempfile::tempdir().expect("temp dir");
    let path = tmp.path().join("v.y4m");
    write_y4m(&s, &path).expect("y4m");
    let bytes = std::fs::read(&path).expect("read");
    let header = b"YUV4MPEG2 W320 H240 F30:1 C420jpeg\n";
    assert!(bytes.starts_with(header));
    let frame = Layout::Yuv420.frame_bytes(320, 240);
    assert_eq!(bytes.len(), header.len() + 3 * (6 + frame));
    let f2 = s.frame(2);
    assert_eq!(
        &bytes[bytes.len() - frame..][..320 * 240],
        &f2.planes[0][..]
    );
}

fn fixture_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures/synth")
}

const FIXTURE_FILES: [&str; 6] = [
    "annotations.toml",
    "windows.csv",
    "background.png",
    "occluder.png",
    "contact.png",
    "video.sha256",
];

#[test]
fn fixture_is_current() {
    let s = scene();
    let dir = fixture_dir();
    if std::env::var_os("LANESPRITE_REGEN").is_some() {
        write_fixture(&s, &dir).expect("write fixture");
    }
    let tmp = tempfile::tempdir().expect("temp dir");
    write_fixture(&s, tmp.path()).expect("write fixture");
    for name in FIXTURE_FILES {
        let fresh = std::fs::read(tmp.path().join(name)).expect("fresh file");
        let committed = std::fs::read(dir.join(name)).unwrap_or_default();
        assert!(
            fresh == committed,
            "fixtures/synth/{name} is out of date; regenerate with \
             `LANESPRITE_REGEN=1 cargo test -p lanesprite --lib synth` and commit it"
        );
    }
}

/// Dump frames and sprites to `$LANESPRITE_SYNTH_DUMP` for looking at.
#[test]
#[ignore]
fn dump_pictures() {
    let Some(dir) = std::env::var_os("LANESPRITE_SYNTH_DUMP") else {
        return;
    };
    let dir = PathBuf::from(dir);
    std::fs::create_dir_all(&dir).expect("dir");
    let s = scene();
    let (w, h) = (s.params.width, s.params.height);
    for f in [0, 20, 40, 60, 80, 100, 120, 149] {
        let rgb: Vec<u8> = s.render_rgb(f).into_iter().flatten().collect();
        output::write_png(&dir.join(format!("frame{f:03}.png")), w, h, 3, &rgb).expect("png");
    }
    let rs = SynthScene::generate(&SynthParams {
        layout: Layout::Rgb,
        ..SynthParams::default()
    });
    for (vi, v) in s.vehicles.iter().enumerate() {
        let (fr, sh) = rs.appearance(vi, v.t_ref, 96, 128);
        let mut rgb = Vec::new();
        for (i, &shi) in sh.iter().enumerate() {
            for k in 0..3 {
                let x = fr.planes[k][i] as f32;
                rgb.push(if x == 0.0 {
                    (shi * 255.0) as u8
                } else {
                    x as u8
                });
            }
        }
        output::write_png(
            &dir.join(format!("sprite-{}.png", v.name)),
            96,
            128,
            3,
            &rgb,
        )
        .expect("png");
    }
    for (vi, v) in s.vehicles.iter().enumerate() {
        let keys = output::key_frames(&s, vi);
        let edges = |t: i64| {
            let win = s.window(vi, t as f64);
            let mut e = String::new();
            for (cut, name) in [
                (win[0] < 0.0, 'L'),
                (win[1] < 0.0, 'T'),
                (win[2] > w as f64, 'R'),
                (win[3] > h as f64, 'B'),
            ] {
                if cut {
                    e.push(name);
                }
            }
            e
        };
        let hidden: Vec<usize> = (0..s.params.frames)
            .filter(|&f| s.occluded(vi, f))
            .collect();
        eprintln!(
            "  enters {} leaves {} occluded frames {:?}..{:?}",
            edges(v.path.0),
            edges(v.path.1),
            hidden.first(),
            hidden.last()
        );
        eprintln!(
            "{:12} {:9} lane {} {} path {:?} keys {:?} t_ref {} z {:?}",
            v.name,
            v.kind,
            v.lane,
            if v.approaching { "appr" } else { "rec " },
            v.path,
            keys,
            v.t_ref,
            v.depth
        );
    }
}

#[test]
fn occluder_only_hides_vehicles_behind_the_gantry() {
    // Physical consistency of "occluder on top": a window touching an
    // occluder pixel belongs to a vehicle farther than the gantry plane.
    let s = scene();
    let z_gantry_max = 24.0 * s.cam.ca + 12.0 * s.cam.sa;
    for (vi, v) in s.vehicles.iter().enumerate() {
        for f in 0..s.params.frames {
            let z = v.depth[0] + v.depth[1] * (f as f64 - v.t_ref);
            assert!(
                !s.occluded(vi, f) || z > z_gantry_max,
                "{} frame {f} z {z}",
                v.name
            );
        }
    }
}
