//! The check sheet of an annotation file (`lanesprite inspect --keys`):
//! per vehicle one PNG, its keys side by side, each the real frame around
//! the key window, enlarged (nearest neighbour, so single pixels show),
//! with the window (yellow: it must hold the vehicle *and* its shadow) and
//! the mask (green outline, body tinted: the body only, no shadow), the
//! frame number above. A person accepts or fixes a proposal from it in a
//! minute.

use crate::annotation::{Annotations, Key};
use crate::cli::error::CliError;
use crate::io::{convert, grab_frames, write_png, Frame, Layout, OpenOptions};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Tile height the crops are enlarged towards, pixels.
const TILE: f64 = 200.0;
/// Space around the window in a tile, as a fraction of its larger side.
const AROUND: f64 = 0.25;
const WINDOW: [u8; 3] = [255, 220, 0];
const MASK: [u8; 3] = [40, 255, 40];
const LABEL_H: usize = 14;

/// A 3x5 bitmap font: digits, lower-case letters and `-_.:/ `.
fn glyph(c: char) -> [u8; 5] {
    match c.to_ascii_lowercase() {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 3, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'a' => [2, 5, 7, 5, 5],
        'b' => [6, 5, 6, 5, 6],
        'c' => [3, 4, 4, 4, 3],
        'd' => [6, 5, 5, 5, 6],
        'e' => [7, 4, 6, 4, 7],
        'f' => [7, 4, 6, 4, 4],
        'g' => [3, 4, 5, 5, 3],
        'h' => [5, 5, 7, 5, 5],
        'i' => [7, 2, 2, 2, 7],
        'j' => [1, 1, 1, 5, 2],
        'k' => [5, 5, 6, 5, 5],
        'l' => [4, 4, 4, 4, 7],
        'm' => [5, 7, 7, 5, 5],
        'n' => [6, 5, 5, 5, 5],
        'o' => [2, 5, 5, 5, 2],
        'p' => [6, 5, 6, 4, 4],
        'q' => [2, 5, 5, 6, 3],
        'r' => [6, 5, 6, 5, 5],
        's' => [3, 4, 2, 1, 6],
        't' => [7, 2, 2, 2, 2],
        'u' => [5, 5, 5, 5, 7],
        'v' => [5, 5, 5, 5, 2],
        'w' => [5, 5, 7, 7, 5],
        'x' => [5, 5, 2, 5, 5],
        'y' => [5, 5, 2, 2, 2],
        'z' => [7, 1, 2, 4, 7],
        '-' => [0, 0, 7, 0, 0],
        '_' => [0, 0, 0, 0, 7],
        '.' => [0, 0, 0, 0, 2],
        ':' => [0, 2, 0, 2, 0],
        '/' => [1, 1, 2, 4, 4],
        _ => [0; 5],
    }
}

fn put(img: &mut Frame, x: i64, y: i64, c: [u8; 3]) {
    if x >= 0 && y >= 0 && (x as usize) < img.width && (y as usize) < img.height {
        let i = y as usize * img.width + x as usize;
        for p in 0..3 {
            img.planes[p][i] = c[p];
        }
    }
}

/// Text in the 3x5 font at twice its size.
fn text(img: &mut Frame, x: i64, y: i64, s: &str, c: [u8; 3]) {
    for (k, ch) in s.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for dy in 0..2 {
                        for dx in 0..2 {
                            put(
                                img,
                                x + 8 * k as i64 + 2 * col + dx,
                                y + 2 * row as i64 + dy,
                                c,
                            );
                        }
                    }
                }
            }
        }
    }
}

fn line(img: &mut Frame, a: [f64; 2], b: [f64; 2], c: [u8; 3]) {
    let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        put(
            img,
            (a[0] + (b[0] - a[0]) * t).floor() as i64,
            (a[1] + (b[1] - a[1]) * t).floor() as i64,
            c,
        );
    }
}

/// One key's tile: the crop around its window, enlarged, with window and
/// mask drawn (and `other`'s in magenta).
fn tile(frame: &Frame, key: &Key, other: Option<&Key>) -> Frame {
    let rgb = convert(frame, Layout::Rgb);
    let w = key.window;
    let side = (w[2] - w[0]).max(w[3] - w[1]).max(4.0);
    let m = (AROUND * side).max(4.0);
    let (x0, y0) = ((w[0] - m).floor(), (w[1] - m).floor());
    let (x1, y1) = ((w[2] + m).ceil(), (w[3] + m).ceil());
    let z = (TILE / (y1 - y0)).round().clamp(2.0, 12.0);
    let (cw, ch) = ((x1 - x0) as usize, (y1 - y0) as usize);
    let (tw, th) = (cw * z as usize, ch * z as usize);
    let mut out = Frame::filled(Layout::Rgb, tw, th + LABEL_H, [24, 24, 24]);
    // The mask polygon in tile coordinates.
    let to_tile = |p: [f64; 2]| [(p[0] - x0) * z, (p[1] - y0) * z + LABEL_H as f64];
    let poly: Vec<[f64; 2]> = key
        .mask
        .as_ref()
        .map(|m| m.iter().map(|&p| to_tile(p)).collect())
        .unwrap_or_default();
    let inside = |x: f64, y: f64| -> bool {
        let mut c = false;
        let n = poly.len();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + n - 1) % n]);
            if (a[1] > y) != (b[1] > y) && x < a[0] + (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) {
                c = !c;
            }
        }
        c
    };
    for ty in 0..th {
        for tx in 0..tw {
            let sx = x0 as i64 + (tx as f64 / z) as i64;
            let sy = y0 as i64 + (ty as f64 / z) as i64;
            let mut c =
                if sx >= 0 && sy >= 0 && (sx as usize) < rgb.width && (sy as usize) < rgb.height {
                    let i = sy as usize * rgb.width + sx as usize;
                    [rgb.planes[0][i], rgb.planes[1][i], rgb.planes[2][i]]
                } else {
                    [0, 0, 64]
                };
            if !poly.is_empty() && inside(tx as f64 + 0.5, (ty + LABEL_H) as f64 + 0.5) {
                c = [c[0] / 2 + 10, (c[1] / 2).saturating_add(90), c[2] / 2 + 10];
            }
            let i = (ty + LABEL_H) * tw + tx;
            for p in 0..3 {
                out.planes[p][i] = c[p];
            }
        }
    }
    let n = poly.len();
    for i in 0..n {
        line(&mut out, poly[i], poly[(i + 1) % n], MASK);
    }
    let rect = |out: &mut Frame, w: [f64; 4], c: [u8; 3]| {
        let (a, b) = (to_tile([w[0], w[1]]), to_tile([w[2], w[3]]));
        let corners = [
            a,
            [b[0] - 1.0, a[1]],
            [b[0] - 1.0, b[1] - 1.0],
            [a[0], b[1] - 1.0],
        ];
        for i in 0..4 {
            line(out, corners[i], corners[(i + 1) % 4], c);
        }
    };
    rect(&mut out, w, WINDOW);
    if let Some(o) = other {
        rect(&mut out, o.window, [255, 60, 255]);
        if let Some(m) = &o.mask {
            let p: Vec<[f64; 2]> = m.iter().map(|&q| to_tile(q)).collect();
            for i in 0..p.len() {
                line(&mut out, p[i], p[(i + 1) % p.len()], [255, 60, 255]);
            }
        }
    }
    text(
        &mut out,
        3,
        2,
        &format!("frame {}", key.frame),
        [230, 230, 230],
    );
    out
}

/// Side by side, top-aligned, 6 px apart, a title row above.
fn row(title: &str, tiles: &[Frame]) -> Frame {
    let w = tiles
        .iter()
        .map(|t| t.width + 6)
        .sum::<usize>()
        .max(8 * title.len() + 6);
    let h = tiles.iter().map(|t| t.height).max().unwrap_or(0) + LABEL_H + 4;
    let mut out = Frame::filled(Layout::Rgb, w, h, [0, 0, 0]);
    text(&mut out, 3, 2, title, [255, 255, 255]);
    let mut x = 0;
    for t in tiles {
        for y in 0..t.height {
            for tx in 0..t.width {
                let (i, j) = ((y + LABEL_H + 4) * w + x + tx, y * t.width + tx);
                for p in 0..3 {
                    out.planes[p][i] = t.planes[p][j];
                }
            }
        }
        x += t.width + 6;
    }
    out
}

/// Writes `DIR/NAME-keys.png` for every vehicle of `ann`, reading the key
/// frames from `input` in one pass; returns the files written.
pub fn write_sheets(
    input: &Path,
    options: &OpenOptions,
    ann: &Annotations,
    against: Option<&Annotations>,
    dir: &Path,
) -> Result<Vec<PathBuf>, CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::failure(format!("{}: {e}", dir.display())))?;
    let wanted: Vec<u32> = ann
        .vehicles
        .iter()
        .flat_map(|v| v.keys.iter().map(|k| k.frame))
        .collect();
    let mut tiles: HashMap<(usize, usize), Frame> = HashMap::new();
    let missing = grab_frames(input, options, &wanted, |f, frame| {
        for (vi, v) in ann.vehicles.iter().enumerate() {
            for (ki, k) in v.keys.iter().enumerate() {
                if k.frame == f {
                    let other = against
                        .and_then(|a| a.vehicle(&v.name))
                        .and_then(|o| o.keys.iter().find(|ok| ok.frame == f));
                    tiles.insert((vi, ki), tile(frame, k, other));
                }
            }
        }
        Ok::<(), CliError>(())
    })??;
    if let Some(f) = missing.first() {
        return Err(CliError::bad_input(
            input,
            format!("has no frame {f} (a key frame of the annotations)"),
        ));
    }
    let mut written = Vec::new();
    let stems = super::inspect::file_stems(ann.vehicles.iter().map(|v| v.name.as_str()));
    for ((vi, v), stem) in ann.vehicles.iter().enumerate().zip(stems) {
        let t: Vec<Frame> = (0..v.keys.len())
            .filter_map(|ki| tiles.remove(&(vi, ki)))
            .collect();
        let path = dir.join(format!("{stem}-keys.png"));
        write_png(&path, &row(&v.name, &t))?;
        written.push(path);
    }
    Ok(written)
}
