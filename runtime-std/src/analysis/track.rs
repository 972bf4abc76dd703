//! A vehicle's track: the rational trajectory fitted to its keys, the
//! drawable path it gives, and the crops of its window in every frame of
//! that path (filled by the second pass over the video).

use crate::analysis::crop::Crop;
use crate::analysis::trajectory_fit::{fit_independent, fit_joint, TimedWindow, TrajectoryFit};
use crate::analysis::{AnalyzeError, AnalyzeOptions, FitKind};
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
    /// picture, trimmed where it has shrunk below 2 px.
    pub fn fit(
        v: &VehicleAnnotation,
        origin: &Path,
        opts: &AnalyzeOptions,
        w: usize,
        h: usize,
    ) -> Result<Track, AnalyzeError> {
        let keys: Vec<TimedWindow> = v
            .keys
            .iter()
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
        let fit = match opts.fit {
            FitKind::Joint => fit_joint(&keys, (k0 as f64, k1 as f64), 5),
            FitKind::Independent => fit_independent(&keys, (k0 as f64, k1 as f64)),
        }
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
