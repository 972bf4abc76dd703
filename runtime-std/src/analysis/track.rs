//! A vehicle's track: the rational trajectory fitted to its keys, the
//! drawable path it gives, and the crops of its window in every frame of
//! that path (filled by the second pass over the video).

use crate::analysis::crop::Crop;
use crate::analysis::trajectory_fit::{
    fit_independent, fit_joint, keyed_from, FitError, KeyResidual, TimedWindow, TrajectoryFit,
};
use crate::analysis::{AnalyzeError, AnalyzeOptions, FitKind, KEY_TOLERANCE};
use crate::annotation::{self, VehicleAnnotation};
use std::path::Path;

/// One frame's window of a track and its crop per plane.
pub struct WindowCrop {
    /// Input frame.
    pub frame: i64,
    /// The fitted window at that frame (luma pixels).
    pub window: [f64; 4],
    /// The crop of each plane around it.
    pub planes: Vec<Crop>,
    /// The frame's exposure gain against the background (1 when not measured).
    pub exposure: f64,
}

/// A vehicle between the keys and its model.
pub struct Track {
    /// Vehicle name.
    pub name: String,
    /// The trajectory fit.
    pub fit: TrajectoryFit,
    /// Which fit it is (keyed, joint or independent, never auto).
    pub fit_kind: FitKind,
    /// The key it passes farthest from.
    pub worst_key: KeyResidual,
    /// Every fit tried, in the order tried: its worst key, or why a fit
    /// that exists was not kept (undrawable, or straying from joint).
    pub fits_tried: Vec<(FitKind, Result<KeyResidual, FitError>)>,
    /// Drawable path, first and last input frame.
    pub path: (i64, i64),
    /// The keys, sorted by frame.
    pub keys: Vec<annotation::Key>,
    /// Crops of the window in the frames of the path, in frame order.
    pub crops: Vec<WindowCrop>,
}

impl Track {
    /// Fits the trajectory of `v`'s keys and finds its drawable path in a
    /// `w × h` frame: extended from the keys to where the window leaves the
    /// picture, trimmed where it has shrunk below 2 px. Keys on frames that
    /// repeat the previous one (`repeats`, per input frame) show the vehicle
    /// at an earlier time and are left out while three others remain.
    pub fn fit(
        v: &VehicleAnnotation,
        origin: &Path,
        opts: &AnalyzeOptions,
        w: usize,
        h: usize,
        repeats: &[bool],
    ) -> Result<Track, AnalyzeError> {
        let repeated = |f: u32| repeats.get(f as usize) == Some(&true);
        let fresh = v.keys.iter().filter(|k| !repeated(k.frame)).count();
        let keys: Vec<TimedWindow> = v
            .keys
            .iter()
            .filter(|k| fresh < 3 || !repeated(k.frame))
            .map(|k| TimedWindow {
                t: k.frame as f64,
                window: k.window,
            })
            .collect();
        let (k0, k1) = (
            v.keys[0].frame as i64,
            v.keys[v.keys.len() - 1].frame as i64,
        );
        let fit_err = |fault: String| AnalyzeError::Fit {
            file: origin.to_path_buf(),
            vehicle: v.name.clone(),
            fault,
        };
        let (fit, fit_kind, worst_key, fits_tried) = choose_fit(
            &keys,
            (k0 as f64, k1 as f64),
            opts.fit,
            (w as f64, h as f64),
        )
        .map_err(|e| fit_err(e.to_string()))?;
        let (mut p0, mut p1) = fit
            .extent_range(w as f64, h as f64, k0, k1, 1500)
            .ok_or_else(|| fit_err("the fitted window is not drawable between the keys".into()))?;
        // Trim the ends where the window has shrunk below 2 px: invisible,
        // and their coefficients would be guesses.
        let big = |f: i64| {
            fit.window(f as f64)
                .is_some_and(|q| q[2] - q[0] >= 2.0 && q[3] - q[1] >= 2.0)
        };
        while p0 < k0 && !big(p0) {
            p0 += 1;
        }
        while p1 > k1 && !big(p1) {
            p1 -= 1;
        }
        Ok(Track {
            name: v.name.clone(),
            fit,
            fit_kind,
            worst_key,
            fits_tried,
            path: (p0, p1),
            keys: v.keys.clone(),
            crops: Vec::new(),
        })
    }

    /// First and last key frame.
    pub fn key_span(&self) -> (i64, i64) {
        (
            self.keys[0].frame as i64,
            self.keys[self.keys.len() - 1].frame as i64,
        )
    }

    /// Whether the fit passes within [`KEY_TOLERANCE`] of every key.
    pub fn meets_keys(&self) -> bool {
        self.worst_key.distance <= KEY_TOLERANCE
    }

    /// An upper bound of the bytes of every crop the second pass takes of
    /// this track in a `w × h` video of `layout`: one per frame of the
    /// path, each the window plus its margin, clamped to the plane.
    pub fn crop_bytes_bound(&self, layout: crate::io::Layout, w: usize, h: usize) -> usize {
        let mut total = 0usize;
        for f in self.path.0.max(0)..=self.path.1 {
            let Some(win) = self.fit.window(f as f64) else {
                continue;
            };
            for p in 0..layout.planes() {
                let s = (1u32 << layout.shift(p)) as f64;
                let (pw, ph) = layout.plane_size(p, w, h);
                let cw = ((win[2] - win[0]) / s + 8.0).clamp(1.0, pw as f64) as usize;
                let ch = ((win[3] - win[1]) / s + 8.0).clamp(1.0, ph as f64) as usize;
                total = total.saturating_add(cw * ch + std::mem::size_of::<Crop>());
            }
        }
        total
    }

    /// The crop taken at input frame `f`, if the path covers it.
    pub fn crop_at(&self, f: i64) -> Option<&WindowCrop> {
        self.crops.iter().find(|c| c.frame == f)
    }
}

/// The fit `kind` asks for over `path`, which it is, its worst key, and
/// every fit tried with its worst key. [`FitKind::Auto`] tries the keyed
/// fit, then the independent one, stopping at the first that passes within
/// [`KEY_TOLERANCE`] of every key; when none does it keeps the one that
/// passes nearest its worst key (an error only when no fit exists at all).
/// A fit whose window is not drawable in the `frame` (width, height) over
/// the whole key span ([`TrajectoryFit::extent_range`]) counts as failed;
/// the keyed fit then falls back to the joint one, which has a single pole
/// (the keyed fit's parted denominators can put one edge's pole between
/// far-apart keys, as on intersection-poles.mp4's red-west).
#[allow(clippy::type_complexity)]
pub fn choose_fit(
    keys: &[TimedWindow],
    path: (f64, f64),
    kind: FitKind,
    frame: (f64, f64),
) -> Result<
    (
        TrajectoryFit,
        FitKind,
        KeyResidual,
        Vec<(FitKind, Result<KeyResidual, FitError>)>,
    ),
    FitError,
> {
    // The joint fit once: the keyed fit starts from it and is checked
    // against it, and it is the keyed fit's fallback.
    let joint = std::cell::OnceCell::new();
    let joint = || *joint.get_or_init(|| fit_joint(keys, path, 5));
    let span = (path.0.floor() as i64, path.1.ceil() as i64);
    let one = |k: FitKind| -> Result<(TrajectoryFit, KeyResidual), FitError> {
        let fit = match k {
            FitKind::Independent => fit_independent(keys, path)?,
            FitKind::Keyed => keyed_from(joint()?, keys, path, KEY_TOLERANCE)?,
            _ => joint()?,
        };
        let worst = fit.worst_key(keys).ok_or(FitError::TooFewKeys { got: 0 })?;
        if fit
            .extent_range(frame.0, frame.1, span.0, span.1, 0)
            .is_none()
        {
            return Err(FitError::Undrawable);
        }
        if k == FitKind::Keyed {
            strays_from_joint(&fit, &joint()?, frame, span)?;
        }
        Ok((fit, worst))
    };
    // Keyed falls back to joint only when it is not kept at all.
    let order: &[FitKind] = match kind {
        FitKind::Auto => &[FitKind::Keyed, FitKind::Independent],
        FitKind::Joint => &[FitKind::Joint],
        FitKind::Keyed => &[FitKind::Keyed, FitKind::Joint],
        FitKind::Independent => &[FitKind::Independent],
    };
    let mut tried = Vec::new();
    let mut best: Option<(TrajectoryFit, FitKind, KeyResidual)> = None;
    let mut first_err = None;
    for &k in order {
        if kind == FitKind::Keyed && best.is_some() {
            break;
        }
        match one(k) {
            Ok((fit, worst)) => {
                tried.push((k, Ok(worst)));
                let better = best.as_ref().is_none_or(|b| worst.distance < b.2.distance);
                if better {
                    best = Some((fit, k, worst));
                }
                if worst.distance <= KEY_TOLERANCE {
                    break;
                }
            }
            Err(e) => {
                // A fit that exists but is not kept is named in analyze's note.
                if matches!(e, FitError::Undrawable | FitError::Strays { .. }) {
                    tried.push((k, Err(e)));
                }
                first_err.get_or_insert(e);
            }
        }
    }
    match best {
        Some((fit, k, worst)) => Ok((fit, k, worst, tried)),
        None => Err(first_err.unwrap_or(FitError::Degenerate)),
    }
}

/// Largest departure of the keyed fit from the joint fit it was started
/// from, over the joint fit's drawable path: at most [`STRAY_PX`] or
/// [`STRAY_SHARE`] of the joint window's larger side, whichever is more.
/// The keyed fit parts the denominators only to meet the keys; beyond them
/// the parted rationals diverge (on intersection-poles.mp4 a slow car's
/// window grew to three times its height 150 frames past its keys), so a
/// keyed fit that strays is not kept.
pub const STRAY_SHARE: f64 = 0.1;

/// See [`STRAY_SHARE`]: the departure always allowed, pixels.
pub const STRAY_PX: f64 = 2.0;

/// `Err(FitError::Strays)` when `keyed` departs from `joint` by more than
/// [`STRAY_SHARE`] / [`STRAY_PX`] on a frame of the joint fit's drawable
/// path in `frame` (extended from the key `span`).
fn strays_from_joint(
    keyed: &TrajectoryFit,
    joint: &TrajectoryFit,
    frame: (f64, f64),
    span: (i64, i64),
) -> Result<(), FitError> {
    let Some((lo, hi)) = joint.extent_range(frame.0, frame.1, span.0, span.1, 1500) else {
        return Ok(());
    };
    for f in lo..=hi {
        let Some(j) = joint.window(f as f64) else {
            continue;
        };
        let allowed = STRAY_PX.max(STRAY_SHARE * (j[2] - j[0]).max(j[3] - j[1]));
        let px = keyed.window(f as f64).map_or(f64::INFINITY, |k| {
            (0..4).map(|c| (k[c] - j[c]).abs()).fold(0.0, f64::max)
        });
        if px > allowed {
            return Err(FitError::Strays {
                frame: f,
                px,
                allowed,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::trajectory_fit::fit_joint_keyed;

    /// A picture the test windows lie in.
    const FRAME: (f64, f64) = (640.0, 480.0);

    /// Keys of a window whose x edges close in with one perspective and
    /// whose y edges with another: no shared denominator fits them, the
    /// paper's per-coordinate fit passes through three keys exactly, the
    /// keyed fit within the tolerance.
    fn split_perspective(times: &[f64]) -> Vec<TimedWindow> {
        times
            .iter()
            .map(|&t| {
                let (dx, dy) = (1.0 + 0.02 * t, 1.0 - 0.008 * t);
                TimedWindow {
                    t,
                    window: [
                        (100.0 + 4.0 * t) / dx,
                        (50.0 + 3.0 * t) / dy,
                        (160.0 + 4.5 * t) / dx,
                        (90.0 + 3.6 * t) / dy,
                    ],
                }
            })
            .collect()
    }

    /// Three keys of a pinhole view of uniform motion (one denominator),
    /// each edge off by up to `a` × 1.5 px as hand keys are.
    fn noisy_pinhole(a: f64) -> Vec<TimedWindow> {
        let noise = [
            [1.5, -1.2, -1.4, 1.3],
            [-1.5, 1.4, 1.2, -1.5],
            [1.2, -1.5, -1.5, 1.4],
        ];
        [10.0, 45.0, 90.0]
            .iter()
            .zip(noise)
            .map(|(&t, n)| {
                let z = 60.0 - 0.3 * t;
                let (x, y) = (-2.0 + 0.05 * t, 1.0 + 0.02 * t);
                let w = [
                    500.0 * x / z + 160.0,
                    500.0 * y / z + 120.0,
                    500.0 * (x + 2.0) / z + 160.0,
                    500.0 * (y + 1.5) / z + 120.0,
                ];
                TimedWindow {
                    t,
                    window: std::array::from_fn(|c| w[c] + a * n[c]),
                }
            })
            .collect()
    }

    #[test]
    fn keyed_and_auto_replace_a_joint_fit_that_misses_a_key() {
        // Up to 1.05 px of noise: joint misses a key by 1.25 px.
        let keys = noisy_pinhole(0.7);
        let path = (10.0, 90.0);
        let (_, kind, worst, tried) = choose_fit(&keys, path, FitKind::Joint, FRAME).unwrap();
        assert_eq!(kind, FitKind::Joint);
        assert!(worst.distance > KEY_TOLERANCE, "joint passes {worst:?}");
        assert_eq!(tried.len(), 1);
        // The keyed fit parts the denominators as far as the keys need, and
        // stays near the joint fit beyond them.
        let (_, kind, keyed_worst, _) = choose_fit(&keys, path, FitKind::Keyed, FRAME).unwrap();
        assert_eq!(kind, FitKind::Keyed);
        assert!(
            keyed_worst.distance <= KEY_TOLERANCE,
            "keyed passes {keyed_worst:?}"
        );
        let (fit, kind, auto_worst, tried) = choose_fit(&keys, path, FitKind::Auto, FRAME).unwrap();
        assert_eq!(kind, FitKind::Keyed);
        assert_eq!(tried.len(), 1);
        assert_eq!(tried[0].0, FitKind::Keyed);
        assert_eq!(fit.worst_key(&keys), Some(auto_worst));
    }

    /// x edges closing in with one perspective and y edges with another (no
    /// pinhole view of one moving box): the keyed fit meets the keys only by
    /// parting the denominators so far that beyond the keys it leaves the
    /// joint fit by more than its allowance, so the joint fit is kept and
    /// the keyed one is named with the frame where it strays.
    #[test]
    fn a_keyed_fit_that_strays_from_the_joint_fit_is_not_kept() {
        let keys = split_perspective(&[0.0, 30.0, 60.0]);
        let (_, kind, worst, tried) =
            choose_fit(&keys, (0.0, 60.0), FitKind::Keyed, FRAME).unwrap();
        assert_eq!(kind, FitKind::Joint);
        assert!(worst.distance > KEY_TOLERANCE);
        assert_eq!(tried.len(), 2, "{tried:?}");
        assert_eq!(tried[0].0, FitKind::Keyed);
        assert!(matches!(tried[0].1, Err(FitError::Strays { .. })));
        let keyed = fit_joint_keyed(&keys, (0.0, 60.0), 5, KEY_TOLERANCE).unwrap();
        let joint = fit_joint(&keys, (0.0, 60.0), 5).unwrap();
        assert!(keyed.worst_key(&keys).unwrap().distance <= KEY_TOLERANCE);
        assert_eq!(
            strays_from_joint(&keyed, &joint, FRAME, (0, 60)).err(),
            tried[0].1.err()
        );
        // A pinhole path with 1.5 px of key noise: the keyed fit meets the
        // keys by parting the poles by ±19 %, and 1200 frames before the
        // keys its window is 12 px from the joint fit's (a few px wide
        // there); 60 frames after them it turns inside out (x0 > x1).
        let keys = noisy_pinhole(1.0);
        let (_, kind, _, tried) = choose_fit(&keys, (10.0, 90.0), FitKind::Keyed, FRAME).unwrap();
        assert_eq!(kind, FitKind::Joint);
        assert!(matches!(
            tried[0].1,
            Err(FitError::Undrawable | FitError::Strays { .. })
        ));
    }

    #[test]
    fn auto_keeps_the_keyed_fit_when_it_meets_every_key() {
        // A pinhole view of uniform motion: one denominator.
        let keys: Vec<TimedWindow> = [0.0, 20.0, 45.0, 70.0]
            .iter()
            .map(|&t: &f64| {
                let d = 1.0 + 0.01 * t;
                TimedWindow {
                    t,
                    window: [
                        (100.0 + 2.0 * t) / d,
                        (40.0 + t) / d,
                        (150.0 + 2.4 * t) / d,
                        (80.0 + 1.5 * t) / d,
                    ],
                }
            })
            .collect();
        let (_, kind, worst, tried) = choose_fit(&keys, (0.0, 70.0), FitKind::Auto, FRAME).unwrap();
        assert_eq!(kind, FitKind::Keyed);
        assert!(worst.distance < 1e-6);
        assert_eq!(tried.len(), 1);
    }

    #[test]
    fn a_key_no_fit_meets_is_named() {
        let mut keys = split_perspective(&[0.0, 15.0, 30.0, 45.0, 60.0]);
        // Key 3 drawn 8 px too far right: neither fit can pass near it.
        keys[3].window[0] += 8.0;
        keys[3].window[2] += 8.0;
        let (_, kind, worst, tried) = choose_fit(&keys, (0.0, 60.0), FitKind::Auto, FRAME).unwrap();
        assert_eq!(tried.len(), 2);
        let distance = |w: &Result<KeyResidual, FitError>| w.map_or(f64::INFINITY, |w| w.distance);
        assert!(tried.iter().all(|(_, w)| distance(w) > KEY_TOLERANCE));
        assert_eq!(worst.key, 3);
        assert_eq!(worst.t, 45.0);
        // The kept fit is the one nearer its worst key.
        let best = tried
            .iter()
            .min_by(|a, b| distance(&a.1).total_cmp(&distance(&b.1)))
            .unwrap();
        assert_eq!(kind, best.0);
        assert_eq!(worst.distance, distance(&best.1));
    }
}
