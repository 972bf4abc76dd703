//! Colour conversion, files: PNG, Y4M, the committed fixture and its SHA-256.

use super::SynthScene;
use lanesprite::io::{Frame, Layout};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::fs;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// Convert 8-bit RGB pixels to a frame: RGB planes, full-range BT.601 grey
/// (Mono), or BT.601 limited-range YUV 4:2:0 with chroma from the 2 × 2
/// block average; integer arithmetic, round to nearest.
pub(crate) fn to_frame(rgb: &[[u8; 3]], w: usize, h: usize, layout: Layout) -> Frame {
    let mut frame = Frame::filled(layout, w, h, [0, 0, 0]);
    match layout {
        Layout::Rgb => {
            for (k, plane) in frame.planes.iter_mut().enumerate() {
                for (o, p) in plane.iter_mut().zip(rgb) {
                    *o = p[k];
                }
            }
        }
        Layout::Mono => {
            for (o, p) in frame.planes[0].iter_mut().zip(rgb) {
                let (r, g, b) = (p[0] as u32, p[1] as u32, p[2] as u32);
                *o = ((77 * r + 150 * g + 29 * b + 128) >> 8).min(255) as u8;
            }
        }
        Layout::Yuv420 => {
            for (o, p) in frame.planes[0].iter_mut().zip(rgb) {
                let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
                *o = (((66 * r + 129 * g + 25 * b + 128) >> 8) + 16).clamp(16, 235) as u8;
            }
            let (cw, ch) = layout.plane_size(1, w, h);
            for cy in 0..ch {
                for cx in 0..cw {
                    let (mut su, mut sv, mut n) = (0i32, 0i32, 0i32);
                    for y in 2 * cy..(2 * cy + 2).min(h) {
                        for x in 2 * cx..(2 * cx + 2).min(w) {
                            let p = rgb[y * w + x];
                            let (r, g, b) = (p[0] as i32, p[1] as i32, p[2] as i32);
                            su += -38 * r - 74 * g + 112 * b;
                            sv += 112 * r - 94 * g - 18 * b;
                            n += 1;
                        }
                    }
                    let d = 256 * n.max(1);
                    let q = |s: i32| (128 + (s + d / 2).div_euclid(d)).clamp(16, 240) as u8;
                    frame.planes[1][cy * cw + cx] = q(su);
                    frame.planes[2][cy * cw + cx] = q(sv);
                }
            }
        }
    }
    frame
}

fn png_err(e: png::EncodingError) -> io::Error {
    io::Error::other(e)
}

/// Write 8-bit pixels (`channels` 1 or 3) as a PNG file.
pub(crate) fn write_png(
    path: &Path,
    w: usize,
    h: usize,
    channels: usize,
    data: &[u8],
) -> io::Result<()> {
    let file = BufWriter::new(fs::File::create(path)?);
    let dims = |x: usize| {
        u32::try_from(x).map_err(|_| io::Error::new(io::ErrorKind::InvalidInput, "image too large"))
    };
    let mut enc = png::Encoder::new(file, dims(w)?, dims(h)?);
    enc.set_color(if channels == 1 {
        png::ColorType::Grayscale
    } else {
        png::ColorType::Rgb
    });
    enc.set_depth(png::BitDepth::Eight);
    let mut writer = enc.write_header().map_err(png_err)?;
    writer.write_image_data(data).map_err(png_err)?;
    writer.finish().map_err(png_err)
}

/// Write the scene's video as Y4M (Mono or YUV 4:2:0; RGB is refused).
pub fn write_y4m(scene: &SynthScene, path: &Path) -> io::Result<()> {
    let cs = match scene.params.layout {
        Layout::Mono => y4m::Colorspace::Cmono,
        Layout::Yuv420 => y4m::Colorspace::C420jpeg,
        Layout::Rgb => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                "Y4M cannot hold RGB frames; generate Mono or Yuv420",
            ))
        }
    };
    let y4m_err = |e: y4m::Error| io::Error::other(format!("{e:?}"));
    let file = BufWriter::new(fs::File::create(path)?);
    let mut enc = y4m::encode(
        scene.params.width,
        scene.params.height,
        y4m::Ratio::new(scene.fps.0 as usize, scene.fps.1 as usize),
    )
    .with_colorspace(cs)
    .write_header(file)
    .map_err(y4m_err)?;
    for f in 0..scene.params.frames {
        let fr = scene.frame(f);
        let empty: &[u8] = &[];
        let planes = match scene.params.layout {
            Layout::Mono => [&fr.planes[0][..], empty, empty],
            _ => [&fr.planes[0][..], &fr.planes[1][..], &fr.planes[2][..]],
        };
        enc.write_frame(&y4m::Frame::new(planes, None))
            .map_err(y4m_err)?;
    }
    Ok(())
}

/// Round to `d` decimals for text output, never printing `-0`.
fn fmt(x: f64, d: usize) -> String {
    let s = format!("{x:.d$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Up to four key frames spread evenly in time over the vehicle's fully
/// visible frames within the clip (the fully visible frame nearest each of
/// four evenly spaced times); none if it has fewer than three.
pub(crate) fn key_frames(scene: &SynthScene, v: usize) -> Vec<usize> {
    let full: Vec<usize> = (0..scene.params.frames)
        .filter(|&f| scene.fully_visible(v, f))
        .collect();
    let (Some(&first), Some(&last)) = (full.first(), full.last()) else {
        return Vec::new();
    };
    if full.len() < 3 {
        return Vec::new();
    }
    let k = if full.len() >= 4 { 4 } else { 3 };
    let mut keys: Vec<usize> = (0..k)
        .filter_map(|i| {
            let target = first + i * (last - first) / (k - 1);
            full.iter()
                .copied()
                .min_by_key(|&f| (f.abs_diff(target), f))
        })
        .collect();
    keys.dedup();
    keys
}

/// The annotation file (DESIGN.md's format) for the scene.
pub(crate) fn annotations(scene: &SynthScene) -> String {
    let mut s = String::new();
    let p = &scene.params;
    let _ = writeln!(
        s,
        "# lanesprite synthetic scene: {}x{}, {} frames, seed {}.\n# Exact windows rounded to 2 decimals; masks are the body polygons.\n# Regenerate: LANESPRITE_REGEN=1 cargo test -p lanesprite --lib synth",
        p.width, p.height, p.frames, p.seed
    );
    for (vi, v) in scene.vehicles.iter().enumerate() {
        let keys = key_frames(scene, vi);
        if keys.is_empty() {
            continue;
        }
        let dir = if v.approaching {
            "approaching"
        } else {
            "receding"
        };
        let _ = writeln!(s, "\n# {} ({}), lane {}, {}", v.name, v.kind, v.lane, dir);
        let _ = writeln!(s, "[[vehicle]]\nname = \"{}\"\nkeys = [", v.name);
        for f in keys {
            let w = scene.window(vi, f as f64);
            let mask: Vec<String> = v
                .polygon
                .iter()
                .map(|&[u, vv]| {
                    let x = w[0] + u * (w[2] - w[0]);
                    let y = w[1] + vv * (w[3] - w[1]);
                    format!("[{}, {}]", fmt(x, 2), fmt(y, 2))
                })
                .collect();
            let _ = writeln!(
                s,
                "  {{ frame = {f}, window = [{}, {}, {}, {}], mask = [{}] }},",
                fmt(w[0], 2),
                fmt(w[1], 2),
                fmt(w[2], 2),
                fmt(w[3], 2),
                mask.join(", ")
            );
        }
        s.push_str("]\n");
    }
    s
}

/// `frame,vehicle,x0,y0,x1,y1` for every frame and visible vehicle.
pub(crate) fn windows_csv(scene: &SynthScene) -> String {
    let mut s = String::from("frame,vehicle,x0,y0,x1,y1\n");
    for f in 0..scene.params.frames {
        for (vi, v) in scene.vehicles.iter().enumerate() {
            if scene.visible(vi, f) {
                let w = scene.window(vi, f as f64);
                let _ = writeln!(
                    s,
                    "{f},{},{},{},{},{}",
                    v.name,
                    fmt(w[0], 4),
                    fmt(w[1], 4),
                    fmt(w[2], 4),
                    fmt(w[3], 4)
                );
            }
        }
    }
    s
}

/// Six frames spread over the clip at half size, tiled 3 × 2 with 2-pixel
/// black gutters, RGB. Returns `(width, height, pixels)`.
pub(crate) fn contact_sheet(scene: &SynthScene) -> (usize, usize, Vec<u8>) {
    let (w, h) = (scene.params.width, scene.params.height);
    let (tw, th) = (w / 2, h / 2);
    let gap = 2;
    let (sw, sh) = (3 * tw + 2 * gap, 2 * th + gap);
    let mut out = vec![0u8; sw * sh * 3];
    let last = scene.params.frames.saturating_sub(1);
    for k in 0..6 {
        if scene.params.frames == 0 {
            break;
        }
        let f = (k * last + 2) / 5;
        let rgb = scene.render_rgb(f);
        let (ox, oy) = ((k % 3) * (tw + gap), (k / 3) * (th + gap));
        for y in 0..th {
            for x in 0..tw {
                for c in 0..3 {
                    let s: u32 = [(0, 0), (1, 0), (0, 1), (1, 1)]
                        .iter()
                        .map(|&(dx, dy)| rgb[(2 * y + dy) * w + 2 * x + dx][c] as u32)
                        .sum();
                    out[((oy + y) * sw + ox + x) * 3 + c] = ((s + 2) / 4) as u8;
                }
            }
        }
    }
    (sw, sh, out)
}

/// SHA-256 of the concatenated planes of every frame of the video.
pub(crate) fn video_hash(scene: &SynthScene) -> String {
    let mut h = Sha256::new();
    for f in 0..scene.params.frames {
        for p in &scene.frame(f).planes {
            h.update(p);
        }
    }
    h.finalize().iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

/// Write the fixture files into `dir` (created if missing): annotations.toml,
/// windows.csv, background.png, occluder.png, contact.png, video.sha256.
pub fn write_fixture(scene: &SynthScene, dir: &Path) -> io::Result<()> {
    fs::create_dir_all(dir)?;
    let (w, h) = (scene.params.width, scene.params.height);
    fs::write(dir.join("annotations.toml"), annotations(scene))?;
    fs::write(dir.join("windows.csv"), windows_csv(scene))?;
    let bg: Vec<u8> = scene.bg_rgb.iter().flatten().copied().collect();
    write_png(&dir.join("background.png"), w, h, 3, &bg)?;
    let occ: Vec<u8> = scene
        .occluder
        .iter()
        .map(|&o| if o { 255 } else { 0 })
        .collect();
    write_png(&dir.join("occluder.png"), w, h, 1, &occ)?;
    let (cw, ch, contact) = contact_sheet(scene);
    write_png(&dir.join("contact.png"), cw, ch, 3, &contact)?;
    let mut f = fs::File::create(dir.join("video.sha256"))?;
    writeln!(
        f,
        "{}  frames 0..{} of the {}x{} {:?} video, planes concatenated",
        video_hash(scene),
        scene.params.frames,
        w,
        h,
        scene.params.layout
    )?;
    Ok(())
}
