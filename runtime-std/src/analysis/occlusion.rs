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
//! * per pixel, the threshold rises with the background's local contrast:
//!   `T_p = max(T, contrast * (max - min of bg over the 3x3 neighbourhood))`.
//!   A codec's error is not uniform: on thin, high-contrast structures (a
//!   traffic-light pole, a tree's branches) it drifts by 5-10 grey levels
//!   for runs of frames, far above the global noise, while flat road stays
//!   quiet; with one global T such a pole departs in a third of the frames
//!   and is never static (intersection-poles.mp4, docs/accuracy.md "A real
//!   occluder"). On flat road `T_p = T`, so vehicles are found as before.
//!   The cost: every high-contrast static texture needs a large departure
//!   to count, the road markings a vehicle drives over too, so they can
//!   turn static and be drawn over it (on the synthetic scene the lane
//!   markings do: gantry IoU 0.987 -> 0.80 with `contrast = 1.5`). Hence
//!   off by default (`contrast = 0`), for footage whose codec drift hides
//!   its occluders (`lanesprite analyze --static-contrast 1.5`). The floor
//!   can be capped (`drift_cap`): a pole's pixels drift by a codec's error,
//!   a covered marking by the vehicle's contrast. No cap keeps both the
//!   poles (IoU 0.45) and the markings (gantry 0.82); a cap of 32 trades
//!   poles for markings (0.34 / 0.91), so neither is the default;
//! * per pixel, count the frames with `|frame - bg| > T_p`;
//! * static iff `count <= frac * frames`;
//! * then opening and closing with a `(2r+1)^2` square ([`super::morph`]) to
//!   remove speckle.
//!
//! Streaming: the first `calib_frames` frames are buffered (memory
//! `calib_frames * w * h` bytes) until T is known; after that only a `u32`
//! count and a `u16` threshold per pixel are kept (`6 * w * h` bytes). The
//! defaults (`t_min = 3` grey levels, the paper's 0.012 * 255; `k = 3`;
//! `frac = 0.01`; `contrast = 0`, 1.5 measured best on intersection-poles.mp4;
//! radius 1) are starting points, to be justified on footage.

use super::morph;
use crate::memory::OutOfMemory;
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
    /// Per-pixel threshold floor in units of the background's 3x3 range
    /// (max - min), so that codec drift on high-contrast structures does
    /// not count as motion; 0 gives the one global threshold.
    pub contrast: f64,
    /// Cap of the contrast floor, grey levels: the most a codec's drift is
    /// forgiven on a high-contrast structure. A pole's own pixels drift by
    /// a codec's error while vehicles pass behind it; a road marking a
    /// vehicle covers changes by the vehicle's contrast against it, past
    /// this cap. Infinite: the floor uncapped.
    pub drift_cap: f64,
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
            contrast: 0.0,
            drift_cap: f64::INFINITY,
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
    OutOfMemory(OutOfMemory),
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
    /// Per pixel: the background's 3x3 range until calibration, then the
    /// departures above this many grey levels count (`d > T_p` for an
    /// integer `d` is `d > floor(T_p)`).
    limits: Vec<u16>,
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
        // The background's local contrast now; calibration turns it into
        // the per-pixel limits in place.
        let mut range = Vec::new();
        crate::memory::reserve(&mut range, n, WHAT).map_err(oom)?;
        range.extend(local_range(bg, w, h).map(u16::from));
        Ok(OcclusionBuilder {
            bg: own_bg,
            w,
            h,
            params,
            pending,
            threshold: None,
            sigma: None,
            limits: range,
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
            Some(_) => self.count(frame),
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
    ///
    /// The statistics are freed before the morphology, and the memory it
    /// takes (at most three more masks beside the raw one) is probed first.
    pub fn finish(mut self) -> Result<Vec<bool>, OutOfMemory> {
        if self.threshold.is_none() {
            self.calibrate();
        }
        const WHAT: &str = "the occlusion map";
        let limit = self.params.frac.max(0.0) * self.frames as f64;
        let mut raw = Vec::new();
        crate::memory::reserve(&mut raw, self.counts.len(), WHAT)?;
        raw.extend(self.counts.iter().map(|&c| f64::from(c) <= limit));
        let (w, h, r) = (self.w, self.h, self.params.radius);
        drop(self);
        crate::memory::probe(raw.len().saturating_mul(3), WHAT)?;
        let opened = morph::open(&raw, w, h, r);
        drop(raw);
        Ok(morph::close(&opened, w, h, r))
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
        let contrast = if self.params.contrast.is_finite() {
            self.params.contrast.max(0.0)
        } else {
            0.0
        };
        let cap = if self.params.drift_cap.is_nan() {
            f64::INFINITY
        } else {
            self.params.drift_cap
        };
        for l in self.limits.iter_mut() {
            *l = t
                .max((contrast * f64::from(*l)).min(cap))
                .floor()
                .min(f64::from(u16::MAX)) as u16;
        }
        let pending = std::mem::take(&mut self.pending);
        let n = self.bg.len();
        if n > 0 {
            for f in pending.chunks_exact(n) {
                self.count(f);
            }
        }
    }

    fn count(&mut self, frame: &[u8]) {
        let px = self.counts.iter_mut().zip(&self.limits);
        for ((c, &l), (&f, &b)) in px.zip(frame.iter().zip(&self.bg)) {
            let d = (i16::from(f) - i16::from(b)).unsigned_abs();
            *c = c.saturating_add(u32::from(d > l));
        }
    }
}

/// Per pixel in row order, `max - min` of `plane` (`w * h`) over the
/// pixel's 3x3 neighbourhood, clipped at the frame's edges: an iterator, so
/// a caller stores it at the width it needs without a temporary frame.
pub fn local_range(plane: &[u8], w: usize, h: usize) -> impl Iterator<Item = u8> + '_ {
    (0..h).flat_map(move |y| {
        let (ya, yb) = (y.saturating_sub(1), (y + 1).min(h - 1));
        (0..w).map(move |x| {
            let (xa, xb) = (x.saturating_sub(1), (x + 1).min(w - 1));
            let (mut lo, mut hi) = (u8::MAX, u8::MIN);
            for yy in ya..=yb {
                for &v in &plane[yy * w + xa..=yy * w + xb] {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
            hi - lo
        })
    })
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
        let map = b.finish().unwrap();
        let iou = mask_iou(&map, &truth);
        println!("occlusion: sigma {sigma:.2}, T {t:.2}, IoU {iou:.4}");
        assert!(iou > 0.99, "iou {iou}");
        // The post survives the 3x3 morphology.
        assert!(map[24 * w + 31]);
        assert!(!map[24 * w + 10]);
    }

    /// A thin dark pole (3 px, blurred edges) on flat road whose pixels
    /// drift by +8 grey levels in a third of the frames (what the codec
    /// does to the poles of intersection-poles.mp4), a vehicle crossing
    /// behind it: with one global threshold the pole is never static; with
    /// the contrast floor it is, and the road the vehicle crosses is not.
    #[test]
    fn codec_drift_on_a_thin_pole_stays_static() {
        let (w, h) = (48, 32);
        let pole = |x: usize| (22..25).contains(&x);
        let bg: Vec<u8> = (0..w * h)
            .map(|i| match i % w {
                23 => 20,
                22 | 24 => 60,
                _ => 110,
            })
            .collect();
        let mut rng = Rng(11);
        let frames: Vec<Vec<u8>> = (0..300)
            .map(|f| {
                let cx = (f * 2) % (w + 16);
                (0..w * h)
                    .map(|i| {
                        let (x, y) = (i % w, i / w);
                        let drift = if pole(x) && (f / 25) % 3 == 0 {
                            8.0
                        } else {
                            0.0
                        };
                        let v = if !pole(x) && (8..24).contains(&y) && x + 16 >= cx && x < cx {
                            200.0
                        } else {
                            f64::from(bg[i]) + drift + 1.5 * rng.gauss()
                        };
                        v.round().clamp(0.0, 255.0) as u8
                    })
                    .collect()
            })
            .collect();
        let capped = |contrast: f64, drift_cap: f64| {
            let params = OcclusionParams {
                contrast,
                drift_cap,
                frac: 0.002,
                ..OcclusionParams::default()
            };
            let mut b = OcclusionBuilder::new(&bg, w, h, params).unwrap();
            frames.iter().for_each(|f| b.push(f).unwrap());
            b.finish().unwrap()
        };
        // A cap above the drift (8) keeps the pole; one below it does not.
        let pole_px = |m: &[bool]| (8..24).filter(|&y| (22..25).all(|x| m[y * w + x])).count();
        assert_eq!(pole_px(&capped(1.5, 12.0)), 16, "cap above the drift");
        assert_eq!(pole_px(&capped(1.5, 6.0)), 0, "cap below the drift");
        let map = |contrast: f64| capped(contrast, f64::INFINITY);
        let (global, floored) = (map(0.0), map(1.5));
        assert_eq!(pole_px(&global), 0, "one global threshold: the pole drifts");
        assert_eq!(pole_px(&floored), 16, "contrast floor: the pole is static");
        for y in 8..24 {
            for x in (0..w).filter(|&x| !(21..26).contains(&x)) {
                assert!(!floored[y * w + x], "road ({x}, {y}) the vehicle crosses");
            }
        }
    }

    #[test]
    fn local_range_of_a_step() {
        let plane = [10u8, 10, 90, 10, 10, 90];
        assert_eq!(
            local_range(&plane, 3, 2).collect::<Vec<_>>(),
            vec![0, 80, 80, 0, 80, 80]
        );
        assert_eq!(local_range(&[7], 1, 1).collect::<Vec<_>>(), vec![0]);
        assert!(local_range(&[], 0, 0).next().is_none());
    }

    #[test]
    fn degenerate_inputs() {
        assert!(OcclusionBuilder::new(&[0; 3], 2, 2, OcclusionParams::default()).is_err());
        let b = OcclusionBuilder::new(&[5; 4], 2, 2, OcclusionParams::default()).unwrap();
        assert_eq!(b.finish().unwrap(), vec![true; 4]);
        assert_eq!(mask_iou(&[], &[]), 1.0);
        assert_eq!(mask_iou(&[true], &[true, false]), 0.0);
        assert!((mask_iou(&[true, true, false], &[true, false, false]) - 0.5).abs() < 1e-12);
    }
}
