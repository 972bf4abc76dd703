//! Shared helpers of the integration tests: packs of the toy scene, whole and
//! banded rendering through the core, PSNR, pictures.

use lanesprite::io::{Frame, Layout};
use lanesprite::scene::model::SceneModel;
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{band_bytes, render_band_with, scratch_words, Band, RenderOptions};
use lanesprite_core::scenario::Instance;
use lanesprite_core::still::StillCache;
use std::path::PathBuf;

/// Pack bytes of `model`.
pub fn pack_of(model: &SceneModel, precision: Precision) -> Vec<u8> {
    pack_bytes(model, precision).expect("model fits the pack format")
}

/// Every vehicle replayed at its own times from output frame 0.
pub fn replay(pack: &ScenePack<'_>) -> Vec<Instance> {
    (0..pack.vehicle_count() as u16)
        .map(|v| Instance::replay(v, 0, 0))
        .collect()
}

/// Render frame `f` through the core in bands of `band` rows; returns the
/// frame's planes packed.
pub fn render_core(
    pack: &ScenePack<'_>,
    inst: &[Instance],
    f: u64,
    opts: &RenderOptions,
    band: usize,
) -> Vec<u8> {
    render_core_with(pack, inst, f, opts, band, None)
}

/// [`render_core`] through a still cache and its arena.
pub fn render_core_with(
    pack: &ScenePack<'_>,
    inst: &[Instance],
    f: u64,
    opts: &RenderOptions,
    band: usize,
    mut still: Option<(&mut StillCache, &mut [i16])>,
) -> Vec<u8> {
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut scratch = vec![0i32; scratch_words(pack)];
    let mut planes: Vec<Vec<u8>> = (0..layout.planes()).map(|_| Vec::new()).collect();
    let mut y0 = 0;
    while y0 < h {
        let y1 = (y0 + band).min(h);
        let mut buf = vec![0u8; band_bytes(layout, w, h, y0, y1)];
        render_band_with(
            pack,
            inst,
            f,
            opts,
            Band {
                y0,
                y1,
                data: &mut buf,
            },
            &mut scratch,
            still.as_mut().map(|(c, d)| (&mut **c, &mut **d)),
        )
        .expect("render");
        let mut off = 0;
        for (p, plane) in planes.iter_mut().enumerate() {
            let (r0, r1) = lanesprite_core::render::plane_rows(layout, p, h, y0, y1);
            let n = layout.plane_size(p, w, h).0 * (r1 - r0);
            plane.extend_from_slice(&buf[off..off + n]);
            off += n;
        }
        y0 = y1;
    }
    planes.concat()
}

/// A packed frame as a [`Frame`].
pub fn to_frame(layout: Layout, w: usize, h: usize, bytes: &[u8]) -> Frame {
    let mut planes = Vec::new();
    let mut off = 0;
    for p in 0..layout.planes() {
        let (pw, ph) = layout.plane_size(p, w, h);
        planes.push(bytes[off..off + pw * ph].to_vec());
        off += pw * ph;
    }
    Frame {
        layout,
        width: w,
        height: h,
        planes,
    }
}

/// PSNR in dB between two equal-length sample sets (∞ when equal).
pub fn psnr(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let mse = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| (x as f64 - y as f64).powi(2))
        .sum::<f64>()
        / a.len() as f64;
    if mse == 0.0 {
        f64::INFINITY
    } else {
        10.0 * (255.0f64 * 255.0 / mse).log10()
    }
}

/// FNV-1a 64 of bytes: golden checksums of rendered frames (the core's).
pub use lanesprite_core::checksum::fnv64;

/// Set (to anything but `0`) to make a missing footage clip or ffmpeg a test
/// failure instead of a skip: `scripts/test.sh` sets it when `../shared`
/// is there, so CI cannot go green without testing the footage.
pub const REQUIRE_FOOTAGE: &str = "LANESPRITE_REQUIRE_FOOTAGE";

/// The shared footage clip `name` (`../shared/footage/NAME`, read in
/// place), or `None`, said on stderr, when it or ffmpeg is missing; a panic
/// instead when [`REQUIRE_FOOTAGE`] is set.
pub fn shared_footage(name: &str) -> Option<PathBuf> {
    let video = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/footage")
        .join(name);
    let ffmpeg = std::process::Command::new("ffmpeg")
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success());
    if video.exists() && ffmpeg {
        return Some(video);
    }
    let why = format!("{} or ffmpeg not available", video.display());
    let required = std::env::var_os(REQUIRE_FOOTAGE).is_some_and(|v| v != "0");
    assert!(!required, "{why}, and {REQUIRE_FOOTAGE} is set");
    eprintln!("skipped: {why}");
    None
}

/// Where test pictures go: `target/test-pictures/`.
pub fn picture_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/test-pictures");
    std::fs::create_dir_all(&d).ok();
    d
}

/// Write the luma plane (or RGB planes) of `frame` as a PNG, scaled up by `zoom`.
pub fn save_png(frame: &Frame, name: &str, zoom: usize) {
    let (w, h) = (frame.width * zoom, frame.height * zoom);
    let rgb = frame.layout == Layout::Rgb;
    let mut data = Vec::with_capacity(w * h * 3);
    for y in 0..h {
        for x in 0..w {
            let i = (y / zoom) * frame.width + x / zoom;
            if rgb {
                data.extend_from_slice(&[
                    frame.planes[0][i],
                    frame.planes[1][i],
                    frame.planes[2][i],
                ]);
            } else {
                let v = frame.planes[0][i];
                data.extend_from_slice(&[v, v, v]);
            }
        }
    }
    let file = std::fs::File::create(picture_dir().join(name)).expect("create png");
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w as u32, h as u32);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.write_header()
        .and_then(|mut wr| wr.write_image_data(&data))
        .expect("write png");
}

/// The samples of `a` and `b` inside vehicle `v`'s own window (its replay
/// instance) at frame `f`, every plane.
pub fn vehicle_window_samples(
    model: &SceneModel,
    v: usize,
    f: u64,
    a: &[u8],
    b: &[u8],
) -> (Vec<u8>, Vec<u8>) {
    window_samples(model, &[Instance::replay(v as u16, 0, 0)], f, a, b)
}

/// The samples of `a` and `b` (packed frames of `model`'s geometry) inside
/// the windows of `inst` at frame `f`, every plane, as two equal vectors.
pub fn window_samples(
    model: &SceneModel,
    inst: &[Instance],
    f: u64,
    a: &[u8],
    b: &[u8],
) -> (Vec<u8>, Vec<u8>) {
    let (layout, w, h) = (model.layout, model.width, model.height);
    let mut inside = vec![false; w * h];
    for i in inst {
        if let Some((win, _)) = lanesprite::measure::reference::place(model, i, f) {
            let x0 = win[0].floor().max(0.0) as usize;
            let y0 = win[1].floor().max(0.0) as usize;
            let x1 = (win[2].ceil().max(0.0) as usize).min(w);
            let y1 = (win[3].ceil().max(0.0) as usize).min(h);
            for y in y0..y1 {
                for x in x0..x1 {
                    inside[y * w + x] = true;
                }
            }
        }
    }
    let (mut va, mut vb) = (Vec::new(), Vec::new());
    let mut off = 0;
    for p in 0..layout.planes() {
        let (pw, ph) = layout.plane_size(p, w, h);
        let s = layout.shift(p);
        for y in 0..ph {
            for x in 0..pw {
                if inside[(y << s).min(h - 1) * w + (x << s).min(w - 1)] {
                    va.push(a[off + y * pw + x]);
                    vb.push(b[off + y * pw + x]);
                }
            }
        }
        off += pw * ph;
    }
    (va, vb)
}
