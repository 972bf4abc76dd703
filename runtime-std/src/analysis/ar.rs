//! Extrapolation of PCA coefficient tracks over frames that are cut off
//! (METHOD.md "Frames that are cut off").
//!
//! Each component is extrapolated on its own. Methods:
//!
//! * [`ArMethod::Burg`]: AR(p) fitted by Burg's method on the mean-removed
//!   track. Burg's reflection coefficients satisfy `|k| <= 1`, so the model
//!   is (marginally) minimum-phase; the polynomial is then *bandwidth
//!   expanded*, `a_i ← a_i d^i`, which scales every root by the damping `d`
//!   (< 1: strictly stable, decays towards the component mean by about `d`
//!   per step). The order drops to `n / 2` for short tracks.
//! * [`ArMethod::Trend`]: a line fitted to the last `window` samples,
//!   continued from its fitted end value with a damped slope (step `s` adds
//!   `slope * d^s`; Gardner's damped trend).
//! * [`ArMethod::BurgDiff`]: the same on the first differences, integrated
//!   back (the level persists, drift and oscillation decay).
//! * [`ArMethod::Validated`]: per component, whichever of a few simple
//!   forecasters (repeat last, mean, half-way between, the recent linear
//!   trend, BurgDiff) best forecast the end of the observed track from its
//!   earlier part (rolling origins over the last quarter). Uses only the
//!   observed samples; a component that drifts gets the trend, one that
//!   wanders gets the last value or the mean.
//! * Baselines [`ArMethod::RepeatLast`] and [`ArMethod::Mean`] (the track's
//!   mean; zeros when coefficients are mean-removed).
//!
//! Burg, Trend, RecentTrend and BurgDiff outputs are clamped to the observed `[min, max]` of each
//! component, widened by `margin * (max - min)` on each side.

/// How to extrapolate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ArMethod {
    /// Burg AR(`order`) with per-step root damping `damping` (0..=1).
    Burg {
        /// Model order p (reduced for short tracks).
        order: usize,
        /// Root scaling per step.
        damping: f64,
    },
    /// Damped linear trend over the last `window` samples.
    Trend {
        /// Samples in the line fit (at least 1; 1 = repeat last).
        window: usize,
        /// Slope factor per step.
        damping: f64,
    },
    /// Burg AR(`order`) on the first differences (ARIMA(p,1,0)): the level
    /// persists, the mean slope and the AR deviations both decay by
    /// `damping` per step. Handles a trend that plain `Burg` pulls back.
    BurgDiff {
        /// Model order p of the differences.
        order: usize,
        /// Root scaling and drift factor per step.
        damping: f64,
    },
    /// Per component, the forecaster of [`VALIDATED`] that best forecast
    /// the last quarter of the observed track from what came before it.
    Validated,
    /// Half-way between the last sample and the track's mean.
    Halfway,
    /// The line through the last quarter (at least 4 samples), continued.
    RecentTrend,
    /// Repeat the last sample.
    RepeatLast,
    /// The track's mean.
    Mean,
}

impl Default for ArMethod {
    /// `Burg { order: 3, damping: 0.9 }`.
    fn default() -> Self {
        ArMethod::Burg {
            order: 3,
            damping: 0.9,
        }
    }
}

/// `n` frames after the end of `seq` (each a K-vector), clamped to the
/// observed range (no margin). K is the shortest vector's length; an empty
/// `seq` gives `n` empty vectors.
pub fn extrapolate(seq: &[Vec<f32>], n: usize, method: ArMethod) -> Vec<Vec<f32>> {
    extrapolate_with(seq, n, method, 0.0)
}

/// `n` frames *before* the start of `seq`, in time order (the last returned
/// frame is the one just before `seq[0]`): [`extrapolate_with`] on the
/// reversed track.
pub fn extrapolate_backward(
    seq: &[Vec<f32>],
    n: usize,
    method: ArMethod,
    margin: f64,
) -> Vec<Vec<f32>> {
    let rev: Vec<Vec<f32>> = seq.iter().rev().cloned().collect();
    let mut out = extrapolate_with(&rev, n, method, margin);
    out.reverse();
    out
}

/// [`extrapolate`] with the clamp range widened by `margin * (max - min)`.
pub fn extrapolate_with(
    seq: &[Vec<f32>],
    n: usize,
    method: ArMethod,
    margin: f64,
) -> Vec<Vec<f32>> {
    let k = seq.iter().map(Vec::len).min().unwrap_or(0);
    let mut out = vec![vec![0f32; k]; n];
    let margin = if margin.is_finite() {
        margin.max(0.0)
    } else {
        0.0
    };
    for c in 0..k {
        let track: Vec<f64> = seq
            .iter()
            .map(|s| f64::from(s[c]))
            .filter(|v| v.is_finite())
            .collect();
        let ext = extrapolate_track(&track, n, method, margin);
        for (o, v) in out.iter_mut().zip(ext) {
            o[c] = v as f32;
        }
    }
    out
}

/// One component: `n` values after `x`.
pub fn extrapolate_track(x: &[f64], n: usize, method: ArMethod, margin: f64) -> Vec<f64> {
    let len = x.len();
    if len == 0 {
        return vec![0.0; n];
    }
    let last = x[len - 1];
    let mean = x.iter().sum::<f64>() / len as f64;
    let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let pad = margin * (hi - lo);
    let clamp = |v: f64| {
        if v.is_finite() {
            v.clamp(lo - pad, hi + pad)
        } else {
            last
        }
    };
    match method {
        ArMethod::RepeatLast => vec![last; n],
        ArMethod::Mean => vec![mean; n],
        ArMethod::Halfway => vec![0.5 * (last + mean); n],
        ArMethod::RecentTrend => {
            let m = (len / 4).max(4).min(len);
            let (level, slope) = line_end(&x[len - m..]);
            (1..=n).map(|s| clamp(level + slope * s as f64)).collect()
        }
        ArMethod::Trend { window, damping } => {
            let m = window.clamp(1, len);
            let tail = &x[len - m..];
            let (level, slope) = line_end(tail);
            let d = damping.clamp(0.0, 1.0);
            let mut v = level;
            let mut g = 1.0;
            (0..n)
                .map(|_| {
                    g *= d;
                    v += slope * g;
                    clamp(v)
                })
                .collect()
        }
        ArMethod::Burg { order, damping } => {
            let y: Vec<f64> = x.iter().map(|v| v - mean).collect();
            let d = damping.clamp(0.0, 1.0);
            let a = damped_burg(&y, order.min(len / 2), d);
            let mut hist: Vec<f64> = y.clone();
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                let v = clamp(mean + predict(&a, &hist));
                hist.push(v - mean);
                out.push(v);
            }
            out
        }
        ArMethod::Validated => {
            let best = VALIDATED
                .iter()
                .map(|&m| (m, validation_error(x, m, margin)))
                .fold((ArMethod::RepeatLast, f64::INFINITY), |b, c| {
                    if c.1 < b.1 {
                        c
                    } else {
                        b
                    }
                })
                .0;
            extrapolate_track(x, n, best, margin)
        }
        ArMethod::BurgDiff { order, damping } => {
            if len < 2 {
                return vec![last; n];
            }
            let dx: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
            let drift = dx.iter().sum::<f64>() / dx.len() as f64;
            let mut hist: Vec<f64> = dx.iter().map(|v| v - drift).collect();
            let d = damping.clamp(0.0, 1.0);
            let a = damped_burg(&hist, order.min(dx.len() / 2), d);
            let (mut level, mut g) = (last, 1.0);
            let mut out = Vec::with_capacity(n);
            for _ in 0..n {
                g *= d;
                let dev = predict(&a, &hist);
                let next = clamp(level + drift * g + dev);
                // Feed back the step actually taken (after the clamp).
                hist.push(next - level - drift * g);
                level = next;
                out.push(next);
            }
            out
        }
    }
}

/// The forecasters [`ArMethod::Validated`] chooses from, in order of
/// preference on a tie: the baselines first, then the trends.
pub const VALIDATED: [ArMethod; 5] = [
    ArMethod::RepeatLast,
    ArMethod::Mean,
    ArMethod::Halfway,
    ArMethod::RecentTrend,
    ArMethod::BurgDiff {
        order: 3,
        damping: 0.9,
    },
];

/// Mean squared forecast error of `method` on the end of `x`: from origins
/// `h` = ¼, ½, ¾ and all of the last quarter before the end, forecast the
/// `h` samples that follow and compare (each origin's mean, summed). Zero
/// for tracks too short to split.
fn validation_error(x: &[f64], method: ArMethod, margin: f64) -> f64 {
    let len = x.len();
    let v = (len / 4).max(2);
    let mut e = 0.0;
    for s in [1.0, 0.75, 0.5, 0.25] {
        let h = ((v as f64 * s).round() as usize).max(1);
        if len < h + 4 {
            continue;
        }
        let o = len - h;
        let f = extrapolate_track(&x[..o], h, method, margin);
        e += f
            .iter()
            .zip(&x[o..])
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            / h as f64;
    }
    e
}

/// Burg polynomial of order `p` with roots scaled by `d` (`a_i d^i`).
fn damped_burg(y: &[f64], p: usize, d: f64) -> Vec<f64> {
    let mut a = burg(y, p);
    let mut g = 1.0;
    for ai in a.iter_mut().skip(1) {
        g *= d;
        *ai *= g;
    }
    a
}

/// One-step prediction `-Σ a_i h_{t-i}` from the end of `hist`.
fn predict(a: &[f64], hist: &[f64]) -> f64 {
    let h = hist.len();
    (1..a.len().min(h + 1)).map(|i| -a[i] * hist[h - i]).sum()
}

/// Least-squares line through `y` at `0..m`: (value at `m - 1`, slope).
fn line_end(y: &[f64]) -> (f64, f64) {
    let m = y.len();
    if m < 2 {
        return (y.first().copied().unwrap_or(0.0), 0.0);
    }
    let tm = (m - 1) as f64 / 2.0;
    let ym = y.iter().sum::<f64>() / m as f64;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, &v) in y.iter().enumerate() {
        let dt = i as f64 - tm;
        sxy += dt * (v - ym);
        sxx += dt * dt;
    }
    let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    (ym + slope * tm, slope)
}

/// Burg's method: AR polynomial `[1, a_1, ..., a_p]` (prediction
/// `y_t = -Σ a_i y_{t-i}`) of the (already mean-removed) `y`. Every
/// reflection coefficient has `|k| <= 1`; the recursion stops early when the
/// prediction errors vanish, so the result may be shorter than `p + 1`.
pub fn burg(y: &[f64], p: usize) -> Vec<f64> {
    let n = y.len();
    let mut a = vec![1.0];
    let mut f = y.to_vec();
    let mut b = y.to_vec();
    for m in 1..=p.min(n.saturating_sub(1)) {
        let (mut num, mut den) = (0.0, 0.0);
        for k in m..n {
            num += f[k] * b[k - 1];
            den += f[k] * f[k] + b[k - 1] * b[k - 1];
        }
        if den.is_nan() || den <= 1e-300 || !num.is_finite() {
            break;
        }
        let kappa = (-2.0 * num / den).clamp(-1.0, 1.0);
        let old = a.clone();
        a.push(0.0);
        for i in 1..=m {
            a[i] = old.get(i).copied().unwrap_or(0.0) + kappa * old[m - i];
        }
        for k in (m..n).rev() {
            let (fk, bk1) = (f[k], b[k - 1]);
            f[k] = fk + kappa * bk1;
            b[k] = bk1 + kappa * fk;
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rms(a: &[f64], b: &[f64]) -> f64 {
        (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt()
    }

    fn noise(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }

    /// Mean forecast RMS of each method over several synthetic tracks:
    /// `amp * sin(ω t + φ) + slope * t + noise`, 60 observed, 15 predicted.
    fn compare(slope: f64, amp: f64) -> Vec<(String, f64)> {
        let methods = [
            (
                "burg(3,0.9)",
                ArMethod::Burg {
                    order: 3,
                    damping: 0.9,
                },
            ),
            (
                "burg(3,0.98)",
                ArMethod::Burg {
                    order: 3,
                    damping: 0.98,
                },
            ),
            (
                "burgdiff(3,0.9)",
                ArMethod::BurgDiff {
                    order: 3,
                    damping: 0.9,
                },
            ),
            (
                "burgdiff(3,0.98)",
                ArMethod::BurgDiff {
                    order: 3,
                    damping: 0.98,
                },
            ),
            (
                "trend(10,0.9)",
                ArMethod::Trend {
                    window: 10,
                    damping: 0.9,
                },
            ),
            (
                "trend(10,0.98)",
                ArMethod::Trend {
                    window: 10,
                    damping: 0.98,
                },
            ),
            ("repeat_last", ArMethod::RepeatLast),
            ("mean", ArMethod::Mean),
        ];
        let mut seed = 42u64;
        let mut sums = vec![0.0; methods.len()];
        let trials = 40;
        for trial in 0..trials {
            let omega = 0.08 + 0.004 * trial as f64;
            let phi = 0.37 * trial as f64;
            let f = |t: f64| amp * (omega * t + phi).sin() + slope * t;
            let obs: Vec<f64> = (0..60)
                .map(|t| f(t as f64) + 0.05 * noise(&mut seed))
                .collect();
            let truth: Vec<f64> = (60..75).map(|t| f(t as f64)).collect();
            for (s, (_, m)) in sums.iter_mut().zip(&methods) {
                *s += rms(&extrapolate_track(&obs, 15, *m, 0.25), &truth) / trials as f64;
            }
        }
        methods
            .iter()
            .map(|(n, _)| n.to_string())
            .zip(sums)
            .collect()
    }

    #[test]
    fn smooth_tracks_method_comparison() {
        let sin_only = compare(0.0, 1.0);
        let sin_trend = compare(0.03, 1.0);
        println!("forecast RMS, 15 steps after 60 samples, sinusoid only: {sin_only:?}");
        println!("forecast RMS, sinusoid + trend 0.03/frame:             {sin_trend:?}");
        let get = |v: &[(String, f64)], name: &str| {
            v.iter()
                .find(|(n, _)| n == name)
                .map(|x| x.1)
                .unwrap_or(f64::NAN)
        };
        assert!(get(&sin_only, "burg(3,0.9)") < get(&sin_only, "repeat_last"));
        assert!(get(&sin_trend, "burgdiff(3,0.9)") < get(&sin_trend, "repeat_last"));
        assert!(get(&sin_only, "burgdiff(3,0.9)") < get(&sin_only, "repeat_last"));
    }

    #[test]
    fn validated_picks_the_trend_of_a_drift_and_the_mean_of_noise() {
        // A steady drift: the validated forecast follows it, repeat-last lags.
        let drift: Vec<f64> = (0..60).map(|t| 0.1 * t as f64).collect();
        let truth: Vec<f64> = (60..70).map(|t| 0.1 * t as f64).collect();
        let v = extrapolate_track(&drift, 10, ArMethod::Validated, 0.5);
        let r = extrapolate_track(&drift, 10, ArMethod::RepeatLast, 0.5);
        assert!(rms(&v, &truth) < 0.1 * rms(&r, &truth), "{v:?}");
        // White noise about 3: the mean forecasts it better than the last sample.
        let mut seed = 7u64;
        let noisy: Vec<f64> = (0..80).map(|_| 3.0 + noise(&mut seed)).collect();
        let v = extrapolate_track(&noisy, 5, ArMethod::Validated, 0.1);
        let mean = noisy.iter().sum::<f64>() / noisy.len() as f64;
        let last = noisy[noisy.len() - 1];
        assert!(
            v.iter()
                .all(|x| (x - mean).abs() <= 0.5 * (last - mean).abs() + 1e-9),
            "{v:?} mean {mean} last {last}"
        );
    }

    #[test]
    fn explosive_input_stays_in_clamp() {
        let seq: Vec<Vec<f32>> = (0..30)
            .map(|t| vec![1.2f32.powi(t), -(1.1f32.powi(t))])
            .collect();
        for m in [
            ArMethod::Burg {
                order: 3,
                damping: 1.0,
            },
            ArMethod::Burg {
                order: 8,
                damping: 0.9,
            },
            ArMethod::Trend {
                window: 5,
                damping: 1.0,
            },
            ArMethod::BurgDiff {
                order: 3,
                damping: 1.0,
            },
            ArMethod::Validated,
            ArMethod::RecentTrend,
        ] {
            let ext = extrapolate(&seq, 200, m);
            let fwd_max = seq.iter().map(|s| s[0]).fold(f32::MIN, f32::max);
            let neg_min = seq.iter().map(|s| s[1]).fold(f32::MAX, f32::min);
            assert!(ext
                .iter()
                .all(|v| v[0].is_finite() && v[0] <= fwd_max && v[0] >= 1.0));
            assert!(ext
                .iter()
                .all(|v| v[1].is_finite() && v[1] >= neg_min && v[1] <= -1.0));
            let back = extrapolate_backward(&seq, 50, m, 0.1);
            assert_eq!(back.len(), 50);
            assert!(back
                .iter()
                .all(|v| v[0].is_finite() && v[0] <= fwd_max * 1.1 + 1.0));
        }
        // Burg's reflection coefficients keep the raw model bounded too.
        let a = burg(&(0..30).map(|t| 1.2f64.powi(t)).collect::<Vec<_>>(), 3);
        assert_eq!(a.len(), 4);
    }

    #[test]
    fn short_sequences() {
        assert_eq!(
            extrapolate(&[], 3, ArMethod::default()),
            vec![Vec::<f32>::new(); 3]
        );
        let one = vec![vec![2.5f32, -1.0]];
        for m in [
            ArMethod::default(),
            ArMethod::Trend {
                window: 4,
                damping: 0.9,
            },
            ArMethod::BurgDiff {
                order: 3,
                damping: 0.9,
            },
            ArMethod::Validated,
            ArMethod::Halfway,
            ArMethod::RecentTrend,
            ArMethod::RepeatLast,
            ArMethod::Mean,
        ] {
            assert_eq!(extrapolate(&one, 4, m), vec![vec![2.5, -1.0]; 4]);
        }
        let two = vec![vec![1.0f32], vec![3.0]];
        for m in [
            ArMethod::default(),
            ArMethod::Trend {
                window: 4,
                damping: 0.9,
            },
            ArMethod::BurgDiff {
                order: 3,
                damping: 0.9,
            },
            ArMethod::Validated,
            ArMethod::RecentTrend,
        ] {
            let e = extrapolate(&two, 5, m);
            assert!(
                e.iter()
                    .all(|v| v[0].is_finite() && (1.0..=3.0).contains(&v[0])),
                "{e:?}"
            );
        }
        assert_eq!(extrapolate(&two, 2, ArMethod::Mean), vec![vec![2.0]; 2]);
        assert_eq!(extrapolate(&two, 0, ArMethod::Mean), Vec::<Vec<f32>>::new());
        let back = extrapolate_backward(&two, 1, ArMethod::RepeatLast, 0.0);
        assert_eq!(back, vec![vec![1.0]]);
    }
}
