//! Sampling a window of a frame onto the common sprite grid, and the fill
//! that blurs the surroundings out of a sprite.
//!
//! The geometry is the renderer's, inverted: common sample `i` of `n` has its
//! centre at window position `x0 + (i + ½)·ww/n`, so render(analyse(x)) is a
//! resampling round trip with no half-pixel drift.

use lanesprite_core::resample::Resample;

/// A rectangle of one plane, copied out of a frame: `data` holds
/// `w × h` samples whose top-left is plane pixel `(x0, y0)`; the plane is
/// `pw × ph`.
#[derive(Clone, Debug)]
pub struct Crop {
    /// Left column in the plane.
    pub x0: usize,
    /// Top row in the plane.
    pub y0: usize,
    /// Width.
    pub w: usize,
    /// Height.
    pub h: usize,
    /// Plane width.
    pub pw: usize,
    /// Plane height.
    pub ph: usize,
    /// Samples.
    pub data: Vec<u8>,
}

impl Crop {
    /// Copy the rectangle covering `win` (plane pixels) plus `margin` pixels
    /// from a `pw × ph` plane, clamped to the plane.
    pub fn take(plane: &[u8], pw: usize, ph: usize, win: [f64; 4], margin: f64) -> Crop {
        let x0 = (win[0] - margin).floor().clamp(0.0, pw as f64 - 1.0) as usize;
        let y0 = (win[1] - margin).floor().clamp(0.0, ph as f64 - 1.0) as usize;
        let x1 = ((win[2] + margin).ceil().clamp(1.0, pw as f64) as usize).max(x0 + 1);
        let y1 = ((win[3] + margin).ceil().clamp(1.0, ph as f64) as usize).max(y0 + 1);
        let (w, h) = (x1 - x0, y1 - y0);
        let mut data = Vec::with_capacity(w * h);
        for y in y0..y1 {
            data.extend_from_slice(&plane[y * pw + x0..y * pw + x1]);
        }
        Crop {
            x0,
            y0,
            w,
            h,
            pw,
            ph,
            data,
        }
    }

    /// The sample at plane pixel `(x, y)`, clamped to the plane edge, then to
    /// the crop (which covers everything the window's taps reach).
    #[inline]
    fn at(&self, x: i64, y: i64) -> f64 {
        let x = x
            .clamp(0, self.pw as i64 - 1)
            .clamp(self.x0 as i64, (self.x0 + self.w - 1) as i64) as usize;
        let y = y
            .clamp(0, self.ph as i64 - 1)
            .clamp(self.y0 as i64, (self.y0 + self.h - 1) as i64) as usize;
        self.data[(y - self.y0) * self.w + (x - self.x0)] as f64
    }

    /// Interpolated sample at plane index coordinate `(sx, sy)`.
    pub fn sample(&self, sx: f64, sy: f64, kernel: Resample) -> f64 {
        let taps = |s: f64| -> ([f64; 4], i64, usize) {
            match kernel {
                Resample::Nearest => ([1.0, 0.0, 0.0, 0.0], (s + 0.5).floor() as i64, 1),
                Resample::Bilinear => {
                    let i = s.floor();
                    let f = s - i;
                    ([1.0 - f, f, 0.0, 0.0], i as i64, 2)
                }
                Resample::Bicubic => {
                    let i = s.floor();
                    let f = s - i;
                    (
                        [
                            (-f * f * f + 2.0 * f * f - f) / 2.0,
                            (3.0 * f * f * f - 5.0 * f * f + 2.0) / 2.0,
                            (-3.0 * f * f * f + 4.0 * f * f + f) / 2.0,
                            (f * f * f - f * f) / 2.0,
                        ],
                        i as i64 - 1,
                        4,
                    )
                }
            }
        };
        let (wx, fx, nx) = taps(sx);
        let (wy, fy, ny) = taps(sy);
        let mut acc = 0.0;
        for j in 0..ny {
            let mut row = 0.0;
            for i in 0..nx {
                row += wx[i] * self.at(fx + i as i64, fy + j as i64);
            }
            acc += wy[j] * row;
        }
        acc
    }
}

/// Sample `win` (plane pixels) of `crop` onto an `n × m` grid. When the window
/// is larger than the grid, each grid sample averages a `s × s` block of
/// interpolated samples (`s = ceil(window / grid)`) so distant detail does not
/// alias.
pub fn to_grid(crop: &Crop, win: [f64; 4], n: usize, m: usize, kernel: Resample) -> Vec<f32> {
    let (ww, wh) = (win[2] - win[0], win[3] - win[1]);
    let sx = (ww / n as f64).ceil().max(1.0) as usize;
    let sy = (wh / m as f64).ceil().max(1.0) as usize;
    let mut out = Vec::with_capacity(n * m);
    for j in 0..m {
        for i in 0..n {
            let mut acc = 0.0;
            for b in 0..sy {
                for a in 0..sx {
                    let u = (i as f64 + (a as f64 + 0.5) / sx as f64) * ww / n as f64;
                    let v = (j as f64 + (b as f64 + 0.5) / sy as f64) * wh / m as f64;
                    acc += crop.sample(win[0] + u - 0.5, win[1] + v - 0.5, kernel);
                }
            }
            out.push((acc / (sx * sy) as f64) as f32);
        }
    }
    out
}

/// Replace what lies outside the soft mask `alpha` by a smooth fill spread
/// from inside (normalised box blur of `alpha · img`), so the old background
/// does not travel with the sprite: `img' = α·img + (1 − α)·fill`.
pub fn blur_out(img: &mut [f32], alpha: &[f32], w: usize, h: usize) {
    let inside: f64 = alpha.iter().map(|&a| a as f64).sum();
    if inside <= 0.0 {
        return;
    }
    let mean = img
        .iter()
        .zip(alpha)
        .map(|(&v, &a)| v as f64 * a as f64)
        .sum::<f64>()
        / inside;
    let mut num: Vec<f64> = img
        .iter()
        .zip(alpha)
        .map(|(&v, &a)| v as f64 * a as f64)
        .collect();
    let mut den: Vec<f64> = alpha.iter().map(|&a| a as f64).collect();
    let r = (w.max(h) / 8).max(2);
    for _ in 0..3 {
        num = box_blur(&num, w, h, r);
        den = box_blur(&den, w, h, r);
    }
    for i in 0..img.len() {
        let fill = if den[i] > 1e-6 { num[i] / den[i] } else { mean };
        let a = alpha[i] as f64;
        img[i] = (a * img[i] as f64 + (1.0 - a) * fill) as f32;
    }
}

fn box_blur(v: &[f64], w: usize, h: usize, r: usize) -> Vec<f64> {
    let mut tmp = vec![0.0; v.len()];
    for y in 0..h {
        for x in 0..w {
            let (a, b) = (x.saturating_sub(r), (x + r + 1).min(w));
            tmp[y * w + x] = v[y * w + a..y * w + b].iter().sum::<f64>() / (2 * r + 1) as f64;
        }
    }
    let mut out = vec![0.0; v.len()];
    for y in 0..h {
        let (a, b) = (y.saturating_sub(r), (y + r + 1).min(h));
        for x in 0..w {
            out[y * w + x] = (a..b).map(|yy| tmp[yy * w + x]).sum::<f64>() / (2 * r + 1) as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn grid_of_an_aligned_window_reproduces_pixels() {
        let plane: Vec<u8> = (0..100).map(|i| (i * 2) as u8).collect();
        let crop = Crop::take(&plane, 10, 10, [2.0, 3.0, 6.0, 7.0], 3.0);
        for k in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
            let g = to_grid(&crop, [2.0, 3.0, 6.0, 7.0], 4, 4, k);
            for j in 0..4 {
                for i in 0..4 {
                    assert!(
                        (g[j * 4 + i] - plane[(3 + j) * 10 + 2 + i] as f32).abs() < 1e-4,
                        "{k:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn blur_out_keeps_the_inside_and_smooths_the_outside() {
        let (w, h) = (16, 8);
        let mut img: Vec<f32> = (0..w * h)
            .map(|i| if i % 2 == 0 { 0.0 } else { 255.0 })
            .collect();
        let alpha: Vec<f32> = (0..w * h)
            .map(|i| if (i % w) < 8 { 1.0 } else { 0.0 })
            .collect();
        for i in 0..w * h {
            if i % w < 8 {
                img[i] = 100.0;
            }
        }
        blur_out(&mut img, &alpha, w, h);
        assert!(img
            .iter()
            .enumerate()
            .filter(|(i, _)| i % w < 8)
            .all(|(_, &v)| v == 100.0));
        assert!(
            img.iter().all(|&v| (v - 100.0).abs() < 1e-3),
            "outside filled from inside"
        );
    }
}
