//! Occlusion map: which pixels are *static* (drawn on top of sprites).
//!
//! METHOD.md "Occlusion map". The paper's rule (never departs by more than
//! T = 0.012) breaks on compressed footage, where every pixel flickers by a
//! few grey levels now and then. The robust rule used here:
//!
//! * `T = max(t_min, k * sigma_noise)`, where `sigma_noise = 1.4826 * MAD` of
//!   the signed difference `frame - bg` over all pixels of the first
//!   `calib_frames` frames (a global, foreground-robust noise estimate: MAD
//!   ignores up to half the samples being vehicles);
//! * per pixel, count the frames with `|frame - bg| > T`;
//! * static iff `count <= frac * frames`;
//! * then opening and closing with a `(2r+1)^2` square ([`super::morph`]) to
//!   remove speckle.
//!
//! Streaming: the first `calib_frames` frames are buffered (memory
//! `calib_frames * w * h` bytes) until T is known; after that only a `u32`
//! count per pixel is kept (`4 * w * h` bytes). The defaults (`t_min = 3`
//! grey levels, the paper's 0.012 * 255; `k = 3`; `frac = 0.01`; radius 1)
//! are starting points, to be justified on footage.

use super::morph;
use thiserror::Error;

/// Parameters of the occlusion rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OcclusionParams {
    /// Lower bound of the threshold in grey levels.
    pub t_min: f64,
    /// Threshold in units of the estimated noise sigma.
    pub k: f64,
    /// Largest fraction of frames a static pixel may depart in.
    pub frac: f64,
    /// Morphology radius (square `2r+1`); 0 disables the clean-up.
    pub radius: usize,
    /// Frames used for the noise estimate (at least 1).
    pub calib_frames: usize,
    /// Use this noise sigma instead of estimating it.
    pub sigma_override: Option<f64>,
}

impl Default for OcclusionParams {
    fn default() -> Self {
        OcclusionParams {
            t_min: 3.0,
            k: 3.0,
            frac: 0.01,
            radius: 1,
            calib_frames: 16,
            sigma_override: None,
        }
    }
}

/// Errors of the occlusion builder.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum OcclusionError {
    /// A plane (background or frame) does not have `w * h` samples.
    #[error("plane has {got} samples, expected {expected}")]
    PlaneSize {
        /// `w * h`.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// Its counts or calibration frames could not be allocated.
    #[error("{0}")]
    OutOfMemory(crate::memory::OutOfMemory),
}

/// Streaming occlusion-map builder.
pub struct OcclusionBuilder {
    bg: Vec<u8>,
    w: usize,
    h: usize,
    params: OcclusionParams,
    pending: Vec<u8>, // calibration frames, until the threshold is known
    threshold: Option<f64>,
    sigma: Option<f64>,
    counts: Vec<u32>,
    frames: u64,
}

impl OcclusionBuilder {
    /// A builder against background `bg` (`w * h` samples).
    pub fn new(
        bg: &[u8],
        w: usize,
        h: usize,
        params: OcclusionParams,
    ) -> Result<OcclusionBuilder, OcclusionError> {
        let n = w.saturating_mul(h);
        if bg.len() != n {
            return Err(OcclusionError::PlaneSize {
                expected: n,
                got: bg.len(),
            });
        }
        // Both buffers at their bound now (no push allocates later).
        const WHAT: &str = "the occlusion statistics";
        let oom = OcclusionError::OutOfMemory;
        let mut pending = Vec::new();
        crate::memory::reserve(
            &mut pending,
            n.saturating_mul(params.calib_frames.max(1)),
            WHAT,
        )
        .map_err(oom)?;
        let mut own_bg = Vec::new();
        crate::memory::reserve(&mut own_bg, n, WHAT).map_err(oom)?;
        own_bg.extend_from_slice(bg);
        Ok(OcclusionBuilder {
            bg: own_bg,
            w,
            h,
            params,
            pending,
            threshold: None,
            sigma: None,
            counts: crate::memory::filled(n, 0, WHAT).map_err(oom)?,
            frames: 0,
        })
    }

    /// Add one frame.
    pub fn push(&mut self, frame: &[u8]) -> Result<(), OcclusionError> {
        if frame.len() != self.bg.len() {
            return Err(OcclusionError::PlaneSize {
                expected: self.bg.len(),
                got: frame.len(),
            });
        }
        self.frames += 1;
        match self.threshold {
            Some(t) => self.count(frame, t),
            None => {
                self.pending.extend_from_slice(frame);
                let n = self.bg.len().max(1);
                if self.pending.len() / n >= self.params.calib_frames.max(1) {
                    self.calibrate();
                }
            }
        }
        Ok(())
    }

    /// The noise sigma in grey levels, once known (after `calib_frames` frames or `finish`).
    pub fn sigma(&self) -> Option<f64> {
        self.sigma
    }

    /// The departure threshold T in grey levels, once known.
    pub fn threshold(&self) -> Option<f64> {
        self.threshold
    }

    /// The map, `true` = static. With no frames every pixel is static.
    pub fn finish(mut self) -> Vec<bool> {
        if self.threshold.is_none() {
            self.calibrate();
        }
        let limit = self.params.frac.max(0.0) * self.frames as f64;
        let raw: Vec<bool> = self.counts.iter().map(|&c| f64::from(c) <= limit).collect();
        let r = self.params.radius;
        let opened = morph::open(&raw, self.w, self.h, r);
        morph::close(&opened, self.w, self.h, r)
    }

    fn calibrate(&mut self) {
        let sigma = match self.params.sigma_override {
            Some(s) if s.is_finite() && s >= 0.0 => s,
            _ => mad_sigma(&self.bg, &self.pending),
        };
        let t = self.params.t_min.max(self.params.k * sigma);
        let t = if t.is_finite() { t } else { self.params.t_min };
        self.sigma = Some(sigma);
        self.threshold = Some(t);
        let pending = std::mem::take(&mut self.pending);
        let n = self.bg.len();
        if n > 0 {
            for f in pending.chunks_exact(n) {
                self.count(f, t);
            }
        }
    }

    fn count(&mut self, frame: &[u8], t: f64) {
        for ((c, &f), &b) in self.counts.iter_mut().zip(frame).zip(&self.bg) {
            let d = (i16::from(f) - i16::from(b)).unsigned_abs();
            if f64::from(d) > t {
                *c = c.saturating_add(1);
            }
        }
    }
}

/// `1.4826 * median(|d - median(d)|)` of `d = frame - bg` over all pixels of
/// the frames in `frames` (concatenated planes), via a 511-bin histogram.
/// Lower medians; 0 when there is no data.
pub fn mad_sigma(bg: &[u8], frames: &[u8]) -> f64 {
    let n = bg.len();
    if n == 0 || frames.len() < n {
        return 0.0;
    }
    let mut hist = vec![0u64; 511];
    for f in frames.chunks_exact(n) {
        for (&a, &b) in f.iter().zip(bg) {
            hist[(i32::from(a) - i32::from(b) + 255) as usize] += 1;
        }
    }
    let total: u64 = hist.iter().sum();
    let rank = (total - 1) / 2;
    let nth = |h: &[u64], rank: u64| -> usize {
        let mut acc = 0;
        for (i, &c) in h.iter().enumerate() {
            acc += c;
            if acc > rank {
                return i;
            }
        }
        h.len() - 1
    };
    let med = nth(&hist, rank) as i32 - 255;
    let mut dev = vec![0u64; 511];
    for (i, &c) in hist.iter().enumerate() {
        dev[(i as i32 - 255 - med).unsigned_abs() as usize] += c;
    }
    1.4826 * nth(&dev, rank) as f64
}

/// Intersection over union of the `true` sets of two masks. Two empty sets
/// give 1.0; masks of different lengths give 0.0.
pub fn mask_iou(a: &[bool], b: &[bool]) -> f64 {
    if a.len() != b.len() {
        return 0.0;
    }
    let (mut inter, mut union) = (0usize, 0usize);
    for (&x, &y) in a.iter().zip(b) {
        inter += usize::from(x && y);
        union += usize::from(x || y);
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Roughly Gaussian (sum of 4 uniforms), unit variance.
        fn gauss(&mut self) -> f64 {
            let s: f64 = (0..4).map(|_| self.next()).sum();
            (s - 2.0) * 3f64.sqrt()
        }
    }

    /// A road with noise (sigma 2), a vehicle (bright block) sweeping along a
    /// lane, and a 4-px-wide "lamp post" across the lane that the vehicle
    /// never changes (drawn over it).
    #[test]
    fn recovers_static_regions_on_noisy_footage() {
        let (w, h) = (64, 48);
        let bg: Vec<u8> = (0..w * h).map(|i| (80 + (i % 7) * 3) as u8).collect();
        let mut rng = Rng(3);
        let in_lane = |x: usize, y: usize| (16..32).contains(&y) && x < w;
        let post = |x: usize| (30..34).contains(&x);
        let mut truth = vec![true; w * h];
        for y in 0..h {
            for x in 0..w {
                if in_lane(x, y) && !post(x) {
                    truth[y * w + x] = false;
                }
            }
        }
        let mut b = OcclusionBuilder::new(&bg, w, h, OcclusionParams::default()).unwrap();
        for f in 0..200 {
            let cx = (f * 3) % (w + 20);
            let frame: Vec<u8> = (0..w * h)
                .map(|i| {
                    let (x, y) = (i % w, i / w);
                    let noisy = f64::from(bg[i]) + 2.0 * rng.gauss();
                    let v = if in_lane(x, y) && !post(x) && x + 20 >= cx && x < cx {
                        200.0
                    } else {
                        noisy
                    };
                    v.round().clamp(0.0, 255.0) as u8
                })
                .collect();
            b.push(&frame).unwrap();
        }
        let sigma = b.sigma().unwrap();
        assert!((1.0..3.5).contains(&sigma), "sigma {sigma}");
        let t = b.threshold().unwrap();
        let map = b.finish();
        let iou = mask_iou(&map, &truth);
        println!("occlusion: sigma {sigma:.2}, T {t:.2}, IoU {iou:.4}");
        assert!(iou > 0.99, "iou {iou}");
        // The post survives the 3x3 morphology.
        assert!(map[24 * w + 31]);
        assert!(!map[24 * w + 10]);
    }

    #[test]
    fn degenerate_inputs() {
        assert!(OcclusionBuilder::new(&[0; 3], 2, 2, OcclusionParams::default()).is_err());
        let b = OcclusionBuilder::new(&[5; 4], 2, 2, OcclusionParams::default()).unwrap();
        assert_eq!(b.finish(), vec![true; 4]);
        assert_eq!(mask_iou(&[], &[]), 1.0);
        assert_eq!(mask_iou(&[true], &[true, false]), 0.0);
        assert!((mask_iou(&[true, true, false], &[true, false, false]) - 0.5).abs() < 1e-12);
    }
}
