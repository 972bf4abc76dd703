//! Tracking objects from frame to frame, with merges and splits.
//!
//! Each live track predicts its box in the new frame (a straight-line fit
//! of each box edge over its last few observed frames). A track and an
//! object are linked when the prediction and the object's box overlap
//! (IoU at least [`TrackRule::link_iou`], or either box lies mostly inside
//! the other). The links fall into groups:
//!
//! - one track, one object: the track continues;
//! - several tracks, one object: a **merge** — each track continues on its
//!   prediction, and the frame is marked [`MERGED`] for all of them (its
//!   pixels belong to more than one vehicle); but when only one of them is
//!   [established](ESTABLISHED), it keeps the object and the young ones
//!   (flicker of leaves, noise) miss the frame;
//! - one track, several objects: the vehicle fell apart (a silver roof the
//!   colour of the road) when the objects together fit the prediction
//!   better than any one does, lie close together (gaps at most
//!   [`TrackRule::fragment_gap`] of the predicted box's smaller side) and
//!   together are not much larger than the prediction —
//!   they are joined ([`FRAGMENTS`]); otherwise
//!   a **split**: the best-fitting object continues the track, the others
//!   start new tracks, and when a split-off part is large, the track was
//!   two vehicles until then (they entered together), so its earlier frames
//!   are marked [`MERGED`];
//! - anything else is resolved greedily by IoU, tracks left without an
//!   object of their own marked merged with the one they overlap.
//!
//! A track not seen for more than [`TrackRule::max_lost`] frames ends.

use super::body::{convex_hull, Object};

/// The window (box plus margin) leaves the frame.
pub const EDGE: u8 = 1;
/// The frame's pixels belong to more than one vehicle.
pub const MERGED: u8 = 2;
/// The object was joined from several parts.
pub const FRAGMENTS: u8 = 4;
/// The body lies over static (occluder) pixels (set after tracking).
pub const OCCLUDED: u8 = 8;

/// Least IoU of the predicted and the found box for joining two tracks.
pub const STITCH_IOU: f32 = 0.3;
/// Clear frames at the start of the later track compared with the prediction.
const STITCH_LOOK: usize = 8;

/// Frames a track must have been seen to be [`Track::established`].
pub const ESTABLISHED: usize = 3;

/// Tracking parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackRule {
    /// Least IoU of prediction and object for a link.
    pub link_iou: f32,
    /// Least fraction of one box inside the other for a link.
    pub link_inside: f32,
    /// Frames a track may go unseen before it ends.
    pub max_lost: u32,
    /// Observed frames the prediction is fitted to.
    pub history: usize,
    /// A split-off part at least this fraction of the track's pixels means
    /// the track held two vehicles.
    pub split_fraction: f32,
    /// Window margin around an object's box, working pixels (for the edge
    /// test): the key windows' margin ([`super::select::SelectRule::margin`]),
    /// so that a frame whose window would leave the picture is [`EDGE`].
    pub margin: f32,
    /// Largest gap between parts of one vehicle, as a fraction of the
    /// predicted box's smaller side.
    pub fragment_gap: f32,
    /// Most frames between two pieces of one vehicle's track.
    pub stitch_gap: u32,
}

impl Default for TrackRule {
    fn default() -> Self {
        TrackRule {
            link_iou: 0.1,
            link_inside: 0.5,
            max_lost: 3,
            history: 6,
            split_fraction: 0.3,
            margin: 1.0,
            fragment_gap: 0.25,
            stitch_gap: 30,
        }
    }
}

/// One frame of a track.
#[derive(Clone, Debug, PartialEq)]
pub struct Det {
    /// Frame number.
    pub frame: u32,
    /// The object (for a merged frame: the prediction, no body).
    pub object: Object,
    /// [`EDGE`], [`MERGED`], [`FRAGMENTS`], [`OCCLUDED`].
    pub flags: u8,
}

/// A tracked object over its frames.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Track {
    /// Number, in order of appearance.
    pub id: u32,
    /// Frames where it was seen (or carried through a merge), in order.
    pub dets: Vec<Det>,
    /// Frames since it was last seen (while tracking).
    pub lost: u32,
    /// Started as the split-off part of another track.
    pub split_from: Option<u32>,
}

/// The tracker's state.
#[derive(Debug, Default)]
pub struct Tracker {
    rule: TrackRule,
    tracks: Vec<Track>,
    live: Vec<usize>,
    size: (f32, f32),
}

/// The gap between two boxes (0 when they touch or overlap).
fn gap(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let dx = a[0].max(b[0]) - a[2].min(b[2]);
    let dy = a[1].max(b[1]) - a[3].min(b[3]);
    dx.max(dy).max(0.0)
}

fn area(b: &[f32; 4]) -> f32 {
    (b[2] - b[0]).max(0.0) * (b[3] - b[1]).max(0.0)
}

fn inter(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let w = a[2].min(b[2]) - a[0].max(b[0]);
    let h = a[3].min(b[3]) - a[1].max(b[1]);
    w.max(0.0) * h.max(0.0)
}

/// IoU of two boxes.
pub fn iou(a: &[f32; 4], b: &[f32; 4]) -> f32 {
    let i = inter(a, b);
    let u = area(a) + area(b) - i;
    if u > 0.0 {
        i / u
    } else {
        0.0
    }
}

impl Track {
    /// The box predicted at `frame` from the last observed frames.
    fn predict(&self, frame: u32, history: usize) -> [f32; 4] {
        let obs: Vec<&Det> = self
            .dets
            .iter()
            .rev()
            .filter(|d| d.flags & MERGED == 0)
            .take(history)
            .collect();
        let last = self.dets.last().map(|d| d.object.bbox).unwrap_or_default();
        if obs.len() < 2 {
            return obs.first().map(|d| d.object.bbox).unwrap_or(last);
        }
        let n = obs.len() as f32;
        let mt = obs.iter().map(|d| d.frame as f32).sum::<f32>() / n;
        let stt: f32 = obs.iter().map(|d| (d.frame as f32 - mt).powi(2)).sum();
        std::array::from_fn(|c| {
            let mc = obs.iter().map(|d| d.object.bbox[c]).sum::<f32>() / n;
            let stc: f32 = obs
                .iter()
                .map(|d| (d.frame as f32 - mt) * (d.object.bbox[c] - mc))
                .sum();
            let slope = if stt > 0.0 { stc / stt } else { 0.0 };
            mc + slope * (frame as f32 - mt)
        })
    }

    /// Its box at a later `frame`, from the trajectory model (METHOD.md's
    /// rational fit) of its last observed frames: a vehicle coming nearer
    /// speeds up and grows on screen, which a straight line misses over a
    /// gap of many frames.
    fn extrapolate(&self, frame: u32) -> Option<[f32; 4]> {
        use crate::analysis::trajectory_fit::{fit_joint, TimedWindow};
        let keys: Vec<TimedWindow> = self
            .dets
            .iter()
            .rev()
            .filter(|d| d.flags & (MERGED | EDGE | OCCLUDED) == 0)
            .take(30)
            .map(|d| TimedWindow {
                t: f64::from(d.frame),
                window: d.object.bbox.map(f64::from),
            })
            .collect();
        if keys.len() < ESTABLISHED {
            return None;
        }
        let (a, b) = (keys[keys.len() - 1].t, f64::from(frame));
        let fit = fit_joint(&keys, (a, b), 3).ok()?;
        let w = fit.window(f64::from(frame))?;
        Some(w.map(|v| v as f32))
    }

    /// Seen in at least [`ESTABLISHED`] frames: a track that can claim a
    /// merged object over younger ones (which are mostly noise).
    fn established(&self) -> bool {
        self.dets.len() >= ESTABLISHED
    }

    /// Median foreground pixels of its last observed frames.
    fn typical_pixels(&self) -> f32 {
        let mut p: Vec<u32> = self
            .dets
            .iter()
            .rev()
            .filter(|d| d.flags & MERGED == 0)
            .take(9)
            .map(|d| d.object.pixels)
            .collect();
        if p.is_empty() {
            return 0.0;
        }
        let mid = p.len() / 2;
        *p.select_nth_unstable(mid).1 as f32
    }
}

/// Several objects joined into one (box union, body = hull of the bodies).
fn join(objs: &[&Object]) -> Object {
    let mut bbox = [f32::MAX, f32::MAX, f32::MIN, f32::MIN];
    let mut pts = Vec::new();
    let (mut pixels, mut body_pixels, mut shadow) = (0, 0, 0);
    for o in objs {
        bbox[0] = bbox[0].min(o.bbox[0]);
        bbox[1] = bbox[1].min(o.bbox[1]);
        bbox[2] = bbox[2].max(o.bbox[2]);
        bbox[3] = bbox[3].max(o.bbox[3]);
        pixels += o.pixels;
        body_pixels += o.body_pixels;
        shadow += o.shadow_pixels;
        // Body vertices lie on the integer pixel grid (hull of pixel corners).
        pts.extend(
            o.body
                .iter()
                .map(|p| [p[0].round() as i32, p[1].round() as i32]),
        );
    }
    let body = convex_hull(&mut pts)
        .into_iter()
        .map(|[x, y]| [x as f32, y as f32])
        .collect();
    Object {
        bbox,
        pixels,
        body,
        body_pixels,
        shadow_pixels: shadow,
    }
}

impl Tracker {
    /// A tracker for frames of `w x h` working pixels.
    pub fn new(rule: TrackRule, w: usize, h: usize) -> Tracker {
        Tracker {
            rule,
            tracks: Vec::new(),
            live: Vec::new(),
            size: (w as f32, h as f32),
        }
    }

    fn edge(&self, b: &[f32; 4]) -> bool {
        let m = self.rule.margin;
        b[0] - m < 0.0 || b[1] - m < 0.0 || b[2] + m > self.size.0 || b[3] + m > self.size.1
    }

    fn push_det(&mut self, t: usize, frame: u32, object: Object, mut flags: u8) {
        if self.edge(&object.bbox) {
            flags |= EDGE;
        }
        let tr = &mut self.tracks[t];
        tr.dets.push(Det {
            frame,
            object,
            flags,
        });
        tr.lost = 0;
    }

    fn start(&mut self, frame: u32, object: Object, split_from: Option<u32>) -> usize {
        let id = self.tracks.len() as u32;
        self.tracks.push(Track {
            id,
            dets: Vec::new(),
            lost: 0,
            split_from,
        });
        let t = self.tracks.len() - 1;
        self.push_det(t, frame, object, 0);
        t
    }

    /// Carry a merged track through this frame on its prediction.
    fn carry(&mut self, t: usize, frame: u32, pred: [f32; 4]) {
        let object = Object {
            bbox: pred,
            pixels: 0,
            body: Vec::new(),
            body_pixels: 0,
            shadow_pixels: 0,
        };
        self.push_det(t, frame, object, MERGED);
    }

    /// The objects of one frame.
    pub fn push(&mut self, frame: u32, objects: Vec<Object>) {
        let r = self.rule;
        let preds: Vec<[f32; 4]> = self
            .live
            .iter()
            .map(|&t| self.tracks[t].predict(frame, r.history))
            .collect();
        let nt = self.live.len();
        let no = objects.len();
        // Links.
        let mut links: Vec<(usize, usize, f32)> = Vec::new();
        for (ti, p) in preds.iter().enumerate() {
            for (oi, o) in objects.iter().enumerate() {
                let i = inter(p, &o.bbox);
                if i <= 0.0 {
                    continue;
                }
                let u = iou(p, &o.bbox);
                let inside = (i / area(p).max(1e-6)).max(i / area(&o.bbox).max(1e-6));
                if u >= r.link_iou || inside >= r.link_inside {
                    links.push((ti, oi, u));
                }
            }
        }
        // Groups: union-find over tracks (0..nt) and objects (nt..nt+no).
        let mut parent: Vec<usize> = (0..nt + no).collect();
        fn find(p: &mut [usize], mut i: usize) -> usize {
            while p[i] != i {
                p[i] = p[p[i]];
                i = p[i];
            }
            i
        }
        for &(t, o, _) in &links {
            let (a, b) = (find(&mut parent, t), find(&mut parent, nt + o));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
        let mut groups: std::collections::BTreeMap<usize, (Vec<usize>, Vec<usize>)> =
            Default::default();
        for i in 0..nt + no {
            let g = find(&mut parent, i);
            let e = groups.entry(g).or_default();
            if i < nt {
                e.0.push(i);
            } else {
                e.1.push(i - nt);
            }
        }
        let mut objects: Vec<Option<Object>> = objects.into_iter().map(Some).collect();
        let mut seen = vec![false; nt];
        for (_, (ts, os)) in groups {
            match (ts.len(), os.len()) {
                (0, _) => {
                    for o in os {
                        if let Some(obj) = objects[o].take() {
                            let t = self.start(frame, obj, None);
                            self.live.push(t);
                        }
                    }
                }
                (_, 0) => {}
                (1, 1) => {
                    let t = self.live[ts[0]];
                    if let Some(obj) = objects[os[0]].take() {
                        self.push_det(t, frame, obj, 0);
                        seen[ts[0]] = true;
                    }
                }
                (1, _) => {
                    let ti = ts[0];
                    let t = self.live[ti];
                    let p = preds[ti];
                    let parts: Vec<&Object> =
                        os.iter().filter_map(|&o| objects[o].as_ref()).collect();
                    let joined = join(&parts);
                    let (best, best_iou) = os
                        .iter()
                        .map(|&o| (o, objects[o].as_ref().map_or(0.0, |ob| iou(&p, &ob.bbox))))
                        .fold((os[0], -1.0f32), |a, b| if b.1 > a.1 { b } else { a });
                    let side = (p[2] - p[0]).min(p[3] - p[1]).max(1.0);
                    let close = parts.iter().all(|a| {
                        parts.iter().any(|b| {
                            !std::ptr::eq(*a, *b) && gap(&a.bbox, &b.bbox) <= r.fragment_gap * side
                        })
                    });
                    let grows = area(&joined.bbox) > 1.6 * area(&p);
                    if close && !grows && iou(&p, &joined.bbox) >= best_iou {
                        for &o in &os {
                            objects[o] = None;
                        }
                        self.push_det(t, frame, joined, FRAGMENTS);
                        seen[ti] = true;
                    } else {
                        let typical = self.tracks[t].typical_pixels();
                        let id = self.tracks[t].id;
                        if let Some(obj) = objects[best].take() {
                            self.push_det(t, frame, obj, 0);
                            seen[ti] = true;
                        }
                        let mut two = false;
                        for &o in &os {
                            if let Some(obj) = objects[o].take() {
                                two |= obj.pixels as f32 >= r.split_fraction * typical;
                                let nt = self.start(frame, obj, Some(id));
                                self.live.push(nt);
                            }
                        }
                        if two {
                            let n = self.tracks[t].dets.len();
                            for d in &mut self.tracks[t].dets[..n - 1] {
                                d.flags |= MERGED;
                            }
                        }
                    }
                }
                (_, 1) => {
                    let old: Vec<usize> = ts
                        .iter()
                        .copied()
                        .filter(|&ti| self.tracks[self.live[ti]].established())
                        .collect();
                    if old.len() == 1 {
                        // One vehicle and young tracks (noise) over it: the
                        // vehicle keeps the object, the young ones miss a frame.
                        if let Some(obj) = objects[os[0]].take() {
                            self.push_det(self.live[old[0]], frame, obj, 0);
                            seen[old[0]] = true;
                        }
                    } else {
                        for &ti in &ts {
                            self.carry(self.live[ti], frame, preds[ti]);
                            seen[ti] = true;
                        }
                        objects[os[0]] = None;
                    }
                }
                _ => {
                    // Greedy one-to-one by IoU; the rest are merged.
                    let mut pairs: Vec<(usize, usize, f32)> = links
                        .iter()
                        .filter(|l| ts.contains(&l.0))
                        .copied()
                        .collect();
                    pairs.sort_by(|a, b| b.2.total_cmp(&a.2));
                    let mut got: Vec<Option<usize>> = vec![None; ts.len()];
                    let mut taken: Vec<bool> = vec![false; no];
                    for &(ti, o, _) in &pairs {
                        let k = ts.iter().position(|&x| x == ti).unwrap_or(0);
                        if got[k].is_none() && !taken[o] {
                            got[k] = Some(o);
                            taken[o] = true;
                        }
                    }
                    let mut shared = vec![false; no];
                    for (k, &ti) in ts.iter().enumerate() {
                        if got[k].is_none() {
                            if let Some(&(_, o, _)) = pairs.iter().find(|l| l.0 == ti) {
                                shared[o] = true;
                            }
                        }
                    }
                    for (k, &ti) in ts.iter().enumerate() {
                        let t = self.live[ti];
                        match got[k] {
                            Some(o) if !shared[o] => {
                                if let Some(obj) = objects[o].take() {
                                    self.push_det(t, frame, obj, 0);
                                }
                            }
                            _ => self.carry(t, frame, preds[ti]),
                        }
                        seen[ti] = true;
                    }
                    for &o in &os {
                        if shared[o] || taken[o] {
                            objects[o] = None;
                        } else if let Some(obj) = objects[o].take() {
                            let t = self.start(frame, obj, None);
                            self.live.push(t);
                        }
                    }
                }
            }
        }
        // Tracks not seen: lost; end those lost too long.
        let max_lost = r.max_lost;
        let mut keep = Vec::with_capacity(self.live.len());
        for (i, &t) in self.live.iter().enumerate() {
            if i < nt && !seen[i] {
                self.tracks[t].lost += 1;
            }
            if self.tracks[t].lost <= max_lost {
                keep.push(t);
            }
        }
        self.live = keep;
    }

    /// The live tracks' latest frames (for pictures of the tracking).
    pub fn latest(&self) -> impl Iterator<Item = (u32, &Det)> + '_ {
        self.live
            .iter()
            .filter_map(|&t| self.tracks[t].dets.last().map(|d| (self.tracks[t].id, d)))
    }

    /// All tracks, in order of appearance (join the pieces of one vehicle
    /// with [`stitch`] once occluded frames are marked).
    pub fn finish(self) -> Vec<Track> {
        self.tracks
    }
}

/// Joins tracks that are one vehicle seen again after a gap (see the
/// module docs); the result is in order of first frame, numbered afresh.
pub fn stitch(mut tracks: Vec<Track>, max_gap: u32) -> Vec<Track> {
    let n = tracks.len();
    // Candidate links (earlier, later, IoU), best first.
    let mut links: Vec<(usize, usize, f32)> = Vec::new();
    for a in 0..n {
        let Some(end) = tracks[a].dets.last().map(|d| d.frame) else {
            continue;
        };
        if tracks[a].dets.len() < ESTABLISHED {
            continue;
        }
        for b in 0..n {
            let Some(first) = tracks[b].dets.first() else {
                continue;
            };
            if b == a || first.frame <= end || first.frame > end + max_gap {
                continue;
            }
            // A vehicle coming out from behind an occluder shows a sliver
            // first: the best of its first frames decides.
            let u = tracks[b]
                .dets
                .iter()
                .filter(|d| d.flags & (MERGED | EDGE | OCCLUDED) == 0)
                .take(STITCH_LOOK)
                .filter_map(|d| {
                    tracks[a]
                        .extrapolate(d.frame)
                        .map(|p| iou(&p, &d.object.bbox))
                })
                .fold(0.0f32, f32::max);
            if u >= STITCH_IOU {
                links.push((a, b, u));
            }
        }
    }
    links.sort_by(|x, y| y.2.total_cmp(&x.2));
    let mut next: Vec<Option<usize>> = vec![None; n];
    let mut has_prev = vec![false; n];
    for (a, b, _) in links {
        if next[a].is_none() && !has_prev[b] {
            next[a] = Some(b);
            has_prev[b] = true;
        }
    }
    let mut out = Vec::new();
    for start in 0..n {
        if has_prev[start] || tracks[start].dets.is_empty() {
            continue;
        }
        let mut t = std::mem::take(&mut tracks[start]);
        let mut cur = start;
        while let Some(b) = next[cur] {
            let more = std::mem::take(&mut tracks[b].dets);
            t.dets.extend(more);
            cur = b;
        }
        out.push(t);
    }
    out.sort_by_key(|t| t.dets.first().map_or(0, |d| d.frame));
    for (i, t) in out.iter_mut().enumerate() {
        t.id = i as u32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn obj(x: f32, y: f32, w: f32, h: f32) -> Object {
        Object {
            bbox: [x, y, x + w, y + h],
            pixels: (w * h) as u32,
            body: vec![[x, y], [x + w, y], [x + w, y + h], [x, y + h]],
            body_pixels: (w * h) as u32,
            shadow_pixels: 0,
        }
    }

    fn tracker() -> Tracker {
        Tracker::new(TrackRule::default(), 200, 100)
    }

    #[test]
    fn follows_a_moving_box() {
        let mut t = tracker();
        for f in 0..20 {
            t.push(f, vec![obj(10.0 + 3.0 * f as f32, 40.0, 12.0, 10.0)]);
        }
        let tr = t.finish();
        assert_eq!(tr.len(), 1);
        assert_eq!(tr[0].dets.len(), 20);
        assert!(tr[0].dets.iter().all(|d| d.flags == 0));
    }

    #[test]
    fn merge_then_split_keeps_both_tracks() {
        let mut t = tracker();
        // Two boxes approach each other, overlap for frames 10..14, part.
        for f in 0..25u32 {
            let a = obj(20.0 + 4.0 * f as f32, 40.0, 12.0, 10.0);
            let b = obj(150.0 - 4.0 * f as f32, 42.0, 12.0, 10.0);
            if iou(&a.bbox, &b.bbox) > 0.0 || (a.bbox[2] - b.bbox[0]).abs() < 3.0 {
                t.push(f, vec![join(&[&a, &b])]);
            } else {
                t.push(f, vec![a, b]);
            }
        }
        let tr = t.finish();
        let long: Vec<&Track> = tr.iter().filter(|t| t.dets.len() >= 20).collect();
        assert_eq!(
            long.len(),
            2,
            "{:?}",
            tr.iter().map(|t| t.dets.len()).collect::<Vec<_>>()
        );
        for t in long {
            let merged = t.dets.iter().filter(|d| d.flags & MERGED != 0).count();
            assert!(merged >= 2, "merged frames {merged}");
            // Clean before and after the merge.
            assert_eq!(t.dets[0].flags & MERGED, 0);
            assert_eq!(t.dets.last().unwrap().flags & MERGED, 0);
        }
    }

    #[test]
    fn pair_entering_together_is_marked_merged_when_it_splits() {
        let mut t = tracker();
        for f in 0..20u32 {
            let a = obj(20.0 + 3.0 * f as f32, 20.0, 12.0, 10.0);
            let b = obj(20.0 + 3.0 * f as f32, 31.0 + f as f32 * 2.0, 12.0, 10.0);
            if f < 8 {
                t.push(f, vec![join(&[&a, &b])]);
            } else {
                t.push(f, vec![a, b]);
            }
        }
        let tr = t.finish();
        assert!(tr.len() >= 2);
        let first = &tr[0];
        assert!(first.dets[..7].iter().all(|d| d.flags & MERGED != 0));
        assert!(tr[1..].iter().any(|t| t.split_from == Some(first.id)));
    }

    #[test]
    fn fragments_are_joined() {
        let mut t = tracker();
        for f in 0..12u32 {
            let x = 10.0 + 3.0 * f as f32;
            if f % 3 == 2 {
                t.push(f, vec![obj(x, 40.0, 12.0, 4.0), obj(x, 46.0, 12.0, 4.0)]);
            } else {
                t.push(f, vec![obj(x, 40.0, 12.0, 10.0)]);
            }
        }
        let tr = t.finish();
        assert_eq!(tr.len(), 1, "{tr:?}");
        assert_eq!(tr[0].dets.len(), 12);
        assert!(tr[0].dets[2].flags & FRAGMENTS != 0);
    }

    #[test]
    fn a_vehicle_lost_behind_an_occluder_is_one_track() {
        let mut t = tracker();
        for f in 0..40u32 {
            let o = obj(10.0 + 3.0 * f as f32, 40.0, 12.0, 10.0);
            // Hidden for frames 15..25.
            t.push(
                f,
                if (15..25).contains(&f) {
                    vec![]
                } else {
                    vec![o]
                },
            );
        }
        let tr = stitch(t.finish(), 30);
        assert_eq!(
            tr.len(),
            1,
            "{:?}",
            tr.iter().map(|t| t.dets.len()).collect::<Vec<_>>()
        );
        assert_eq!(tr[0].dets.len(), 30);
        // A different vehicle appearing elsewhere is not joined.
        let mut t = tracker();
        for f in 0..10u32 {
            t.push(f, vec![obj(10.0 + 3.0 * f as f32, 40.0, 12.0, 10.0)]);
        }
        for f in 20..30u32 {
            t.push(f, vec![obj(150.0, 10.0 + 2.0 * f as f32, 12.0, 10.0)]);
        }
        assert_eq!(stitch(t.finish(), 30).len(), 2);
    }

    #[test]
    fn edge_frames_are_flagged() {
        let mut t = tracker();
        for f in 0..10u32 {
            t.push(f, vec![obj(-6.0 + 4.0 * f as f32, 40.0, 12.0, 10.0)]);
        }
        let tr = t.finish();
        assert!(tr[0].dets[0].flags & EDGE != 0);
        assert!(tr[0].dets[9].flags & EDGE == 0);
    }
}
