//! Streaming per-pixel temporal median: the background plate.
//!
//! METHOD.md "Background": a per-pixel median over the input, either exact
//! (a 256-bin histogram per pixel) or over a subsample of the frames. Both
//! live behind [`MedianBuilder`]; [`MedianMode`] picks one and states its
//! memory bound. Ties (an even number of samples) take the **lower** median,
//! i.e. the sample of rank `(n - 1) / 2` (0-based) in sorted order.

use thiserror::Error;

/// Memory budget under which [`MedianMode::default_for`] picks the exact
/// histogram: 256 MiB.
pub const HISTOGRAM_BUDGET_BYTES: usize = 256 << 20;

/// How the median is computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MedianMode {
    /// Exact: per-pixel 256-bin histogram of `u16` counts.
    /// Memory: `w * h * 256 * 2` bytes (39.3 MB for 320x240, 1.06 GB for
    /// 1920x1080). A bin that would overflow `u16` halves that pixel's whole
    /// histogram (rounding up non-zero bins), which keeps the median to
    /// within the halving's rounding after 65535 equal samples.
    Histogram,
    /// Keep frames `0, every, 2*every, ...` up to `cap` of them, then the
    /// exact median of the kept frames. When `cap` is reached the kept set is
    /// thinned to every other frame and `every` doubles, so inputs of any
    /// length stay evenly covered. Memory: `cap * w * h` bytes (+ `cap`
    /// bytes scratch): 15.4 MB for 320x240 with `cap = 200`.
    Subsample {
        /// Keep every `every`-th frame (at least 1).
        every: usize,
        /// At most this many kept frames (at least 1).
        cap: usize,
    },
}

impl MedianMode {
    /// Default: exact histogram when `w * h * 512` bytes fit in
    /// [`HISTOGRAM_BUDGET_BYTES`], else `Subsample { every: 1, cap: 200 }`.
    pub fn default_for(w: usize, h: usize) -> MedianMode {
        match w.checked_mul(h).and_then(|n| n.checked_mul(512)) {
            Some(bytes) if bytes <= HISTOGRAM_BUDGET_BYTES => MedianMode::Histogram,
            _ => MedianMode::Subsample { every: 1, cap: 200 },
        }
    }

    /// For a video of `frames` frames (when known): every frame kept when
    /// that takes less memory than [`MedianMode::default_for`] (the same
    /// exact lower median, from `frames · w · h` bytes instead of 512 per
    /// pixel: a short clip needs a fraction of the histograms), else the
    /// default.
    pub fn for_video(w: usize, h: usize, frames: Option<usize>) -> MedianMode {
        let default = MedianMode::default_for(w, h);
        match frames {
            Some(n) if n >= 1 => {
                let all = MedianMode::Subsample { every: 1, cap: n };
                let fits = match default {
                    MedianMode::Subsample { cap, .. } => n <= cap,
                    MedianMode::Histogram => true,
                };
                if fits && all.memory_bound(w, h) < default.memory_bound(w, h) {
                    all
                } else {
                    default
                }
            }
            _ => default,
        }
    }

    /// Upper bound of the builder's state in bytes for a `w x h` plane.
    pub fn memory_bound(&self, w: usize, h: usize) -> usize {
        let n = w.saturating_mul(h);
        match *self {
            MedianMode::Histogram => n.saturating_mul(512),
            MedianMode::Subsample { cap, .. } => n.saturating_mul(cap.max(1)),
        }
    }
}

/// Errors of [`MedianBuilder::push`].
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum MedianError {
    /// The pushed plane does not have `w * h` samples.
    #[error("frame has {got} samples, expected {expected}")]
    FrameSize {
        /// `w * h`.
        expected: usize,
        /// What was pushed.
        got: usize,
    },
    /// Room for a kept frame could not be allocated.
    #[error("{0}")]
    OutOfMemory(crate::memory::OutOfMemory),
}

enum State {
    Hist(Vec<u16>),
    Sub {
        every: usize,
        cap: usize,
        kept: Vec<u8>, // kept frames, one after another
    },
}

/// Streaming temporal median of `w x h` planes.
pub struct MedianBuilder {
    n: usize,
    frames: u64,
    state: State,
}

impl MedianBuilder {
    /// A builder in the default mode for the size ([`MedianMode::default_for`]).
    pub fn new(w: usize, h: usize) -> MedianBuilder {
        MedianBuilder::with_mode(w, h, MedianMode::default_for(w, h))
    }

    /// A builder in an explicit mode.
    ///
    /// # Panics
    /// When its memory bound cannot be allocated (see
    /// [`MedianBuilder::try_with_mode`]).
    pub fn with_mode(w: usize, h: usize, mode: MedianMode) -> MedianBuilder {
        match MedianBuilder::try_with_mode(w, h, mode) {
            Ok(b) => b,
            Err(e) => panic!("{e}"),
        }
    }

    /// A builder in an explicit mode. The histograms are allocated now; kept
    /// frames grow as frames come, never past the bound
    /// ([`MedianMode::memory_bound`]). Memory that cannot be had is an
    /// error, here or from [`MedianBuilder::push`].
    pub fn try_with_mode(
        w: usize,
        h: usize,
        mode: MedianMode,
    ) -> Result<MedianBuilder, crate::memory::OutOfMemory> {
        const WHAT: &str = "the median background";
        let n = w.saturating_mul(h);
        let state = match mode {
            MedianMode::Histogram => {
                State::Hist(crate::memory::filled(n.saturating_mul(256), 0, WHAT)?)
            }
            MedianMode::Subsample { every, cap } => {
                // A first frame's room now; more as frames come (fallibly).
                let mut kept = Vec::new();
                crate::memory::reserve(&mut kept, n, WHAT)?;
                State::Sub {
                    every: every.max(1),
                    cap: cap.max(1),
                    kept,
                }
            }
        };
        Ok(MedianBuilder {
            n,
            frames: 0,
            state,
        })
    }

    /// Frames pushed so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Add one frame (`w * h` samples).
    pub fn push(&mut self, frame: &[u8]) -> Result<(), MedianError> {
        if frame.len() != self.n {
            return Err(MedianError::FrameSize {
                expected: self.n,
                got: frame.len(),
            });
        }
        let index = self.frames;
        self.frames += 1;
        match &mut self.state {
            State::Hist(hist) => {
                for (px, &v) in frame.iter().enumerate() {
                    let bins = &mut hist[px * 256..(px + 1) * 256];
                    if bins[v as usize] == u16::MAX {
                        for b in bins.iter_mut() {
                            *b = b.div_ceil(2);
                        }
                    }
                    bins[v as usize] += 1;
                }
            }
            State::Sub { every, cap, kept } => {
                if !index.is_multiple_of(*every as u64) {
                    return Ok(());
                }
                let n = self.n;
                if n > 0 && kept.len() / n >= *cap {
                    // Thin: keep kept frames 0, 2, 4, ... (frame indices
                    // 0, 2*every, ...); the next kept index is a multiple of 2*every.
                    let count = kept.len() / n;
                    let mut dst = 0;
                    for k in (0..count).step_by(2) {
                        kept.copy_within(k * n..(k + 1) * n, dst * n);
                        dst += 1;
                    }
                    kept.truncate(dst * n);
                    *every *= 2;
                    if !index.is_multiple_of(*every as u64) {
                        return Ok(());
                    }
                }
                if kept.capacity() - kept.len() < n {
                    // Double, but never past the bound of `cap` frames.
                    let want = (2 * kept.capacity()).max(kept.len() + n).min(*cap * n);
                    crate::memory::reserve(kept, want - kept.len(), "the median background")
                        .map_err(MedianError::OutOfMemory)?;
                }
                kept.extend_from_slice(frame);
            }
        }
        Ok(())
    }

    /// The median plane. With no frames pushed it is all zeros (check
    /// [`MedianBuilder::frames`] first if that matters).
    pub fn finish(self) -> Vec<u8> {
        let n = self.n;
        let mut out = vec![0u8; n];
        if self.frames == 0 {
            return out;
        }
        match self.state {
            State::Hist(hist) => {
                for (px, o) in out.iter_mut().enumerate() {
                    let bins = &hist[px * 256..(px + 1) * 256];
                    let total: u64 = bins.iter().map(|&b| u64::from(b)).sum();
                    let rank = (total.saturating_sub(1)) / 2; // lower median
                    let mut acc = 0u64;
                    for (v, &b) in bins.iter().enumerate() {
                        acc += u64::from(b);
                        if acc > rank {
                            *o = v as u8;
                            break;
                        }
                    }
                }
            }
            State::Sub { kept, .. } => {
                if n == 0 {
                    return out;
                }
                let count = kept.len() / n;
                if count == 0 {
                    return out;
                }
                let mut scratch = vec![0u8; count];
                for (px, o) in out.iter_mut().enumerate() {
                    for (k, s) in scratch.iter_mut().enumerate() {
                        *s = kept[k * n + px];
                    }
                    let rank = (count - 1) / 2;
                    let (_, m, _) = scratch.select_nth_unstable(rank);
                    *o = *m;
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> u8 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 56) as u8
    }

    #[test]
    fn default_mode_and_bounds() {
        assert_eq!(MedianMode::default_for(320, 240), MedianMode::Histogram);
        assert_eq!(MedianMode::Histogram.memory_bound(320, 240), 39_321_600);
        assert!(matches!(
            MedianMode::default_for(1920, 1080),
            MedianMode::Subsample { .. }
        ));
    }

    #[test]
    fn exact_lower_median_both_modes() {
        let (w, h) = (7, 5);
        let mut seed = 7u64;
        let frames: Vec<Vec<u8>> = (0..40)
            .map(|_| (0..w * h).map(|_| lcg(&mut seed)).collect())
            .collect();
        for mode in [
            MedianMode::Histogram,
            MedianMode::Subsample { every: 1, cap: 200 },
        ] {
            for count in [1usize, 2, 3, 40] {
                let mut b = MedianBuilder::with_mode(w, h, mode);
                for f in &frames[..count] {
                    b.push(f).unwrap();
                }
                let med = b.finish();
                for px in 0..w * h {
                    let mut v: Vec<u8> = frames[..count].iter().map(|f| f[px]).collect();
                    v.sort_unstable();
                    assert_eq!(med[px], v[(count - 1) / 2], "mode {mode:?} n {count}");
                }
            }
        }
    }

    #[test]
    fn subsample_thins_and_covers_whole_input() {
        // Values 0..=99 over 100 frames, cap 10: kept frames must spread over
        // the input, so the median lands near the middle, not in the first 10.
        let mut b = MedianBuilder::with_mode(1, 1, MedianMode::Subsample { every: 1, cap: 10 });
        for v in 0..100u8 {
            b.push(&[v]).unwrap();
        }
        let m = b.finish()[0];
        assert!((32..=64).contains(&m), "median {m}");
    }

    #[test]
    fn bad_size_and_empty() {
        let mut b = MedianBuilder::new(4, 4);
        assert_eq!(
            b.push(&[0; 3]),
            Err(MedianError::FrameSize {
                expected: 16,
                got: 3
            })
        );
        assert_eq!(b.finish(), vec![0; 16]);
        let b = MedianBuilder::new(0, 0);
        assert!(b.finish().is_empty());
    }

    #[test]
    fn histogram_overflow_halves() {
        let mut b = MedianBuilder::with_mode(1, 1, MedianMode::Histogram);
        for _ in 0..70_000 {
            b.push(&[10]).unwrap();
        }
        for _ in 0..100 {
            b.push(&[200]).unwrap();
        }
        assert_eq!(b.finish(), vec![10]);
    }
}
