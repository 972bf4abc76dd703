//! The detector's background: per-pixel median of the working planes over
//! an even subsample of the frames, and per-pixel luma spread
//! (`1.4826 * MAD` about that median), so that pixels that never hold
//! still (leaves in the wind, flicker) need a larger departure to count as
//! foreground.
//!
//! Frames `0, every, 2*every, ...` are kept, at most `cap`; when `cap` is
//! reached every other kept frame is dropped and `every` doubles (as
//! [`crate::analysis::median`] does), so any length is evenly covered.
//! Memory: `cap * (w * h + 2 * cw * ch)` bytes.

use super::planes::WorkPlanes;

/// Streaming subsampled median and spread.
#[derive(Debug, Clone)]
pub struct BackgroundBuilder {
    every: u64,
    cap: usize,
    index: u64,
    shape: Option<(usize, usize, usize, usize)>,
    y: Vec<u8>,
    u: Vec<u8>,
    v: Vec<u8>,
}

/// What [`BackgroundBuilder::finish`] gives.
#[derive(Debug, Clone, PartialEq)]
pub struct BackgroundPlanes {
    /// Median planes.
    pub planes: WorkPlanes,
    /// Luma spread per pixel, grey levels.
    pub spread: Vec<f32>,
}

impl BackgroundBuilder {
    /// Keeps at most `cap` frames (at least 1).
    pub fn new(cap: usize) -> BackgroundBuilder {
        BackgroundBuilder {
            every: 1,
            cap: cap.max(1),
            index: 0,
            shape: None,
            y: Vec::new(),
            u: Vec::new(),
            v: Vec::new(),
        }
    }

    /// Whether the next frame offered will be kept (so the caller can skip
    /// preparing it otherwise).
    pub fn wants_next(&self) -> bool {
        self.index.is_multiple_of(self.every) && {
            let kept = self.kept();
            kept < self.cap || (self.index.is_multiple_of(2 * self.every))
        }
    }

    fn kept(&self) -> usize {
        match self.shape {
            Some((w, h, _, _)) if w * h > 0 => self.y.len() / (w * h),
            _ => 0,
        }
    }

    /// Offer the next frame (all frames must have the first one's size;
    /// a frame of another size is ignored and `false` returned).
    pub fn push(&mut self, f: &WorkPlanes) -> bool {
        let shape = (f.w, f.h, f.cw, f.ch);
        if *self.shape.get_or_insert(shape) != shape {
            return false;
        }
        let index = self.index;
        self.index += 1;
        if !index.is_multiple_of(self.every) {
            return true;
        }
        if self.kept() >= self.cap {
            let thin = |p: &mut Vec<u8>, n: usize| {
                if n == 0 {
                    return;
                }
                let count = p.len() / n;
                let mut dst = 0;
                for k in (0..count).step_by(2) {
                    p.copy_within(k * n..(k + 1) * n, dst * n);
                    dst += 1;
                }
                p.truncate(dst * n);
            };
            thin(&mut self.y, f.w * f.h);
            thin(&mut self.u, f.cw * f.ch);
            thin(&mut self.v, f.cw * f.ch);
            self.every *= 2;
            if !index.is_multiple_of(self.every) {
                return true;
            }
        }
        self.y.extend_from_slice(&f.y);
        self.u.extend_from_slice(&f.u);
        self.v.extend_from_slice(&f.v);
        true
    }

    /// Bytes held at most for frames of this size.
    pub fn memory_bound(&self, f: &WorkPlanes) -> usize {
        self.cap * (f.y.len() + f.u.len() + f.v.len())
    }

    /// The median planes and spread, `None` before any frame.
    pub fn finish(self) -> Option<BackgroundPlanes> {
        let (w, h, cw, ch) = self.shape?;
        let n = w * h;
        let count = self.kept();
        if count == 0 {
            return None;
        }
        let mut scratch = vec![0u8; count];
        let mut y = vec![0u8; n];
        let mut spread = vec![0f32; n];
        let mut dev = vec![0u8; count];
        let rank = (count - 1) / 2;
        for px in 0..n {
            for (k, s) in scratch.iter_mut().enumerate() {
                *s = self.y[k * n + px];
            }
            let m = *scratch.select_nth_unstable(rank).1;
            y[px] = m;
            for (d, &s) in dev.iter_mut().zip(&scratch) {
                *d = s.abs_diff(m);
            }
            spread[px] = 1.4826 * f32::from(*dev.select_nth_unstable(rank).1);
        }
        let median = |p: &[u8], n: usize| -> Vec<u8> {
            if n == 0 || p.len() < n * count {
                return Vec::new();
            }
            let mut out = vec![0u8; n];
            let mut s = vec![0u8; count];
            for px in 0..n {
                for k in 0..count {
                    s[k] = p[k * n + px];
                }
                out[px] = *s.select_nth_unstable(rank).1;
            }
            out
        };
        let (u, v) = (median(&self.u, cw * ch), median(&self.v, cw * ch));
        Some(BackgroundPlanes {
            planes: WorkPlanes {
                w,
                h,
                y,
                cw: if u.is_empty() { 0 } else { cw },
                ch: if u.is_empty() { 0 } else { ch },
                u,
                v,
            },
            spread,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(v: u8) -> WorkPlanes {
        WorkPlanes {
            w: 2,
            h: 1,
            y: vec![v, 100],
            ..WorkPlanes::default()
        }
    }

    #[test]
    fn median_and_spread() {
        let mut b = BackgroundBuilder::new(1000);
        // Pixel 0 cycles 90/100/110 (median 100, MAD 10), pixel 1 is still.
        for i in 0..99 {
            b.push(&plane(90 + 10 * (i % 3) as u8));
        }
        let bg = b.finish().unwrap();
        assert_eq!(bg.planes.y, vec![100, 100]);
        assert!((bg.spread[0] - 14.826).abs() < 1e-3);
        assert_eq!(bg.spread[1], 0.0);
    }

    #[test]
    fn cap_thins_evenly() {
        let mut b = BackgroundBuilder::new(10);
        for v in 0..100u8 {
            b.push(&plane(v));
        }
        let m = b.finish().unwrap().planes.y[0];
        assert!((32..=64).contains(&m), "{m}");
    }
}
