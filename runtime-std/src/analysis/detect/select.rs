//! Which tracks are worth modelling, and why the others are not.
//!
//! A track is kept for its longest **clean stretch**: consecutive frames
//! where it was seen on its own (not [`MERGED`]), its window inside the
//! picture (not [`EDGE`]) and its body clear of static occluder pixels (not
//! [`OCCLUDED`]), and [`OCCLUDER_MARGIN`] frames away from frames behind an
//! occluder. The stretch must be at least [`SelectRule::min_frames`]
//! long, the body big enough to model, the vehicle moving, and its windows
//! must follow the method's trajectory model (the rational fit of
//! METHOD.md "Trajectory"): a vehicle that turns or changes lane does not,
//! and is cut to the longest part that does, or rejected.

use super::tracker::{Det, Track, EDGE, FRAGMENTS, MERGED, OCCLUDED};
use crate::analysis::mask::rasterize_soft;
use crate::analysis::trajectory_fit::{fit_joint, TimedWindow as Key, TrajectoryFit};
use std::fmt;

/// Frames a clean stretch keeps away from frames behind an occluder.
pub const OCCLUDER_MARGIN: usize = 3;

/// Frames a clean stretch keeps away from frames cut by the picture's edge.
pub const EDGE_MARGIN: usize = 1;

/// Selection thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelectRule {
    /// Least clean frames in a row.
    pub min_frames: usize,
    /// Least body side (working pixels) at the stretch's largest frame.
    pub min_size: f32,
    /// Largest RMS residual of the trajectory fit, as a fraction of the
    /// mean window side.
    pub max_fit_error: f64,
    /// Least travel of the window centre over the stretch, in mean window
    /// heights.
    pub min_travel: f32,
    /// Window margin around the object's box, working pixels: the blur of
    /// the vehicle's edge and a soft shadow's penumbra fall below the
    /// foreground threshold a pixel or two beyond the box, and a key
    /// window must hold them. The analysis grows every key window by its
    /// own drawn margin (`AnalyzeOptions::window_margin`, 2 px) over which
    /// the shadow map fades to 1, so 1 px here makes the window the hand
    /// keys' convention (box plus 1-2 px) and the drawn window theirs too.
    /// Measured (automatic pack, `analyze` without `-a`, scored by
    /// replay_psnr.py on the hand keys): uk-motorway-cctv 0 / 1 / 2 / 3 px
    /// 34.68 / 38.12 / 37.86 / 37.75 dB (hand pack 38.88; at 3 px car-1's
    /// windows fall under IoU 0.7 with the hand ones), cdnet-highway 1 / 2 px 34.32 / 34.35
    /// (hand 34.38). Before the drawn margin, 2 px had beaten 1 (uk 37.06
    /// -> 37.46 dB).
    pub margin: f32,
}

impl Default for SelectRule {
    fn default() -> Self {
        SelectRule {
            min_frames: 15,
            min_size: 8.0,
            max_fit_error: 0.05,
            min_travel: 0.5,
            margin: 1.0,
        }
    }
}

/// Why a track was not kept.
#[derive(Clone, Debug, PartialEq)]
pub enum Reason {
    /// Seen in fewer frames than a stretch needs.
    TooShort {
        /// Frames seen.
        frames: usize,
    },
    /// Seen long enough, but never cleanly for long enough.
    NoCleanStretch {
        /// Longest clean stretch, frames.
        longest: usize,
        /// Frames seen.
        seen: usize,
        /// Of those, frames merged with another vehicle.
        merged: usize,
        /// Frames whose window left the picture.
        edge: usize,
        /// Frames behind an occluder.
        occluded: usize,
        /// Frames between its first and last in which it was not found
        /// (lost in the background or split into parts too small to keep).
        missed: usize,
    },
    /// Too small to model.
    TooSmall {
        /// Largest body side, working pixels.
        side: f32,
    },
    /// Does not move (a parked vehicle, a ghost of one that left).
    NotMoving {
        /// Travel in window heights.
        travel: f32,
    },
    /// Its windows do not follow the trajectory model for long enough.
    Turns {
        /// RMS residual of the fit over the clean stretch, pixels.
        rms: f64,
        /// As a fraction of the window side.
        relative: f64,
        /// Frames of the clean stretch.
        frames: usize,
    },
}

impl fmt::Display for Reason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Reason::TooShort { frames } => write!(f, "seen in only {frames} frames"),
            Reason::NoCleanStretch {
                longest,
                seen,
                merged,
                edge,
                occluded,
                missed,
            } => {
                let mut causes = Vec::new();
                if *merged > 0 {
                    causes.push(format!("merged with another vehicle in {merged}"));
                }
                if *edge > 0 {
                    causes.push(format!("cut by the frame edge in {edge}"));
                }
                if *occluded > 0 {
                    causes.push(format!("cut by an occluder in {occluded}"));
                }
                if *missed > 0 {
                    causes.push(format!("not found in {missed} more"));
                }
                write!(
                    f,
                    "longest clean stretch {longest} frames: of {seen} frames seen, {}",
                    causes.join(", ")
                )
            }
            Reason::TooSmall { side } => write!(f, "too small to model ({side:.0} px)"),
            Reason::NotMoving { travel } => {
                write!(f, "not moving (travels {travel:.2} window heights)")
            }
            Reason::Turns {
                rms,
                relative,
                frames,
            } => write!(
                f,
                "does not follow a straight lane (turns or changes lane): trajectory fit rms {rms:.1} px ({:.0} % of its size) over {frames} frames",
                100.0 * relative
            ),
        }
    }
}

/// A kept track: its clean stretch, fit and quality.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// Index into the tracks.
    pub track: usize,
    /// First frame of the stretch.
    pub first: u32,
    /// Last frame of the stretch (inclusive).
    pub last: u32,
    /// Window trajectory over the stretch (working pixels, margin included).
    pub fit: TrajectoryFit,
    /// Fit RMS residual over the mean window side.
    pub fit_error: f64,
    /// Mean IoU of the bodies of consecutive frames, in window coordinates.
    pub stability: f64,
    /// Fraction of the track's frames inside the stretch.
    pub clean: f64,
    /// Overall score in [0, 1] (see [`score`]).
    pub score: f64,
}

/// A rejected track and why.
#[derive(Clone, Debug)]
pub struct Rejected {
    /// Index into the tracks.
    pub track: usize,
    /// First and last frame seen.
    pub frames: (u32, u32),
    /// Why.
    pub reason: Reason,
}

/// The score of a stretch in [0, 1]: `0.35 * stability + 0.25 * length +
/// 0.25 * fit + 0.15 * clean`, where length is `frames / (4 * min_frames)`
/// capped at 1, fit is `exp(-fit_error / 0.02)`, and clean the fraction of
/// the track's frames in the stretch.
pub fn score(stability: f64, frames: usize, min_frames: usize, fit_error: f64, clean: f64) -> f64 {
    let len = (frames as f64 / (4 * min_frames.max(1)) as f64).min(1.0);
    0.35 * stability + 0.25 * len + 0.25 * (-fit_error / 0.02).exp() + 0.15 * clean
}

/// The window of a det (box plus margin).
pub fn window(d: &Det, margin: f32) -> [f64; 4] {
    let b = d.object.bbox;
    [
        f64::from(b[0] - margin),
        f64::from(b[1] - margin),
        f64::from(b[2] + margin),
        f64::from(b[3] + margin),
    ]
}

/// Fit over `dets` (consecutive, clean): the fit and its relative error.
fn fit(dets: &[Det], margin: f32) -> Option<(TrajectoryFit, f64)> {
    let keys: Vec<Key> = dets
        .iter()
        .map(|d| Key {
            t: f64::from(d.frame),
            window: window(d, margin),
        })
        .collect();
    let (a, b) = (keys[0].t, keys[keys.len() - 1].t);
    let fit = fit_joint(&keys, (a, b), 5).ok()?;
    let size = keys
        .iter()
        .map(|k| 0.5 * (k.window[2] - k.window[0] + k.window[3] - k.window[1]))
        .sum::<f64>()
        / keys.len() as f64;
    let rel = fit.rms_residual / size.max(1.0);
    Some((fit, rel))
}

/// Mean squared residual of the fit at the given dets.
fn residual(fit: &TrajectoryFit, dets: &[Det], margin: f32) -> f64 {
    let mut s = 0.0;
    for d in dets {
        let w = window(d, margin);
        if let Some(p) = fit.window(f64::from(d.frame)) {
            s += (0..4).map(|c| (p[c] - w[c]).powi(2)).sum::<f64>();
        } else {
            s += 1e6;
        }
    }
    s / dets.len().max(1) as f64
}

/// Mean soft IoU of consecutive bodies normalised to their boxes, on a
/// 24 x 24 grid.
fn stability(dets: &[Det]) -> f64 {
    const G: usize = 24;
    let grid = |d: &Det| {
        let b = d.object.bbox;
        let (sx, sy) = ((b[2] - b[0]).max(1.0), (b[3] - b[1]).max(1.0));
        let poly: Vec<[f64; 2]> = d
            .object
            .body
            .iter()
            .map(|p| {
                [
                    f64::from((p[0] - b[0]) / sx) * G as f64,
                    f64::from((p[1] - b[1]) / sy) * G as f64,
                ]
            })
            .collect();
        rasterize_soft(&poly, G, G)
    };
    let mut prev: Option<Vec<f32>> = None;
    let (mut sum, mut n) = (0.0, 0usize);
    for d in dets {
        let g = grid(d);
        if let Some(p) = &prev {
            let (mut i, mut u) = (0f64, 0f64);
            for (a, b) in p.iter().zip(&g) {
                i += f64::from(a.min(*b));
                u += f64::from(a.max(*b));
            }
            if u > 0.0 {
                sum += i / u;
                n += 1;
            }
        }
        prev = Some(g);
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// The tracks' clean stretches, or why there is none worth modelling.
/// Tracks seen in fewer than `min_frames / 2` frames are not reported
/// (blobs of noise, pedestrians); their number is returned.
pub fn select(tracks: &[Track], rule: &SelectRule) -> (Vec<Candidate>, Vec<Rejected>, usize) {
    let mut kept = Vec::new();
    let mut rejected = Vec::new();
    let mut short = 0usize;
    for (ti, t) in tracks.iter().enumerate() {
        let n = t.dets.len();
        let (Some(first), Some(last)) = (t.dets.first(), t.dets.last()) else {
            continue;
        };
        let frames = (first.frame, last.frame);
        let reject = |reason| Rejected {
            track: ti,
            frames,
            reason,
        };
        if n < rule.min_frames {
            if n >= rule.min_frames.div_ceil(2) {
                rejected.push(reject(Reason::TooShort { frames: n }));
            } else {
                short += 1;
            }
            continue;
        }
        // Longest clean run of consecutive frames.
        let bad = |d: &Det| d.flags & (EDGE | MERGED | OCCLUDED) != 0;
        let (mut best, mut start) = ((0usize, 0usize), None::<usize>);
        for i in 0..n {
            if bad(&t.dets[i]) {
                start = None;
                continue;
            }
            let s = match start {
                Some(s) if t.dets[i].frame == t.dets[i - 1].frame + 1 => s,
                _ => i,
            };
            start = Some(s);
            if i + 1 - s > best.1 - best.0 {
                best = (s, i + 1);
            }
        }
        // Next to a cut the first frames of it are missed: an occluder
        // shows only once a tenth of the body is hidden, and the picture's
        // edge only once the box reaches it, when the faint rim of the
        // shadow left it before. Keep away from both.
        let away = |i: usize| {
            t.dets.get(i).map_or(0, |d| {
                if d.flags & OCCLUDED != 0 {
                    OCCLUDER_MARGIN
                } else if d.flags & EDGE != 0 {
                    EDGE_MARGIN
                } else {
                    0
                }
            })
        };
        if best.1 > best.0 {
            best.1 = best.1.saturating_sub(away(best.1)).max(best.0);
        }
        if best.0 > 0 && best.1 > best.0 {
            best.0 = (best.0 + away(best.0 - 1)).min(best.1);
        }
        let count = |flag: u8| t.dets.iter().filter(|d| d.flags & flag != 0).count();
        let longest = best.1 - best.0;
        if longest < rule.min_frames {
            rejected.push(reject(Reason::NoCleanStretch {
                longest,
                seen: n,
                merged: count(MERGED),
                edge: count(EDGE),
                occluded: count(OCCLUDED),
                missed: ((last.frame - first.frame + 1) as usize).saturating_sub(n),
            }));
            continue;
        }
        let mut run = &t.dets[best.0..best.1];
        let side = run
            .iter()
            .map(|d| {
                let (mut lo, mut hi) = ([f32::MAX; 2], [f32::MIN; 2]);
                for p in &d.object.body {
                    for c in 0..2 {
                        lo[c] = lo[c].min(p[c]);
                        hi[c] = hi[c].max(p[c]);
                    }
                }
                (hi[0] - lo[0]).min(hi[1] - lo[1])
            })
            .fold(0.0f32, f32::max);
        if side < rule.min_size {
            rejected.push(reject(Reason::TooSmall { side }));
            continue;
        }
        let centre = |d: &Det| {
            let b = d.object.bbox;
            [0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])]
        };
        let (c0, c1) = (centre(&run[0]), centre(&run[run.len() - 1]));
        let height = run
            .iter()
            .map(|d| d.object.bbox[3] - d.object.bbox[1])
            .sum::<f32>()
            / run.len() as f32;
        let travel = ((c1[0] - c0[0]).powi(2) + (c1[1] - c0[1]).powi(2)).sqrt() / height.max(1.0);
        if travel < rule.min_travel {
            rejected.push(reject(Reason::NotMoving { travel }));
            continue;
        }
        // Fit; trim the worse end while the fit is off.
        let full = run.len();
        let Some((mut f, mut rel)) = fit(run, rule.margin) else {
            rejected.push(reject(Reason::Turns {
                rms: f64::INFINITY,
                relative: f64::INFINITY,
                frames: full,
            }));
            continue;
        };
        let first_rms = (f.rms_residual, rel);
        while rel > rule.max_fit_error && run.len() > rule.min_frames {
            let cut = (run.len() / 10).max(1).min(run.len() - rule.min_frames);
            let head = residual(&f, &run[..cut], rule.margin);
            let tail = residual(&f, &run[run.len() - cut..], rule.margin);
            run = if head > tail {
                &run[cut..]
            } else {
                &run[..run.len() - cut]
            };
            match fit(run, rule.margin) {
                Some((nf, nr)) => {
                    f = nf;
                    rel = nr;
                }
                None => break,
            }
        }
        if rel > rule.max_fit_error {
            rejected.push(reject(Reason::Turns {
                rms: first_rms.0,
                relative: first_rms.1,
                frames: full,
            }));
            continue;
        }
        let stab = stability(run);
        let clean = run.len() as f64 / n as f64;
        let fragments = run.iter().filter(|d| d.flags & FRAGMENTS != 0).count();
        let stab = stab * (1.0 - 0.5 * fragments as f64 / run.len() as f64);
        kept.push(Candidate {
            track: ti,
            first: run[0].frame,
            last: run[run.len() - 1].frame,
            fit: f,
            fit_error: rel,
            stability: stab,
            clean,
            score: score(stab, run.len(), rule.min_frames, rel, clean),
        });
    }
    (kept, rejected, short)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::detect::body::Object;

    fn det(frame: u32, x: f32, y: f32, s: f32, flags: u8) -> Det {
        Det {
            frame,
            object: Object {
                bbox: [x, y, x + s, y + s],
                pixels: (s * s) as u32,
                body: vec![[x, y], [x + s, y], [x + s, y + 0.7 * s], [x, y + 0.7 * s]],
                body_pixels: (s * s * 0.7) as u32,
                shadow_pixels: 0,
            },
            flags,
        }
    }

    fn track(dets: Vec<Det>) -> Track {
        Track {
            dets,
            ..Track::default()
        }
    }

    #[test]
    fn keeps_the_longest_clean_stretch() {
        let dets = (0..60)
            .map(|f| {
                let flags = if (20..25).contains(&f) { MERGED } else { 0 };
                det(f, 10.0 + 2.0 * f as f32, 30.0, 12.0, flags)
            })
            .collect();
        let (k, r, _) = select(&[track(dets)], &SelectRule::default());
        assert!(r.is_empty(), "{r:?}");
        assert_eq!((k[0].first, k[0].last), (25, 59));
        assert!(k[0].fit_error < 0.01);
        assert!(k[0].stability > 0.99);
    }

    #[test]
    fn a_track_with_gaps_says_so() {
        // Seen every other 10 frames (lost in between): 30 frames seen, no
        // 15 of them in a row.
        let dets = (0..60)
            .filter(|f| (f / 10) % 2 == 0)
            .map(|f| det(f, 10.0 + 2.0 * f as f32, 30.0, 12.0, 0))
            .collect();
        let (k, r, _) = select(&[track(dets)], &SelectRule::default());
        assert!(k.is_empty());
        assert!(
            matches!(
                r[0].reason,
                Reason::NoCleanStretch {
                    longest: 10,
                    seen: 30,
                    missed: 20,
                    ..
                }
            ),
            "{r:?}"
        );
        assert!(
            r[0].reason.to_string().ends_with("not found in 20 more"),
            "{}",
            r[0].reason
        );
    }

    #[test]
    fn says_why() {
        let rule = SelectRule::default();
        let edge: Vec<Det> = (0..40)
            .map(|f| det(f, 2.0 * f as f32, 0.0, 12.0, EDGE))
            .collect();
        let still: Vec<Det> = (0..40).map(|f| det(f, 50.0, 50.0, 12.0, 0)).collect();
        let tiny: Vec<Det> = (0..40)
            .map(|f| det(f, 2.0 * f as f32, 50.0, 4.0, 0))
            .collect();
        // A path that bends through a right angle: no rational fit.
        let turn: Vec<Det> = (0..60)
            .map(|f| {
                let (x, y) = if f < 30 {
                    (10.0 + 3.0 * f as f32, 40.0)
                } else {
                    (100.0, 40.0 + 3.0 * (f - 30) as f32)
                };
                det(f, x, y, 12.0, 0)
            })
            .collect();
        let (k, r, _) = select(
            &[track(edge), track(still), track(tiny), track(turn)],
            &rule,
        );
        let reasons: Vec<&Reason> = r.iter().map(|x| &x.reason).collect();
        assert!(
            matches!(reasons[0], Reason::NoCleanStretch { edge: 40, .. }),
            "{reasons:?}"
        );
        assert!(
            matches!(reasons[1], Reason::NotMoving { .. }),
            "{reasons:?}"
        );
        assert!(matches!(reasons[2], Reason::TooSmall { .. }), "{reasons:?}");
        // The turning track is either rejected or cut to one straight leg.
        match reasons.get(3) {
            Some(Reason::Turns { .. }) => assert!(k.is_empty()),
            _ => {
                assert_eq!(k.len(), 1);
                assert!(
                    k[0].last < 32 || k[0].first > 28,
                    "{:?}",
                    (k[0].first, k[0].last)
                );
            }
        }
        assert!(reasons[0].to_string().contains("frame edge"));
    }
}
