//! Pictures of what the detector sees in a frame, for tuning and for bug
//! reports: the frame in grey, foreground tinted red, shadow blue, each
//! live track's box and body polygon in its own colour.

use super::foreground::{is_shadow, Background, FrameNoise, ShadowRule};
use super::planes::WorkPlanes;
use super::tracker::{Det, MERGED};
use crate::io::{write_png, Frame, Layout, VideoError};
use std::path::Path;

/// A colour per track number.
pub fn colour(id: u32) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [255, 60, 60],
        [60, 230, 60],
        [80, 140, 255],
        [255, 220, 0],
        [255, 0, 255],
        [0, 230, 230],
        [255, 140, 0],
        [255, 255, 255],
    ];
    P[id as usize % P.len()]
}

/// Draws a line from `a` to `b` (working pixels) into an RGB frame.
pub fn line(img: &mut Frame, a: [f32; 2], b: [f32; 2], c: [u8; 3]) {
    let n = ((b[0] - a[0]).abs().max((b[1] - a[1]).abs()).ceil() as usize).max(1);
    for i in 0..=n {
        let t = i as f32 / n as f32;
        let (x, y) = (a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t);
        let (x, y) = (x.floor() as i64, y.floor() as i64);
        if x >= 0 && y >= 0 && (x as usize) < img.width && (y as usize) < img.height {
            let i = y as usize * img.width + x as usize;
            for p in 0..3 {
                img.planes[p][i] = c[p];
            }
        }
    }
}

/// Writes the picture of one frame.
#[allow(clippy::too_many_arguments)]
pub fn write(
    path: &Path,
    f: &WorkPlanes,
    bg: &Background,
    noise: &FrameNoise,
    rule: &ShadowRule,
    fg: &[u8],
    dets: &[(u32, &Det)],
) -> Result<(), VideoError> {
    let (w, h) = (f.w, f.h);
    let mut img = Frame::filled(Layout::Rgb, w, h, [0, 0, 0]);
    for y in 0..h {
        for x in 0..w {
            let i = y * w + x;
            let g = f.y[i];
            let mut c = [g, g, g];
            if fg[i] != 0 {
                c = if is_shadow(f, bg, noise, rule, x, y) {
                    [g / 3, g / 3, 160]
                } else {
                    [200, g / 2, g / 2]
                };
            }
            for p in 0..3 {
                img.planes[p][i] = c[p];
            }
        }
    }
    for (id, d) in dets {
        let c = colour(*id);
        let b = d.object.bbox;
        let dim = if d.flags & MERGED != 0 {
            [c[0] / 2, c[1] / 2, c[2] / 2]
        } else {
            c
        };
        let corners = [
            [b[0], b[1]],
            [b[2] - 1.0, b[1]],
            [b[2] - 1.0, b[3] - 1.0],
            [b[0], b[3] - 1.0],
        ];
        for k in 0..4 {
            line(&mut img, corners[k], corners[(k + 1) % 4], dim);
        }
        let n = d.object.body.len();
        for k in 0..n {
            line(
                &mut img,
                d.object.body[k],
                d.object.body[(k + 1) % n],
                [255, 255, 255],
            );
        }
    }
    // Twice the size, for eyes.
    let mut big = Frame::filled(Layout::Rgb, 2 * w, 2 * h, [0, 0, 0]);
    for y in 0..2 * h {
        for x in 0..2 * w {
            for p in 0..3 {
                big.planes[p][y * 2 * w + x] = img.planes[p][(y / 2) * w + x / 2];
            }
        }
    }
    write_png(path, &big)
}
