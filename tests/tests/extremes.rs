//! Compositing edge cases on tiny hand-made scenes, drawn as ASCII so a
//! failure shows the picture: occluders in front, nearer over farther, every
//! frame edge, windows off screen / one pixel wide / larger than the frame /
//! of zero area, K = 0, coefficients at ±max, black and saturated pixels
//! under a shadow.

use lanesprite::io::{Frame, Layout};
use lanesprite::scene::model::{SceneModel, VehicleModel};
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;
use lanesprite_testkit::pack_of;

const W: usize = 12;
const H: usize = 8;

/// A flat square vehicle: colour `c`, window fixed at `win` for all time.
fn flat(name: &str, win: [f64; 4], c: f32) -> VehicleModel {
    let (cw, ch) = (4, 4);
    let mut mean = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
    mean.extend(std::iter::repeat_n(c, cw * ch));
    VehicleModel {
        name: name.into(),
        common: (cw, ch),
        vertices: 4,
        has_shadow: false,
        t_ref: 0,
        traj: [
            [0.0, win[0], 0.0],
            [0.0, win[1], 0.0],
            [0.0, win[2], 0.0],
            [0.0, win[3], 0.0],
        ],
        path: (0, 9),
        observed: (0, 9),
        track_first: 0,
        mean,
        basis: vec![],
        eigenvalues: vec![],
        coeffs: vec![vec![]; 10],
        corrections: vec![],
    }
}

fn scene(vehicles: Vec<VehicleModel>, bg: u8, occluder: Option<&[(usize, usize)]>) -> SceneModel {
    SceneModel {
        layout: Layout::Mono,
        width: W,
        height: H,
        fps: (25, 1),
        source_frames: 10,
        background: Frame::filled(Layout::Mono, W, H, [bg, 0, 0]),
        occlusion: occluder.map(|px| {
            let mut m = vec![false; W * H];
            for &(x, y) in px {
                m[y * W + x] = true;
            }
            m
        }),
        vehicles,
        road: None,
        exposure: vec![],
    }
}

fn render(model: &SceneModel, inst: &[Instance], opts: RenderOptions) -> (Vec<u8>, usize) {
    let bytes = pack_of(model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let mut buf = vec![0u8; W * H];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    let n = render_frame(&pack, inst, 3, &opts, &mut buf, &mut scratch).unwrap();
    (buf, n)
}

/// `.` background 100, `#` 200, `o` 50, `+` anything else.
fn ascii(buf: &[u8]) -> Vec<String> {
    buf.chunks(W)
        .map(|r| {
            r.iter()
                .map(|&v| match v {
                    100 => '.',
                    200 => '#',
                    50 => 'o',
                    _ => '+',
                })
                .collect()
        })
        .collect()
}

fn all(n: usize) -> Vec<Instance> {
    (0..n as u16).map(|v| Instance::replay(v, 0, 0)).collect()
}

fn opts() -> RenderOptions {
    RenderOptions {
        resample: Resample::Bicubic,
        ..Default::default()
    }
}

#[test]
fn pixel_aligned_square_and_occluder_in_front() {
    let m = scene(
        vec![flat("a", [2.0, 1.0, 6.0, 5.0], 200.0)],
        100,
        Some(&[(3, 2), (4, 2)]),
    );
    let (buf, n) = render(&m, &all(1), opts());
    assert_eq!(n, 1);
    assert_eq!(
        ascii(&buf),
        [
            "............",
            "..####......",
            "..#..#......",
            "..####......",
            "..####......",
            "............",
            "............",
            "............",
        ],
        "the occluder pixels (3,2) and (4,2) stay background"
    );
}

#[test]
fn nearer_vehicle_covers_farther_whatever_the_instance_order() {
    let far = flat("far", [1.0, 1.0, 6.0, 5.0], 200.0);
    let near = flat("near", [4.0, 2.0, 9.0, 7.0], 50.0);
    let want = [
        "............",
        ".#####......",
        ".###ooooo...",
        ".###ooooo...",
        ".###ooooo...",
        "....ooooo...",
        "....ooooo...",
        "............",
    ];
    let m = scene(vec![far.clone(), near.clone()], 100, None);
    assert_eq!(ascii(&render(&m, &all(2), opts()).0), want);
    let m = scene(vec![near, far], 100, None);
    assert_eq!(
        ascii(&render(&m, &all(2), opts()).0),
        want,
        "order in the pack does not matter"
    );
}

#[test]
fn clipped_at_every_edge() {
    let cases: [([f64; 4], [&str; 8]); 4] = [
        (
            [-2.0, -2.0, 2.0, 2.0],
            [
                "##..........",
                "##..........",
                "............",
                "............",
                "............",
                "............",
                "............",
                "............",
            ],
        ),
        (
            [10.0, 6.0, 15.0, 11.0],
            [
                "............",
                "............",
                "............",
                "............",
                "............",
                "............",
                "..........##",
                "..........##",
            ],
        ),
        (
            [-3.0, 3.0, 1.0, 5.0],
            [
                "............",
                "............",
                "............",
                "#...........",
                "#...........",
                "............",
                "............",
                "............",
            ],
        ),
        (
            [11.0, -9.0, 14.0, 1.0],
            [
                "...........#",
                "............",
                "............",
                "............",
                "............",
                "............",
                "............",
                "............",
            ],
        ),
    ];
    for (win, want) in cases {
        let m = scene(vec![flat("a", win, 200.0)], 100, None);
        assert_eq!(
            ascii(&render(&m, &all(1), opts()).0),
            want,
            "window {win:?}"
        );
    }
}

#[test]
fn off_screen_huge_thin_and_empty_windows() {
    for win in [
        [-20.0, 0.0, -10.0, 5.0],
        [12.0, 0.0, 20.0, 5.0],
        [0.0, 8.0, 5.0, 12.0],
        [0.0, -9.0, 5.0, 0.0],
    ] {
        let m = scene(vec![flat("a", win, 200.0)], 100, None);
        let (buf, n) = render(&m, &all(1), opts());
        assert_eq!(n, 0, "{win:?} is off screen");
        assert!(buf.iter().all(|&v| v == 100));
    }
    let m = scene(
        vec![flat("a", [-500.0, -300.0, 900.0, 700.0], 200.0)],
        100,
        None,
    );
    assert!(
        render(&m, &all(1), opts()).0.iter().all(|&v| v == 200),
        "larger than the frame covers it"
    );
    let m = scene(vec![flat("a", [5.0, 2.0, 6.0, 6.0], 200.0)], 100, None);
    let art = ascii(&render(&m, &all(1), opts()).0);
    assert_eq!(art[1], "............");
    assert_eq!(art[3], ".....#......", "one pixel wide");
    for win in [
        [5.0, 2.0, 5.0, 6.0],
        [5.0, 2.0, 9.0, 2.0],
        [6.0, 2.0, 5.0, 6.0],
    ] {
        let m = scene(vec![flat("a", win, 200.0)], 100, None);
        let (buf, n) = render(&m, &all(1), opts());
        assert_eq!(n, 0, "zero or negative area {win:?}");
        assert!(buf.iter().all(|&v| v == 100));
    }
}

/// A vehicle with one component that adds `amp` grey levels everywhere.
fn with_component(amp: f32, coef: f32) -> VehicleModel {
    let mut v = flat("a", [0.0, 0.0, 12.0, 8.0], 128.0);
    let n = v.mean.len();
    let mut b = vec![0.0f32; n];
    b[8..].iter_mut().for_each(|x| *x = amp);
    v.basis = vec![b];
    v.eigenvalues = vec![1.0];
    v.coeffs = vec![vec![coef]; 10];
    v
}

#[test]
fn k_zero_is_the_mean() {
    let m = scene(vec![with_component(1.0, 50.0)], 100, None);
    let full = render(&m, &all(1), opts()).0;
    assert!(full.iter().all(|&v| v == 178), "mean 128 + 50");
    let mean = render(
        &m,
        &all(1),
        RenderOptions {
            levels: 0,
            ..opts()
        },
    )
    .0;
    assert!(mean.iter().all(|&v| v == 128), "K = 0 draws the mean only");
}

#[test]
fn extreme_coefficients_saturate_not_wrap() {
    for (coef, want) in [(1.0e6f32, 255u8), (-1.0e6, 0)] {
        let m = scene(vec![with_component(1.0, coef)], 100, None);
        let buf = render(&m, &all(1), opts()).0;
        assert!(
            buf.iter().all(|&v| v == want),
            "coef {coef}: {:?}",
            &buf[..4]
        );
    }
}

#[test]
fn shadows_over_black_and_saturated_background() {
    let shadowed = |ratio: f32, bg: u8| {
        let mut v = flat("a", [0.0, 0.0, 12.0, 8.0], 200.0);
        // A tiny polygon in a corner; the rest of the window is shadow.
        v.mean[..8].copy_from_slice(&[0.0, 0.0, 0.01, 0.0, 0.01, 0.01, 0.0, 0.01]);
        v.has_shadow = true;
        v.mean.extend(std::iter::repeat_n(ratio, 16));
        render(&scene(vec![v], bg, None), &all(1), opts()).0[W * 4 + 6]
    };
    assert_eq!(shadowed(0.5, 255), 128, "255 × 0.5 rounds to 128");
    assert_eq!(
        shadowed(1.5, 255),
        255,
        "brightening a saturated pixel saturates"
    );
    assert_eq!(shadowed(1.5, 200), 255);
    assert_eq!(shadowed(0.5, 0), 0, "black stays black");
    assert_eq!(shadowed(3.9, 100), 255);
    assert_eq!(shadowed(-1.0, 100), 0, "a negative ratio clamps to 0");
}

/// A model registered 2 px to the right (its window corrections) is drawn
/// where a model whose trajectory is 2 px to the right is: the same bytes.
/// A correction that varies along the track moves the window with it.
#[test]
fn window_corrections_move_the_drawn_window() {
    let mut shifted = flat("a", [2.0, 1.0, 6.0, 5.0], 200.0);
    shifted.corrections = vec![[2.0, 0.0, 2.0, 0.0]; 10];
    let moved = flat("a", [4.0, 1.0, 8.0, 5.0], 200.0);
    let a = render(&scene(vec![shifted], 100, None), &all(1), opts()).0;
    let b = render(&scene(vec![moved], 100, None), &all(1), opts()).0;
    assert_eq!(ascii(&a), ascii(&b));
    assert_eq!(a, b);
    assert_eq!(ascii(&a)[2], "....####....");
    // Frame 3 (what `render` draws) takes the track's fourth correction:
    // the window grows 1 px down there.
    let mut grown = flat("a", [2.0, 1.0, 6.0, 5.0], 200.0);
    grown.corrections = (0..10)
        .map(|f| {
            if f == 3 {
                [0.0, 0.0, 0.0, 1.0]
            } else {
                [0.0; 4]
            }
        })
        .collect();
    let g = ascii(&render(&scene(vec![grown], 100, None), &all(1), opts()).0);
    assert_eq!(
        &g[1..7],
        [
            "..####......",
            "..####......",
            "..####......",
            "..####......",
            "..####......",
            "............"
        ]
    );
}

/// The exposure track: a replay frame is the rendered frame with its
/// brightness multiplied by the source frame's gain (luma only in 4:2:0),
/// and a gain of 1 changes nothing.
#[test]
fn exposure_scales_the_brightness_of_a_replay_frame() {
    use lanesprite_core::exposure::expose_band;
    use lanesprite_core::render::Band;
    let mut m = scene(vec![flat("a", [2.0, 1.0, 6.0, 5.0], 200.0)], 100, None);
    m.layout = Layout::Yuv420;
    m.background = Frame::filled(Layout::Yuv420, W, H, [100, 90, 160]);
    m.vehicles[0].mean = {
        let mut v = vec![0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0, 1.0];
        v.extend(std::iter::repeat_n(200.0, 16));
        v.extend(std::iter::repeat_n(128.0, 8));
        v
    };
    m.exposure = (0..10).map(|f| 1.0 + 0.1 * f as f32).collect();
    let bytes = pack_of(&m, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    assert_eq!(pack.exposure(0), Some(8192));
    assert_eq!(pack.exposure(3), Some((1.3f64 * 8192.0).round() as i16));
    assert_eq!(pack.exposure(10), None);
    let mut buf = vec![0u8; Layout::Yuv420.frame_bytes(W, H)];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    render_frame(&pack, &all(1), 3, &opts(), &mut buf, &mut scratch).unwrap();
    let plain = buf.clone();
    let data = &mut buf[..];
    expose_band(
        &pack,
        Band { y0: 0, y1: H, data },
        i32::from(pack.exposure(3).unwrap()),
    );
    for (i, (&p, &e)) in plain.iter().zip(&buf).enumerate() {
        let want = if i < W * H {
            ((p as f64 * 1.3).round()).min(255.0) as u8
        } else {
            p
        };
        assert_eq!(e, want, "sample {i}");
    }
    let data = &mut buf[..];
    let before = data.to_vec();
    expose_band(&pack, Band { y0: 0, y1: H, data }, 8192);
    assert_eq!(buf, before);
}
