//! Scenarios on a pack with a road: the TOML becomes the traffic engine's
//! configuration ([`TrafficScene`]), and [`TrafficRun::frame`] steps the
//! engine once per output frame and places its vehicles (bounded work per
//! frame, however long the scenario).
//!
//! Where a vehicle is drawn, and whether, is the engine's
//! ([`lanesprite_traffic::draw`]): the body anchor on the footprint's point
//! nearest the camera, the model's window at the observed scale nearest
//! the road's there, drawn only within [`SCALE_EXTENSION`] of the observed
//! scales and within the lane's observed extent widened by
//! [`EXTENT_EXTENSION`]. This module builds each model's look from the pack
//! and turns the drawn windows into the core's instances.

use crate::analysis::road::body_anchor_core;
use lanesprite_core::fixed::FRAME;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::{Instance, Placed, TimeMap};
use lanesprite_core::trajectory::Window;
use lanesprite_traffic::draw::{across_scale, window as drawn_window, Look, Seen};
use lanesprite_traffic::view::place;
use lanesprite_traffic::{
    Config, Event, Homography, Idm, LaneFlow, LaneSpec, ModelSpec, Road, Status, Traffic,
};

/// Most vehicles the engine drives at once (its default capacity): with the
/// scenario's own instances, what a frame may have to draw.
pub const ENGINE_VEHICLES: usize = 128;

/// The engine as the runtime runs it: exact maths, [`ENGINE_VEHICLES`].
type Engine<'a> = Traffic<'a, lanesprite_traffic::math::Libm, ENGINE_VEHICLES>;

/// How far beyond the observed scales a model may be drawn: a factor.
pub const SCALE_EXTENSION: f64 = 1.25;

/// How far beyond a lane's observed extent vehicles are drawn, as a
/// fraction of the lane's length at each end.
pub const EXTENT_EXTENSION: f64 = 0.1;

/// Metres the engine's lanes reach back before the pack's lane (where
/// arrivals settle to their speeds and gaps before they come into view) and
/// on past its end.
pub const LEAD_IN_M: f32 = 250.0;

/// Metres the engine's lanes reach past the pack's lane's exit.
pub const LEAD_OUT_M: f32 = 50.0;

/// How far before a lane's drawn part a wrong-way driver leaves the road
/// (and the lane is closed while it drives it), metres: out of view, so it
/// drives the whole visible lane and the queue it holds up stands unseen.
pub const WRONG_WAY_MARGIN_M: f32 = 10.0;

/// The longest a dry run looks for a wrong-way driver to come into view,
/// frames ([`TrafficScene::show_wrong_way_at`]).
pub const MAX_SHOW_DELAY: u64 = 20_000;

/// A body's length over its width, for the engine's model lengths (the
/// camera shows widths reliably, lengths not).
pub const LENGTH_PER_WIDTH: f64 = 2.5;

/// Where model `m` was seen: per observed frame its across-scale (px/m),
/// the frame, and its window size.
#[derive(Clone, Debug)]
struct ModelRef {
    pack_index: u16,
    anchor: [f64; 2],
    /// Observed frames, sorted by scale.
    seen: Vec<Seen>,
}

/// What a traffic vehicle's label adds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoadLabel {
    /// Engine serial number.
    pub id: u64,
    /// Lane index (the pack's road section).
    pub lane: u8,
    /// Front bumper, metres along the lane from its entry.
    pub distance_m: f64,
    /// Speed, km/h.
    pub speed_kmh: f64,
    /// Body length bumper to bumper, metres (the engine's; not a CSV
    /// column: gaps between labelled vehicles need it).
    pub length_m: f64,
    /// What it is doing.
    pub status: Status,
}

/// A scenario's traffic on the pack's road, ready to run.
#[derive(Clone, Debug)]
pub struct TrafficScene {
    road: Road,
    flows: Vec<LaneFlow>,
    models: Vec<ModelSpec>,
    refs: Vec<ModelRef>,
    events: Vec<Event>,
    drawn: Vec<(f32, f32)>,
    /// Seed of the engine.
    pub seed: u64,
    /// Frames per second.
    pub fps: f32,
    /// Car following.
    pub idm: Idm,
    /// Frames stepped before output frame 0 so the road is busy and its
    /// occupancy settled ([`Traffic::warm_up_settled`] in windows of
    /// [`TrafficScene::warm_up_window`]; at most [`MAX_WARM_UP`]).
    pub warm_up: u64,
    /// The warm-up's window: 1.5 × the longest lane at the slowest flow's
    /// speed, in frames (at most [`MAX_WARM_UP`]).
    pub warm_up_window: u64,
    /// Frames stepped after the warm-up and before output frame 0 with the
    /// events running (event times count from their start): so an event
    /// that takes the road long to show can be sent before the output starts.
    pub lead: u64,
}

/// Most engine steps of the warm-up (before output frame 0 and at each
/// restart of a `--loop`): one window of 1.5 × the longest lane at the
/// slowest flow's speed is 540 000 steps for a 100 m lane at 1 km/h and
/// 1000 fps, 40 s before the first frame. Capped, such a road is not yet
/// full at frame 0. The demo pack at 0.8 arrivals/s settles in 6 000 to
/// 8 500 steps (docs/performance.md).
pub const MAX_WARM_UP: u64 = 20_000;

/// The road, lanes and models of `pack`, or `None` when it has no road.
pub struct RoadBasis {
    /// The engine's road.
    pub road: Road,
    /// Per engine model, the pack vehicle and where it was seen.
    models: Vec<ModelSpec>,
    refs: Vec<ModelRef>,
    /// Lanes' observed extents, lane metres.
    pub observed: Vec<(f32, f32)>,
    /// Lanes' drawn extents (observed, widened by [`EXTENT_EXTENSION`] of
    /// the pack lane's length at each end), lane metres.
    pub drawn: Vec<(f32, f32)>,
    /// Median observed speed per lane, km/h (90 when unknown).
    pub lane_speed_kmh: Vec<f64>,
    /// Lane of each pack vehicle, if any.
    pub lane_of: Vec<Option<u8>>,
}

impl RoadBasis {
    /// The engine model index of pack vehicle `v` (`None`: in no lane).
    pub fn model_index(&self, v: u16) -> Option<u8> {
        self.refs
            .iter()
            .position(|r| r.pack_index == v)
            .map(|i| i as u8)
    }

    /// Builds the engine's view of `pack`'s road section.
    pub fn of(pack: &ScenePack<'_>) -> Option<RoadBasis> {
        let rs = pack.road()?;
        let fps = pack.fps().0 as f64 / pack.fps().1.max(1) as f64;
        let h = Homography::from_road_to_image(rs.homography()).ok()?;
        let mut points: Vec<Vec<[f32; 2]>> = Vec::new();
        let mut dirs = Vec::new();
        let mut observed = Vec::new();
        let mut lane_of = vec![None; pack.vehicle_count()];
        for i in 0..rs.lane_count() {
            let lane = rs.lane(i)?;
            let mut pts: Vec<[f32; 2]> = (0..lane.point_count()).map(|k| lane.point(k)).collect();
            let unit = |a: [f32; 2], b: [f32; 2]| {
                let n = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2))
                    .sqrt()
                    .max(1e-6);
                [(b[0] - a[0]) / n, (b[1] - a[1]) / n]
            };
            let n = pts.len();
            let (d0, d1) = (unit(pts[0], pts[1]), unit(pts[n - 2], pts[n - 1]));
            pts[0] = [pts[0][0] - d0[0] * LEAD_IN_M, pts[0][1] - d0[1] * LEAD_IN_M];
            pts[n - 1] = [
                pts[n - 1][0] + d1[0] * LEAD_OUT_M,
                pts[n - 1][1] + d1[1] * LEAD_OUT_M,
            ];
            points.push(pts);
            dirs.push(lane.direction());
            let (o0, o1) = lane.observed();
            observed.push((o0 + LEAD_IN_M, o1 + LEAD_IN_M));
            for m in 0..lane.member_count() {
                lane_of[lane.member(m) as usize] = Some(i as u8);
            }
        }
        let specs: Vec<LaneSpec<'_>> = points
            .iter()
            .zip(&dirs)
            .map(|(p, &d)| LaneSpec {
                points: p,
                direction: d,
            })
            .collect();
        let road = Road::new(&specs, h).ok()?;
        let drawn = road
            .lanes()
            .iter()
            .zip(&observed)
            .map(|(l, &(o0, o1))| {
                let ext = EXTENT_EXTENSION as f32 * (l.length().m() - LEAD_IN_M - LEAD_OUT_M);
                (o0 - ext, o1 + ext)
            })
            .collect();
        let mut models = Vec::new();
        let mut refs = Vec::new();
        let mut speeds: Vec<Vec<f64>> = vec![Vec::new(); dirs.len()];
        for v in 0..pack.vehicle_count() {
            let Some(lane) = lane_of[v] else { continue };
            let Some(m) = pack.vehicle(v) else { continue };
            if models.len() >= lanesprite_traffic::config::MAX_MODELS {
                break;
            }
            let anchor = body_anchor_core(&m);
            let (o0, o1) = m.observed();
            let mut seen = Vec::new();
            let mut widths = Vec::new();
            let mut first_last: Option<([f32; 2], [f32; 2])> = None;
            for t in o0..=o1 {
                let Some(w) = m.trajectory().window(t * FRAME) else {
                    continue;
                };
                let px = |q: i32| q as f64 / 65536.0;
                let (ww, wh) = (px(w.x1) - px(w.x0), px(w.y1) - px(w.y0));
                let a = [px(w.x0) + anchor[0] * ww, px(w.y0) + anchor[1] * wh];
                let Some(p) = h.to_road([a[0] as f32, a[1] as f32]) else {
                    continue;
                };
                let Some(k) = across_scale(&h, p) else {
                    continue;
                };
                seen.push(Seen {
                    scale: k,
                    frame: t,
                    w: ww,
                    h: wh,
                });
                widths.push(anchor[2] * ww / k);
                first_last = Some(match first_last {
                    None => (p, p),
                    Some((f, _)) => (f, p),
                });
            }
            if seen.len() < 2 {
                continue;
            }
            if let Some((f, l)) = first_last {
                let d = (((l[0] - f[0]).powi(2) + (l[1] - f[1]).powi(2)) as f64).sqrt();
                speeds[lane as usize].push(d / (o1 - o0).max(1) as f64 * fps * 3.6);
            }
            seen.sort_by(|a, b| a.scale.total_cmp(&b.scale));
            widths.sort_by(f64::total_cmp);
            let width = widths[widths.len() / 2].clamp(1.0, 3.0);
            models.push(ModelSpec {
                length_m: (width * LENGTH_PER_WIDTH) as f32,
                width_m: width as f32,
                direction: dirs[lane as usize],
            });
            refs.push(ModelRef {
                pack_index: v as u16,
                anchor: [anchor[0], anchor[1]],
                seen,
            });
        }
        if models.is_empty() {
            return None;
        }
        let lane_speed_kmh = speeds
            .iter_mut()
            .map(|s| {
                s.sort_by(f64::total_cmp);
                s.get(s.len() / 2).copied().unwrap_or(90.0)
            })
            .collect();
        Some(RoadBasis {
            road,
            models,
            refs,
            observed,
            drawn,
            lane_speed_kmh,
            lane_of,
        })
    }
}

impl TrafficScene {
    /// The scene from `basis` with per-lane flows, events, seed, fps and
    /// car following `idm` (checked here, with the rest of the engine's
    /// configuration).
    pub fn new(
        basis: RoadBasis,
        flows: Vec<LaneFlow>,
        events: Vec<Event>,
        seed: u64,
        fps: f32,
        idm: Idm,
    ) -> Result<TrafficScene, lanesprite_traffic::ConfigError> {
        let lane_lengths: Vec<f32> = basis.road.lanes().iter().map(|l| l.length().m()).collect();
        let slowest = flows
            .iter()
            .map(|f| f.speed_kmh)
            .fold(f32::MAX, f32::min)
            .max(1.0);
        let longest = lane_lengths.iter().copied().fold(0.0, f32::max);
        let mut scene = TrafficScene {
            road: basis.road,
            flows,
            models: basis.models,
            refs: basis.refs,
            events,
            drawn: basis.drawn,
            seed,
            fps,
            idm,
            warm_up: 0,
            warm_up_window: ((1.5 * longest / (slowest / 3.6) * fps) as u64).min(MAX_WARM_UP),
            lead: 0,
        };
        // Validate now: the run cannot fail later. The warm-up's length is
        // found once, here; every run (and restart) steps exactly as many.
        let steps = {
            let mut t: Engine<'_> = Traffic::new(&scene.road, &scene.config())?;
            t.warm_up_settled(scene.warm_up_window, MAX_WARM_UP)
        };
        scene.warm_up = steps;
        Ok(scene)
    }

    /// Re-times the (first, one-off) wrong-way event so that its driver
    /// comes into view, in a drawn part of its lane, at output frame `at`:
    /// it has to wait until the vehicles past its closure have left the
    /// lane and then drive in from the lane's exit, which a dry run of the
    /// engine measures (at most [`MAX_SHOW_DELAY`] frames). When that takes
    /// longer than `at` the event is sent before output frame 0 (in
    /// [`TrafficScene::lead`]), and every other event moves with the output
    /// frames. The frame the driver comes into view, or `None` (event times
    /// unchanged) when there is no such event or it never shows.
    pub fn show_wrong_way_at(&mut self, at: u64) -> Option<u64> {
        let i = self.events.iter().position(|e| {
            e.every == 0 && matches!(e.kind, lanesprite_traffic::EventKind::WrongWay { .. })
        })?;
        let mut dry = self.clone();
        dry.lead = 0;
        dry.events[i].at = 0;
        let delay = dry.first_wrong_way_in_view()?;
        let lead = delay.saturating_sub(at);
        for (k, e) in self.events.iter_mut().enumerate() {
            e.at = if k == i {
                (at + lead) - delay
            } else {
                e.at.saturating_add(lead)
            };
        }
        self.lead = lead;
        Some(at)
    }

    /// Output frames (of a run without lead) until a wrong-way driver is
    /// drawn: placed exactly as [`TrafficRun::frame`] places it.
    fn first_wrong_way_in_view(&self) -> Option<u64> {
        let mut run = self.run();
        (0..MAX_SHOW_DELAY).find(|&f| {
            let (_, labels) = run.frame(f);
            labels.iter().any(|l| l.status == Status::WrongWay)
        })
    }

    fn config(&self) -> Config<'_> {
        Config {
            fps: self.fps,
            seed: self.seed,
            idm: self.idm,
            flows: &self.flows,
            models: &self.models,
            events: &self.events,
        }
    }

    /// A run from output frame 0 (after the warm-up).
    pub fn run(&self) -> TrafficRun<'_> {
        let mut engine: Engine<'_> = match Traffic::new(&self.road, &self.config()) {
            Ok(t) => t,
            Err(_) => unreachable!("validated in TrafficScene::new"),
        };
        engine.warm_up(self.warm_up);
        for _ in 0..self.lead {
            engine.step();
        }
        TrafficRun {
            scene: self,
            start: engine.clone(),
            engine,
            earlier: Demand::default(),
            instances: Vec::new(),
            labels: Vec::new(),
        }
    }
}

/// A running engine and this frame's instances.
pub struct TrafficRun<'a> {
    scene: &'a TrafficScene,
    /// The engine before output frame 0 (warmed up, lead stepped): a
    /// restart (a `--loop`, a jump back) copies it instead of warming up
    /// again.
    start: Engine<'a>,
    engine: Engine<'a>,
    /// Arrivals of the output run before the last restart.
    earlier: Demand,
    instances: Vec<Instance>,
    labels: Vec<RoadLabel>,
}

/// Arrivals of an output run (warm-up and lead excluded): how many the
/// flows drew, and how many found their lane's entry queue full and were
/// never let in (the rate asked for is above what the lane carries).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Demand {
    /// Arrivals drawn.
    pub arrivals: u64,
    /// Arrivals dropped at a full entry.
    pub dropped: u64,
}

impl Demand {
    fn between(from: &Engine<'_>, to: &Engine<'_>) -> Demand {
        let (a, b) = (from.stats(), to.stats());
        Demand {
            arrivals: b.arrivals.saturating_sub(a.arrivals),
            dropped: b.dropped.saturating_sub(a.dropped),
        }
    }
}

impl<'a> TrafficRun<'a> {
    /// The arrivals of the output frames so far (every loop of a `--loop`).
    pub fn demand(&self) -> Demand {
        let run = Demand::between(&self.start, &self.engine);
        Demand {
            arrivals: self.earlier.arrivals.saturating_add(run.arrivals),
            dropped: self.earlier.dropped.saturating_add(run.dropped),
        }
    }

    /// The engine, at the frame [`TrafficRun::frame`] last placed (every
    /// vehicle, drawn or not: for checks against the labels).
    pub fn engine(&self) -> &Traffic<'a> {
        &self.engine
    }

    /// Steps to output frame `f` (forwards one step a frame; a jump back
    /// restarts, a jump ahead steps through) and places the vehicles; the
    /// instances and their labels, parallel.
    pub fn frame(&mut self, f: u64) -> (&[Instance], &[RoadLabel]) {
        let f_engine = f.saturating_add(self.scene.lead);
        if f_engine + 1 < self.engine.frame() {
            let run = Demand::between(&self.start, &self.engine);
            self.earlier.arrivals = self.earlier.arrivals.saturating_add(run.arrivals);
            self.earlier.dropped = self.earlier.dropped.saturating_add(run.dropped);
            self.engine = self.start.clone();
        }
        while self.engine.frame() <= f_engine {
            self.engine.step();
        }
        self.instances.clear();
        self.labels.clear();
        let sc = self.scene;
        let h = *self.engine.road().homography();
        for v in self.engine.vehicles() {
            let r = &sc.refs[v.model as usize];
            let pl = place(&self.engine, v);
            let look = Look {
                anchor: r.anchor,
                seen: &r.seen,
            };
            let Some(d) = drawn_window(&h, &pl, &look, sc.drawn[v.lane as usize], SCALE_EXTENSION)
            else {
                continue;
            };
            let q = |v: f64| {
                (v * 65536.0)
                    .round()
                    .clamp(-(1 << 30) as f64, (1 << 30) as f64) as i32
            };
            let window = Window {
                x0: q(d.x0),
                y0: q(d.y0),
                x1: q(d.x0 + d.w),
                y1: q(d.y0 + d.h),
            };
            let model_time = d.frame * FRAME;
            self.instances.push(Instance {
                model: r.pack_index,
                lane: r.pack_index,
                time: TimeMap::constant(f, model_time),
                offset: (0, 0),
                placed: Some(Placed { window, model_time }),
            });
            self.labels.push(RoadLabel {
                id: v.id,
                lane: v.lane,
                distance_m: pl.s_m as f64,
                speed_kmh: v.v.kmh(sc.fps) as f64,
                length_m: v.length().m() as f64,
                status: v.status(),
            });
        }
        (&self.instances, &self.labels)
    }
}
