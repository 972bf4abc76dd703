//! Repeated input frames: a frame that shows the same picture as the one
//! before it (a frame-rate conversion or a stalled capture duplicated it)
//! carries no new appearance and puts the vehicle at the wrong time, so the
//! analysis leaves it out of the PCA and the fits (it keeps its place in
//! the timing: frame numbers stay the input's).
//!
//! Rule: a frame repeats the previous one when at most one luma pixel in
//! [`REPEAT_FRACTION_INV`] differs from the previous frame's by more than
//! [`REPEAT_STEP`] grey levels. A re-encoded duplicate differs only by
//! compression noise (on the footage: at most 3 in 100 000 pixels beyond 8
//! levels), while a moving vehicle changes its edges by tens of levels on
//! far more pixels (the footage's least-changed new frames: over 1 %).

/// Grey levels a pixel may change by and still count as the same picture.
pub const REPEAT_STEP: u8 = 8;
/// At most `1 / REPEAT_FRACTION_INV` of the pixels may change by more.
pub const REPEAT_FRACTION_INV: usize = 10_000;

/// Whether luma plane `cur` repeats `prev` (same length) by the rule above.
pub fn repeats_previous(cur: &[u8], prev: &[u8]) -> bool {
    if cur.len() != prev.len() || cur.is_empty() {
        return false;
    }
    let allowed = cur.len() / REPEAT_FRACTION_INV;
    let mut changed = 0usize;
    for (&a, &b) in cur.iter().zip(prev) {
        if a.abs_diff(b) > REPEAT_STEP {
            changed += 1;
            if changed > allowed {
                return false;
            }
        }
    }
    true
}

/// Tracks which frames of a stream repeat their predecessor.
#[derive(Default)]
pub struct RepeatDetector {
    prev: Vec<u8>,
    /// Per frame pushed: whether it repeats the previous one (the first never does).
    pub repeats: Vec<bool>,
}

impl RepeatDetector {
    /// Takes the next frame's luma plane.
    pub fn push(&mut self, luma: &[u8]) {
        let rep = !self.repeats.is_empty() && repeats_previous(luma, &self.prev);
        self.repeats.push(rep);
        self.prev.clear();
        self.prev.extend_from_slice(luma);
    }

    /// Number of repeated frames so far.
    pub fn count(&self) -> usize {
        self.repeats.iter().filter(|&&r| r).count()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn duplicates_and_noise_repeat_motion_does_not() {
        let w = 200;
        let h = 100;
        let base: Vec<u8> = (0..w * h).map(|i| ((i * 7) % 200) as u8 + 20).collect();
        // Compression-like noise of +-3 levels everywhere plus one outlier in 20 000.
        let noisy: Vec<u8> = base
            .iter()
            .enumerate()
            .map(|(i, &v)| match i {
                5000 => v.wrapping_add(40),
                _ => v.saturating_add((i % 7) as u8).saturating_sub(3),
            })
            .collect();
        // A 6x6 dark block moved: 72 pixels beyond 8 levels (0.36 %).
        let mut moved = base.clone();
        for y in 40..46 {
            for x in 100..112 {
                moved[y * w + x] = if x < 106 { 0 } else { 255 };
            }
        }
        let mut d = RepeatDetector::default();
        for f in [&base, &base, &noisy, &moved, &moved] {
            d.push(f);
        }
        assert_eq!(d.repeats, vec![false, true, true, false, true]);
        assert_eq!(d.count(), 3);
        // Three pixels beyond the step in 20 000 is more than one in 10 000.
        let mut three = base.clone();
        for i in [10, 2000, 9000] {
            three[i] = three[i].wrapping_add(100);
        }
        assert!(!repeats_previous(&three, &base));
        assert!(!repeats_previous(&base, &base[1..]));
    }
}
