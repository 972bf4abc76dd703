//! Which instances are on their paths at each output frame, so the work of
//! a frame touches only those, however long the scenario.
//!
//! Every instance has a live span: the output frames whose source time lies
//! within its lane's drawable path ([`live_frames`], computed exactly as
//! the core's time map counts; outside it the core never draws the
//! instance). Instances known up front are kept sorted by the start of
//! their span; generated normal traffic is produced lane by lane in start
//! order as the frames reach it ([`super::generate::LaneTraffic`]). A
//! [`Timeline`] walks the frames: each step adds what starts and drops what
//! has ended, so the work per frame is bounded by the instances on their
//! paths at once (at most [`MAX_INSTANCES`] of them may be on screen, which
//! [`Scenario::peak`] checks before the first frame).
//!
//! The traffic engine (issue 12) replaces the generated part with vehicles
//! stepped frame by frame; this module's interface (the instances of one
//! frame, with their label ids) is what it feeds.

use super::generate::{LaneCursor, Produced};
use super::Scenario;
use lanesprite_core::render::MAX_INSTANCES;
use lanesprite_core::scenario::Instance;

/// A live span: first output frame, and last (`None`: for as long as the
/// run goes).
pub type Span = (u64, Option<u64>);

/// The output frames in which a time map that starts at `start` with source
/// time `t0` (Q16 frames) and speed `speed` (Q16), then takes each
/// `(at, speed)` of `events`, lies within `path` (Q16 source times,
/// inclusive) — with the core's arithmetic (saturating, integer). `None`:
/// never.
pub fn live_frames(
    start: u64,
    t0: i64,
    speed: i32,
    events: &[(u64, i32)],
    path: (i64, i64),
) -> Option<Span> {
    let (p0, p1) = (i128::from(path.0), i128::from(path.1));
    let mut first: Option<u64> = None;
    let mut last: Option<Option<u64>> = None;
    let mut add = |lo: u64, hi: Option<u64>| {
        first = Some(first.map_or(lo, |f| f.min(lo)));
        last = Some(match (last, hi) {
            (None, h) => h,
            (Some(None), _) | (_, None) => None,
            (Some(Some(a)), Some(b)) => Some(a.max(b)),
        });
    };
    let (mut a, mut t, mut v) = (start, t0, speed);
    let mut segments = events.iter().map(|&(at, sp)| (at, sp)).peekable();
    loop {
        // This segment runs over [a, b) (b = None: for ever).
        let b = segments.peek().map(|&(at, _)| at);
        if b.is_none_or(|b| b > a) {
            let end = b.map(|b| b - 1);
            let tt = i128::from(t);
            let vv = i128::from(v);
            // Frames k = f - a >= 0 with p0 <= tt + vv * k <= p1.
            let range: Option<(i128, Option<i128>)> = if vv == 0 {
                (p0 <= tt && tt <= p1).then_some((0, None))
            } else if vv > 0 {
                (tt <= p1).then(|| {
                    let lo = if tt >= p0 { 0 } else { div_ceil(p0 - tt, vv) };
                    (lo, Some((p1 - tt).div_euclid(vv)))
                })
            } else {
                let w = -vv;
                (tt >= p0).then(|| {
                    let lo = if tt <= p1 { 0 } else { div_ceil(tt - p1, w) };
                    (lo, Some((tt - p0).div_euclid(w)))
                })
            };
            if let Some((lo, hi)) = range {
                let lo = u64::try_from(i128::from(a) + lo).unwrap_or(u64::MAX);
                let hi = hi.map(|h| u64::try_from(i128::from(a) + h).unwrap_or(u64::MAX));
                let hi = match (hi, end) {
                    (Some(h), Some(e)) => Some(h.min(e)),
                    (Some(h), None) => Some(h),
                    (None, e) => e,
                };
                if hi.is_none_or(|h| lo <= h) {
                    add(lo, hi);
                }
            }
        }
        let Some((at, sp)) = segments.next() else {
            break;
        };
        t = advance(t, v, at.saturating_sub(a));
        a = at;
        v = sp;
    }
    Some((first?, last?))
}

fn div_ceil(n: i128, d: i128) -> i128 {
    n.div_euclid(d) + i128::from(n.rem_euclid(d) != 0)
}

/// The core's source-time advance (saturating).
fn advance(t: i64, speed: i32, frames: u64) -> i64 {
    let frames = frames.min(i64::MAX as u64) as i64;
    t.saturating_add((speed as i64).saturating_mul(frames))
}

/// The instances of one output frame that are on their paths, in label id
/// order (the renderer's order for equal depths).
#[derive(Debug)]
pub struct View<'a> {
    /// The instances.
    pub instances: &'a [Instance],
    /// Their label ids (1-based), parallel.
    pub ids: &'a [usize],
    /// Whether each is queued (held up by the jam's car following) at this
    /// frame, parallel.
    pub queued: &'a [bool],
}

/// One instance on its path.
#[derive(Debug)]
struct Entry {
    /// Last live frame (`u64::MAX`: for ever).
    last: u64,
    /// Index of its [`super::InstanceInfo`] in the scenario, if it has one.
    info: Option<usize>,
}

/// Walks a scenario's output frames, keeping the instances on their paths.
pub struct Timeline<'s> {
    sc: &'s Scenario,
    /// The next instance known up front to enter (index into `by_start`).
    next: usize,
    /// One cursor per generated lane, and the vehicle it produced that has
    /// not started yet.
    lanes: Vec<(LaneCursor<'s>, Option<Produced>)>,
    entries: Vec<Entry>,
    instances: Vec<Instance>,
    ids: Vec<usize>,
    queued: Vec<bool>,
    /// The frame of the last [`Timeline::frame`].
    at: Option<u64>,
}

impl<'s> Timeline<'s> {
    /// A timeline at the start of `sc`.
    pub fn new(sc: &'s Scenario) -> Timeline<'s> {
        Timeline {
            sc,
            next: 0,
            lanes: Vec::new(),
            entries: Vec::new(),
            instances: Vec::new(),
            ids: Vec::new(),
            queued: Vec::new(),
            at: None,
        }
    }

    /// Back to before frame 0.
    fn rewind(&mut self) {
        self.next = 0;
        // Into the same buffers: a `--loop` that wraps allocates nothing.
        self.lanes.clear();
        let sc = self.sc;
        self.lanes
            .extend(sc.lanes.iter().map(|t| (t.cursor(), None)));
        self.entries.clear();
        self.instances.clear();
        self.ids.clear();
        self.at = None;
    }

    /// The instances on their paths at output frame `f`. Frames in order
    /// cost the instances entering and leaving; a jump back (`--loop`)
    /// rewinds, and a jump forward (`--start`) walks the generated lanes
    /// up to it.
    pub fn frame(&mut self, f: u64) -> View<'_> {
        if self.at.is_none_or(|a| f < a) {
            self.rewind();
        }
        self.at = Some(f);
        // Drop what has ended.
        let mut k = 0;
        while k < self.entries.len() {
            if self.entries[k].last < f {
                self.entries.remove(k);
                self.instances.remove(k);
                self.ids.remove(k);
            } else {
                k += 1;
            }
        }
        // Add what has started (and not ended: after a jump).
        let sc = self.sc;
        while let Some(&i) = sc.by_start.get(self.next) {
            let (first, last) = sc.live[i];
            if first > f {
                break;
            }
            self.next += 1;
            let last = last.unwrap_or(u64::MAX);
            if last >= f {
                self.insert(sc.ids[i], last, Some(i), sc.instances[i].clone());
            }
        }
        for l in 0..self.lanes.len() {
            loop {
                let (cursor, pending) = &mut self.lanes[l];
                if pending.is_none() {
                    *pending = cursor.next();
                }
                let Some(p) = pending.take_if(|p| p.first <= f) else {
                    break;
                };
                if p.last >= f {
                    self.insert(p.id, p.last, None, p.instance);
                }
            }
        }
        self.queued.clear();
        for e in &self.entries {
            let q = e
                .info
                .and_then(|i| sc.info.get(i))
                .is_some_and(|inf| inf.is_queued(f));
            self.queued.push(q);
        }
        View {
            instances: &self.instances,
            ids: &self.ids,
            queued: &self.queued,
        }
    }

    fn insert(&mut self, id: usize, last: u64, info: Option<usize>, inst: Instance) {
        let at = self.ids.partition_point(|&x| x < id);
        self.entries.insert(at, Entry { last, info });
        self.ids.insert(at, id);
        self.instances.insert(at, inst);
    }
}

/// The most instances on their paths at once and the first frame with that
/// many, over live spans given in start order (`spans` may come from
/// several sorted sources: they are merged by start here).
pub(crate) fn peak(
    mut sources: Vec<Box<dyn Iterator<Item = Span> + '_>>,
    frames: u64,
) -> (usize, u64) {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    // The next span of each source, by start.
    let mut heads: BinaryHeap<Reverse<(u64, u64, usize)>> = BinaryHeap::new();
    let clip = |(a, b): Span| (a, b.unwrap_or(u64::MAX).min(frames.saturating_sub(1)));
    for (k, s) in sources.iter_mut().enumerate() {
        if let Some(sp) = s.next() {
            let (a, b) = clip(sp);
            heads.push(Reverse((a, b, k)));
        }
    }
    let mut ends: BinaryHeap<Reverse<u64>> = BinaryHeap::new();
    let mut best = (0usize, 0u64);
    while let Some(Reverse((a, b, k))) = heads.pop() {
        if a >= frames {
            // Sources are in start order: nothing later starts in the run.
            continue;
        }
        while ends.peek().is_some_and(|&Reverse(e)| e < a) {
            ends.pop();
        }
        if a <= b {
            ends.push(Reverse(b));
        }
        if ends.len() > best.0 {
            best = (ends.len(), a);
        }
        if let Some(sp) = sources[k].next() {
            let (a, b) = clip(sp);
            heads.push(Reverse((a, b, k)));
        }
    }
    best
}

/// Whether `peak` instances at once can be drawn.
pub(crate) fn drawable(peak: usize) -> bool {
    peak <= MAX_INSTANCES
}

#[cfg(test)]
mod tests {
    use super::*;
    use lanesprite_core::scenario::{TimeMap, SPEED_ONE};

    /// The live frames by brute force through the core's own time map.
    fn brute(
        start: u64,
        t0: i64,
        speed: i32,
        ev: &[(u64, i32)],
        path: (i64, i64),
        n: u64,
    ) -> Vec<u64> {
        let tm = TimeMap::new(start, t0, speed, ev).unwrap();
        (0..n)
            .filter(|&f| {
                tm.source_time(f)
                    .is_some_and(|t| path.0 <= t && t <= path.1)
            })
            .collect()
    }

    #[test]
    fn live_frames_agree_with_the_core_time_map() {
        let one = SPEED_ONE;
        let path = (10 * one as i64, 40 * one as i64);
        type Case = (u64, i64, i32, Vec<(u64, i32)>);
        let cases: Vec<Case> = vec![
            (0, 10 * one as i64, one, vec![]),
            (5, 0, one, vec![]),
            (5, 0, one / 3, vec![]),
            (0, 50 * one as i64, -one, vec![]),
            (0, 12 * one as i64, one, vec![(10, 0), (30, -2 * one)]),
            (3, 39 * one as i64, one, vec![(3, -one), (20, 0)]),
            (0, 100 * one as i64, one, vec![]),
            (0, 20 * one as i64, 0, vec![]),
            (0, 20 * one as i64, one, vec![(5, 0), (5, one), (8, -one)]),
        ];
        for (start, t0, v, ev) in cases {
            let got = brute(start, t0, v, &ev, path, 300);
            let span = live_frames(start, t0, v, &ev, path);
            match (got.first(), got.last(), span) {
                (None, None, None) => {}
                (Some(&a), Some(&b), Some((x, y))) => {
                    assert_eq!(a, x, "{start} {t0} {v} {ev:?}");
                    let y = y.map_or(299, |y| y.min(299));
                    assert_eq!(b, y, "{start} {t0} {v} {ev:?}");
                }
                other => panic!("{start} {t0} {v} {ev:?}: {other:?} vs {got:?}"),
            }
        }
    }

    #[test]
    fn the_peak_is_found_across_sources() {
        let a: Vec<Span> = vec![(0, Some(10)), (5, Some(6)), (20, Some(30))];
        let b: Vec<Span> = vec![(6, Some(6)), (7, None)];
        let p = peak(
            vec![Box::new(a.clone().into_iter()), Box::new(b.into_iter())],
            100,
        );
        assert_eq!(p, (3, 6));
        // Spans starting past the run do not count.
        let p = peak(vec![Box::new(a.into_iter())], 4);
        assert_eq!(p, (1, 0));
    }
}
