//! The detector's working picture: luma binned to at most
//! [`MAX_WORK_WIDTH`] pixels across, chroma (4:2:0) binned by the same
//! factor. Detection at this size is fast and its noise lower; positions
//! are scaled back to the frame by the bin factor.

use crate::io::{convert, Frame, Layout};

/// Frames wider than this are binned by an integer factor for detection.
pub const MAX_WORK_WIDTH: usize = 480;

/// The bin factor for a `w`-pixel-wide frame: the smallest integer `s` with
/// `w / s <= MAX_WORK_WIDTH` (1 for 320- and 480-wide clips, 2 for 640,
/// 3 for 1280, 4 for 1920).
pub fn bin_factor(w: usize) -> usize {
    w.div_ceil(MAX_WORK_WIDTH).max(1)
}

/// One frame at working size: luma `w x h` and, when the input has colour,
/// chroma `cw x ch` (half the luma size, rounded up).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct WorkPlanes {
    /// Luma width.
    pub w: usize,
    /// Luma height.
    pub h: usize,
    /// Luma samples, row-major.
    pub y: Vec<u8>,
    /// Chroma width (0 without colour).
    pub cw: usize,
    /// Chroma height (0 without colour).
    pub ch: usize,
    /// Cb samples (empty without colour).
    pub u: Vec<u8>,
    /// Cr samples (empty without colour).
    pub v: Vec<u8>,
}

impl WorkPlanes {
    /// Whether chroma is present.
    pub fn has_chroma(&self) -> bool {
        !self.u.is_empty()
    }

    /// Fill from `frame` binned by `s` (RGB is converted to 4:2:0 first; a
    /// Mono frame gives no chroma). Reuses the buffers.
    pub fn load(&mut self, frame: &Frame, s: usize) {
        let s = s.max(1);
        let converted;
        let f = if frame.layout == Layout::Rgb {
            converted = convert(frame, Layout::Yuv420);
            &converted
        } else {
            frame
        };
        self.w = f.width / s;
        self.h = f.height / s;
        bin(&f.planes[0], f.width, s, self.w, self.h, &mut self.y);
        if f.layout == Layout::Yuv420 && f.planes.len() == 3 {
            let (pw, _) = f.plane_size(1);
            self.cw = self.w.div_ceil(2);
            self.ch = self.h.div_ceil(2);
            bin_clamped(&f.planes[1], f, pw, s, self.cw, self.ch, &mut self.u);
            bin_clamped(&f.planes[2], f, pw, s, self.cw, self.ch, &mut self.v);
        } else {
            self.cw = 0;
            self.ch = 0;
            self.u.clear();
            self.v.clear();
        }
    }
}

/// Box average of `s x s` blocks, rounded to nearest.
fn bin(src: &[u8], stride: usize, s: usize, w: usize, h: usize, out: &mut Vec<u8>) {
    out.resize(w * h, 0);
    if s == 1 {
        for y in 0..h {
            out[y * w..(y + 1) * w].copy_from_slice(&src[y * stride..y * stride + w]);
        }
        return;
    }
    let n = (s * s) as u32;
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in 0..s {
                let row = &src[(y * s + dy) * stride + x * s..][..s];
                sum += row.iter().map(|&v| u32::from(v)).sum::<u32>();
            }
            out[y * w + x] = ((sum + n / 2) / n) as u8;
        }
    }
}

/// Chroma binned by `s`, reading inside the source plane only (the last
/// chroma row/column of an odd-sized frame is repeated).
fn bin_clamped(
    src: &[u8],
    f: &Frame,
    stride: usize,
    s: usize,
    w: usize,
    h: usize,
    out: &mut Vec<u8>,
) {
    let (pw, ph) = f.plane_size(1);
    out.resize(w * h, 0);
    if s == 1 && w <= pw && h <= ph {
        for y in 0..h {
            out[y * w..(y + 1) * w].copy_from_slice(&src[y * stride..y * stride + w]);
        }
        return;
    }
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0u32;
            for dy in 0..s {
                let sy = (y * s + dy).min(ph - 1);
                for dx in 0..s {
                    let sx = (x * s + dx).min(pw - 1);
                    sum += u32::from(src[sy * stride + sx]);
                }
            }
            let n = (s * s) as u32;
            out[y * w + x] = ((sum + n / 2) / n) as u8;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors() {
        assert_eq!(bin_factor(320), 1);
        assert_eq!(bin_factor(480), 1);
        assert_eq!(bin_factor(640), 2);
        assert_eq!(bin_factor(1280), 3);
        assert_eq!(bin_factor(1920), 4);
    }

    #[test]
    fn binning_averages_blocks() {
        let mut f = Frame::filled(Layout::Yuv420, 4, 4, [0, 128, 128]);
        f.planes[0] = vec![0, 2, 10, 10, 4, 6, 10, 10, 0, 0, 255, 255, 0, 1, 255, 255];
        let mut p = WorkPlanes::default();
        p.load(&f, 2);
        assert_eq!((p.w, p.h, p.cw, p.ch), (2, 2, 1, 1));
        assert_eq!(p.y, vec![3, 10, 0, 255]);
        assert_eq!(p.u, vec![128]);
        let mono = Frame::filled(Layout::Mono, 3, 2, [7, 0, 0]);
        p.load(&mono, 1);
        assert!(!p.has_chroma());
        assert_eq!(p.y, vec![7; 6]);
    }
}
