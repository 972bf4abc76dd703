//! The traffic engine: one [`Traffic::step`] per output frame, bounded
//! memory (`N` vehicles, fixed queues), seeded and deterministic.
//!
//! Per frame, in this order:
//! 1. events due now fire; events waiting for a vehicle retry;
//! 2. requested lane changes whose gaps are safe happen;
//! 3. every vehicle, front to back within its lane, takes one IDM step
//!    against the nearest of: its leader, a lane closure it can stop for,
//!    its own stop line; a hard floor keeps every gap ≥ `min_gap_m`;
//! 4. vehicles whose rear has passed the lane's end leave;
//! 5. each lane with traffic draws one Bernoulli arrival (the only random
//!    draw per lane and frame, integer: the same arrivals with either maths
//!    backend), which waits at the entry until there is room.
//!
//! Time is the integer frame counter; positions are relative to the lane
//! (see [`crate::units`]); nothing grows with the run's length.

use crate::config::{Config, ConfigError, ModelSpec, MAX_EVENTS, MAX_MODELS};
use crate::event::{Event, EventKind, MAX_ARMED};
use crate::math::{Libm, Math};
use crate::rng::Rng;
use crate::road::{Road, MAX_LANES};
use crate::units::{q32_from_f32, q32_to_f32, Metres, Speed, MAX_VEHICLE_M};
use crate::vehicle::{Hold, Shift, Travel, Vehicle};
use core::marker::PhantomData;
use heapless::{Deque, Vec};

/// Arrivals that may wait at one lane's entry; more are dropped (counted).
pub const MAX_PENDING: usize = 8;

/// Lane closures in force at once.
pub const MAX_CLOSURES: usize = 8;

/// Hardest braking the model may ask for, m/s² (the hard gap floor still
/// holds beyond it).
pub const MAX_BRAKE: f32 = 9.0;

/// Deceleration at which a vehicle given a stop starts braking for it,
/// m/s² (firm braking; it then brakes at the constant deceleration that
/// stands it at the line).
pub const STOP_BRAKE: f32 = 3.0;

/// Closer than this to its stop point a braking vehicle stands (it is
/// moving at walking pace or less by then), metres.
const STAND_M: f32 = 0.05;

/// Counters of a run (saturating).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Stats {
    /// Arrivals drawn.
    pub arrivals: u64,
    /// Vehicles that entered a lane.
    pub entered: u64,
    /// Vehicles that left.
    pub exited: u64,
    /// Arrivals dropped because the entry queue or the vehicle store was full.
    pub dropped: u64,
    /// Events that could not act (closure table full, wrong way already
    /// under way, or the armed list full).
    pub missed: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
struct Arrival {
    id: u64,
    model: u8,
    desired: Speed,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
enum LaneMode {
    Open,
    /// A wrong-way driver waits for the lane to empty past `leave`; entry
    /// closed (and the lane closed at `leave` when it is above 0).
    Clearing {
        id: u64,
        model: u8,
        leave: Metres,
    },
    /// A wrong-way driver is on it until a jam gap short of `leave`; entry
    /// closed, and the lane at `leave`.
    WrongWay {
        leave: Metres,
    },
}

impl LaneMode {
    /// Where the lane is closed for a wrong-way driver (not at 0: the
    /// closed entry holds arrivals there).
    fn closed_at(&self) -> Option<Metres> {
        match *self {
            LaneMode::Clearing { leave, .. } | LaneMode::WrongWay { leave }
                if leave > Metres::ZERO =>
            {
                Some(leave)
            }
            _ => None,
        }
    }
}

#[derive(Clone, Debug)]
struct LaneState {
    length: Metres,
    direction: u8,
    /// Arrival when `next_u32 < threshold`; `1 << 32` = every frame.
    threshold: u64,
    desired: Speed,
    models: Vec<u8, MAX_MODELS>,
    pending: Deque<Arrival, MAX_PENDING>,
    mode: LaneMode,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Closure {
    lane: u8,
    at: Metres,
    until: u64,
}

/// IDM constants in per-frame units.
#[derive(Clone, Copy, Debug)]
struct Params {
    a: f32,
    b: f32,
    t: f32,
    s0: f32,
    delta: f32,
    two_sqrt_ab: f32,
    max_brake: f32,
    min_gap: Metres,
    jam_gap: Metres,
    spread: f32,
    shift_frames: u16,
}

/// The engine over road `'a`, maths backend `M`, at most `N` vehicles.
#[derive(Clone, Debug)]
pub struct Traffic<'a, M: Math = Libm, const N: usize = 128> {
    road: &'a Road,
    models: &'a [ModelSpec],
    events: &'a [Event],
    fps: f32,
    p: Params,
    lanes: Vec<LaneState, MAX_LANES>,
    /// Sorted by lane, then front first (largest `u`), then id.
    vehicles: Vec<Vehicle, N>,
    next_fire: Vec<u64, MAX_EVENTS>,
    armed: Vec<u8, MAX_ARMED>,
    closures: Vec<Closure, MAX_CLOSURES>,
    rng: Rng,
    frame: u64,
    next_id: u64,
    stats: Stats,
    _math: PhantomData<M>,
}

fn finite_pos(v: f32) -> bool {
    v.is_finite() && v > 0.0
}

impl<'a, M: Math, const N: usize> Traffic<'a, M, N> {
    /// Validates `cfg` against `road` and starts an empty road at frame 0.
    pub fn new(road: &'a Road, cfg: &Config<'a>) -> Result<Self, ConfigError> {
        if !finite_pos(cfg.fps) {
            return Err(ConfigError::Fps);
        }
        let fps = cfg.fps;
        let lanes_n = road.lanes().len();
        if cfg.flows.len() != lanes_n {
            return Err(ConfigError::Flows {
                lanes: lanes_n,
                flows: cfg.flows.len(),
            });
        }
        if cfg.models.is_empty() || cfg.models.len() > MAX_MODELS {
            return Err(ConfigError::Models(cfg.models.len()));
        }
        for (i, m) in cfg.models.iter().enumerate() {
            if !(finite_pos(m.length_m) && m.length_m <= MAX_VEHICLE_M && finite_pos(m.width_m)) {
                return Err(ConfigError::Model { model: i });
            }
        }
        let idm = &cfg.idm;
        let checks: [(&'static str, bool); 8] = [
            ("accel", finite_pos(idm.accel)),
            ("decel", finite_pos(idm.decel)),
            (
                "headway_s",
                idm.headway_s.is_finite() && idm.headway_s >= 0.0,
            ),
            ("jam_gap_m", finite_pos(idm.jam_gap_m)),
            ("delta", finite_pos(idm.delta)),
            (
                "min_gap_m",
                idm.min_gap_m.is_finite() && idm.min_gap_m >= 0.0 && idm.min_gap_m <= idm.jam_gap_m,
            ),
            ("speed_spread", (0.0..1.0).contains(&idm.speed_spread)),
            (
                "lane_change_s",
                idm.lane_change_s.is_finite() && (0.0..=600.0).contains(&idm.lane_change_s),
            ),
        ];
        if let Some((name, _)) = checks.iter().find(|c| !c.1) {
            return Err(ConfigError::Idm(name));
        }
        let fps2 = fps * fps;
        let (a, b) = (idm.accel / fps2, idm.decel / fps2);
        let p = Params {
            a,
            b,
            t: idm.headway_s * fps,
            s0: idm.jam_gap_m,
            delta: idm.delta,
            two_sqrt_ab: 2.0 * M::sqrt(a * b),
            max_brake: MAX_BRAKE.max(idm.decel) / fps2,
            min_gap: Metres::from_m(idm.min_gap_m),
            jam_gap: Metres::from_m(idm.jam_gap_m),
            spread: idm.speed_spread,
            shift_frames: (idm.lane_change_s * fps + 0.5).clamp(1.0, u16::MAX as f32) as u16,
        };
        let mut lanes = Vec::new();
        for (i, (lane, flow)) in road.lanes().iter().zip(cfg.flows).enumerate() {
            let speed_ok = finite_pos(flow.speed_kmh) && flow.speed_kmh < 1000.0;
            if !(flow.rate_per_s.is_finite() && flow.rate_per_s >= 0.0 && speed_ok) {
                return Err(ConfigError::Flow { lane: i });
            }
            let mut models = Vec::new();
            for (k, m) in cfg.models.iter().enumerate() {
                if m.direction == lane.direction() {
                    let _ = models.push(k as u8); // at most MAX_MODELS
                }
            }
            if flow.rate_per_s > 0.0 && models.is_empty() {
                return Err(ConfigError::NoModel { lane: i });
            }
            let prob = flow.rate_per_s / fps;
            let threshold = if prob >= 1.0 {
                1u64 << 32
            } else {
                // prob·2^32 < 2^32: exact in u64 after rounding.
                (prob as f64 * 4_294_967_296.0 + 0.5) as u64
            };
            let _ = lanes.push(LaneState {
                length: lane.length(),
                direction: lane.direction(),
                threshold,
                desired: Speed::from_kmh(flow.speed_kmh, fps),
                models,
                pending: Deque::new(),
                mode: LaneMode::Open,
            });
        }
        if cfg.events.len() > MAX_EVENTS {
            return Err(ConfigError::TooManyEvents(cfg.events.len()));
        }
        for (i, e) in cfg.events.iter().enumerate() {
            if !event_ok(e, road, cfg.models.len()) {
                return Err(ConfigError::Event { event: i });
            }
        }
        let mut t = Traffic {
            road,
            models: cfg.models,
            events: cfg.events,
            fps,
            p,
            lanes,
            vehicles: Vec::new(),
            next_fire: Vec::new(),
            armed: Vec::new(),
            closures: Vec::new(),
            rng: Rng::new(cfg.seed),
            frame: 0,
            next_id: 1,
            stats: Stats::default(),
            _math: PhantomData,
        };
        t.set_frame(0);
        Ok(t)
    }

    /// Steps `frames` frames with no events (the road fills as if traffic had
    /// been flowing), then sets the frame counter back to 0.
    pub fn warm_up(&mut self, frames: u64) {
        for _ in 0..frames {
            self.step_inner(false);
        }
        self.set_frame(0);
    }

    /// Steps with no events until the road's occupancy has settled, then
    /// sets the frame counter back to 0; the frames stepped. Occupancy is
    /// the vehicle count summed over a window of `window` frames (at most
    /// `window · N`: no overflow in u64); it stops after the first window
    /// whose sum is not above the window's before it (so at least two
    /// windows), or after `max` frames in all, whichever comes first.
    ///
    /// An entry fed faster than it admits fills slowly: each arrival is let
    /// in at its leader's speed with the IDM's desired gap `s0 + vT`, short
    /// of the equilibrium gap, so it brakes and the next is let in slower;
    /// the entry's speed falls over about a hundred arrivals per lane, far
    /// longer than one traversal, and the road fills as it falls.
    pub fn warm_up_settled(&mut self, window: u64, max: u64) -> u64 {
        let window = window.max(1);
        let mut stepped = 0u64;
        let mut before: Option<u64> = None;
        while stepped < max {
            let n = window.min(max - stepped);
            let mut sum = 0u64;
            for _ in 0..n {
                self.step_inner(false);
                sum = sum.saturating_add(self.vehicles.len() as u64);
            }
            stepped += n;
            // A short last window is not compared (it ends at `max` anyway).
            if n == window && before.is_some_and(|b| sum <= b) {
                break;
            }
            before = Some(sum);
        }
        self.set_frame(0);
        stepped
    }

    /// Sets the frame counter (events are rescheduled to their next firing
    /// at or after `frame`). The dynamics do not depend on it: a road run
    /// from frame 10⁹ evolves exactly as one run from 0.
    pub fn set_frame(&mut self, frame: u64) {
        self.frame = frame;
        self.next_fire.clear();
        for e in self.events {
            let next = if e.at >= frame {
                e.at
            } else if e.every > 0 {
                let k = (frame - e.at).div_ceil(e.every);
                e.at.saturating_add(k.saturating_mul(e.every))
            } else {
                u64::MAX
            };
            let _ = self.next_fire.push(next); // at most MAX_EVENTS
        }
    }

    /// The frame the next [`Traffic::step`] computes.
    pub fn frame(&self) -> u64 {
        self.frame
    }

    /// Frames per second.
    pub fn fps(&self) -> f32 {
        self.fps
    }

    /// The road.
    pub fn road(&self) -> &'a Road {
        self.road
    }

    /// The models.
    pub fn models(&self) -> &'a [ModelSpec] {
        self.models
    }

    /// The vehicles now, by lane then front first.
    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }

    /// Counters so far.
    pub fn stats(&self) -> Stats {
        self.stats
    }

    /// FNV-1a 64 over the frame counter and every vehicle's id, lane,
    /// position and speed: one number to compare runs on different builds
    /// and platforms (the no_std demo prints it).
    pub fn state_hash(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |x: u64| {
            for b in x.to_le_bytes() {
                h ^= b as u64;
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(self.frame);
        for v in &self.vehicles {
            eat(v.id);
            eat(v.lane as u64);
            eat(v.u.0 as u64);
            eat(v.v.0 as u64);
        }
        h
    }

    /// Arrivals waiting at `lane`'s entry.
    pub fn pending(&self, lane: usize) -> usize {
        self.lanes.get(lane).map_or(0, |l| l.pending.len())
    }

    /// A vehicle's front bumper in its lane's own coordinate (from the entry).
    pub fn lane_position(&self, v: &Vehicle) -> Metres {
        match v.travel {
            Travel::With => v.u,
            Travel::Against => self.lanes[v.lane as usize].length.saturating_sub(v.u),
        }
    }

    /// Advances one frame.
    pub fn step(&mut self) {
        self.step_inner(true);
    }

    fn step_inner(&mut self, events: bool) {
        let f = self.frame;
        if events {
            self.fire_events(f);
        }
        self.closures.retain(|c| c.until > f);
        if self.change_lanes() {
            self.sort();
        }
        self.follow();
        self.leave();
        self.arrive();
        self.enter();
        self.sort();
        self.frame = f.wrapping_add(1);
    }

    fn fire_events(&mut self, f: u64) {
        // Armed events first (in arming order), then the ones due now.
        let mut k = 0;
        while k < self.armed.len() {
            if self.bind(self.armed[k] as usize) {
                self.armed.remove(k);
            } else {
                k += 1;
            }
        }
        for e in 0..self.events.len() {
            if self.next_fire[e] != f {
                continue;
            }
            let ev = self.events[e];
            self.next_fire[e] = if ev.every > 0 {
                f.saturating_add(ev.every)
            } else {
                u64::MAX
            };
            self.fire(e);
        }
    }

    fn fire(&mut self, e: usize) {
        let ev = self.events[e];
        match ev.kind {
            EventKind::Resume { lane } => {
                for v in self.vehicles.iter_mut().filter(|v| v.lane == lane) {
                    v.hold = Hold::Free;
                }
            }
            EventKind::Close {
                lane,
                at_m,
                duration,
            } => {
                let c = Closure {
                    lane,
                    at: Metres::from_m(at_m),
                    until: self.frame.saturating_add(duration as u64),
                };
                if self.closures.push(c).is_err() {
                    self.stats.missed = self.stats.missed.saturating_add(1);
                }
            }
            EventKind::WrongWay {
                lane,
                model,
                leave_m,
            } => {
                let l = lane as usize;
                let model = model.unwrap_or_else(|| self.wrong_way_model(l));
                if self.lanes[l].mode == LaneMode::Open {
                    let id = self.take_id();
                    let leave = Metres::from_m(leave_m);
                    self.lanes[l].mode = LaneMode::Clearing { id, model, leave };
                } else {
                    self.stats.missed = self.stats.missed.saturating_add(1);
                }
            }
            EventKind::Stop { .. } | EventKind::Slow { .. } | EventKind::LaneChange { .. } => {
                if !self.bind(e) && self.armed.push(e as u8).is_err() {
                    self.stats.missed = self.stats.missed.saturating_add(1);
                }
            }
        }
    }

    /// A model for a wrong-way driver on `lane`: one seen driving another
    /// direction if any, else one of the lane's own.
    fn wrong_way_model(&mut self, lane: usize) -> u8 {
        let dir = self.lanes[lane].direction;
        let other = self.models.iter().filter(|m| m.direction != dir).count() as u32;
        let (want_other, n) = if other > 0 {
            (true, other)
        } else {
            (false, self.models.len() as u32)
        };
        let pick = self.rng.below(n) as usize;
        self.models
            .iter()
            .enumerate()
            .filter(|(_, m)| !want_other || m.direction != dir)
            .nth(pick)
            .map_or(0, |(i, _)| i as u8)
    }

    /// Gives event `e` to its vehicle; false when none can take it now.
    fn bind(&mut self, e: usize) -> bool {
        let ev = self.events[e];
        let (lane, at_m) = match ev.kind {
            EventKind::Stop { lane, at_m, .. }
            | EventKind::Slow { lane, at_m, .. }
            | EventKind::LaneChange { lane, at_m, .. } => (lane, at_m),
            _ => return true,
        };
        let at = Metres::from_m(at_m);
        let p = self.p;
        let jam = p.jam_gap;
        let candidate = self
            .vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.lane == lane && v.travel == Travel::With && v.u < at)
            .filter(|(_, v)| match ev.kind {
                EventKind::Stop { .. } => {
                    let room = q32_to_f32(at.saturating_sub(v.u).saturating_sub(jam).0);
                    let vf = v.v.m_per_frame();
                    !matches!(v.hold, Hold::StopAt { .. } | Hold::Stopped { .. })
                        && room >= vf * vf / (2.0 * p.max_brake)
                }
                EventKind::Slow { .. } => matches!(v.hold, Hold::Free),
                _ => v.wants.is_none() && v.shift.is_none(),
            })
            .max_by_key(|(_, v)| v.u)
            .map(|(i, _)| i);
        let Some(i) = candidate else {
            return false;
        };
        if let EventKind::Stop { .. } = ev.kind {
            // It brakes once it needs STOP_BRAKE, or is within a headway.
            let v = &self.vehicles[i];
            let room = q32_to_f32(at.saturating_sub(v.u).saturating_sub(jam).0);
            let vf = v.v.m_per_frame();
            let firm = STOP_BRAKE / (self.fps * self.fps);
            if vf * vf < 2.0 * firm * room && room > p.s0 + vf * p.t {
                return false;
            }
        }
        let v = &mut self.vehicles[i];
        match ev.kind {
            EventKind::Stop { duration, .. } => v.hold = Hold::StopAt { at, duration },
            EventKind::Slow {
                speed_kmh,
                duration,
                ..
            } => {
                v.hold = Hold::Slow {
                    speed: Speed::from_kmh(speed_kmh, self.fps),
                    left: (duration > 0).then_some(duration),
                }
            }
            EventKind::LaneChange { to, .. } => v.wants = Some(to),
            _ => {}
        }
        true
    }

    /// Commits requested lane changes whose gaps are safe; true if any did.
    fn change_lanes(&mut self) -> bool {
        let mut any = false;
        for i in 0..self.vehicles.len() {
            let v = self.vehicles[i];
            let Some(to) = v.wants else { continue };
            if v.shift.is_some() || v.travel != Travel::With {
                continue;
            }
            let tl = to as usize;
            if self.lanes[tl].mode != LaneMode::Open {
                continue;
            }
            let here = self.road.lanes()[v.lane as usize].point(v.u.m()).0;
            let u_to = Metres::from_m(self.road.lanes()[tl].project(here));
            if self.safe_in(tl, u_to, &v) {
                let w = &mut self.vehicles[i];
                w.shift = Some(Shift {
                    from: v.lane,
                    offset: v.u.saturating_sub(u_to),
                    left: self.p.shift_frames,
                    total: self.p.shift_frames,
                });
                w.lane = to;
                w.u = u_to;
                w.wants = None;
                any = true;
            }
        }
        any
    }

    /// Whether `v` fits into lane `lane` at `u`: jam gaps to the new leader
    /// and follower, and the follower need not brake harder than `b`.
    fn safe_in(&self, lane: usize, u: Metres, v: &Vehicle) -> bool {
        let p = self.p;
        let mut lead: Option<&Vehicle> = None;
        let mut follow: Option<&Vehicle> = None;
        for w in self.vehicles.iter().filter(|w| w.lane as usize == lane) {
            if w.u >= u {
                if lead.is_none_or(|l| w.u < l.u) {
                    lead = Some(w);
                }
            } else if follow.is_none_or(|f| w.u > f.u) {
                follow = Some(w);
            }
        }
        if let Some(l) = lead {
            if l.u.saturating_sub(l.length).saturating_sub(u) < p.jam_gap {
                return false;
            }
        }
        if let Some(f) = follow {
            let gap = u.saturating_sub(v.length).saturating_sub(f.u);
            if gap < p.jam_gap {
                return false;
            }
            let acc = self.idm(f.v, f.desired(), Some((gap, v.v)));
            if acc < -p.b {
                return false;
            }
        }
        true
    }

    /// IDM acceleration, m/frame², for speed `v` wanting `v0`, with an
    /// obstacle `(gap, its speed)` ahead or none.
    fn idm(&self, v: Speed, v0: Speed, obstacle: Option<(Metres, Speed)>) -> f32 {
        let inter = obstacle.map_or(0.0, |o| self.interaction(v, o));
        (self.free_road(v, v0) - inter).max(-self.p.max_brake)
    }

    /// The IDM's free-road term `a(1 − (v/v0)^δ)`; above `v0`, IIDM's
    /// braking `−b(1 − (v0/v)^δ)` towards it. The one power per step.
    #[inline]
    fn free_road(&self, v: Speed, v0: Speed) -> f32 {
        let p = &self.p;
        let (vf, v0f) = (v.m_per_frame(), v0.m_per_frame().max(1e-6));
        if vf <= v0f {
            p.a * (1.0 - M::powf(vf / v0f, p.delta))
        } else {
            -p.b * (1.0 - M::powf(v0f / vf, p.delta))
        }
    }

    /// The IDM's interaction term `a (s*/s)²` for an obstacle `gap` ahead
    /// moving at `vl`, `s* = s0 + max(0, vT + vΔv / 2√(ab))`.
    #[inline]
    fn interaction(&self, v: Speed, (gap, vl): (Metres, Speed)) -> f32 {
        let p = &self.p;
        let vf = v.m_per_frame();
        let dv = vf - vl.m_per_frame();
        let star = p.s0 + (vf * p.t + vf * dv / p.two_sqrt_ab).max(0.0);
        let s = q32_to_f32(gap.0).max(1e-3);
        p.a * (star / s) * (star / s)
    }

    /// One car-following step for every vehicle, front to back per lane.
    fn follow(&mut self) {
        let p = self.p;
        for i in 0..self.vehicles.len() {
            let v = self.vehicles[i];
            let lead = (i > 0
                && self.vehicles[i - 1].lane == v.lane
                && self.vehicles[i - 1].travel == v.travel)
                .then(|| self.vehicles[i - 1]);
            // The obstacles: leader (new position), a closure it can stop
            // for; and its own stop point.
            let vf = v.v.m_per_frame();
            // A closure binds vehicles that can still stop before it with the
            // hardest braking (a camera's view is often shorter than a
            // comfortable stop).
            let stop_dist = vf * vf / (2.0 * p.max_brake);
            let mut limit: Option<Metres> = None;
            let mut obstacles: [Option<(Metres, Speed)>; 2] = [None; 2];
            if let Some(l) = lead {
                let rear = l.u.saturating_sub(l.length);
                obstacles[0] = Some((rear.saturating_sub(v.u), l.v));
                limit = Some(rear.saturating_sub(p.min_gap));
            }
            if v.travel == Travel::With {
                let mut near: Option<Metres> = None;
                // A wrong-way driver's closure binds every vehicle before it
                // once the driver is on the lane (those that could not stop
                // were let past while it cleared).
                let mode = self.lanes[v.lane as usize].mode;
                let binding = matches!(mode, LaneMode::WrongWay { .. });
                let lane_closures = self
                    .closures
                    .iter()
                    .filter(|c| c.lane == v.lane)
                    .map(|c| (c.at, false))
                    .chain(mode.closed_at().map(|at| (at, binding)));
                // At the line too: a vehicle clamped there stays.
                for (at, must) in lane_closures.filter(|&(at, _)| at >= v.u) {
                    let gap = at.saturating_sub(v.u);
                    let can = must || q32_to_f32(gap.0) >= stop_dist;
                    if can && near.is_none_or(|n| at < n) {
                        near = Some(at);
                    }
                }
                if let Some(at) = near {
                    obstacles[1] = Some((at.saturating_sub(v.u), Speed::ZERO));
                    limit = Some(limit.map_or(at, |l| l.min(at)));
                }
            }
            // A vehicle given a stop brakes at the constant deceleration
            // that stands it a jam gap before the line: v² / 2·room.
            let stop_point = match v.hold {
                Hold::StopAt { at, .. } => Some(at.saturating_sub(p.jam_gap).max(v.u)),
                _ => None,
            };
            if let Some(sp) = stop_point {
                limit = Some(limit.map_or(sp, |l| l.min(sp)));
            }
            let mut w = v;
            match v.hold {
                Hold::Stopped { left } => {
                    w.v = Speed::ZERO;
                    w.hold = match left {
                        Some(0) | Some(1) => Hold::Free,
                        Some(n) => Hold::Stopped { left: Some(n - 1) },
                        None => Hold::Stopped { left: None },
                    };
                    w.queued = false;
                }
                _ => {
                    let v0 = v.desired();
                    // The nearest-acting obstacle is the one with the
                    // largest interaction term.
                    let inter = obstacles
                        .iter()
                        .flatten()
                        .map(|&o| self.interaction(v.v, o))
                        .fold(0.0f32, f32::max);
                    let bound = inter > 0.0;
                    let mut acc = (self.free_road(v.v, v0) - inter).max(-p.max_brake);
                    if let Some(sp) = stop_point {
                        let room = q32_to_f32(sp.saturating_sub(v.u).0);
                        let need = if room > 0.0 {
                            vf * vf / (2.0 * room)
                        } else {
                            vf
                        };
                        acc = acc.min(-need.min(vf));
                    }
                    let mut nv = Speed(v.v.0.saturating_add(q32_from_f32(acc)).max(0));
                    let mut nu = v.u.saturating_add(nv.per_frame());
                    if let Some(l) = limit {
                        if nu > l {
                            nu = l.max(v.u);
                            nv = Speed(nu.saturating_sub(v.u).0);
                        }
                    }
                    w.u = nu;
                    w.v = nv;
                    // Held up: slow, and the binding obstacle within 2 s*.
                    let nvf = nv.m_per_frame();
                    let star = p.s0 + nvf * p.t;
                    let near = obstacles
                        .iter()
                        .flatten()
                        .any(|o| q32_to_f32(o.0 .0) < 2.0 * star);
                    w.queued = bound && near && nv.0 < v0.0 / 2;
                    w.hold = match v.hold {
                        Hold::StopAt { duration, .. } => {
                            let sp = stop_point.unwrap_or(nu);
                            let close = sp.saturating_sub(nu) <= Metres::from_m(STAND_M);
                            if nv == Speed::ZERO || close {
                                w.v = Speed::ZERO;
                                Hold::Stopped {
                                    left: (duration > 0).then_some(duration),
                                }
                            } else {
                                v.hold
                            }
                        }
                        Hold::Slow {
                            speed,
                            left: Some(n),
                        } => {
                            if n <= 1 {
                                Hold::Free
                            } else {
                                Hold::Slow {
                                    speed,
                                    left: Some(n - 1),
                                }
                            }
                        }
                        h => h,
                    };
                }
            }
            if let Some(s) = w.shift {
                w.shift = (s.left > 1).then_some(Shift {
                    left: s.left - 1,
                    ..s
                });
            }
            self.vehicles[i] = w;
        }
    }

    /// Removes vehicles whose rear has passed their lane's end, and
    /// wrong-way drivers whose front has come a jam gap short of where they
    /// leave.
    fn leave(&mut self) {
        let lanes = &self.lanes;
        let jam = self.p.jam_gap;
        let before = self.vehicles.len();
        self.vehicles.retain(|v| {
            let lane = &lanes[v.lane as usize];
            match (v.travel, lane.mode.closed_at()) {
                // Its front at lane position `length − u`.
                (Travel::Against, Some(leave)) => {
                    lane.length.saturating_sub(v.u) > leave.saturating_add(jam)
                }
                _ => v.u.saturating_sub(v.length) <= lane.length,
            }
        });
        let gone = (before - self.vehicles.len()) as u64;
        self.stats.exited = self.stats.exited.saturating_add(gone);
        for (l, lane) in self.lanes.iter_mut().enumerate() {
            if matches!(lane.mode, LaneMode::WrongWay { .. })
                && !self
                    .vehicles
                    .iter()
                    .any(|v| v.lane as usize == l && v.travel == Travel::Against)
            {
                lane.mode = LaneMode::Open;
            }
        }
    }

    /// One Bernoulli arrival draw per lane with traffic.
    fn arrive(&mut self) {
        for lane in self.lanes.iter_mut() {
            if lane.threshold == 0 {
                continue;
            }
            if (self.rng.next_u32() as u64) >= lane.threshold {
                continue;
            }
            self.stats.arrivals = self.stats.arrivals.saturating_add(1);
            let model = lane.models[self.rng.below(lane.models.len() as u32) as usize];
            // Factor uniform in 1 ± spread, from 24 random bits (exact in f32).
            let r = (self.rng.next_u32() >> 8) as f32 / 16_777_216.0;
            let factor = 1.0 + self.p.spread * (2.0 * r - 1.0);
            let desired = Speed(q32_from_f32(lane.desired.m_per_frame() * factor));
            let id = self.next_id;
            self.next_id = self.next_id.saturating_add(1);
            if lane
                .pending
                .push_back(Arrival { id, model, desired })
                .is_err()
            {
                self.stats.dropped = self.stats.dropped.saturating_add(1);
            }
        }
    }

    /// Lets waiting arrivals (and wrong-way drivers) in where there is room.
    fn enter(&mut self) {
        let p = self.p;
        for l in 0..self.lanes.len() {
            let last = self
                .vehicles
                .iter()
                .rev()
                .find(|v| v.lane as usize == l && v.travel == Travel::With)
                .copied();
            // For a wrong-way driver the lane past its closure must be
            // empty, and every vehicle before it able to stop there (the
            // whole lane empty when it drives it all).
            let clear = match self.lanes[l].mode.closed_at() {
                Some(leave) => !self.vehicles.iter().any(|v| {
                    let vf = v.v.m_per_frame();
                    let room = q32_to_f32(leave.saturating_sub(v.u).0);
                    v.lane as usize == l
                        && v.travel == Travel::With
                        && (v.u > leave || room < vf * vf / (2.0 * p.max_brake))
                }),
                None => last.is_none(),
            };
            let mode = self.lanes[l].mode;
            if let LaneMode::Clearing { id, model, leave } = mode {
                if clear && !self.vehicles.is_full() {
                    let d = self.lanes[l].desired;
                    self.admit(id, l, model, d, d, Travel::Against);
                    self.lanes[l].mode = LaneMode::WrongWay { leave };
                }
            }
            // Arrivals enter an open lane, and one closed further on for a
            // wrong-way driver (they queue at the closure).
            if mode != LaneMode::Open && mode.closed_at().is_none() {
                continue;
            }
            let Some(a) = self.lanes[l].pending.front().copied() else {
                continue;
            };
            let speed = last.map_or(a.desired, |w| a.desired.min(w.v));
            if let Some(w) = last {
                let gap = q32_to_f32(w.u.saturating_sub(w.length).0);
                if gap < p.s0 + speed.m_per_frame() * p.t {
                    continue;
                }
            }
            if self.vehicles.is_full() {
                continue;
            }
            self.lanes[l].pending.pop_front();
            self.admit(a.id, l, a.model, speed, a.desired, Travel::With);
        }
    }

    /// The next serial number: arrivals and wrong-way drivers take one when
    /// they are drawn or fire (not when they enter), so both maths backends
    /// number the same vehicles alike.
    fn take_id(&mut self) -> u64 {
        let id = self.next_id;
        self.next_id = self.next_id.saturating_add(1);
        id
    }

    fn admit(&mut self, id: u64, lane: usize, model: u8, v: Speed, base: Speed, travel: Travel) {
        let length = Metres::from_m(self.models[model as usize].length_m);
        // Capacity checked by the callers.
        let _ = self.vehicles.push(Vehicle {
            id,
            model,
            lane: lane as u8,
            u: Metres::ZERO,
            v,
            travel,
            shift: None,
            base,
            hold: Hold::Free,
            wants: None,
            queued: false,
            length,
        });
        self.stats.entered = self.stats.entered.saturating_add(1);
    }

    /// Insertion sort by (lane, with its direction before against, front
    /// first, id): the order barely changes from frame to frame, so this is
    /// linear in practice.
    fn sort(&mut self) {
        let key = |v: &Vehicle| {
            let against = v.travel == Travel::Against;
            (v.lane, against, core::cmp::Reverse(v.u), v.id)
        };
        let vs = &mut self.vehicles;
        for i in 1..vs.len() {
            let mut j = i;
            while j > 0 && key(&vs[j - 1]) > key(&vs[j]) {
                vs.swap(j - 1, j);
                j -= 1;
            }
        }
    }
}

fn event_ok(e: &Event, road: &Road, models: usize) -> bool {
    let lanes = road.lanes();
    let lane = e.kind.lane() as usize;
    if lane >= lanes.len() {
        return false;
    }
    let pos_ok = |m: f32| m.is_finite() && (-MAX_VEHICLE_M..=crate::units::MAX_LANE_M).contains(&m);
    match e.kind {
        EventKind::Stop { at_m, .. } => pos_ok(at_m),
        EventKind::Slow {
            at_m, speed_kmh, ..
        } => pos_ok(at_m) && finite_pos(speed_kmh) && speed_kmh < 1000.0,
        EventKind::Resume { .. } => true,
        EventKind::Close { at_m, duration, .. } => pos_ok(at_m) && duration > 0,
        EventKind::WrongWay { model, leave_m, .. } => {
            model.is_none_or(|m| (m as usize) < models)
                && leave_m.is_finite()
                && leave_m >= 0.0
                && leave_m < lanes[lane].length().m()
        }
        EventKind::LaneChange { to, at_m, .. } => {
            (to as usize) < lanes.len()
                && to as usize != lane
                && lanes[to as usize].direction() == lanes[lane].direction()
                && pos_ok(at_m)
        }
    }
}
