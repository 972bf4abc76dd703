//! Foreground and cast shadow, pixel by pixel, against the median
//! background.
//!
//! **Foreground**: a pixel whose luma departs from the background by more
//! than `T = max(t_min, k * sigma, k_pixel * spread)` after the frame's
//! global offset is taken off (`sigma = 1.4826 * MAD` and the offset =
//! median of `frame - bg`, both from a grid of every third pixel of every
//! third row of the frame, so exposure drift and compression noise set the
//! threshold; `spread` is the pixel's own spread over time, see
//! `background.rs`, so leaves in the wind need more), or whose chroma
//! departs by more than `Tc = max(tc_min, k * sigma_c)`.
//!
//! **Cast shadow** ([`ShadowRule`]): a foreground pixel that is
//! - *darker*: `r = luma / bg` within `[r_min, r_max]`;
//! - *of the road's chromaticity*: both chroma differences at most
//!   `max(chroma_min, k_chroma * sigma_c)`;
//! - *of the road's texture*: its gradient magnitude at most `r` times the
//!   background's plus `grad_slack * sigma_g` (a shadow scales the road's
//!   texture; a vehicle brings edges of its own), `sigma_g` the frame's
//!   texture noise (spread of the gradient difference to the background).
//!
//! What is left of an object once its shadow is taken off is its body
//! (see `body.rs`).

use super::planes::WorkPlanes;

/// Foreground thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForegroundRule {
    /// Smallest luma threshold, grey levels.
    pub t_min: f64,
    /// Luma threshold in noise sigmas.
    pub k: f64,
    /// Luma threshold in units of the pixel's own spread over time.
    pub k_pixel: f64,
    /// Smallest chroma threshold, levels.
    pub tc_min: f64,
    /// Chroma threshold in chroma noise sigmas.
    pub k_chroma: f64,
}

impl Default for ForegroundRule {
    fn default() -> Self {
        ForegroundRule {
            t_min: 10.0,
            k: 3.5,
            k_pixel: 2.5,
            tc_min: 8.0,
            k_chroma: 4.0,
        }
    }
}

/// The cast-shadow test (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowRule {
    /// Darkest luma ratio a shadow has.
    pub r_min: f64,
    /// Lightest luma ratio a shadow has.
    pub r_max: f64,
    /// Smallest chroma tolerance, levels.
    pub chroma_min: f64,
    /// Chroma tolerance in chroma noise sigmas.
    pub k_chroma: f64,
    /// Texture tolerance in texture noise sigmas.
    pub grad_slack: f64,
    /// When positive, the tolerance falls linearly to zero as the ratio
    /// rises to this (deep shadow keeps noise; light shadow must keep the
    /// road's texture exactly).
    pub grad_knee: f64,
}

impl Default for ShadowRule {
    fn default() -> Self {
        ShadowRule {
            r_min: 0.12,
            r_max: 0.92,
            chroma_min: 4.0,
            k_chroma: 3.0,
            grad_slack: 8.0,
            grad_knee: 0.45,
        }
    }
}

/// The background at working size with what the rules need of it.
#[derive(Clone, Debug)]
pub struct Background {
    /// The median planes.
    pub planes: WorkPlanes,
    /// Sobel gradient magnitude of the background luma ([`sobel8`]).
    pub grad: Vec<u16>,
    /// Per-pixel part of the luma threshold, `k_pixel * spread`, grey levels.
    pub pixel_threshold: Vec<u8>,
}

impl Background {
    /// The median planes and the per-pixel luma spread (empty: none).
    pub fn new(planes: WorkPlanes, spread: &[f32], rule: &ForegroundRule) -> Background {
        let grad = gradient(&planes.y, planes.w, planes.h);
        let pixel_threshold = if spread.len() == planes.y.len() {
            spread
                .iter()
                .map(|&s| (rule.k_pixel * f64::from(s)).round().clamp(0.0, 255.0) as u8)
                .collect()
        } else {
            vec![0; planes.y.len()]
        };
        Background {
            planes,
            grad,
            pixel_threshold,
        }
    }
}

/// Sobel magnitude `(|gx| + |gy|) / 8` in 1/8 grey levels (so `u16`),
/// zero on the border.
pub fn gradient(p: &[u8], w: usize, h: usize) -> Vec<u16> {
    let mut g = vec![0u16; w * h];
    for y in 1..h.saturating_sub(1) {
        for x in 1..w - 1 {
            g[y * w + x] = sobel8(p, w, x, y);
        }
    }
    g
}

/// `|gx| + |gy|` of the 3x3 Sobel operator at an interior pixel (eight
/// times the L1 gradient per pixel).
#[inline]
pub fn sobel8(p: &[u8], w: usize, x: usize, y: usize) -> u16 {
    let at = |dx: isize, dy: isize| -> i32 {
        i32::from(p[((y as isize + dy) as usize) * w + (x as isize + dx) as usize])
    };
    let gx = at(1, -1) + 2 * at(1, 0) + at(1, 1) - at(-1, -1) - 2 * at(-1, 0) - at(-1, 1);
    let gy = at(-1, 1) + 2 * at(0, 1) + at(1, 1) - at(-1, -1) - 2 * at(0, -1) - at(1, -1);
    (gx.unsigned_abs() + gy.unsigned_abs()) as u16
}

/// Per-frame noise statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameNoise {
    /// Median of `frame - bg` (luma), grey levels.
    pub offset: i32,
    /// Luma noise sigma (`1.4826 * MAD`, at least 1).
    pub sigma: f64,
    /// Chroma noise sigma (at least 0.5; 0 without chroma).
    pub sigma_c: f64,
    /// Texture noise: `1.4826 *` median of `|sobel8(frame) - sobel8(bg)|`
    /// (in [`sobel8`] units, at least 1).
    pub sigma_g: f64,
}

/// Median and `1.4826 * MAD` of a 511-bin histogram of differences
/// (`bin = d + 255`).
fn median_mad(hist: &[u32; 511]) -> (i32, f64) {
    let total: u64 = hist.iter().map(|&c| u64::from(c)).sum();
    if total == 0 {
        return (0, 0.0);
    }
    let rank = (total - 1) / 2;
    let nth = |h: &[u32], rank: u64| -> usize {
        let mut acc = 0u64;
        for (i, &c) in h.iter().enumerate() {
            acc += u64::from(c);
            if acc > rank {
                return i;
            }
        }
        h.len() - 1
    };
    let med = nth(hist, rank) as i32 - 255;
    let mut dev = [0u32; 511];
    for (i, &c) in hist.iter().enumerate() {
        dev[(i as i32 - 255 - med).unsigned_abs() as usize] += c;
    }
    (med, 1.4826 * nth(&dev, rank) as f64)
}

/// Noise of one frame against the background, from every third pixel of
/// every third row.
pub fn frame_noise(f: &WorkPlanes, bg: &WorkPlanes) -> FrameNoise {
    let mut hist = [0u32; 511];
    for y in (1..f.h).step_by(3) {
        let (a, b) = (&f.y[y * f.w..(y + 1) * f.w], &bg.y[y * f.w..(y + 1) * f.w]);
        for x in (1..f.w).step_by(3) {
            hist[(i32::from(a[x]) - i32::from(b[x]) + 255) as usize] += 1;
        }
    }
    let (offset, sigma) = median_mad(&hist);
    // Texture noise, on the same grid (interior pixels).
    let mut ghist = vec![0u32; 1024];
    for y in (1..f.h.saturating_sub(1)).step_by(3) {
        for x in (1..f.w.saturating_sub(1)).step_by(3) {
            let d = i32::from(sobel8(&f.y, f.w, x, y)) - i32::from(sobel8(&bg.y, f.w, x, y));
            ghist[(d.unsigned_abs() as usize).min(1023)] += 1;
        }
    }
    let total: u64 = ghist.iter().map(|&c| u64::from(c)).sum();
    let mut acc = 0u64;
    let mut gmed = 0usize;
    for (i, &c) in ghist.iter().enumerate() {
        acc += u64::from(c);
        if total > 0 && acc * 2 > total {
            gmed = i;
            break;
        }
    }
    let sigma_c = if f.has_chroma() {
        let mut hist = [0u32; 511];
        for (a, b) in [(&f.u, &bg.u), (&f.v, &bg.v)] {
            for i in (0..a.len()).step_by(3) {
                hist[(i32::from(a[i]) - i32::from(b[i]) + 255) as usize] += 1;
            }
        }
        median_mad(&hist).1.max(0.5)
    } else {
        0.0
    };
    FrameNoise {
        offset,
        sigma: sigma.max(1.0),
        sigma_c,
        sigma_g: (1.4826 * gmed as f64).max(1.0),
    }
}

/// The foreground mask of a frame (`w x h`, 0/1) into `out`.
pub fn foreground(
    f: &WorkPlanes,
    bg: &Background,
    noise: &FrameNoise,
    rule: &ForegroundRule,
    out: &mut Vec<u8>,
) {
    let b = &bg.planes;
    let (w, h) = (f.w, f.h);
    out.resize(w * h, 0);
    let t = rule.t_min.max(rule.k * noise.sigma).round() as i32;
    let off = noise.offset;
    for (((o, &a), &bb), &tp) in out.iter_mut().zip(&f.y).zip(&b.y).zip(&bg.pixel_threshold) {
        let d = i32::from(a) - i32::from(bb) - off;
        *o = u8::from(d.abs() > t.max(i32::from(tp)));
    }
    if f.has_chroma() {
        let tc = rule.tc_min.max(rule.k_chroma * noise.sigma_c).round() as i32;
        for cy in 0..f.ch {
            for cx in 0..f.cw {
                let i = cy * f.cw + cx;
                let du = (i32::from(f.u[i]) - i32::from(b.u[i])).abs();
                let dv = (i32::from(f.v[i]) - i32::from(b.v[i])).abs();
                if du.max(dv) > tc {
                    for y in 2 * cy..(2 * cy + 2).min(h) {
                        for x in 2 * cx..(2 * cx + 2).min(w) {
                            out[y * w + x] = 1;
                        }
                    }
                }
            }
        }
    }
}

/// Whether foreground pixel `(x, y)` (interior or not) passes the shadow
/// test.
#[inline]
pub fn is_shadow(
    f: &WorkPlanes,
    bg: &Background,
    noise: &FrameNoise,
    rule: &ShadowRule,
    x: usize,
    y: usize,
) -> bool {
    let w = f.w;
    let i = y * w + x;
    let b = f64::from(bg.planes.y[i]);
    let v = f64::from(f.y[i]) - f64::from(noise.offset);
    if b < 8.0 {
        return false;
    }
    let r = v / b;
    if !(rule.r_min..=rule.r_max).contains(&r) {
        return false;
    }
    if f.has_chroma() {
        let tol = rule.chroma_min.max(rule.k_chroma * noise.sigma_c);
        let ci = (y / 2).min(f.ch - 1) * f.cw + (x / 2).min(f.cw - 1);
        let du = (f64::from(f.u[ci]) - f64::from(bg.planes.u[ci])).abs();
        let dv = (f64::from(f.v[ci]) - f64::from(bg.planes.v[ci])).abs();
        if du > tol || dv > tol {
            return false;
        }
    }
    if x > 0 && y > 0 && x + 1 < w && y + 1 < f.h {
        let g = f64::from(sobel8(&f.y, w, x, y));
        let gb = f64::from(bg.grad[i]);
        let slack = if rule.grad_knee > 0.0 {
            rule.grad_slack * ((rule.grad_knee - r) / rule.grad_knee).max(0.0)
        } else {
            rule.grad_slack
        };
        if g > r * gb + slack * noise.sigma_g {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planes(w: usize, h: usize, y: u8, c: u8) -> WorkPlanes {
        WorkPlanes {
            w,
            h,
            y: vec![y; w * h],
            cw: w / 2,
            ch: h / 2,
            u: vec![c; w * h / 4],
            v: vec![c; w * h / 4],
        }
    }

    #[test]
    fn noise_and_foreground_threshold() {
        let bg = Background::new(planes(12, 12, 100, 128), &[], &ForegroundRule::default());
        let mut f = planes(12, 12, 104, 128); // a uniform +4 exposure drift
        f.y[5 * 12 + 5] = 130; // a vehicle pixel
        let n = frame_noise(&f, &bg.planes);
        assert_eq!(n.offset, 4);
        assert_eq!(n.sigma, 1.0);
        let mut m = Vec::new();
        foreground(&f, &bg, &n, &ForegroundRule::default(), &mut m);
        assert_eq!(m.iter().filter(|&&v| v == 1).count(), 1);
        assert_eq!(m[5 * 12 + 5], 1);
        // A chroma change alone is foreground too (its 2x2 luma block).
        let mut f2 = planes(12, 12, 100, 128);
        f2.u[2 * 6 + 2] = 150;
        foreground(
            &f2,
            &bg,
            &frame_noise(&f2, &bg.planes),
            &ForegroundRule::default(),
            &mut m,
        );
        assert_eq!(m.iter().filter(|&&v| v == 1).count(), 4);
        assert_eq!(m[4 * 12 + 4], 1);
    }

    #[test]
    fn shadow_is_darker_same_colour_no_texture() {
        let bg = Background::new(planes(12, 12, 120, 128), &[], &ForegroundRule::default());
        let rule = ShadowRule::default();
        let noise = FrameNoise {
            offset: 0,
            sigma: 2.0,
            sigma_c: 0.5,
            sigma_g: 8.0,
        };
        // Uniformly darkened: a shadow.
        let f = planes(12, 12, 60, 128);
        assert!(is_shadow(&f, &bg, &noise, &rule, 5, 5));
        // Darkened but coloured: not a shadow.
        let mut c = planes(12, 12, 60, 128);
        c.u.iter_mut().for_each(|u| *u = 140);
        assert!(!is_shadow(&c, &bg, &noise, &rule, 5, 5));
        // Darkened with an edge of its own: not a shadow.
        let mut e = planes(12, 12, 60, 128);
        for y in 0..12 {
            e.y[y * 12 + 6] = 20;
        }
        assert!(!is_shadow(&e, &bg, &noise, &rule, 5, 5));
        // Brighter: not a shadow; nearly black: not a shadow.
        assert!(!is_shadow(
            &planes(12, 12, 200, 128),
            &bg,
            &noise,
            &rule,
            5,
            5
        ));
        assert!(!is_shadow(
            &planes(12, 12, 5, 128),
            &bg,
            &noise,
            &rule,
            5,
            5
        ));
    }
}
