//! Scoring proposed keys against hand-made ones.
//!
//! A hand vehicle is **found** when some proposed vehicle's windows, at the
//! hand keys' frames, reach IoU >= [`FOUND_IOU`] with the hand windows at
//! every one of them. The proposed window at a frame is what the analysis
//! would use: the joint rational fit of the proposed keys (METHOD.md
//! "Trajectory"), evaluated there. Its mask there is the analysis' too: the
//! proposed key masks in window coordinates, put in correspondence and
//! interpolated in time, placed in that window. Mask IoU is exact area
//! overlap of the two polygons.

use crate::analysis::mask::rasterize_soft;
use crate::analysis::polygon::{correspond, denormalize, interpolate, normalize};
use crate::analysis::trajectory_fit::{fit_joint, TimedWindow as FitKey, TrajectoryFit};
use crate::annotation::{Annotations, Key, VehicleAnnotation};

/// Least window IoU, at every hand key, for a hand vehicle to be found.
pub const FOUND_IOU: f64 = 0.7;

/// One hand vehicle against the proposals.
#[derive(Clone, Debug, PartialEq)]
pub struct Match {
    /// Hand vehicle.
    pub hand: String,
    /// The best proposed vehicle (highest least window IoU), if any overlaps.
    pub auto: Option<String>,
    /// Per hand key: frame, window IoU, mask IoU (when both have masks).
    pub keys: Vec<(u32, f64, Option<f64>)>,
    /// The proposed vehicle's window and mask at the hand keys' frames.
    pub proposed: Vec<Key>,
}

impl Match {
    /// Least window IoU over the hand keys.
    pub fn min_window_iou(&self) -> f64 {
        self.keys.iter().map(|k| k.1).fold(f64::INFINITY, f64::min)
    }

    /// Whether the hand vehicle counts as found.
    pub fn found(&self) -> bool {
        self.auto.is_some() && self.min_window_iou() >= FOUND_IOU
    }

    /// Mean mask IoU over the hand keys that have one.
    pub fn mean_mask_iou(&self) -> Option<f64> {
        let v: Vec<f64> = self.keys.iter().filter_map(|k| k.2).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// All hand vehicles against the proposals.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// Per hand vehicle.
    pub matches: Vec<Match>,
    /// Proposed vehicles.
    pub proposed: usize,
}

impl Comparison {
    /// Found hand vehicles.
    pub fn found(&self) -> usize {
        self.matches.iter().filter(|m| m.found()).count()
    }

    /// Fraction of the hand vehicles found.
    pub fn recall(&self) -> f64 {
        self.found() as f64 / self.matches.len().max(1) as f64
    }

    /// Mean mask IoU over the keys of the found vehicles.
    pub fn mean_mask_iou(&self) -> Option<f64> {
        let v: Vec<f64> = self
            .matches
            .iter()
            .filter(|m| m.found())
            .flat_map(|m| m.keys.iter().filter_map(|k| k.2))
            .collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    }
}

/// A proposed vehicle as the analysis would see it: trajectory and masks.
struct Model {
    fit: TrajectoryFit,
    masks: Vec<(f64, Vec<[f64; 2]>)>,
}

fn model(v: &VehicleAnnotation) -> Option<Model> {
    let keys: Vec<FitKey> = v
        .keys
        .iter()
        .map(|k| FitKey {
            t: f64::from(k.frame),
            window: k.window,
        })
        .collect();
    let (a, b) = (keys.first()?.t, keys.last()?.t);
    let fit = fit_joint(&keys, (a, b), 5).ok()?;
    let with: Vec<&crate::annotation::Key> = v.keys.iter().filter(|k| k.mask.is_some()).collect();
    let polys: Vec<Vec<[f64; 2]>> = with
        .iter()
        .filter_map(|k| k.mask.as_ref().map(|m| normalize(m, k.window)))
        .collect();
    let masks = with
        .iter()
        .map(|k| f64::from(k.frame))
        .zip(correspond(&polys))
        .collect();
    Some(Model { fit, masks })
}

fn box_iou(a: [f64; 4], b: [f64; 4]) -> f64 {
    let iw = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let ih = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let i = iw * ih;
    let u = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - i;
    if u > 0.0 {
        i / u
    } else {
        0.0
    }
}

/// Exact area IoU of two polygons (pixel coordinates).
pub fn polygon_iou(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in a.iter().chain(b) {
        for c in 0..2 {
            lo[c] = lo[c].min(p[c]);
            hi[c] = hi[c].max(p[c]);
        }
    }
    if !(lo[0].is_finite() && hi[0].is_finite()) {
        return 0.0;
    }
    let (x0, y0) = (lo[0].floor() - 1.0, lo[1].floor() - 1.0);
    let (w, h) = (
        (hi[0].ceil() - x0 + 1.0) as usize,
        (hi[1].ceil() - y0 + 1.0) as usize,
    );
    if w * h > 1 << 24 {
        return 0.0;
    }
    let shift =
        |p: &[[f64; 2]]| -> Vec<[f64; 2]> { p.iter().map(|q| [q[0] - x0, q[1] - y0]).collect() };
    let (ra, rb) = (
        rasterize_soft(&shift(a), w, h),
        rasterize_soft(&shift(b), w, h),
    );
    let (mut i, mut u) = (0f64, 0f64);
    for (x, y) in ra.iter().zip(&rb) {
        i += f64::from(x.min(*y));
        u += f64::from(x.max(*y));
    }
    if u > 0.0 {
        i / u
    } else {
        0.0
    }
}

/// The detector's own body at each hand key (no keys, no interpolation):
/// per hand key, the IoU of the hand mask with the body of the tracked
/// object whose box best overlaps the hand window at that frame (`None`
/// without a hand mask or an overlapping object). A diagnosis of the pixel
/// rule apart from key placement.
pub fn direct_mask_iou(
    tracks: &[super::tracker::Track],
    bin: usize,
    hand: &Annotations,
) -> Vec<Vec<Option<f64>>> {
    let s = bin as f64;
    hand.vehicles
        .iter()
        .map(|v| {
            v.keys
                .iter()
                .map(|k| {
                    let hm = k.mask.as_ref()?;
                    let det = tracks
                        .iter()
                        .filter_map(|t| t.dets.iter().find(|d| d.frame == k.frame))
                        .filter(|d| d.object.body.len() >= 3)
                        .map(|d| {
                            let b = d.object.bbox.map(|c| f64::from(c) * s);
                            (box_iou(b, k.window), d)
                        })
                        .filter(|(i, _)| *i > 0.3)
                        .max_by(|a, b| a.0.total_cmp(&b.0))?;
                    let body: Vec<[f64; 2]> = det
                        .1
                        .object
                        .body
                        .iter()
                        .map(|p| [f64::from(p[0]) * s, f64::from(p[1]) * s])
                        .collect();
                    Some(polygon_iou(&body, hm))
                })
                .collect()
        })
        .collect()
}

/// Compare proposals with hand annotations.
pub fn compare(auto: &Annotations, hand: &Annotations) -> Comparison {
    let models: Vec<(String, Option<Model>)> = auto
        .vehicles
        .iter()
        .map(|v| (v.name.clone(), model(v)))
        .collect();
    let mut matches = Vec::new();
    for hv in &hand.vehicles {
        type Best<'a> = (f64, &'a str, Vec<(u32, f64, Option<f64>)>, Vec<Key>);
        let mut best: Option<Best<'_>> = None;
        for (name, m) in &models {
            let Some(m) = m else { continue };
            let mut keys = Vec::new();
            let mut proposed = Vec::new();
            for k in &hv.keys {
                let t = f64::from(k.frame);
                let Some(win) = m.fit.window(t) else {
                    keys.push((k.frame, 0.0, None));
                    continue;
                };
                let wi = box_iou(win, k.window);
                let am = (!m.masks.is_empty()).then(|| denormalize(&interpolate(&m.masks, t), win));
                let mi = match (&k.mask, &am) {
                    (Some(hm), Some(am)) => Some(polygon_iou(am, hm)),
                    _ => None,
                };
                keys.push((k.frame, wi, mi));
                proposed.push(Key {
                    frame: k.frame,
                    window: win,
                    mask: am,
                });
            }
            let least = keys.iter().map(|k| k.1).fold(f64::INFINITY, f64::min);
            if least > 0.0 && best.as_ref().is_none_or(|b| least > b.0) {
                best = Some((least, name, keys, proposed));
            }
        }
        matches.push(match best {
            Some((_, name, keys, proposed)) => Match {
                hand: hv.name.clone(),
                auto: Some(name.to_string()),
                keys,
                proposed,
            },
            None => Match {
                hand: hv.name.clone(),
                auto: None,
                keys: hv.keys.iter().map(|k| (k.frame, 0.0, None)).collect(),
                proposed: Vec::new(),
            },
        });
    }
    Comparison {
        matches,
        proposed: auto.vehicles.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn veh(name: &str, dx: f64) -> VehicleAnnotation {
        VehicleAnnotation {
            name: name.into(),
            keys: (0..3)
                .map(|i| {
                    let x = 10.0 + 20.0 * i as f64 + dx;
                    Key {
                        frame: 10 * i,
                        window: [x, 10.0, x + 20.0, 30.0],
                        mask: Some(vec![
                            [x + 2.0, 12.0],
                            [x + 18.0, 12.0],
                            [x + 18.0, 26.0],
                            [x + 2.0, 26.0],
                        ]),
                    }
                })
                .collect(),
        }
    }

    #[test]
    fn found_needs_every_key_window() {
        let hand = Annotations {
            vehicles: vec![veh("h", 0.0)],
            road: Default::default(),
        };
        let same = compare(
            &Annotations {
                vehicles: vec![veh("a", 0.0), veh("b", 15.0)],
                road: Default::default(),
            },
            &hand,
        );
        assert_eq!(same.found(), 1);
        assert_eq!(same.matches[0].auto.as_deref(), Some("a"));
        assert!((same.mean_mask_iou().unwrap() - 1.0).abs() < 1e-6);
        // Shifted by 4 px of 20: IoU 16/24 = 0.667 < 0.7: not found.
        let off = compare(
            &Annotations {
                vehicles: vec![veh("a", 4.0)],
                road: Default::default(),
            },
            &hand,
        );
        assert_eq!(off.found(), 0);
        assert!((off.matches[0].min_window_iou() - 16.0 / 24.0).abs() < 1e-6);
    }

    #[test]
    fn polygon_iou_is_exact() {
        let a = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]];
        let b = [[5.0, 0.0], [15.0, 0.0], [15.0, 10.0], [5.0, 10.0]];
        assert!((polygon_iou(&a, &b) - 1.0 / 3.0).abs() < 1e-6);
    }
}
