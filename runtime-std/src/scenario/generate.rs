//! The generators of a `[generate]` table: the paper's four situations as
//! instances with speed events — normal traffic (seeded headways), a jam
//! (IDM car following behind a stop-and-go bottleneck), a stopped vehicle and
//! a wrong-way driver.
//!
//! How long a scenario may be, and what that costs (until the traffic
//! engine of issue 12 replaces this module with vehicles stepped frame by
//! frame):
//! - Normal traffic (also on the other lanes of `stopped` and `wrong-way`)
//!   is never compiled whole: each lane is a [`LaneTraffic`], a seeded
//!   cursor that produces its vehicles in start order as the frames reach
//!   them ([`super::Timeline`]), in constant memory. Before the first frame
//!   each lane is walked once without building anything (about 0.2 µs a
//!   vehicle), to fix the random state each lane starts from and the label
//!   ids (lane by lane, as they always were), and to find the most vehicles
//!   on screen at once. The same seed gives the same traffic, ids and bytes
//!   as the compiled form did. So that walk is bounded: the vehicles a
//!   scenario's rate and length make (expected, from the mean headway) are
//!   at most [`MAX_GENERATED_VEHICLES`]; longer runs use `--loop`.
//! - The jam's car following is simulated over the whole scenario up front
//!   (each car's track is compiled into speed events when it leaves), so it
//!   is bounded: at most [`MAX_JAM_FRAMES`]; longer jams use `--loop`.
//! - Lane geometry and which models fit a lane are computed once per
//!   vehicle (they were per generated vehicle, quadratic in path length).

use super::file::{names_to_lanes, value, Ctx, RawGenerate};
use super::lanes::{distinct_lanes, lane_geometry, LaneGeometry};
use super::rng::Lcg;
use super::timeline::{live_frames, Span};
use super::{traffic, InstanceInfo, Scenario, ScenarioError, ScenarioFault};
use crate::fixed::SourceTime;
use lanesprite_core::fixed::FRAME;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::{Instance, TimeMap, MAX_EVENTS, SPEED_ONE};
use toml::Spanned;

/// The generators a `[generate]` table can ask for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GeneratorKind {
    /// Steady traffic on every lane: seeded random headways (`rate`
    /// vehicles per second per lane) and models.
    Normal,
    /// A queue with stop-and-go waves behind a bottleneck at fraction
    /// `queue_at` of each lane's visible part that closes for `red` of every `cycle` frames
    /// from frame `from`; IDM car following, vehicles never overlap.
    Jam,
    /// Normal traffic on the other lanes; on `lane` one vehicle that stops
    /// at frame `at` at fraction `position` of the visible part of its path for `duration` frames.
    Stopped,
    /// Normal traffic on the other lanes; on `lane` one vehicle driving
    /// backwards (speed −1) from its path's end from frame `at`.
    WrongWay,
}

impl GeneratorKind {
    pub(super) fn parse(s: &str) -> Option<GeneratorKind> {
        Some(match s {
            "normal" => GeneratorKind::Normal,
            "jam" => GeneratorKind::Jam,
            "stopped" => GeneratorKind::Stopped,
            "wrong-way" | "wrong_way" => GeneratorKind::WrongWay,
            _ => return None,
        })
    }
}

/// Longest jam scenario: its car following is simulated whole before the
/// first frame (about a second and 100 MB per million frames).
pub const MAX_JAM_FRAMES: u64 = 1_000_000;

/// Most vehicles normal traffic may bring over a scenario (expected from
/// the rate, the lanes and the length): each is walked once before the
/// first frame, so this bounds the start-up (under half a second here; a
/// 10^7-frame run on the demo pack at 0.8 vehicles/s brings 0.87 M).
pub const MAX_GENERATED_VEHICLES: f64 = 2_000_000.0;

/// What the generators may cost before the first frame, checked from the
/// scenario before any walk or simulation: the vehicles normal traffic
/// brings (expected) and a jam's frames. The runtime's are
/// [`MAX_GENERATED_VEHICLES`] and [`MAX_JAM_FRAMES`] ([`Budget::default`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Budget {
    /// Most vehicles normal traffic may bring over a scenario (expected).
    pub generated_vehicles: f64,
    /// Longest jam, frames.
    pub jam_frames: u64,
}

impl Default for Budget {
    fn default() -> Budget {
        Budget {
            generated_vehicles: MAX_GENERATED_VEHICLES,
            jam_frames: MAX_JAM_FRAMES,
        }
    }
}

impl Budget {
    /// This budget divided by `k` (at least one vehicle and one frame).
    pub fn divided_by(self, k: u32) -> Budget {
        Budget {
            generated_vehicles: (self.generated_vehicles / f64::from(k.max(1))).max(1.0),
            jam_frames: (self.jam_frames / u64::from(k.max(1))).max(1),
        }
    }
}

struct Gen {
    kind: GeneratorKind,
    rate: f64,
    lanes: Vec<u16>,
    models: Vec<u16>,
}

/// Lane geometry and model fits, computed once per vehicle.
struct Lanes<'p> {
    pack: &'p ScenePack<'p>,
    geometry: Vec<Option<Option<LaneGeometry>>>,
}

impl<'p> Lanes<'p> {
    fn new(pack: &'p ScenePack<'p>) -> Lanes<'p> {
        Lanes {
            pack,
            geometry: vec![None; pack.vehicle_count()],
        }
    }

    fn geometry(&mut self, v: u16) -> Option<LaneGeometry> {
        let pack = self.pack;
        *self
            .geometry
            .get_mut(v as usize)?
            .get_or_insert_with(|| lane_geometry(pack, v))
    }

    /// The models of `gen` whose windows fit lane `l`'s perspective (as
    /// [`super::fits_lane`] decides).
    fn fitting(&mut self, gen: &Gen, l: u16) -> Vec<u16> {
        let lane = self.geometry(l);
        let mut fit = Vec::new();
        for &m in &gen.models {
            let ok = m == l
                || match (self.geometry(m), lane) {
                    (Some(a), Some(b)) => {
                        let (aa, ab) = (a.mid_size.0 * a.mid_size.1, b.mid_size.0 * b.mid_size.1);
                        aa > 0.0 && ab > 0.0 && (0.5..=2.0).contains(&(aa / ab))
                    }
                    _ => false,
                };
            if ok {
                fit.push(m);
            }
        }
        fit
    }
}

/// Largest `jam_gap_m` a scenario may ask, metres (a standing queue a
/// bus length apart is already no queue).
pub const MAX_JAM_GAP_M: f64 = 20.0;

/// Largest `headway_s` a scenario may ask, seconds.
pub const MAX_HEADWAY_S: f64 = 10.0;

/// `[generate]` on a pack with a road: the traffic engine's configuration.
/// `rate` (arrivals per second per lane), `speed_kmh` (default: each lane's
/// median observed speed), `speed_spread`, `jam_gap_m` and `headway_s`
/// (the IDM's `s0` in metres and `T` in seconds); `normal` adds no event; `jam` closes every lane
/// at `queue_at` of its observed extent for `red` of every `cycle` frames
/// from `from`; `stopped` stops the vehicle reaching `position` of `lane`'s
/// observed extent at frame `at` for `duration` frames; `wrong-way` sends a
/// wrong-way driver down `lane` at frame `at`. `lanes`/`lane` name vehicles:
/// their lanes. `events = [...]` adds engine events (docs/scenarios.md).
pub(super) fn generate_traffic(
    cx: &Ctx<'_>,
    g: &Spanned<RawGenerate>,
    basis: traffic::RoadBasis,
    sc: &Scenario,
) -> Result<traffic::TrafficScene, ScenarioError> {
    use lanesprite_traffic::{Event as TEvent, EventKind, LaneFlow};
    let r = g.get_ref();
    let Some(kind) = GeneratorKind::parse(r.kind.get_ref()) else {
        return cx.err(
            r.kind.span(),
            ScenarioFault::UnknownKind(format!(
                "{}\" (generators are \"normal\", \"jam\", \"stopped\", \"wrong-way",
                crate::text::shown(r.kind.get_ref())
            )),
        );
    };
    let nl = basis.observed.len();
    let lane_of_name = |n: &Spanned<String>| -> Result<u8, ScenarioError> {
        let v = cx.lane(n, None)?;
        basis.lane_of[v as usize].map_or_else(
            || {
                cx.err(
                    n.span(),
                    value(
                        "lane",
                        format!(
                            "\"{}\" is in no lane of the pack's road",
                            crate::text::shown(n.get_ref())
                        ),
                    ),
                )
            },
            Ok,
        )
    };
    let mut on = vec![r.lanes.is_none(); nl];
    if let Some(ls) = &r.lanes {
        for n in ls {
            on[lane_of_name(n)? as usize] = true;
        }
    }
    let rate = match &r.rate {
        Some(v) if !(v.get_ref().is_finite() && *v.get_ref() >= 0.0) => {
            return cx.err(
                v.span(),
                value("rate", "must be a number of vehicles per second >= 0"),
            )
        }
        Some(v) => *v.get_ref(),
        None => 0.5,
    };
    let speed = match &r.speed_kmh {
        Some(v) if !(v.get_ref().is_finite() && *v.get_ref() > 0.0 && *v.get_ref() < 1000.0) => {
            return cx.err(v.span(), value("speed_kmh", "must be in (0, 1000) km/h"))
        }
        Some(v) => Some(*v.get_ref()),
        None => None,
    };
    let flows: Vec<LaneFlow> = (0..nl)
        .map(|l| LaneFlow {
            rate_per_s: if on[l] { rate as f32 } else { 0.0 },
            speed_kmh: speed.unwrap_or(basis.lane_speed_kmh[l]) as f32,
        })
        .collect();
    let int = |f: &Option<Spanned<i64>>, name: &'static str, default: i64, min: i64| match f {
        Some(v) if *v.get_ref() < min => cx.err(
            v.span(),
            value(name, format!("{} is below {min}", v.get_ref())),
        ),
        Some(v) => Ok(*v.get_ref()),
        None => Ok(default),
    };
    let frac = |f: &Option<Spanned<f64>>, name: &'static str, default: f64| match f {
        Some(v) if !(0.0..=1.0).contains(v.get_ref()) => cx.err(
            v.span(),
            value(name, format!("{} is not a fraction in [0, 1]", v.get_ref())),
        ),
        Some(v) => Ok(*v.get_ref()),
        None => Ok(default),
    };
    let along = |l: usize, x: f64| {
        let (a, b) = basis.observed[l];
        (a as f64 + x * (b - a) as f64) as f32
    };
    let lane = match &r.lane {
        Some(n) => lane_of_name(n)?,
        None => (0..nl).find(|&l| on[l]).unwrap_or(0) as u8,
    };
    // A wrong-way driver leaves the road (and the lane is closed meanwhile)
    // this far before the lane's drawn part, out of view.
    let leave_default = |l: usize| (basis.drawn[l].0 - traffic::WRONG_WAY_MARGIN_M).max(0.0);
    let frames = sc.frames;
    let mut events = Vec::new();
    let mut show_at = None;
    match kind {
        GeneratorKind::Normal => {}
        GeneratorKind::Jam => {
            let q = frac(&r.queue_at, "queue_at", 0.75)?;
            let from = int(&r.from, "from", (frames / 6) as i64, 0)? as u64;
            let cycle = int(&r.cycle, "cycle", 120, 1)? as u64;
            let red = int(&r.red, "red", 70, 1)? as u32;
            for l in (0..nl).filter(|&l| on[l]) {
                events.push(TEvent {
                    at: from,
                    every: cycle,
                    kind: EventKind::Close {
                        lane: l as u8,
                        at_m: along(l, q),
                        duration: red,
                    },
                });
            }
        }
        GeneratorKind::Stopped => {
            let at = int(&r.at, "at", (frames / 4) as i64, 0)? as u64;
            let duration = int(&r.duration, "duration", frames as i64, 1)? as u32;
            let pos = frac(&r.position, "position", 0.5)?;
            events.push(TEvent {
                at,
                every: 0,
                kind: EventKind::Stop {
                    lane,
                    at_m: along(lane as usize, pos),
                    duration,
                },
            });
        }
        GeneratorKind::WrongWay => {
            let at = int(&r.at, "at", (frames / 5) as i64, 0)? as u64;
            let model = match &r.model {
                Some(m) => {
                    let v = cx.model(m)?;
                    basis.model_index(v)
                }
                None => None,
            };
            // Sent at 0 here; re-timed below so the driver shows at `at`.
            show_at = Some(at);
            events.push(TEvent {
                at: 0,
                every: 0,
                kind: EventKind::WrongWay {
                    lane,
                    model,
                    leave_m: leave_default(lane as usize),
                },
            });
        }
    }
    for e in &r.events {
        let (span, e) = (e.span(), e.get_ref());
        let bad = |what: &str| cx.err::<TEvent>(span.clone(), value("events", what.to_string()));
        let at_m = e
            .at_m
            .unwrap_or_else(|| along(e.lane as usize % nl.max(1), 0.5));
        let kind = match e.kind.as_str() {
            "stop" => EventKind::Stop { lane: e.lane, at_m, duration: e.duration },
            "slow" => EventKind::Slow {
                lane: e.lane,
                at_m,
                speed_kmh: e.speed_kmh.unwrap_or(30.0),
                duration: e.duration,
            },
            "resume" => EventKind::Resume { lane: e.lane },
            "close" => EventKind::Close { lane: e.lane, at_m, duration: e.duration.max(1) },
            "wrong-way" | "wrong_way" => EventKind::WrongWay {
                lane: e.lane,
                model: match &e.model {
                    Some(name) => match cx.pack.find(name) {
                        Some(v) => basis.model_index(v as u16),
                        None => {
                            return bad(&format!(
                                "unknown model \"{}\"",
                                crate::text::shown(name)
                            ))
                            .map(|_| unreachable!())
                        }
                    },
                    None => None,
                },
                leave_m: e.at_m.unwrap_or_else(|| leave_default(e.lane as usize % nl.max(1))),
            },
            "lane-change" | "lane_change" => match e.to {
                Some(to) => EventKind::LaneChange { lane: e.lane, to, at_m },
                None => return bad("a lane-change needs `to`").map(|_| unreachable!()),
            },
            k => {
                return cx.err(
                    span,
                    ScenarioFault::UnknownKind(format!(
                        "{}\" (events are \"stop\", \"slow\", \"resume\", \"close\", \"wrong-way\", \"lane-change",
                        crate::text::shown(k)
                    )),
                )
            }
        };
        events.push(TEvent {
            at: e.at,
            every: e.every,
            kind,
        });
    }
    let fps = fps_f64(sc.fps.unwrap_or(cx.pack.fps())) as f32;
    let mut idm = lanesprite_traffic::Idm::default();
    if let Some(v) = &r.speed_spread {
        if !(0.0..1.0).contains(v.get_ref()) {
            return cx.err(v.span(), value("speed_spread", "must be in [0, 1)"));
        }
        idm.speed_spread = *v.get_ref() as f32;
    }
    // Gaps in metres and seconds: the standing queue's bumper-to-bumper
    // gap, never below the engine's hard floor, and the time headway.
    if let Some(v) = &r.jam_gap_m {
        let (lo, x) = (f64::from(idm.min_gap_m), *v.get_ref());
        if !(lo..=MAX_JAM_GAP_M).contains(&x) {
            return cx.err(
                v.span(),
                value(
                    "jam_gap_m",
                    format!(
                        "must be in [{lo}, {MAX_JAM_GAP_M}] metres (no gap closes below {lo} m)"
                    ),
                ),
            );
        }
        idm.jam_gap_m = x as f32;
    }
    if let Some(v) = &r.headway_s {
        if !(0.0..=MAX_HEADWAY_S).contains(v.get_ref()) {
            return cx.err(
                v.span(),
                value(
                    "headway_s",
                    format!("must be in [0, {MAX_HEADWAY_S}] seconds"),
                ),
            );
        }
        idm.headway_s = *v.get_ref() as f32;
    }
    let mut scene =
        traffic::TrafficScene::new(basis, flows, events, sc.seed, fps, idm).map_err(|e| {
            ScenarioError {
                line: Some(cx.lines.line(g.span().start)),
                fault: value("generate", e.to_string()),
            }
        })?;
    if let Some(at) = show_at {
        scene.show_wrong_way_at(at);
    }
    Ok(scene)
}

pub(super) fn generate(
    cx: &Ctx<'_>,
    g: &Spanned<RawGenerate>,
    top_lanes: Option<&[u16]>,
    sc: &mut Scenario,
) -> Result<(), ScenarioError> {
    let r = g.get_ref();
    let Some(kind) = GeneratorKind::parse(r.kind.get_ref()) else {
        return cx.err(
            r.kind.span(),
            ScenarioFault::UnknownKind(format!(
                "{}\" (generators are \"normal\", \"jam\", \"stopped\", \"wrong-way",
                crate::text::shown(r.kind.get_ref())
            )),
        );
    };
    let lanes = match (&r.lanes, top_lanes) {
        (Some(l), _) => names_to_lanes(cx, l, None)?,
        (None, Some(l)) => l.to_vec(),
        (None, None) => distinct_lanes(cx.pack),
    };
    let models = match &r.models {
        Some(m) => m.iter().map(|n| cx.model(n)).collect::<Result<_, _>>()?,
        None => (0..cx.pack.vehicle_count() as u16).collect(),
    };
    let rate = match &r.rate {
        Some(v) if !(v.get_ref().is_finite() && *v.get_ref() > 0.0) => {
            return cx.err(
                v.span(),
                value("rate", "must be a positive number of vehicles per second"),
            )
        }
        Some(v) => *v.get_ref(),
        None => 0.5,
    };
    let int = |f: &Option<Spanned<i64>>, name: &'static str, default: i64, min: i64| match f {
        Some(v) if *v.get_ref() < min => cx.err(
            v.span(),
            value(name, format!("{} is below {min}", v.get_ref())),
        ),
        Some(v) => Ok(*v.get_ref()),
        None => Ok(default),
    };
    let frac = |f: &Option<Spanned<f64>>, name: &'static str, default: f64| match f {
        Some(v) if !(0.0..=1.0).contains(v.get_ref()) => cx.err(
            v.span(),
            value(
                name,
                format!("{} is not a fraction of the path in [0, 1]", v.get_ref()),
            ),
        ),
        Some(v) => Ok(*v.get_ref()),
        None => Ok(default),
    };
    let gen = Gen {
        kind,
        rate,
        lanes,
        models,
    };
    let mut rng = Lcg(sc.seed ^ 0x9e37_79b9_7f4a_7c15);
    let fps = fps_f64(sc.fps.unwrap_or(cx.pack.fps()));
    let frames = sc.frames;
    let special_lane = match &r.lane {
        Some(l) => Some(cx.lane(l, Some(&gen.lanes))?),
        None => gen.lanes.first().copied(),
    };
    let special_model = match &r.model {
        Some(m) => Some(cx.model(m)?),
        None => None,
    };
    let mut lanes = Lanes::new(cx.pack);
    // Known before any walk: how many vehicles normal traffic brings.
    if gen.kind != GeneratorKind::Jam {
        let mut expected = 0.0;
        for &l in &gen.lanes {
            if let Some(geo) = lanes.geometry(l) {
                let mean = (fps / rate).max(2.5 * geo.length);
                expected += (frames as f64 + geo.span()) / mean;
            }
        }
        let most = cx.budget.generated_vehicles;
        if expected > most {
            return cx.err(
                r.kind.span(),
                value(
                    "generate",
                    format!(
                        "{} frames at {rate} vehicles/s on {} lanes bring about {expected:.0} \
                         vehicles; at most {most} are generated \
                         (MAX_GENERATED_VEHICLES): render a shorter scenario with --loop",
                        frames,
                        gen.lanes.len()
                    ),
                ),
            );
        }
    }
    match gen.kind {
        GeneratorKind::Normal => {
            for &l in &gen.lanes {
                normal_lane(&mut lanes, &gen, l, frames, fps, &mut rng, sc);
            }
        }
        GeneratorKind::Jam => {
            let most = cx.budget.jam_frames;
            if frames > most {
                return cx.err(
                    r.kind.span(),
                    value(
                        "jam",
                        format!(
                            "a jam is simulated whole before the first frame: at most \
                             {most} frames (MAX_JAM_FRAMES), the scenario has \
                             {frames}; render a shorter jam with --loop"
                        ),
                    ),
                );
            }
            let jam = Jam {
                queue_at: frac(&r.queue_at, "queue_at", 0.75)?,
                from: int(&r.from, "from", (frames / 6) as i64, 0)? as f64,
                cycle: int(&r.cycle, "cycle", 120, 1)? as f64,
                red: int(&r.red, "red", 70, 0)? as f64,
            };
            for &l in &gen.lanes {
                jam_lane(&mut lanes, &gen, l, frames, fps, &jam, &mut rng, sc);
            }
        }
        GeneratorKind::Stopped | GeneratorKind::WrongWay => {
            let lane = special_lane.ok_or_else(|| ScenarioError {
                line: Some(cx.lines.line(g.span().start)),
                fault: value("lanes", "there is no lane to use"),
            })?;
            for &l in gen.lanes.iter().filter(|&&l| l != lane) {
                normal_lane(&mut lanes, &gen, l, frames, fps, &mut rng, sc);
            }
            let model = special_model.unwrap_or(lane);
            let Some(geo) = lanes.geometry(lane) else {
                return cx.err(g.span(), value("lane", "has no drawable path"));
            };
            let path = path_times(cx.pack, lane);
            if gen.kind == GeneratorKind::Stopped {
                let at = int(&r.at, "at", (frames / 4) as i64, 0)?;
                let duration = int(&r.duration, "duration", frames as i64, 1)?;
                let pos = frac(&r.position, "position", 0.5)?;
                // At frame `at` the vehicle is at `pos` of the visible path.
                let t_at = geo.visible.0 + pos * (geo.visible.1 - geo.visible.0);
                let s = at as f64 - (t_at - geo.path.0);
                let start = s.max(0.0).ceil();
                let t0 = geo.path.0 + (start - s);
                let mut ev = vec![(at as u64, 0)];
                if (at + duration) < frames as i64 {
                    ev.push(((at + duration) as u64, SPEED_ONE));
                }
                let (inst, span) =
                    gen_instance(model, lane, start as u64, t0, SPEED_ONE, &ev, path);
                sc.push(inst, InstanceInfo::default(), span);
            } else {
                let at = int(&r.at, "at", (frames / 5) as i64, 0)?;
                let (inst, span) =
                    gen_instance(model, lane, at as u64, geo.path.1, -SPEED_ONE, &[], path);
                sc.push(inst, InstanceInfo::default(), span);
            }
        }
    }
    Ok(())
}

fn fps_f64(fps: (u32, u32)) -> f64 {
    fps.0 as f64 / fps.1.max(1) as f64
}

/// Lane `l`'s drawable path as Q16 source times (what the core draws).
fn path_times(pack: &ScenePack<'_>, l: u16) -> (i64, i64) {
    pack.vehicle(l as usize).map_or((0, -1), |m| m.path_times())
}

/// An instance from float times, and its live span.
fn gen_instance(
    model: u16,
    lane: u16,
    start: u64,
    t0: f64,
    speed: i32,
    events: &[(u64, i32)],
    path: (i64, i64),
) -> (Instance, Option<Span>) {
    // Generated events are ordered and at most MAX_EVENTS by construction.
    let t0 = SourceTime::from_frames(t0).map_or(0, |t| t.0);
    let (time, events) = match TimeMap::new(start, t0, speed, events) {
        Ok(t) => (t, events),
        Err(_) => (
            TimeMap::new(start, t0, speed, &[]).unwrap_or_else(|_| TimeMap::constant(start, t0)),
            &[][..],
        ),
    };
    (
        Instance {
            model,
            lane,
            time,
            offset: (0, 0),
            placed: None,
        },
        live_frames(start, t0, speed, events, path),
    )
}

fn pick_model(fit: &[u16], lane: u16, rng: &mut Lcg) -> u16 {
    if fit.is_empty() {
        return lane;
    }
    fit[((rng.next_f64() * fit.len() as f64) as usize).min(fit.len() - 1)]
}

/// Exponential headways of mean `fps / rate` frames, never below two and a
/// half vehicle lengths, so speed-1 traffic on a lane never overlaps.
fn headway(geo: &LaneGeometry, rate: f64, fps: f64, rng: &mut Lcg) -> f64 {
    super::cost::headway();
    let min = 2.5 * geo.length;
    let mean = (fps / rate).max(min);
    min - (mean - min) * (1.0 - rng.next_f64()).max(1e-12).ln()
}

/// Normal traffic on lane `lane`: added to `sc` as a [`LaneTraffic`] (not
/// compiled); `rng` is left as the whole lane's traffic leaves it.
fn normal_lane(
    lanes: &mut Lanes<'_>,
    gen: &Gen,
    lane: u16,
    frames: u64,
    fps: f64,
    rng: &mut Lcg,
    sc: &mut Scenario,
) {
    let Some(geo) = lanes.geometry(lane) else {
        return;
    };
    let mut t = LaneTraffic {
        lane,
        geo,
        fit: lanes.fitting(gen, lane),
        rate: gen.rate,
        fps,
        frames,
        rng: rng.clone(),
        path: path_times(lanes.pack, lane),
        first_id: 0,
        count: 0,
    };
    // The counting walk: how many vehicles, and the random state after them.
    let mut c = t.cursor();
    let mut count = 0;
    while c.step().is_some() {
        count += 1;
    }
    *rng = c.rng;
    t.count = count;
    sc.push_traffic(t);
}

/// Normal traffic on one lane, produced vehicle by vehicle in start order
/// by a seeded cursor instead of compiled whole: exponential headways
/// (never below two and a half vehicle lengths), models that fit the lane,
/// each vehicle from the path's start at speed 1 (the first ones already on
/// their way at frame 0). Label ids run `first_id..first_id + count`.
#[derive(Clone, Debug)]
pub struct LaneTraffic {
    lane: u16,
    geo: LaneGeometry,
    /// Models that fit the lane (its own one when none does).
    fit: Vec<u16>,
    rate: f64,
    fps: f64,
    frames: u64,
    /// The generator's random state where this lane's traffic begins.
    rng: Lcg,
    /// The lane's drawable path, Q16 source times.
    path: (i64, i64),
    /// Label id of the lane's first vehicle.
    pub(crate) first_id: usize,
    /// Vehicles on the lane over the whole scenario.
    pub(crate) count: usize,
}

/// A vehicle a [`LaneCursor`] produced: its label id, instance and live span.
#[derive(Debug)]
pub struct Produced {
    /// Label id.
    pub id: usize,
    /// The instance.
    pub instance: Instance,
    /// First live frame.
    pub first: u64,
    /// Last live frame.
    pub last: u64,
}

/// Walks a [`LaneTraffic`] from its start.
#[derive(Clone, Debug)]
pub struct LaneCursor<'a> {
    t: &'a LaneTraffic,
    rng: Lcg,
    /// Output frame at which the next vehicle enters the path (fractional).
    s: f64,
    /// Vehicles produced so far.
    k: usize,
}

impl LaneTraffic {
    /// A cursor at the lane's first vehicle.
    pub fn cursor(&self) -> LaneCursor<'_> {
        let mut rng = self.rng.clone();
        // Start one path length early so the lane is already busy at frame 0.
        let r = rng.next_f64();
        let s = -self.geo.span() + r * headway(&self.geo, self.rate, self.fps, &mut rng);
        LaneCursor {
            t: self,
            rng,
            s,
            k: 0,
        }
    }

    /// The live spans of the lane's vehicles, in start order.
    pub(crate) fn spans(&self) -> impl Iterator<Item = Span> + '_ {
        let mut c = self.cursor();
        std::iter::from_fn(move || {
            let (_, start, t0) = c.step()?;
            live_frames(start, t0, SPEED_ONE, &[], self.path)
        })
    }
}

impl LaneCursor<'_> {
    /// The next vehicle's model, start frame and Q16 source time there,
    /// drawing exactly what the compiled generator drew.
    fn step(&mut self) -> Option<(u16, u64, i64)> {
        let t = self.t;
        while self.s < t.frames as f64 {
            let model = pick_model(&t.fit, t.lane, &mut self.rng);
            let start = self.s.max(0.0).ceil();
            let t0 = t.geo.path.0 + (start - self.s);
            self.s += headway(&t.geo, t.rate, t.fps, &mut self.rng);
            if t0 <= t.geo.path.1 {
                let t0 = SourceTime::from_frames(t0).map_or(0, |q| q.0);
                self.k += 1;
                return Some((model, start as u64, t0));
            }
        }
        None
    }
}

impl Iterator for LaneCursor<'_> {
    type Item = Produced;

    fn next(&mut self) -> Option<Produced> {
        loop {
            let (model, start, t0) = self.step()?;
            let id = self.t.first_id + self.k - 1;
            // A vehicle that is never on its path (rounding at the path's
            // end) keeps its id but is not drawn.
            let Some((first, last)) = live_frames(start, t0, SPEED_ONE, &[], self.t.path) else {
                continue;
            };
            return Some(Produced {
                id,
                instance: Instance {
                    model,
                    lane: self.t.lane,
                    time: TimeMap::constant(start, t0),
                    offset: (0, 0),
                    placed: None,
                },
                first,
                last: last.unwrap_or(u64::MAX),
            });
        }
    }
}

struct Jam {
    queue_at: f64,
    from: f64,
    cycle: f64,
    red: f64,
}

/// One simulated vehicle of the jam: its track per output frame.
struct Car {
    model: u16,
    /// Output frame of its first position.
    first: i64,
    /// Path position (source frames) per output frame from `first`.
    x: Vec<f64>,
    /// Speed per output frame from `first`.
    v: Vec<f64>,
}

/// IDM parameters in path units: source frames and output frames.
const IDM_A: f64 = 0.05;
const IDM_B: f64 = 0.1;
const IDM_DELTA: i32 = 4;

#[allow(clippy::too_many_arguments)]
fn jam_lane(
    lanes: &mut Lanes<'_>,
    gen: &Gen,
    lane: u16,
    frames: u64,
    fps: f64,
    jam: &Jam,
    rng: &mut Lcg,
    sc: &mut Scenario,
) {
    let Some(geo) = lanes.geometry(lane) else {
        return;
    };
    let fit = lanes.fitting(gen, lane);
    let path = path_times(lanes.pack, lane);
    let len = geo.length;
    let s0 = 0.6 * len; // standstill gap of the model
    let hard = 0.4 * len; // gap never violated, whatever the model says
    let headway_t = 0.8 * len;
    let v0 = 1.0;
    let xb = geo.visible.0 + jam.queue_at * (geo.visible.1 - geo.visible.0);
    let warm = (geo.span() * 1.5).ceil() as i64;
    let mut arrivals = std::collections::VecDeque::new();
    let mut t = -(warm as f64);
    while t < frames as f64 {
        arrivals.push_back(t);
        t += headway(&geo, gen.rate, fps, rng);
    }
    // The cars on the lane, front to back (no overtaking: they leave in the
    // order they came, and each is compiled and freed as it leaves, so ids
    // stay in arrival order and memory holds only the cars on the lane).
    let mut active: std::collections::VecDeque<Car> = std::collections::VecDeque::new();
    let last = |c: &Car| (c.x[c.x.len() - 1], c.v[c.v.len() - 1]);
    for f in -warm..frames as i64 {
        let ff = f as f64;
        let red = ff >= jam.from && (ff - jam.from).rem_euclid(jam.cycle) < jam.red;
        // Step the cars on the lane, front first.
        let mut leader: Option<(f64, f64)> = None; // new position, speed
        for car in active.iter_mut() {
            let (x, v) = last(car);
            let mut gap_lead: Option<(f64, f64)> = leader.map(|(lx, lv)| (lx - x - len, lv));
            if red && x < xb {
                // The stop line, unless too close to stop comfortably (amber).
                let s = xb - x;
                if s > v * v / (2.0 * IDM_B) {
                    let cand = (s, 0.0);
                    gap_lead = match gap_lead {
                        Some(g) if g.0 < cand.0 => Some(g),
                        _ => Some(cand),
                    };
                }
            }
            let mut acc = IDM_A * (1.0 - (v / v0).powi(IDM_DELTA));
            if let Some((s, lv)) = gap_lead {
                let star =
                    s0 + (v * headway_t + v * (v - lv) / (2.0 * (IDM_A * IDM_B).sqrt())).max(0.0);
                acc -= IDM_A * (star / s.max(0.01)).powi(2);
            }
            let mut nv = (v + acc).clamp(0.0, v0);
            let mut nx = x + nv;
            if let Some((lx, _)) = leader {
                let limit = lx - len - hard;
                if nx > limit {
                    nx = limit.max(x);
                    nv = nx - x;
                }
            }
            car.x.push(nx);
            car.v.push(nv);
            leader = Some((nx, nv));
        }
        // Cars well past the path's end leave (the front ones).
        while active
            .front()
            .is_some_and(|c| last(c).0 >= geo.path.1 + 4.0 * len)
        {
            if let Some(car) = active.pop_front() {
                push_track(sc, &car, frames, &geo, lane, len, path);
            }
        }
        // Let the next car in when it is due and there is room.
        if arrivals.front().is_some_and(|&a| a <= ff) {
            let room = active
                .back()
                .is_none_or(|c| last(c).0 - geo.path.0 >= len + s0 + headway_t);
            if room {
                arrivals.pop_front();
                let v = active.back().map_or(v0, |c| last(c).1);
                active.push_back(Car {
                    model: pick_model(&fit, lane, rng),
                    first: f,
                    x: vec![geo.path.0],
                    v: vec![v],
                });
            }
        }
    }
    for car in active {
        push_track(sc, &car, frames, &geo, lane, len, path);
    }
}

/// A car's compiled track into `sc` (when it is on the path in the run).
fn push_track(
    sc: &mut Scenario,
    car: &Car,
    frames: u64,
    geo: &LaneGeometry,
    lane: u16,
    len: f64,
    path: (i64, i64),
) {
    if let Some((inst, info, span)) = compile_track(car, frames, geo, lane, len, path) {
        sc.push(inst, info, span);
    }
}

/// Piecewise-linear fit of a simulated track from output frame 0 on, within
/// a tolerance of a fraction of a vehicle length (widened until it fits in
/// the core's [`MAX_EVENTS`]).
fn compile_track(
    car: &Car,
    frames: u64,
    geo: &LaneGeometry,
    lane: u16,
    len: f64,
    path: (i64, i64),
) -> Option<(Instance, InstanceInfo, Option<Span>)> {
    let skip = (-car.first).max(0) as usize;
    let start = car.first.max(0) as u64;
    let xs: Vec<f64> = car.x.iter().skip(skip).copied().collect();
    let vs: Vec<f64> = car.v.iter().skip(skip).copied().collect();
    // Only what is on the path matters; stop fitting once past its end.
    let end = xs
        .iter()
        .position(|&x| x > geo.path.1)
        .map_or(xs.len(), |i| i + 1)
        .min((frames - start.min(frames)) as usize);
    if end == 0 || xs[0] > geo.path.1 {
        return None;
    }
    let xq: Vec<i64> = xs[..end]
        .iter()
        .map(|&x| SourceTime::from_frames(x).map_or(0, |t| t.0))
        .collect();
    let mut tol = 0.12 * len;
    let segs = loop {
        let segs = fit_segments(&xq, (tol * FRAME as f64) as i64);
        if segs.len() <= MAX_EVENTS + 1 || tol > geo.span() {
            break segs;
        }
        tol *= 1.5;
    };
    let events: Vec<(u64, i32)> = segs
        .iter()
        .skip(1)
        .take(MAX_EVENTS)
        .map(|&(k, s)| (start + k as u64, s))
        .collect();
    let speed = segs.first().map_or(SPEED_ONE, |s| s.1);
    let time = TimeMap::new(start, xq[0], speed, &events).ok()?;
    let span = live_frames(start, xq[0], speed, &events, path);
    let mut queued = Vec::new();
    let mut run: Option<u64> = None;
    for (k, &v) in vs[..end].iter().enumerate() {
        let f = start + k as u64;
        match (v < 0.5, run) {
            (true, None) => run = Some(f),
            (false, Some(a)) => {
                queued.push(a..f);
                run = None;
            }
            _ => {}
        }
    }
    if let Some(a) = run {
        queued.push(a..start + end as u64);
    }
    Some((
        Instance {
            model: car.model,
            lane,
            time,
            offset: (0, 0),
            placed: None,
        },
        InstanceInfo { queued },
        span,
    ))
}

/// Frames a fitted segment must span before it may be fitted as standing
/// still (shorter ones are slow moves, kept smooth).
const STILL_FRAMES: i64 = 8;

/// Greedy segments `(first index, Q16 speed)` following `xq` (Q16 times per
/// frame) within `tol`, each starting where the previous one ends as the
/// core computes it (quantised speeds, no drift). Linear time: the feasible
/// speeds of a segment narrow to an interval as it grows ("swing door").
fn fit_segments(xq: &[i64], tol: i64) -> Vec<(usize, i32)> {
    let mut segs = Vec::new();
    let mut a = 0usize;
    let mut ta = xq[0];
    if xq.len() < 2 {
        segs.push((0, 0));
        return segs;
    }
    while a + 1 < xq.len() {
        let (mut lo, mut hi) = (i64::MIN, i64::MAX);
        let mut best = (a + 1, speed_between(ta, xq[a + 1], 1));
        for (b, &xb) in xq.iter().enumerate().skip(a + 1) {
            let n = (b - a) as i64;
            let l = (xb - tol - ta).div_euclid(n) + i64::from((xb - tol - ta).rem_euclid(n) != 0);
            let h = (xb + tol - ta).div_euclid(n);
            let (nl, nh) = (lo.max(l), hi.min(h));
            if nl > nh {
                break;
            }
            (lo, hi) = (nl, nh);
            // Standing still when the tolerance allows it over at least
            // `STILL_FRAMES` frames: a queued vehicle then stops exactly (no
            // creep of a few 1/65536 frames), which is also what lets the
            // still cache serve it.
            let s = if n >= STILL_FRAMES && lo <= 0 && 0 <= hi {
                0
            } else {
                (speed_between(ta, xb, n) as i64).clamp(lo, hi)
            };
            best = (b, s.clamp(i32::MIN as i64, i32::MAX as i64) as i32);
        }
        segs.push((a, best.1));
        ta += best.1 as i64 * (best.0 - a) as i64;
        a = best.0;
    }
    segs
}

fn speed_between(t0: i64, t1: i64, n: i64) -> i32 {
    let d = t1 - t0;
    let s = if d >= 0 {
        (d + n / 2) / n
    } else {
        -((-d + n / 2) / n)
    };
    s.clamp(-(32 * SPEED_ONE as i64), 32 * SPEED_ONE as i64) as i32
}
