//! The generators of a `[generate]` table: the paper's four situations as
//! instances with speed events — normal traffic (seeded headways), a jam
//! (IDM car following behind a stop-and-go bottleneck), a stopped vehicle and
//! a wrong-way driver.

use super::file::{names_to_lanes, value, Ctx, RawGenerate};
use super::lanes::{distinct_lanes, fits_lane, lane_geometry, LaneGeometry};
use super::rng::Lcg;
use super::{traffic, InstanceInfo, Scenario, ScenarioError, ScenarioFault};
use crate::fixed::SourceTime;
use crate::text::line_of;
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

struct Gen {
    kind: GeneratorKind,
    rate: f64,
    lanes: Vec<u16>,
    models: Vec<u16>,
}

/// `[generate]` on a pack with a road: the traffic engine's configuration.
/// `rate` (arrivals per second per lane), `speed_kmh` (default: each lane's
/// median observed speed); `normal` adds no event; `jam` closes every lane
/// at `queue_at` of its observed extent for `red` of every `cycle` frames
/// from `from`; `stopped` stops the vehicle reaching `position` of `lane`'s
/// observed extent at frame `at` for `duration` frames; `wrong-way` sends a
/// wrong-way driver down `lane` at frame `at`. `lanes`/`lane` name vehicles:
/// their lanes. `events = [...]` adds engine events (docs/scenarios.md).
pub(super) fn generate_traffic(
    cx: &Ctx<'_, '_>,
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
                r.kind.get_ref()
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
                        format!("\"{}\" is in no lane of the pack's road", n.get_ref()),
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
    let frames = sc.frames;
    let mut events = Vec::new();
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
            events.push(TEvent {
                at,
                every: 0,
                kind: EventKind::WrongWay { lane, model },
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
                        None => return bad(&format!("unknown model \"{name}\"")).map(|_| unreachable!()),
                    },
                    None => None,
                },
            },
            "lane-change" | "lane_change" => match e.to {
                Some(to) => EventKind::LaneChange { lane: e.lane, to, at_m },
                None => return bad("a lane-change needs `to`").map(|_| unreachable!()),
            },
            k => {
                return cx.err(
                    span,
                    ScenarioFault::UnknownKind(format!(
                        "{k}\" (events are \"stop\", \"slow\", \"resume\", \"close\", \"wrong-way\", \"lane-change"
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
    let spread = match &r.speed_spread {
        Some(v) if !(0.0..1.0).contains(v.get_ref()) => {
            return cx.err(v.span(), value("speed_spread", "must be in [0, 1)"))
        }
        Some(v) => Some(*v.get_ref() as f32),
        None => None,
    };
    traffic::TrafficScene::new(basis, flows, events, sc.seed, fps, spread).map_err(|e| {
        ScenarioError {
            line: Some(line_of(cx.text, g.span().start)),
            fault: value("generate", e.to_string()),
        }
    })
}

pub(super) fn generate(
    cx: &Ctx<'_, '_>,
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
                r.kind.get_ref()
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
    let mut out = Vec::new();
    match gen.kind {
        GeneratorKind::Normal => {
            for &l in &gen.lanes {
                normal_lane(cx.pack, &gen, l, frames, fps, &mut rng, &mut out);
            }
        }
        GeneratorKind::Jam => {
            let jam = Jam {
                queue_at: frac(&r.queue_at, "queue_at", 0.75)?,
                from: int(&r.from, "from", (frames / 6) as i64, 0)? as f64,
                cycle: int(&r.cycle, "cycle", 120, 1)? as f64,
                red: int(&r.red, "red", 70, 0)? as f64,
            };
            for &l in &gen.lanes {
                jam_lane(cx.pack, &gen, l, frames, fps, &jam, &mut rng, &mut out);
            }
        }
        GeneratorKind::Stopped | GeneratorKind::WrongWay => {
            let lane = special_lane.ok_or_else(|| ScenarioError {
                line: Some(line_of(cx.text, g.span().start)),
                fault: value("lanes", "there is no lane to use"),
            })?;
            for &l in gen.lanes.iter().filter(|&&l| l != lane) {
                normal_lane(cx.pack, &gen, l, frames, fps, &mut rng, &mut out);
            }
            let model = special_model.unwrap_or(lane);
            let Some(geo) = lane_geometry(cx.pack, lane) else {
                return cx.err(g.span(), value("lane", "has no drawable path"));
            };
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
                out.push(gen_instance(model, lane, start as u64, t0, SPEED_ONE, &ev));
            } else {
                let at = int(&r.at, "at", (frames / 5) as i64, 0)?;
                out.push(gen_instance(
                    model,
                    lane,
                    at as u64,
                    geo.path.1,
                    -SPEED_ONE,
                    &[],
                ));
            }
        }
    }
    for (inst, info) in out {
        sc.instances.push(inst);
        sc.info.push(info);
    }
    Ok(())
}

fn fps_f64(fps: (u32, u32)) -> f64 {
    fps.0 as f64 / fps.1.max(1) as f64
}

fn gen_instance(
    model: u16,
    lane: u16,
    start: u64,
    t0: f64,
    speed: i32,
    events: &[(u64, i32)],
) -> (Instance, InstanceInfo) {
    // Generated events are ordered and at most MAX_EVENTS by construction.
    let t0 = SourceTime::from_frames(t0).map_or(0, |t| t.0);
    let time = TimeMap::new(start, t0, speed, events)
        .or_else(|_| TimeMap::new(start, t0, speed, &[]))
        .unwrap_or_else(|_| TimeMap::constant(start, t0));
    (
        Instance {
            model,
            lane,
            time,
            offset: (0, 0),
            placed: None,
        },
        InstanceInfo::default(),
    )
}

fn pick_model(pack: &ScenePack<'_>, gen: &Gen, lane: u16, rng: &mut Lcg) -> u16 {
    let fit: Vec<u16> = gen
        .models
        .iter()
        .copied()
        .filter(|&m| fits_lane(pack, m, lane))
        .collect();
    if fit.is_empty() {
        return lane;
    }
    fit[((rng.next_f64() * fit.len() as f64) as usize).min(fit.len() - 1)]
}

/// Exponential headways of mean `fps / rate` frames, never below two and a
/// half vehicle lengths, so speed-1 traffic on a lane never overlaps.
fn headway(geo: &LaneGeometry, gen: &Gen, fps: f64, rng: &mut Lcg) -> f64 {
    let min = 2.5 * geo.length;
    let mean = (fps / gen.rate).max(min);
    min - (mean - min) * (1.0 - rng.next_f64()).max(1e-12).ln()
}

fn normal_lane(
    pack: &ScenePack<'_>,
    gen: &Gen,
    lane: u16,
    frames: u64,
    fps: f64,
    rng: &mut Lcg,
    out: &mut Vec<(Instance, InstanceInfo)>,
) {
    let Some(geo) = lane_geometry(pack, lane) else {
        return;
    };
    // Start one path length early so the lane is already busy at frame 0.
    let mut s = -geo.span() + rng.next_f64() * headway(&geo, gen, fps, rng);
    while s < frames as f64 {
        let model = pick_model(pack, gen, lane, rng);
        let start = s.max(0.0).ceil();
        let t0 = geo.path.0 + (start - s);
        if t0 <= geo.path.1 {
            out.push(gen_instance(model, lane, start as u64, t0, SPEED_ONE, &[]));
        }
        s += headway(&geo, gen, fps, rng);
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
    pack: &ScenePack<'_>,
    gen: &Gen,
    lane: u16,
    frames: u64,
    fps: f64,
    jam: &Jam,
    rng: &mut Lcg,
    out: &mut Vec<(Instance, InstanceInfo)>,
) {
    let Some(geo) = lane_geometry(pack, lane) else {
        return;
    };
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
        t += headway(&geo, gen, fps, rng);
    }
    let mut cars: Vec<Car> = Vec::new();
    let mut active: Vec<usize> = Vec::new(); // front to back
    for f in -warm..frames as i64 {
        let ff = f as f64;
        let red = ff >= jam.from && (ff - jam.from).rem_euclid(jam.cycle) < jam.red;
        // Step the cars on the lane, front first.
        let mut leader: Option<(f64, f64)> = None; // new position, speed
        for &c in &active {
            let car = &cars[c];
            let (x, v) = (car.x[car.x.len() - 1], car.v[car.v.len() - 1]);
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
            let car = &mut cars[c];
            car.x.push(nx);
            car.v.push(nv);
            leader = Some((nx, nv));
        }
        // Drop cars well past the path's end.
        active.retain(|&c| cars[c].x[cars[c].x.len() - 1] < geo.path.1 + 4.0 * len);
        // Let the next car in when it is due and there is room.
        if arrivals.front().is_some_and(|&a| a <= ff) {
            let room = active.last().is_none_or(|&c| {
                cars[c].x[cars[c].x.len() - 1] - geo.path.0 >= len + s0 + headway_t
            });
            if room {
                arrivals.pop_front();
                let v = active
                    .last()
                    .map_or(v0, |&c| cars[c].v[cars[c].v.len() - 1]);
                cars.push(Car {
                    model: pick_model(pack, gen, lane, rng),
                    first: f,
                    x: vec![geo.path.0],
                    v: vec![v],
                });
                active.push(cars.len() - 1);
            }
        }
    }
    for car in &cars {
        if let Some(c) = compile_track(car, frames, &geo, lane, len) {
            out.push(c);
        }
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
) -> Option<(Instance, InstanceInfo)> {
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
