//! A frame's plan: where every instance is at one output frame, what it
//! looks like there, and in which order instances are drawn — computed once
//! per frame and read by every band of it, by the still cache and by
//! consumers such as label writers.
//!
//! Per instance ([`InstancePlan`]): source time from its time map → window
//! from its lane's trajectory (plus its offset) → the model's time on its
//! own track → PCA weights there → each plane's whole-frame clip of the
//! window. Instances whose window misses the frame (or whose time is off
//! their lane's path, or near a pole) are not in the plan. Draw order is
//! back to front: farther first (smaller window bottom edge), ties by
//! instance index.
//!
//! A [`FramePlan`] is heapless, bounded by its capacity `N` (by default
//! [`MAX_INSTANCES`]); it can be kept and re-planned in place every frame.

use crate::appearance::{reconstruct, Weights};
use crate::fixed::{Time, UNIT_BITS};
use crate::lod::{drawn_levels, Lod};
use crate::pack::{ScenePack, VehicleView, MAX_VERTICES};
use crate::render::RenderError;
use crate::scenario::Instance;
use crate::trajectory::Window;
use heapless::Vec;

/// Most instances drawn in one frame (the default plan capacity).
pub const MAX_INSTANCES: usize = 256;

/// Where an instance is at an output frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Placement {
    /// Window in Q15.16 frame pixels (offset applied).
    pub window: Window,
    /// Source time on the lane's path.
    pub lane_time: Time,
    /// Source time on the model's own track.
    pub model_time: Time,
}

/// Where `inst` is drawn at output frame `frame`: `None` when its time lies
/// outside its lane's drawable path, near a pole, or its window misses the
/// frame (or it names a vehicle the pack does not have).
pub fn place(pack: &ScenePack<'_>, inst: &Instance, frame: u64) -> Option<Placement> {
    let lane = pack.vehicle(inst.lane as usize)?;
    let model = pack.vehicle(inst.model as usize)?;
    place_models(pack, &lane, &model, inst, frame)
}

/// [`place`] with the lane's and model's views at hand.
fn place_models(
    pack: &ScenePack<'_>,
    lane: &VehicleView<'_>,
    model: &VehicleView<'_>,
    inst: &Instance,
    frame: u64,
) -> Option<Placement> {
    if let Some(p) = inst.placed {
        // Placed by the caller (a traffic engine): its window and model time.
        if !p.window.meets_frame(pack.width(), pack.height()) {
            return None;
        }
        return Some(Placement {
            window: p.window,
            lane_time: p.model_time,
            model_time: p.model_time,
        });
    }
    let t = inst.time.source_time(frame)?;
    let (p0, p1) = lane.path_times();
    if t < p0 || t > p1 {
        return None;
    }
    let model_time = if inst.model == inst.lane {
        t
    } else {
        // Same fraction of the model's own path as of the lane's.
        // Bound: path times are below 2^41 in magnitude (frame numbers
        // < 2^24, Q16), so the product is below 2^83: i128.
        let (m0, m1) = model.path_times();
        let span = (p1 - p0).max(1) as i128;
        m0 + ((t - p0) as i128 * (m1 - m0) as i128 / span) as i64
    };
    // The model's registration: where its sprite sits against the window
    // (Q15.16 px per edge, zero without corrections).
    let c = model.correction_at(model_time);
    let w = lane.trajectory().window(t)?;
    let window = Window {
        x0: w.x0.saturating_add(c[0]),
        y0: w.y0.saturating_add(c[1]),
        x1: w.x1.saturating_add(c[2]),
        y1: w.y1.saturating_add(c[3]),
    }
    .offset(inst.offset.0, inst.offset.1);
    if !window.meets_frame(pack.width(), pack.height()) {
        return None;
    }
    Some(Placement {
        window,
        lane_time: t,
        model_time,
    })
}

/// The polygon of `inst` at output frame `frame` in luma frame pixels
/// (Q15.16), reconstructed with `levels` PCA levels; `None` when not drawn.
/// One-off use; a frame's consumers read [`InstancePlan::polygon`].
pub fn polygon(
    pack: &ScenePack<'_>,
    inst: &Instance,
    frame: u64,
    levels: usize,
) -> Option<Vec<(i32, i32), MAX_VERTICES>> {
    let pl = place(pack, inst, frame)?;
    let model = pack.vehicle(inst.model as usize)?;
    let weights = Weights::at(&model, pl.model_time, levels);
    let mut n = [0i32; 2 * MAX_VERTICES];
    let n = normalised_polygon(&model, &weights, &mut n);
    Some(window_polygon(n, &pl.window, 0))
}

/// The window-normalised polygon (Q2.13 pairs `u, v`) of `model` with
/// `weights`, into `buf`; the filled part is returned.
pub(crate) fn normalised_polygon<'b>(
    model: &VehicleView<'_>,
    weights: &Weights,
    buf: &'b mut [i32; 2 * MAX_VERTICES],
) -> &'b [i32] {
    let nv = model.vertices().min(MAX_VERTICES);
    reconstruct(model, 0, weights, &mut buf[..2 * nv]);
    &buf[..2 * nv]
}

/// Window-normalised Q2.13 vertices → Q15.16 pixels of a plane subsampled
/// by `2^s`, rounded, saturated to `i32`.
pub(crate) fn window_polygon(n: &[i32], win: &Window, s: u32) -> Vec<(i32, i32), MAX_VERTICES> {
    let wx0 = (win.x0 as i64) >> s;
    let wy0 = (win.y0 as i64) >> s;
    let ww = (win.width() as i64) >> s;
    let wh = (win.height() as i64) >> s;
    let mut poly = Vec::new();
    // Bound: |v| < 2^22 (appearance.rs) and |ww| < 2^32: the product fits i64.
    for v in n.chunks_exact(2) {
        let x = wx0 + ((v[0] as i64 * ww + (1 << (UNIT_BITS - 1))) >> UNIT_BITS);
        let y = wy0 + ((v[1] as i64 * wh + (1 << (UNIT_BITS - 1))) >> UNIT_BITS);
        let _ = poly.push((crate::fixed::sat_i32(x), crate::fixed::sat_i32(y)));
        // ≤ MAX_VERTICES pairs
    }
    poly
}

/// The pixels of one plane that a window touches in the whole frame:
/// columns `x0..x1`, rows `y0..y1` (plane pixels, clipped to the plane;
/// empty for a degenerate window).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct PlaneClip {
    /// First column.
    pub x0: u16,
    /// End column (exclusive).
    pub x1: u16,
    /// First row.
    pub y0: u16,
    /// End row (exclusive).
    pub y1: u16,
}

impl PlaneClip {
    /// The clip of window `win` in a plane subsampled by `2^s` of `size`
    /// pixels (each at most [`crate::pack::MAX_FRAME_DIM`], so `u16` holds
    /// it).
    pub fn of(win: &Window, s: u32, size: (usize, usize)) -> PlaneClip {
        let wx0 = (win.x0 as i64) >> s;
        let wy0 = (win.y0 as i64) >> s;
        let ww = (win.width() as i64) >> s;
        let wh = (win.height() as i64) >> s;
        if ww <= 0 || wh <= 0 {
            return PlaneClip::default();
        }
        let (w, h) = (size.0.min(u16::MAX as usize), size.1.min(u16::MAX as usize));
        let x0 = (wx0 >> 16).clamp(0, w as i64);
        let x1 = ((wx0 + ww + 0xFFFF) >> 16).clamp(x0, w as i64);
        let y0 = (wy0 >> 16).clamp(0, h as i64);
        let y1 = ((wy0 + wh + 0xFFFF) >> 16).clamp(y0, h as i64);
        PlaneClip {
            x0: x0 as u16,
            x1: x1 as u16,
            y0: y0 as u16,
            y1: y1 as u16,
        }
    }

    /// Columns of the clip.
    pub fn cols(&self) -> usize {
        (self.x1 - self.x0) as usize
    }

    /// Rows of the clip.
    pub fn rows(&self) -> usize {
        (self.y1 - self.y0) as usize
    }

    /// Whether it covers no pixel.
    pub fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    /// Its rows inside plane rows `[r0, r1)`, `(lo, hi)`; `lo >= hi` when
    /// none (or when the clip has no column).
    pub fn rows_in(&self, r0: usize, r1: usize) -> (usize, usize) {
        if self.x0 >= self.x1 {
            return (0, 0);
        }
        ((self.y0 as usize).max(r0), (self.y1 as usize).min(r1))
    }
}

/// One instance at one output frame: everything drawing it needs that does
/// not depend on the band.
#[derive(Clone, Copy, Debug)]
pub struct InstancePlan {
    index: u32,
    model: u16,
    lane: u16,
    placement: Placement,
    /// All stored components at the model's time; truncated at use.
    weights: Weights,
    clips: [PlaneClip; 3],
    /// Pyramid level drawn ([`crate::pyramid::choose_level`]).
    level: u8,
    /// PCA levels drawn at the plan's [`Detail`]
    /// ([`crate::lod::drawn_levels`]; at most the model's components).
    levels: u16,
}

impl InstancePlan {
    /// The instance's index in the slice the plan was made from.
    pub fn index(&self) -> usize {
        self.index as usize
    }

    /// Vehicle index of the appearance model.
    pub fn model(&self) -> u16 {
        self.model
    }

    /// Vehicle index of the lane it follows.
    pub fn lane(&self) -> u16 {
        self.lane
    }

    /// Window, lane time and model time.
    pub fn placement(&self) -> &Placement {
        &self.placement
    }

    /// Window in Q15.16 luma frame pixels.
    pub fn window(&self) -> Window {
        self.placement.window
    }

    /// Draw-order key: drawn before every instance with a larger key.
    pub fn draw_key(&self) -> (i32, u32) {
        (self.placement.window.y1, self.index)
    }

    /// The model's pyramid level this instance is drawn from at its window
    /// ([`crate::pyramid::choose_level`]; 0 without a pyramid).
    pub fn pyramid_level(&self) -> usize {
        self.level as usize
    }

    /// PCA levels it is drawn with at the plan's [`Detail`]: level of
    /// detail found once per frame, not once per band.
    pub fn levels(&self) -> usize {
        self.levels as usize
    }

    /// All stored PCA weights at the model's time (what level of detail
    /// reads).
    pub fn all_weights(&self) -> &Weights {
        &self.weights
    }

    /// PCA weights with `levels` levels (at most what the model stores).
    pub fn weights(&self, levels: usize) -> Weights {
        self.weights.truncated(levels)
    }

    /// The whole-frame clip of the window in plane `p` (empty past the
    /// layout's planes).
    pub fn clip(&self, p: usize) -> PlaneClip {
        self.clips.get(p).copied().unwrap_or_default()
    }

    /// The pixels of the frame it touches: the luma clip.
    pub fn visible(&self) -> PlaneClip {
        self.clips[0]
    }

    /// Its polygon in luma frame pixels (Q15.16) with `levels` PCA levels,
    /// from the planned weights (nothing is placed again); `None` when
    /// `pack` is not the pack planned with.
    pub fn polygon(
        &self,
        pack: &ScenePack<'_>,
        levels: usize,
    ) -> Option<Vec<(i32, i32), MAX_VERTICES>> {
        let model = pack.vehicle(self.model as usize)?;
        let w = self.weights.truncated(levels.min(model.components()));
        let mut n = [0i32; 2 * MAX_VERTICES];
        let n = normalised_polygon(&model, &w, &mut n);
        Some(window_polygon(n, &self.placement.window, 0))
    }
}

/// The PCA levels a plan draws: a cap and level of detail, as in
/// [`crate::render::RenderOptions`]. A renderer whose options differ from
/// its plan's finds each instance's levels itself.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Detail {
    /// Level of detail (`None`: off).
    pub lod: Option<Lod>,
    /// At most this many PCA levels.
    pub levels: usize,
}

impl Detail {
    /// Every stored level, no level of detail.
    pub const ALL: Detail = Detail {
        lod: None,
        levels: usize::MAX,
    };
}

impl Default for Detail {
    /// [`Detail::ALL`].
    fn default() -> Self {
        Detail::ALL
    }
}

/// Every drawn instance of one output frame, planned once, in draw order.
/// See the module docs.
#[derive(Clone, Debug)]
pub struct FramePlan<const N: usize = MAX_INSTANCES> {
    /// The pack planned with: checksum and frame size.
    pack: (u32, usize, usize),
    frame: u64,
    /// The levels the next [`FramePlan::update`] finds each instance's
    /// [`InstancePlan::levels`] at.
    next_detail: Detail,
    /// The levels the entries were found at (by the last update).
    detail: Detail,
    /// Drawn instances in instance order.
    entries: Vec<InstancePlan, N>,
    /// Positions in `entries`, back to front.
    order: Vec<u16, N>,
    /// Positions in `order` in the order they are drawn
    /// ([`FramePlan::in_exec_order`]).
    exec: Vec<u16, N>,
}

/// [`FramePlan::schedule`]'s mark of a scheduled instance.
const DONE: u16 = u16::MAX;

/// Whether the clips of two planned instances meet in any plane: only then
/// does the order they are drawn in change a byte.
fn clips_meet(a: &InstancePlan, b: &InstancePlan) -> bool {
    a.clips
        .iter()
        .zip(&b.clips)
        .any(|(c, d)| c.x0.max(d.x0) < c.x1.min(d.x1) && c.y0.max(d.y0) < c.y1.min(d.y1))
}

impl<const N: usize> Default for FramePlan<N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const N: usize> FramePlan<N> {
    /// An empty plan (no instance drawn) to fill with [`FramePlan::update`].
    pub const fn new() -> Self {
        const { assert!(N <= 1 << 16, "plan positions are u16") };
        FramePlan {
            pack: (0, 0, 0),
            frame: 0,
            next_detail: Detail::ALL,
            detail: Detail::ALL,
            entries: Vec::new(),
            order: Vec::new(),
            exec: Vec::new(),
        }
    }

    /// The plan of output frame `frame` of `instances`.
    pub fn of(
        pack: &ScenePack<'_>,
        instances: &[Instance],
        frame: u64,
    ) -> Result<Self, RenderError> {
        let mut plan = Self::new();
        plan.update(pack, instances, frame)?;
        Ok(plan)
    }

    /// Re-plan in place for output frame `frame` of `instances` (any number;
    /// at most `N` may be on screen). Returns how many are drawn.
    ///
    /// Errors: [`RenderError::UnknownVehicle`] when an instance names a
    /// vehicle the pack does not have, [`RenderError::TooManyVisible`] when
    /// more than `N` are on screen. On error the plan is left empty.
    pub fn update(
        &mut self,
        pack: &ScenePack<'_>,
        instances: &[Instance],
        frame: u64,
    ) -> Result<usize, RenderError> {
        self.pack = (pack.checksum(), pack.width(), pack.height());
        self.frame = frame;
        self.detail = self.next_detail;
        self.entries.clear();
        self.order.clear();
        self.exec.clear();
        for inst in instances {
            for v in [inst.model, inst.lane] {
                if v as usize >= pack.vehicle_count() {
                    return Err(RenderError::UnknownVehicle(v));
                }
            }
        }
        let layout = pack.layout();
        let (w, h) = (pack.width(), pack.height());
        for (i, inst) in instances.iter().enumerate() {
            let (Some(lane), Some(model)) = (
                pack.vehicle(inst.lane as usize),
                pack.vehicle(inst.model as usize),
            ) else {
                continue; // checked above
            };
            let Some(pl) = place_models(pack, &lane, &model, inst, frame) else {
                continue;
            };
            let mut clips = [PlaneClip::default(); 3];
            for (p, c) in clips.iter_mut().enumerate().take(layout.planes()) {
                *c = PlaneClip::of(&pl.window, layout.shift(p), layout.plane_size(p, w, h));
            }
            let weights = Weights::at(&model, pl.model_time, usize::MAX);
            let levels = drawn_levels(self.detail.lod, &model, &weights, self.detail.levels);
            let entry = InstancePlan {
                index: i.min(u32::MAX as usize) as u32,
                model: inst.model,
                lane: inst.lane,
                placement: pl,
                weights,
                levels: levels.min(u16::MAX as usize) as u16,
                clips,
                level: crate::pyramid::choose_level(
                    model.common_size(),
                    &pl.window,
                    model.pyramid_levels(),
                    pack.pyramid_margin(),
                ) as u8,
            };
            if self.entries.push(entry).is_err() {
                let visible = N
                    + 1
                    + instances[i + 1..]
                        .iter()
                        .filter(|inst| place(pack, inst, frame).is_some())
                        .count();
                self.entries.clear();
                return Err(RenderError::TooManyVisible {
                    visible,
                    capacity: N,
                });
            }
        }
        for p in 0..self.entries.len() {
            let _ = self.order.push(p as u16); // as many as entries
        }
        let entries = &self.entries;
        self.order
            .sort_unstable_by_key(|&p| entries[p as usize].draw_key());
        self.schedule();
        Ok(self.entries.len())
    }

    /// The execution order ([`FramePlan::in_exec_order`]): back to front,
    /// except that after an instance the next one of the same model is
    /// drawn first when no farther instance whose clips meet it is still
    /// to be drawn. Instances whose clips meet keep their back-to-front
    /// order, so every pixel sees the same composites in the same order.
    /// `n²` clip tests for `n` drawn instances.
    fn schedule(&mut self) {
        let n = self.order.len();
        let at = |d: usize| &self.entries[self.order[d] as usize];
        // Per position in `order`: how many farther instances whose clips
        // meet it are not yet scheduled (`DONE` once it is).
        let mut pending: Vec<u16, N> = Vec::new();
        for d in 0..n {
            let farther = (0..d).filter(|&e| clips_meet(at(e), at(d))).count();
            let _ = pending.push(farther as u16); // n ≤ N entries, each < N ≤ 2^16
        }
        self.exec.clear();
        let mut first = 0;
        let mut model = None;
        for _ in 0..n {
            // `first`, the farthest not yet drawn, is always free: all
            // farther ones are drawn.
            let same =
                model.and_then(|m| (first..n).find(|&d| pending[d] == 0 && at(d).model == m));
            let pick = same.unwrap_or(first);
            pending[pick] = DONE;
            for d in pick + 1..n {
                if pending[d] != DONE && clips_meet(at(pick), at(d)) {
                    pending[d] -= 1;
                }
            }
            model = Some(at(pick).model);
            let _ = self.exec.push(pick as u16); // n ≤ N
            while first < n && pending[first] == DONE {
                first += 1;
            }
        }
    }

    /// Plan the PCA levels of `detail` from the next [`FramePlan::update`]
    /// on (the render options' `lod` and `levels`).
    pub fn set_detail(&mut self, detail: Detail) {
        self.next_detail = detail;
    }

    /// The levels this plan's instances were planned at (by the last
    /// [`FramePlan::update`]; a later [`FramePlan::set_detail`] does not
    /// count until the next).
    pub fn detail(&self) -> Detail {
        self.detail
    }

    /// The PCA levels `ip` (one of this plan's, of `model`) is drawn with
    /// at `detail`: its planned count when the plan was made at `detail`,
    /// else found now ([`drawn_levels`]). What the renderer and the
    /// labeller both ask, so that a label describes the polygon drawn.
    pub fn levels_at(&self, ip: &InstancePlan, model: &VehicleView<'_>, detail: Detail) -> usize {
        if self.detail == detail {
            ip.levels()
        } else {
            drawn_levels(detail.lod, model, ip.all_weights(), detail.levels)
        }
    }

    /// The output frame planned.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// How many instances are drawn.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether no instance is drawn.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The drawn instances in draw order, back to front (`.rev()`: nearest
    /// first).
    pub fn in_draw_order(
        &self,
    ) -> impl DoubleEndedIterator<Item = &InstancePlan> + ExactSizeIterator + '_ {
        self.order.iter().map(|&p| &self.entries[p as usize])
    }

    /// The drawn instances in the order the renderer draws them, each with
    /// its place in [`FramePlan::in_draw_order`]: back to front where
    /// their clips meet, the instances of one model one after another
    /// where they do not, so that a model's basis is read again while it
    /// is still in cache (the same bytes as back to front).
    pub fn in_exec_order(&self) -> impl ExactSizeIterator<Item = (usize, &InstancePlan)> + '_ {
        self.exec.iter().map(|&d| {
            let d = d as usize;
            (d, &self.entries[self.order[d] as usize])
        })
    }

    /// The drawn instances in instance order.
    pub fn instances(&self) -> &[InstancePlan] {
        &self.entries
    }

    /// The plan of instance `index`, if it is drawn.
    pub fn get(&self, index: usize) -> Option<&InstancePlan> {
        let i = self
            .entries
            .binary_search_by_key(&index, |e| e.index())
            .ok()?;
        self.entries.get(i)
    }

    /// Whether this plan was made with `pack` (same contents checksum and
    /// frame size).
    pub fn is_for(&self, pack: &ScenePack<'_>) -> bool {
        self.pack == (pack.checksum(), pack.width(), pack.height())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Layout;
    use crate::scenario::TimeMap;
    use crate::testpack::{build, replay, scene};

    #[test]
    fn placement_follows_the_lane_and_maps_the_models_time() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let lane = pack.vehicle(0).expect("lane");
        let mut inst = Instance::replay(0, 0, 0);
        inst.offset = (3 << 16, -(1 << 15));
        for f in 0..40u64 {
            let t = f as i64 * crate::fixed::FRAME;
            let want = lane
                .trajectory()
                .window(t)
                .map(|w| w.offset(3 << 16, -(1 << 15)));
            let got = place(&pack, &inst, f);
            match (got, want) {
                (Some(p), Some(w)) => {
                    assert_eq!(p.window, w);
                    assert_eq!((p.lane_time, p.model_time), (t, t));
                }
                (None, Some(w)) => assert!(!w.meets_frame(40, 30), "frame {f}"),
                (g, w) => panic!("frame {f}: {g:?} vs {w:?}"),
            }
        }
        // Before the start and past the path's end nothing is drawn.
        let late = Instance {
            time: TimeMap::constant(5, 0),
            ..Instance::replay(0, 0, 0)
        };
        assert_eq!(place(&pack, &late, 4), None);
        assert_eq!(place(&pack, &Instance::replay(0, 0, 0), 40), None);
        // A window pushed off the frame is not drawn.
        let off = Instance {
            offset: (100 << 16, 0),
            ..Instance::replay(0, 0, 0)
        };
        assert_eq!(place(&pack, &off, 10), None);
        // Another model on this lane: the same fraction of its own path.
        let other = Instance {
            model: 1,
            ..Instance::replay(0, 0, 0)
        };
        let (m0, m1) = pack.vehicle(1).expect("model").path_times();
        let first = place(&pack, &other, 6).expect("drawn at 6").model_time;
        let (p0, p1) = lane.path_times();
        let t = 6 * crate::fixed::FRAME;
        assert_eq!(first, m0 + (t - p0) * (m1 - m0) / (p1 - p0));
    }

    #[test]
    fn the_plan_holds_the_drawn_instances_in_draw_order() {
        let b = build(&scene(Layout::Rgb));
        let pack = b.pack();
        let mut inst: heapless::Vec<Instance, 8> = replay(&pack);
        // One never drawn, one the same as the first, one off the frame.
        let _ = inst.push(Instance {
            time: TimeMap::constant(1000, 0),
            ..Instance::replay(1, 0, 0)
        });
        let _ = inst.push(inst[0].clone());
        let _ = inst.push(Instance {
            offset: (-(200 << 16), 0),
            ..Instance::replay(2, 0, 0)
        });
        for f in [0u64, 9, 25, 38] {
            let plan = FramePlan::<8>::of(&pack, &inst, f).expect("plan");
            assert_eq!(plan.frame(), f);
            let drawn: heapless::Vec<usize, 8> = (0..inst.len())
                .filter(|&i| place(&pack, &inst[i], f).is_some())
                .collect();
            assert_eq!(plan.len(), drawn.len(), "frame {f}");
            let mut prev = None;
            for ip in plan.in_draw_order() {
                assert!(prev < Some(ip.draw_key()), "frame {f}: sorted");
                prev = Some(ip.draw_key());
                let i = ip.index();
                assert!(drawn.contains(&i));
                assert_eq!(plan.get(i).map(|e| e.index()), Some(i));
                assert_eq!(Some(*ip.placement()), place(&pack, &inst[i], f));
                assert_eq!((ip.model(), ip.lane()), (inst[i].model, inst[i].lane));
                for levels in [0, 1, 2, usize::MAX] {
                    assert_eq!(
                        ip.polygon(&pack, levels),
                        polygon(&pack, &inst[i], f, levels)
                    );
                    let model = pack.vehicle(ip.model() as usize).expect("model");
                    let w = Weights::at(&model, ip.placement().model_time, levels);
                    assert_eq!(ip.weights(levels).as_slice(), w.as_slice());
                }
                let win = ip.window();
                let v = ip.visible();
                assert!(!v.is_empty());
                assert_eq!(v.x0 as i64, (win.x0 as i64 >> 16).max(0));
                assert_eq!(v.y1 as i64, ((win.y1 as i64 + 0xFFFF) >> 16).min(30));
            }
            for i in 0..inst.len() {
                assert_eq!(plan.get(i).is_some(), drawn.contains(&i));
            }
        }
        // Re-planning in place gives the same plan as a new one.
        let mut plan = FramePlan::<8>::of(&pack, &inst, 3).expect("plan");
        plan.update(&pack, &inst, 25).expect("plan");
        let fresh = FramePlan::<8>::of(&pack, &inst, 25).expect("plan");
        let keys = |p: &FramePlan<8>| -> heapless::Vec<(i32, u32), 8> {
            p.in_draw_order().map(|ip| ip.draw_key()).collect()
        };
        assert_eq!(keys(&plan), keys(&fresh));
    }

    #[test]
    fn plane_clips_cover_the_window_inside_the_plane() {
        let win = Window {
            x0: -(3 << 16) + 5,
            y0: (7 << 16) + (1 << 15),
            x1: 20 << 16,
            y1: (31 << 16) + 1,
        };
        let luma = PlaneClip::of(&win, 0, (40, 30));
        assert_eq!((luma.x0, luma.x1, luma.y0, luma.y1), (0, 20, 7, 30));
        let chroma = PlaneClip::of(&win, 1, (20, 15));
        assert_eq!((chroma.x0, chroma.x1, chroma.y0, chroma.y1), (0, 10, 3, 15));
        assert_eq!(luma.rows_in(10, 12), (10, 12));
        assert_eq!(luma.rows_in(0, 5), (7, 5), "empty: lo >= hi");
        let flat = Window { y1: win.y0, ..win };
        assert!(PlaneClip::of(&flat, 0, (40, 30)).is_empty());
        let beyond = Window {
            x0: 50 << 16,
            x1: 60 << 16,
            ..win
        };
        assert!(PlaneClip::of(&beyond, 0, (40, 30)).is_empty());
    }
}
