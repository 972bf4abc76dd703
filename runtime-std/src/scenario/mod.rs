//! Scenario files: TOML → the core's [`Instance`]s (piecewise-linear time
//! maps), plus the generators of the paper's four situations.
//!
//! The minimal form of DESIGN.md always works:
//!
//! ```toml
//! frames = 300
//! seed = 1
//! [[instance]]
//! model = "car-1"     # appearance: a vehicle name from the pack
//! lane = "car-1"      # whose trajectory it follows (default: its own)
//! start = 0           # output frame at which it appears
//! t0 = 12.0           # source time at `start` (default: the lane's first path frame)
//! speed = 1.0         # source frames per output frame
//! offset = [0, 0]     # pixels (floats allowed)
//! events = [ { at = 100, speed = 0.0 }, { at = 160, kind = "reverse" } ]
//! ```
//!
//! Event kinds: plain `{ at, speed }`; `stop` (speed 0); `slow` (needs
//! `speed`); `resume` (back to the instance's base speed); `reverse` (minus
//! the base speed, or minus `speed` when given).
//!
//! A `[generate]` table adds generated traffic (see [`GeneratorKind`]):
//! `normal` (seeded random headways and models), `jam` (an IDM car-following
//! model stepped per output frame behind a stop-and-go bottleneck, compiled
//! into speed events), `stopped` (one vehicle stops) and `wrong-way` (one
//! vehicle drives its lane backwards). Lanes are named by vehicles; `lanes =
//! [...]` (top level or in `[generate]`) lists which ones generators use,
//! by default one per distinct path of the pack. A generator puts a model on a
//! lane only when the model's windows are similar in size to the lane's own.
//!
//! Every error is one [`ScenarioError`] whose [`ScenarioError::line`] comes
//! from the TOML spans, so the CLI prints `file:line: fault`.

use rng::Lcg;
pub mod rng;
pub mod traffic;

use lanesprite_core::fixed::Time;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::{Instance, TimeMap, TimeMapError, MAX_EVENTS, SPEED_ONE};
use serde::Deserialize;
use std::fmt;
use std::ops::Range;
use toml::Spanned;

/// A compiled scenario: what to render and for how long.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Output length in frames.
    pub frames: u64,
    /// Output frame rate, when the scenario sets one (else the pack's).
    pub fps: Option<(u32, u32)>,
    /// The seed generators used.
    pub seed: u64,
    /// The instances, in file order then generated order (label id = index + 1).
    pub instances: Vec<Instance>,
    /// What the labels need to know per instance, parallel to `instances`.
    pub info: Vec<InstanceInfo>,
    /// Generated traffic on the pack's road, stepped per frame by the
    /// traffic engine (packs with a road section; else `None` and the
    /// generators compile into `instances`).
    pub traffic: Option<traffic::TrafficScene>,
}

/// Per-instance facts the core's time map does not carry.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct InstanceInfo {
    /// Output frame ranges in which the car-following model has the vehicle
    /// queued (slowed below half speed or stopped behind another).
    pub queued: Vec<Range<u64>>,
}

impl InstanceInfo {
    /// Whether the vehicle is queued at output frame `f`.
    pub fn is_queued(&self, f: u64) -> bool {
        self.queued.iter().any(|r| r.contains(&f))
    }
}

/// What is wrong with a scenario file.
#[derive(Clone, Debug, PartialEq)]
pub enum ScenarioFault {
    /// The TOML does not parse or has a field of the wrong type or name.
    Syntax(String),
    /// A model name the pack does not have.
    UnknownModel {
        /// The name in the file.
        name: String,
        /// The pack's vehicle names.
        known: Vec<String>,
    },
    /// A lane name the pack (or the scenario's `lanes` list) does not have.
    UnknownLane {
        /// The name in the file.
        name: String,
        /// The lanes that exist.
        known: Vec<String>,
    },
    /// `frames` is zero or negative.
    Frames(i64),
    /// An event before the instance's start or before the previous event.
    EventOrder {
        /// Its output frame.
        at: i64,
        /// The frame it must not precede.
        after: i64,
    },
    /// A field with an impossible value.
    Value {
        /// Which field.
        field: &'static str,
        /// What is wrong.
        what: String,
    },
    /// More speed changes than the core stores per instance.
    TooManyEvents(usize),
    /// An event or generator kind that does not exist.
    UnknownKind(String),
}

impl fmt::Display for ScenarioFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioFault::Syntax(m) => write!(f, "{m}"),
            ScenarioFault::UnknownModel { name, known } => {
                write!(f, "unknown model \"{name}\" (the pack has {})", list(known))
            }
            ScenarioFault::UnknownLane { name, known } => {
                write!(f, "unknown lane \"{name}\" (lanes are {})", list(known))
            }
            ScenarioFault::Frames(n) => write!(f, "frames = {n}: must be at least 1"),
            ScenarioFault::EventOrder { at, after } => write!(
                f,
                "event at frame {at} is out of order (must be at or after frame {after})"
            ),
            ScenarioFault::Value { field, what } => write!(f, "{field}: {what}"),
            ScenarioFault::TooManyEvents(n) => {
                write!(f, "{n} events, at most {MAX_EVENTS} per instance")
            }
            ScenarioFault::UnknownKind(k) => write!(f, "unknown kind \"{k}\""),
        }
    }
}

fn list(names: &[String]) -> String {
    const SHOWN: usize = 6;
    let mut s = names
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join(", ");
    if names.len() > SHOWN {
        s.push_str(", ...");
    }
    if s.is_empty() {
        s.push_str("no vehicles");
    }
    s
}

/// A scenario fault and the 1-based line it is on (when known).
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// 1-based line in the file.
    pub line: Option<usize>,
    /// What is wrong.
    pub fault: ScenarioFault,
}

impl ScenarioError {
    /// The one-line message naming `file` and the line: `jam.toml:7: unknown model ...`.
    pub fn message(&self, file: &str) -> String {
        match self.line {
            Some(l) => format!("{file}:{l}: {}", self.fault),
            None => format!("{file}: {}", self.fault),
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.fault),
            None => write!(f, "{}", self.fault),
        }
    }
}

impl std::error::Error for ScenarioError {}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    frames: Option<Spanned<i64>>,
    seed: Option<u64>,
    fps: Option<Spanned<f64>>,
    lanes: Option<Vec<Spanned<String>>>,
    #[serde(default)]
    instance: Vec<RawInstance>,
    generate: Option<Spanned<RawGenerate>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInstance {
    model: Spanned<String>,
    lane: Option<Spanned<String>>,
    start: Option<Spanned<i64>>,
    t0: Option<Spanned<f64>>,
    speed: Option<Spanned<f64>>,
    offset: Option<Spanned<[f64; 2]>>,
    #[serde(default)]
    events: Vec<Spanned<RawEvent>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvent {
    at: i64,
    speed: Option<f64>,
    kind: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGenerate {
    kind: Spanned<String>,
    rate: Option<Spanned<f64>>,
    lanes: Option<Vec<Spanned<String>>>,
    models: Option<Vec<Spanned<String>>>,
    lane: Option<Spanned<String>>,
    model: Option<Spanned<String>>,
    at: Option<Spanned<i64>>,
    duration: Option<Spanned<i64>>,
    position: Option<Spanned<f64>>,
    queue_at: Option<Spanned<f64>>,
    from: Option<Spanned<i64>>,
    cycle: Option<Spanned<i64>>,
    red: Option<Spanned<i64>>,
    speed_kmh: Option<Spanned<f64>>,
    speed_spread: Option<Spanned<f64>>,
    #[serde(default)]
    events: Vec<Spanned<RawTrafficEvent>>,
}

/// An engine event in `[generate] events = [...]` (packs with a road).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTrafficEvent {
    kind: String,
    at: u64,
    #[serde(default)]
    every: u64,
    lane: u8,
    to: Option<u8>,
    at_m: Option<f32>,
    #[serde(default)]
    duration: u32,
    speed_kmh: Option<f32>,
    model: Option<String>,
}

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
    fn parse(s: &str) -> Option<GeneratorKind> {
        Some(match s {
            "normal" => GeneratorKind::Normal,
            "jam" => GeneratorKind::Jam,
            "stopped" => GeneratorKind::Stopped,
            "wrong-way" | "wrong_way" => GeneratorKind::WrongWay,
            _ => return None,
        })
    }
}

/// Line (1-based) of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

struct Ctx<'t, 'p> {
    text: &'t str,
    pack: &'p ScenePack<'p>,
    names: Vec<String>,
}

impl Ctx<'_, '_> {
    fn err<T>(&self, span: Range<usize>, fault: ScenarioFault) -> Result<T, ScenarioError> {
        Err(ScenarioError {
            line: Some(line_of(self.text, span.start)),
            fault,
        })
    }

    fn model(&self, name: &Spanned<String>) -> Result<u16, ScenarioError> {
        match self.pack.find(name.get_ref()) {
            Some(v) => Ok(v as u16),
            None => self.err(
                name.span(),
                ScenarioFault::UnknownModel {
                    name: name.get_ref().clone(),
                    known: self.names.clone(),
                },
            ),
        }
    }

    fn lane(&self, name: &Spanned<String>, lanes: Option<&[u16]>) -> Result<u16, ScenarioError> {
        let found = self.pack.find(name.get_ref()).map(|v| v as u16);
        match (found, lanes) {
            (Some(v), None) => Ok(v),
            (Some(v), Some(l)) if l.contains(&v) => Ok(v),
            _ => {
                let known = match lanes {
                    Some(l) => l.iter().map(|&v| self.names[v as usize].clone()).collect(),
                    None => self.names.clone(),
                };
                self.err(
                    name.span(),
                    ScenarioFault::UnknownLane {
                        name: name.get_ref().clone(),
                        known,
                    },
                )
            }
        }
    }
}

/// Q15.16 from a float, rounded; `None` when not finite or out of range.
fn q16(v: f64) -> Option<i32> {
    let r = (v * 65536.0).round();
    (r.is_finite() && r.abs() < i32::MAX as f64).then_some(r as i32)
}

/// [`Time`] (Q47.16 frames) from float frames, rounded.
fn time_of(frames: f64) -> Option<Time> {
    let r = (frames * 65536.0).round();
    (r.is_finite() && r.abs() < (1u64 << 60) as f64).then_some(r as Time)
}

/// The built-in `replay` scenario: every vehicle on its own trajectory at its
/// original times; output frame `f` is input frame `f`, for the pack's
/// `source_frames`.
pub fn replay(pack: &ScenePack<'_>) -> Scenario {
    let n = pack.vehicle_count() as u16;
    Scenario {
        frames: u64::from(pack.source_frames()).max(1),
        fps: None,
        seed: 0,
        instances: (0..n).map(|v| Instance::replay(v, 0, 0)).collect(),
        info: vec![InstanceInfo::default(); n as usize],
        traffic: None,
    }
}

/// Compiles scenario TOML `text` against `pack`.
pub fn parse(text: &str, pack: &ScenePack<'_>) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError {
        line: e.span().map(|s| line_of(text, s.start)),
        fault: ScenarioFault::Syntax(one_line(e.message())),
    })?;
    let cx = Ctx {
        text,
        pack,
        names: (0..pack.vehicle_count())
            .map(|v| {
                pack.vehicle(v)
                    .map_or(String::new(), |m| m.name().to_string())
            })
            .collect(),
    };
    let frames = match &raw.frames {
        Some(f) if *f.get_ref() < 1 => {
            return cx.err(f.span(), ScenarioFault::Frames(*f.get_ref()))
        }
        Some(f) => *f.get_ref() as u64,
        None => u64::from(pack.source_frames()).max(1),
    };
    let fps = match &raw.fps {
        Some(f) => {
            let v = *f.get_ref();
            if !(v.is_finite() && v > 0.0 && v <= 1000.0) {
                return cx.err(
                    f.span(),
                    ScenarioFault::Value {
                        field: "fps",
                        what: format!("{v} is not a frame rate in (0, 1000]"),
                    },
                );
            }
            Some(fps_ratio(v))
        }
        None => None,
    };
    let seed = raw.seed.unwrap_or(1);
    let lanes = match &raw.lanes {
        Some(l) => Some(names_to_lanes(&cx, l, None)?),
        None => None,
    };

    let mut sc = Scenario {
        frames,
        fps,
        seed,
        instances: Vec::new(),
        info: Vec::new(),
        traffic: None,
    };
    for ri in &raw.instance {
        let inst = compile_instance(&cx, ri, lanes.as_deref())?;
        sc.instances.push(inst);
        sc.info.push(InstanceInfo::default());
    }
    if let Some(g) = &raw.generate {
        match traffic::RoadBasis::of(pack) {
            Some(basis) => sc.traffic = Some(generate_traffic(&cx, g, basis, &sc)?),
            None => generate(&cx, g, lanes.as_deref(), &mut sc)?,
        }
    }
    Ok(sc)
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

/// A frame rate as a ratio: integers exactly, else millihertz.
fn fps_ratio(v: f64) -> (u32, u32) {
    if (v - v.round()).abs() < 1e-9 {
        (v.round() as u32, 1)
    } else if (v * 1001.0 / 1000.0 - (v * 1001.0 / 1000.0).round()).abs() < 1e-3 {
        ((v * 1001.0 / 1000.0).round() as u32 * 1000, 1001)
    } else {
        ((v * 1000.0).round() as u32, 1000)
    }
}

fn names_to_lanes(
    cx: &Ctx<'_, '_>,
    names: &[Spanned<String>],
    within: Option<&[u16]>,
) -> Result<Vec<u16>, ScenarioError> {
    names.iter().map(|n| cx.lane(n, within)).collect()
}

fn compile_instance(
    cx: &Ctx<'_, '_>,
    ri: &RawInstance,
    lanes: Option<&[u16]>,
) -> Result<Instance, ScenarioError> {
    let model = cx.model(&ri.model)?;
    let lane = match &ri.lane {
        Some(l) => cx.lane(l, lanes)?,
        None => model,
    };
    let start = match &ri.start {
        Some(s) if *s.get_ref() < 0 => {
            return cx.err(
                s.span(),
                ScenarioFault::Value {
                    field: "start",
                    what: format!("{} is negative", s.get_ref()),
                },
            )
        }
        Some(s) => *s.get_ref(),
        None => 0,
    };
    let lane_model = cx.pack.vehicle(lane as usize);
    let t0 = match &ri.t0 {
        Some(t) => match time_of(*t.get_ref()) {
            Some(t) => t,
            None => return cx.err(t.span(), value("t0", "is not a finite frame time")),
        },
        None => lane_model.map_or(0, |m| m.path_times().0),
    };
    let speed_f = ri.speed.as_ref().map_or(1.0, |s| *s.get_ref());
    let speed = match q16(speed_f) {
        Some(s) => s,
        None => {
            let span = ri.speed.as_ref().map_or(ri.model.span(), |s| s.span());
            return cx.err(span, value("speed", "is not a finite speed"));
        }
    };
    let offset = match &ri.offset {
        Some(o) => {
            let [dx, dy] = *o.get_ref();
            match (q16(dx), q16(dy)) {
                (Some(x), Some(y)) => (x, y),
                _ => return cx.err(o.span(), value("offset", "is not a finite pixel offset")),
            }
        }
        None => (0, 0),
    };
    let mut events = Vec::new();
    let mut prev = start;
    for ev in &ri.events {
        let e = ev.get_ref();
        if e.at < prev {
            return cx.err(
                ev.span(),
                ScenarioFault::EventOrder {
                    at: e.at,
                    after: prev,
                },
            );
        }
        prev = e.at;
        let sp = match (e.kind.as_deref(), e.speed) {
            (None, Some(s)) | (Some("slow"), Some(s)) | (Some("speed"), Some(s)) => s,
            (None, None) | (Some("slow"), None) => {
                return cx.err(ev.span(), value("event", "needs a speed (or a kind)"))
            }
            (Some("stop"), _) => 0.0,
            (Some("resume"), _) => speed_f,
            (Some("reverse"), s) => -s.unwrap_or(speed_f).abs(),
            (Some(k), _) => return cx.err(ev.span(), ScenarioFault::UnknownKind(k.into())),
        };
        let Some(q) = q16(sp) else {
            return cx.err(ev.span(), value("speed", "is not a finite speed"));
        };
        events.push((e.at as u64, q));
    }
    let time = TimeMap::new(start as u64, t0, speed, &events).map_err(|e| match e {
        TimeMapError::TooManyEvents => ScenarioError {
            line: Some(line_of(cx.text, ri.model.span().start)),
            fault: ScenarioFault::TooManyEvents(events.len()),
        },
        other => ScenarioError {
            line: Some(line_of(cx.text, ri.model.span().start)),
            fault: value("events", other.to_string()),
        },
    })?;
    Ok(Instance {
        model,
        lane,
        time,
        offset,
        placed: None,
    })
}

fn value(field: &'static str, what: impl Into<String>) -> ScenarioFault {
    ScenarioFault::Value {
        field,
        what: what.into(),
    }
}

// ---------------------------------------------------------------- geometry

/// A lane's geometry in float pixels and source frames, for the generators.
#[derive(Clone, Copy, Debug)]
pub struct LaneGeometry {
    /// The vehicle whose trajectory the lane is.
    pub vehicle: u16,
    /// First and last drawable source frame.
    pub path: (f64, f64),
    /// A vehicle length on this lane in source frames (how long the window
    /// takes to move by its own extent along the motion).
    pub length: f64,
    /// Window size `(w, h)` in pixels halfway along the path.
    pub mid_size: (f64, f64),
    /// First and last source frame whose window centre is inside the frame
    /// (the path when it never is): where positions along the lane refer to.
    pub visible: (f64, f64),
}

impl LaneGeometry {
    /// Path length in source frames.
    pub fn span(&self) -> f64 {
        self.path.1 - self.path.0
    }
}

/// The window of vehicle `v`'s trajectory at source frame `t`, float pixels.
pub fn window_at(pack: &ScenePack<'_>, v: u16, t: f64) -> Option<[f64; 4]> {
    let m = pack.vehicle(v as usize)?;
    let w = m.trajectory().window(time_of(t)?)?;
    let px = |q: i32| q as f64 / 65536.0;
    Some([px(w.x0), px(w.y0), px(w.x1), px(w.y1)])
}

/// The geometry of the lane of vehicle `v`.
pub fn lane_geometry(pack: &ScenePack<'_>, v: u16) -> Option<LaneGeometry> {
    let m = pack.vehicle(v as usize)?;
    let (p0, p1) = m.path();
    let (p0, p1) = (p0 as f64, p1 as f64);
    let mid = 0.5 * (p0 + p1);
    let w = window_at(pack, v, mid)?;
    let (a, b) = (
        window_at(pack, v, mid - 1.0)?,
        window_at(pack, v, mid + 1.0)?,
    );
    let centre = |w: &[f64; 4]| (0.5 * (w[0] + w[2]), 0.5 * (w[1] + w[3]));
    let (ca, cb) = (centre(&a), centre(&b));
    let (dx, dy) = ((cb.0 - ca.0) / 2.0, (cb.1 - ca.1) / 2.0);
    let speed = (dx * dx + dy * dy).sqrt();
    let (ww, wh) = (w[2] - w[0], w[3] - w[1]);
    let length = if speed > 1e-6 {
        ((dx.abs() * ww + dy.abs() * wh) / speed) / speed
    } else {
        p1 - p0
    };
    let (fw, fh) = (pack.width() as f64, pack.height() as f64);
    let inside: Vec<f64> = (p0 as i64..=p1 as i64)
        .map(|t| t as f64)
        .filter(|&t| {
            window_at(pack, v, t).is_some_and(|w| {
                let (cx, cy) = centre(&w);
                (0.0..fw).contains(&cx) && (0.0..fh).contains(&cy)
            })
        })
        .collect();
    let visible = match (inside.first(), inside.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        _ => (p0, p1),
    };
    Some(LaneGeometry {
        vehicle: v,
        visible,
        path: (p0, p1),
        length: length.clamp(1.0, (p1 - p0).max(1.0)),
        mid_size: (ww, wh),
    })
}

/// One lane per distinct path: a vehicle whose windows at a quarter, half
/// and three quarters of its path lie within half a window of an earlier
/// vehicle's at the same fractions drives the same lane and is left out.
pub fn distinct_lanes(pack: &ScenePack<'_>) -> Vec<u16> {
    let samples = |v: u16| -> Option<Vec<[f64; 4]>> {
        let g = lane_geometry(pack, v)?;
        [0.25, 0.5, 0.75]
            .iter()
            .map(|f| window_at(pack, v, g.path.0 + f * g.span()))
            .collect()
    };
    let mut kept: Vec<(u16, Vec<[f64; 4]>)> = Vec::new();
    for v in 0..pack.vehicle_count() as u16 {
        let Some(s) = samples(v) else { continue };
        let same = kept.iter().any(|(_, k)| {
            k.iter().zip(&s).all(|(a, b)| {
                let (cax, cay) = (0.5 * (a[0] + a[2]), 0.5 * (a[1] + a[3]));
                let (cbx, cby) = (0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3]));
                (cax - cbx).abs() < 0.5 * (a[2] - a[0]).max(b[2] - b[0])
                    && (cay - cby).abs() < 0.5 * (a[3] - a[1]).max(b[3] - b[1])
            })
        });
        if !same {
            kept.push((v, s));
        }
    }
    kept.into_iter().map(|(v, _)| v).collect()
}

/// Whether model `m`'s windows are similar in size to lane `l`'s (area
/// within a factor of two halfway along both paths): perspective fits.
pub fn fits_lane(pack: &ScenePack<'_>, m: u16, l: u16) -> bool {
    if m == l {
        return true;
    }
    match (lane_geometry(pack, m), lane_geometry(pack, l)) {
        (Some(a), Some(b)) => {
            let (aa, ab) = (a.mid_size.0 * a.mid_size.1, b.mid_size.0 * b.mid_size.1);
            aa > 0.0 && ab > 0.0 && (0.5..=2.0).contains(&(aa / ab))
        }
        _ => false,
    }
}

// ---------------------------------------------------------------- generators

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
fn generate_traffic(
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

fn generate(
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
    let t0 = time_of(t0).unwrap_or(0);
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
    let xq: Vec<i64> = xs[..end].iter().map(|&x| time_of(x).unwrap_or(0)).collect();
    let mut tol = 0.12 * len;
    let segs = loop {
        let segs = fit_segments(&xq, (tol * 65536.0) as i64);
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

/// Reads and compiles the scenario `path` (`replay` is built in); errors are
/// one line `file:line: fault`, exit status 2.
pub fn load(path: &str, pack: &ScenePack<'_>) -> Result<Scenario, crate::cli::error::CliError> {
    if path == "replay" {
        return Ok(replay(pack));
    }
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            crate::cli::error::CliError::bad_input(path, "not found")
        } else {
            crate::cli::error::CliError::bad_input(path, e)
        }
    })?;
    parse(&text, pack).map_err(|e| crate::cli::error::CliError {
        code: 2,
        message: e.message(path),
    })
}
