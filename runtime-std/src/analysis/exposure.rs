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

/// Sub-sampling step of the estimate in x and y.
const STEP: usize = 2;
/// Inlier tolerance: `|frame − gain · background| ≤ max(TOL_ABS, TOL_REL · background)`.
const TOL_ABS: f64 = 6.0;
/// See [`TOL_ABS`].
const TOL_REL: f64 = 0.04;
/// The gain is kept within this factor of 1.
const RANGE: (f64, f64) = (0.5, 2.0);

/// The exposure gain of `frame` against `background` (luma planes of the
/// same size, `w` wide): 1 when nothing can be measured.
pub fn frame_gain(frame: &[u8], background: &[u8], w: usize) -> f64 {
    if w == 0 || frame.len() != background.len() {
        return 1.0;
    }
    let h = frame.len() / w;
    let mut pairs: Vec<(f64, f64)> = Vec::with_capacity(frame.len() / (STEP * STEP) + 1);
    for y in (0..h).step_by(STEP) {
        for x in (0..w).step_by(STEP) {
            let b = background[y * w + x] as f64;
            if (16.0..=240.0).contains(&b) {
                pairs.push((frame[y * w + x] as f64, b));
            }
        }
    }
    let mut gain = 1.0;
    let mut ratios = Vec::with_capacity(pairs.len());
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

#[cfg(test)]
mod tests {
    use super::*;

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
