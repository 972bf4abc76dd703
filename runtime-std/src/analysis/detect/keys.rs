//! Keys of a kept track: where they go, their windows and masks, and the
//! annotation file they are written to.
//!
//! - **How many**: `3 + frames / frames_per_key`, at most `max_keys`.
//! - **Where**: evenly over the clean stretch, first and last frame
//!   included (the analysis trusts its trajectory only a little beyond the
//!   keys), each moved by at most `search` frames to the frame whose body
//!   fills its window most typically (body / window area nearest the
//!   stretch's median; parts joined from fragments avoided).
//! - **Window**: the stretch's fitted trajectory at that frame (all its
//!   frames' boxes, margin included, by least squares: steadier than one
//!   frame's box), so it holds the vehicle *and its cast shadow*.
//! - **Mask**: the body (no shadow) of the key frame and its neighbours up
//!   to `fuse` frames away, each in its own window's normalised
//!   coordinates, averaged, thresholded at one half, convex hull,
//!   simplified to at most `max_vertices`.

use super::body::{row_hull, shrink_convex, simplify_convex};
use super::select::Candidate;
use super::tracker::{Det, Track, FRAGMENTS};
use crate::analysis::mask::rasterize_soft;
use crate::annotation::{Annotations, Key, VehicleAnnotation, MIN_KEYS};

/// Key placement and shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeyRule {
    /// Most keys per vehicle (at least [`MIN_KEYS`]).
    pub max_keys: usize,
    /// One more key per this many frames of stretch.
    pub frames_per_key: usize,
    /// Frames a key may move to a better one.
    pub search: u32,
    /// Frames each side whose bodies are averaged into a key's mask.
    pub fuse: u32,
    /// Most mask vertices.
    pub max_vertices: usize,
    /// The mask's edges are moved inwards by this many working pixels (the
    /// foreground blob is wider than the body by the blur and ringing of
    /// its edge).
    pub shrink: f32,
}

impl Default for KeyRule {
    fn default() -> Self {
        KeyRule {
            max_keys: 6,
            frames_per_key: 40,
            search: 2,
            fuse: 2,
            max_vertices: 12,
            shrink: 1.0,
        }
    }
}

/// Body area over window area.
fn fill(d: &Det, win: [f64; 4]) -> f64 {
    let a = (win[2] - win[0]) * (win[3] - win[1]);
    f64::from(d.object.body_pixels) / a.max(1.0)
}

/// The key frames of a stretch.
pub fn key_frames(c: &Candidate, t: &Track, rule: &KeyRule) -> Vec<u32> {
    let dets: Vec<&Det> = t
        .dets
        .iter()
        .filter(|d| d.frame >= c.first && d.frame <= c.last)
        .collect();
    let len = (c.last - c.first + 1) as usize;
    let n = (MIN_KEYS + len / rule.frames_per_key.max(1))
        .min(rule.max_keys.max(MIN_KEYS))
        .min(len);
    let win = |d: &Det| {
        c.fit
            .window(f64::from(d.frame))
            .unwrap_or([0.0, 0.0, 1.0, 1.0])
    };
    let mut fills: Vec<f64> = dets.iter().map(|d| fill(d, win(d))).collect();
    fills.sort_by(f64::total_cmp);
    let median = fills.get(fills.len() / 2).copied().unwrap_or(0.0);
    let mut out: Vec<u32> = Vec::with_capacity(n);
    for k in 0..n {
        let target = c.first as f64 + (c.last - c.first) as f64 * k as f64 / (n - 1).max(1) as f64;
        let target = target.round() as u32;
        let lo = target.saturating_sub(rule.search).max(c.first);
        let hi = (target + rule.search).min(c.last);
        let best = dets
            .iter()
            .filter(|d| d.frame >= lo && d.frame <= hi && !out.contains(&d.frame))
            .min_by(|a, b| {
                let cost = |d: &Det| {
                    (fill(d, win(d)) - median).abs()
                        + if d.flags & FRAGMENTS != 0 { 1.0 } else { 0.0 }
                        + 0.002 * (d.frame as f64 - target as f64).abs()
                };
                cost(a).total_cmp(&cost(b))
            });
        if let Some(d) = best {
            out.push(d.frame);
        }
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// The fused body mask at `frame`, normalised to its window (`[0, 1]^2`).
pub fn fused_mask(c: &Candidate, t: &Track, frame: u32, rule: &KeyRule) -> Vec<[f64; 2]> {
    let Some(win) = c.fit.window(f64::from(frame)) else {
        return Vec::new();
    };
    // Grid of about two cells per working pixel, at least 16 a side.
    let gw = ((2.0 * (win[2] - win[0])).round() as usize).clamp(16, 256);
    let gh = ((2.0 * (win[3] - win[1])).round() as usize).clamp(16, 256);
    let mut acc = vec![0f32; gw * gh];
    let mut n = 0usize;
    for d in t.dets.iter().filter(|d| {
        d.frame >= c.first
            && d.frame <= c.last
            && d.frame + rule.fuse >= frame
            && d.frame <= frame + rule.fuse
            && d.object.body.len() >= 3
    }) {
        let Some(w) = c.fit.window(f64::from(d.frame)) else {
            continue;
        };
        let (sx, sy) = ((w[2] - w[0]).max(1e-6), (w[3] - w[1]).max(1e-6));
        let poly: Vec<[f64; 2]> = d
            .object
            .body
            .iter()
            .map(|p| {
                [
                    (f64::from(p[0]) - w[0]) / sx * gw as f64,
                    (f64::from(p[1]) - w[1]) / sy * gh as f64,
                ]
            })
            .collect();
        for (a, v) in acc.iter_mut().zip(rasterize_soft(&poly, gw, gh)) {
            *a += v;
        }
        n += 1;
    }
    if n == 0 {
        return Vec::new();
    }
    let half = 0.5 * n as f32;
    let hull = row_hull(gw, gh, &|x, y| acc[y * gw + x] >= half);
    if hull.len() < 3 {
        return Vec::new();
    }
    hull.iter()
        .map(|p| [f64::from(p[0]) / gw as f64, f64::from(p[1]) / gh as f64])
        .collect()
}

/// The keys of a kept track, in frame pixels (working pixels times `bin`).
pub fn keys(c: &Candidate, t: &Track, bin: usize, rule: &KeyRule) -> Vec<Key> {
    let s = bin as f64;
    let round2 = |v: f64| (v * 100.0).round() / 100.0;
    key_frames(c, t, rule)
        .into_iter()
        .filter_map(|f| {
            let w = c.fit.window(f64::from(f))?;
            let window = w.map(|v| round2(v * s));
            let norm = fused_mask(c, t, f, rule);
            let (sx, sy) = (window[2] - window[0], window[3] - window[1]);
            let px: Vec<[f32; 2]> = norm
                .iter()
                .map(|p| {
                    [
                        (window[0] + p[0] * sx) as f32,
                        (window[1] + p[1] * sy) as f32,
                    ]
                })
                .collect();
            let simple = simplify_convex(&px, rule.max_vertices, 0.5 * s as f32);
            let simple = shrink_convex(&simple, rule.shrink * s as f32);
            let mask = (simple.len() >= 3).then(|| {
                simple
                    .iter()
                    .map(|p| {
                        [
                            round2(f64::from(p[0]).clamp(window[0], window[2])),
                            round2(f64::from(p[1]).clamp(window[1], window[3])),
                        ]
                    })
                    .collect()
            });
            Some(Key {
                frame: f,
                window,
                mask,
            })
        })
        .collect()
}

/// The annotation TOML of `vehicles` with a comment block before each
/// (`comments[i]`, one `# ` line per entry) and a header.
pub fn to_toml_with_comments(
    header: &[String],
    vehicles: &[(VehicleAnnotation, Vec<String>)],
) -> String {
    let mut s = String::new();
    for h in header {
        s.push_str(&format!("# {h}\n"));
    }
    s.push('\n');
    for (v, comments) in vehicles {
        for c in comments {
            s.push_str(&format!("# {c}\n"));
        }
        let one = Annotations {
            vehicles: vec![v.clone()],
            road: Default::default(),
        };
        s.push_str(&one.to_toml_string());
    }
    s
}
