//! The camera's exposure frame by frame: how much brighter or darker each
//! frame is than the median background, as one gain.
//!
//! Automatic gain and passing clouds move a whole frame's brightness by a
//! few per cent (±5 % on the footage). Left in, that drift ends up in every
//! vehicle's shadow map (the road around the vehicle) and sprite, and a
//! vehicle replayed over the median sits in a faint box; it also costs PCA
//! components. So each frame's gain is measured here, the vehicles are
//! modelled at exposure 1, and a replay applies the gain to the whole frame.
//!
//! The gain is the median of `frame / background` over the background
//! pixels that agree with the frame (most of the road: vehicles and
//! anything else that moves are outliers), refined twice with only the
//! pixels within a tolerance of the current estimate. Samples every second
//! pixel of every second row, and only mid-range background (16..=240),
//! where neither black nor clipping hides a gain.

use crate::memory::{self, OutOfMemory};

/// Sub-sampling step of the estimate in x and y.
const STEP: usize = 2;
/// Inlier tolerance: `|frame − gain · background| ≤ max(TOL_ABS, TOL_REL · background)`.
const TOL_ABS: f64 = 6.0;
/// See [`TOL_ABS`].
const TOL_REL: f64 = 0.04;
/// The gain is kept within this factor of 1.
const RANGE: (f64, f64) = (0.5, 2.0);

/// Measures frames' exposure gains against one background; holds the
/// joint histogram the medians are taken from, so a frame costs no
/// allocation (a 4096 × 2304 frame's list of samples was 57 MB, asked for
/// infallibly every frame).
///
/// The median of `frame / background` over samples is the weighted median
/// over the distinct (frame, background) value pairs, so the gain is the
/// same number a sort of every sample gives, at a fixed 1.25 MiB.
pub struct ExposureMeter {
    /// `counts[f << 8 | b]`: samples of frame value `f` over background
    /// value `b`. At most one per sampled pixel, `(w / 2) · (h / 2)`, so u32
    /// holds any frame under 2^34 pixels.
    counts: Vec<u32>,
    /// This round's distinct ratios with their sample counts.
    cells: Vec<(f64, u32)>,
}

impl ExposureMeter {
    /// A meter, or [`OutOfMemory`] for its 1.25 MiB.
    pub fn new() -> Result<Self, OutOfMemory> {
        let what = "the exposure histogram";
        let counts = memory::filled(256 * 256, 0u32, what)?;
        let mut cells = Vec::new();
        memory::reserve(&mut cells, 256 * 256, what)?;
        Ok(Self { counts, cells })
    }

    /// The exposure gain of `frame` against `background` (luma planes of
    /// the same size, `w` wide): 1 when nothing can be measured.
    pub fn gain(&mut self, frame: &[u8], background: &[u8], w: usize) -> f64 {
        if w == 0 || frame.len() != background.len() {
            return 1.0;
        }
        let h = frame.len() / w;
        self.counts.fill(0);
        for y in (0..h).step_by(STEP) {
            let (f_row, b_row) = (&frame[y * w..][..w], &background[y * w..][..w]);
            for x in (0..w).step_by(STEP) {
                let b = b_row[x];
                if (16..=240).contains(&b) {
                    self.counts[(f_row[x] as usize) << 8 | b as usize] += 1;
                }
            }
        }
        let mut gain = 1.0;
        for round in 0..3 {
            self.cells.clear();
            let mut total = 0u64;
            for f in 0..256usize {
                for b in 16..=240usize {
                    let c = self.counts[f << 8 | b];
                    let (f, b) = (f as f64, b as f64);
                    if c > 0 && (round == 0 || (f - gain * b).abs() <= TOL_ABS.max(TOL_REL * b)) {
                        self.cells.push((f / b, c));
                        total += c as u64;
                    }
                }
            }
            if total < 16 {
                return if round == 0 { 1.0 } else { gain };
            }
            // The sample at sorted index total / 2, as a select over every
            // sample would take it.
            let mid = total / 2;
            self.cells.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let mut below = 0u64;
            for &(r, c) in &self.cells {
                below += c as u64;
                if below > mid {
                    gain = r.clamp(RANGE.0, RANGE.1);
                    break;
                }
            }
        }
        gain
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gain as first written: every sample's ratio in a list, the
    /// median by selection.
    fn gain_by_selection(frame: &[u8], background: &[u8], w: usize) -> f64 {
        if w == 0 || frame.len() != background.len() {
            return 1.0;
        }
        let h = frame.len() / w;
        let mut pairs = Vec::new();
        for y in (0..h).step_by(STEP) {
            for x in (0..w).step_by(STEP) {
                let b = background[y * w + x] as f64;
                if (16.0..=240.0).contains(&b) {
                    pairs.push((frame[y * w + x] as f64, b));
                }
            }
        }
        let mut gain = 1.0;
        let mut ratios = Vec::new();
        for round in 0..3 {
            ratios.clear();
            for &(f, b) in &pairs {
                if round == 0 || (f - gain * b).abs() <= TOL_ABS.max(TOL_REL * b) {
                    ratios.push(f / b);
                }
            }
            if ratios.len() < 16 {
                return if round == 0 { 1.0 } else { gain };
            }
            let mid = ratios.len() / 2;
            let (_, m, _) = ratios.select_nth_unstable_by(mid, f64::total_cmp);
            gain = m.clamp(RANGE.0, RANGE.1);
        }
        gain
    }

    fn frame_gain(frame: &[u8], background: &[u8], w: usize) -> f64 {
        ExposureMeter::new().unwrap().gain(frame, background, w)
    }

    /// The histogram's weighted median is the selection's median, to the
    /// bit, on frames of every kind: noise, gains, odd sizes, clipping,
    /// few samples; one meter reused across them.
    #[test]
    fn histogram_median_equals_selection_median() {
        let mut meter = ExposureMeter::new().unwrap();
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed
        };
        for case in 0..200 {
            let w = 1 + (next() % 97) as usize;
            let h = 1 + (next() % 61) as usize;
            let g = 0.4 + (next() % 1000) as f64 / 500.0;
            let noise = (next() % 40) as i32;
            let bg: Vec<u8> = (0..w * h).map(|_| (next() % 256) as u8).collect();
            let frame: Vec<u8> = bg
                .iter()
                .map(|&b| {
                    if next() % 5 == 0 {
                        (next() % 256) as u8
                    } else {
                        let n = (next() % (2 * noise as u64 + 1)) as i32 - noise;
                        ((b as f64 * g).round() as i32 + n).clamp(0, 255) as u8
                    }
                })
                .collect();
            let want = gain_by_selection(&frame, &bg, w);
            let got = meter.gain(&frame, &bg, w);
            assert_eq!(
                got.to_bits(),
                want.to_bits(),
                "case {case}: {w}x{h} gain {g}"
            );
        }
    }

    /// A textured road 6 % darker than its median, a quarter of it covered
    /// by a bright vehicle: the gain is the road's.
    #[test]
    fn gain_of_a_darker_frame_with_a_vehicle() {
        let (w, h) = (64, 48);
        let bg: Vec<u8> = (0..w * h).map(|i| (60 + (i * 7919) % 150) as u8).collect();
        let frame: Vec<u8> = bg
            .iter()
            .enumerate()
            .map(|(i, &b)| {
                let (x, y) = (i % w, i / w);
                if x < w / 2 && y < h / 2 {
                    250
                } else {
                    (b as f64 * 0.94).round() as u8
                }
            })
            .collect();
        let g = frame_gain(&frame, &bg, w);
        assert!((g - 0.94).abs() < 0.005, "gain {g}");
        assert_eq!(frame_gain(&bg, &bg, w), 1.0);
        // Nothing measurable (black background): 1.
        assert_eq!(frame_gain(&frame, &vec![0; w * h], w), 1.0);
        assert_eq!(frame_gain(&frame, &bg[..10], w), 1.0);
    }
}
