//! Scenario TOML → instances: the file's fields checked one by one, each
//! error with the line it is on.

use super::generate::{self, Budget};
use super::timeline::{drawable, live_frames, Span};
use super::{InstanceInfo, Scenario, ScenarioError, ScenarioFault};
use crate::fixed::{SourceTime, Q16};
use crate::limits::{check_fps, MAX_FPS, MAX_SCENARIO_FRAMES, MIN_FPS};
use crate::text::{one_line, LineIndex};
use lanesprite_core::fixed::FRAME;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::MAX_INSTANCES;
use lanesprite_core::scenario::{Instance, TimeMap, TimeMapError};
use serde::Deserialize;
use std::ops::Range;
use toml::Spanned;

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
pub(super) struct RawGenerate {
    pub(super) kind: Spanned<String>,
    pub(super) rate: Option<Spanned<f64>>,
    pub(super) lanes: Option<Vec<Spanned<String>>>,
    pub(super) models: Option<Vec<Spanned<String>>>,
    pub(super) lane: Option<Spanned<String>>,
    pub(super) model: Option<Spanned<String>>,
    pub(super) at: Option<Spanned<i64>>,
    pub(super) duration: Option<Spanned<i64>>,
    pub(super) position: Option<Spanned<f64>>,
    pub(super) queue_at: Option<Spanned<f64>>,
    pub(super) from: Option<Spanned<i64>>,
    pub(super) cycle: Option<Spanned<i64>>,
    pub(super) red: Option<Spanned<i64>>,
    pub(super) speed_kmh: Option<Spanned<f64>>,
    pub(super) speed_spread: Option<Spanned<f64>>,
    pub(super) jam_gap_m: Option<Spanned<f64>>,
    pub(super) headway_s: Option<Spanned<f64>>,
    #[serde(default)]
    pub(super) events: Vec<Spanned<RawTrafficEvent>>,
}

/// An engine event in `[generate] events = [...]` (packs with a road).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTrafficEvent {
    pub(super) kind: String,
    pub(super) at: u64,
    #[serde(default)]
    pub(super) every: u64,
    pub(super) lane: u8,
    pub(super) to: Option<u8>,
    pub(super) at_m: Option<f32>,
    #[serde(default)]
    pub(super) duration: u32,
    pub(super) speed_kmh: Option<f32>,
    pub(super) model: Option<String>,
}

pub(super) struct Ctx<'p> {
    /// Line starts of the file's text: every error names its line in log time.
    pub(super) lines: LineIndex,
    pub(super) pack: &'p ScenePack<'p>,
    pub(super) names: Vec<String>,
    /// What the generators may cost before the first frame.
    pub(super) budget: Budget,
}

impl Ctx<'_> {
    pub(super) fn err<T>(
        &self,
        span: Range<usize>,
        fault: ScenarioFault,
    ) -> Result<T, ScenarioError> {
        Err(ScenarioError {
            line: Some(self.lines.line(span.start)),
            fault,
        })
    }

    pub(super) fn model(&self, name: &Spanned<String>) -> Result<u16, ScenarioError> {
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

    pub(super) fn lane(
        &self,
        name: &Spanned<String>,
        lanes: Option<&[u16]>,
    ) -> Result<u16, ScenarioError> {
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

/// Compiles scenario TOML `text` against `pack`.
pub fn parse(text: &str, pack: &ScenePack<'_>) -> Result<Scenario, ScenarioError> {
    parse_within(text, pack, Budget::default())
}

/// [`parse`] with the generators' start-up cost bounded by `budget`
/// instead of the runtime's limits (the scenario fuzzer's instrumented
/// build runs about ten times slower, so it checks the same mechanism
/// under a smaller budget).
pub fn parse_within(
    text: &str,
    pack: &ScenePack<'_>,
    budget: Budget,
) -> Result<Scenario, ScenarioError> {
    let raw: RawScenario = toml::from_str(text).map_err(|e| ScenarioError {
        line: e.span().map(|s| LineIndex::new(text).line(s.start)),
        fault: ScenarioFault::Syntax(one_line(e.message())),
    })?;
    let cx = Ctx {
        lines: LineIndex::new(text),
        pack,
        names: (0..pack.vehicle_count())
            .map(|v| {
                pack.vehicle(v)
                    .map_or(String::new(), |m| m.name().to_string())
            })
            .collect(),
        budget,
    };
    let frames = match &raw.frames {
        Some(f) if *f.get_ref() < 1 || *f.get_ref() as u64 > MAX_SCENARIO_FRAMES => {
            return cx.err(f.span(), ScenarioFault::Frames(*f.get_ref()))
        }
        Some(f) => *f.get_ref() as u64,
        None => u64::from(pack.source_frames()).max(1),
    };
    let fps = match &raw.fps {
        Some(f) => {
            let v = *f.get_ref();
            let ratio = (v.is_finite() && v > 0.0 && v <= f64::from(MAX_FPS))
                .then(|| fps_ratio(v))
                .filter(|&r| check_fps(r).is_ok());
            match ratio {
                Some(r) => Some(r),
                None => {
                    return cx.err(
                        f.span(),
                        ScenarioFault::Value {
                            field: "fps",
                            what: format!(
                                "{v} is not a frame rate from {}/{} to {MAX_FPS}",
                                MIN_FPS.0, MIN_FPS.1
                            ),
                        },
                    )
                }
            }
        }
        None => None,
    };
    let seed = raw.seed.unwrap_or(1);
    let lanes = match &raw.lanes {
        Some(l) => Some(names_to_lanes(&cx, l, None)?),
        None => None,
    };

    let mut sc = Scenario::new(frames, fps, seed);
    for ri in &raw.instance {
        let (inst, span) = compile_instance(&cx, ri, lanes.as_deref(), frames)?;
        sc.push(inst, InstanceInfo::default(), Some(span));
    }
    if let Some(g) = &raw.generate {
        match super::traffic::RoadBasis::of(pack) {
            Some(basis) => sc.traffic = Some(generate::generate_traffic(&cx, g, basis, &sc)?),
            None => generate::generate(&cx, g, lanes.as_deref(), &mut sc)?,
        }
    }
    sc.seal();
    // Known before the first frame: more on screen at once than the core
    // draws is refused here, not at the frame where it happens.
    let (peak, at) = sc.peak();
    // On a pack with a road the engine may add as many as it drives.
    let engine = sc
        .traffic
        .as_ref()
        .map_or(0, |_| super::traffic::ENGINE_VEHICLES);
    if !drawable(peak + engine) {
        return Err(ScenarioError {
            line: raw.generate.as_ref().map(|g| cx.lines.line(g.span().start)),
            fault: value(
                "instances",
                if engine == 0 {
                    format!(
                        "{peak} vehicles are on their paths at once from frame {at}; \
                         at most {MAX_INSTANCES} are drawn (MAX_INSTANCES)"
                    )
                } else {
                    format!(
                        "{peak} vehicles are on their paths at once from frame {at}, and the \
                         traffic engine drives up to {engine} more; at most {MAX_INSTANCES} \
                         are drawn (MAX_INSTANCES)"
                    )
                },
            ),
        });
    }
    Ok(sc)
}

/// A frame rate as a ratio: integers exactly, NTSC rates as N·1000/1001,
/// rates under one frame a second as one frame per whole seconds, else
/// millihertz.
fn fps_ratio(v: f64) -> (u32, u32) {
    if v < 1.0 {
        (1, (1.0 / v).round().min(u32::MAX as f64) as u32)
    } else if (v - v.round()).abs() < 1e-9 {
        (v.round() as u32, 1)
    } else if (v * 1001.0 / 1000.0 - (v * 1001.0 / 1000.0).round()).abs() < 1e-3 {
        ((v * 1001.0 / 1000.0).round() as u32 * 1000, 1001)
    } else {
        ((v * 1000.0).round() as u32, 1000)
    }
}

pub(super) fn names_to_lanes(
    cx: &Ctx<'_>,
    names: &[Spanned<String>],
    within: Option<&[u16]>,
) -> Result<Vec<u16>, ScenarioError> {
    names.iter().map(|n| cx.lane(n, within)).collect()
}

fn compile_instance(
    cx: &Ctx<'_>,
    ri: &RawInstance,
    lanes: Option<&[u16]>,
    frames: u64,
) -> Result<(Instance, Span), ScenarioError> {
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
        Some(s) if *s.get_ref() as u64 >= frames => {
            return cx.err(
                s.span(),
                value(
                    "start",
                    format!(
                        "{} is not before the scenario's end (frames = {frames}): \
                         the instance would never be drawn",
                        s.get_ref()
                    ),
                ),
            )
        }
        Some(s) => *s.get_ref(),
        None => 0,
    };
    let lane_model = cx.pack.vehicle(lane as usize);
    let path = lane_model.map_or((0, -1), |m| m.path_times());
    let t0 = match &ri.t0 {
        Some(t) => match SourceTime::from_frames(*t.get_ref()) {
            Some(t) => t.0,
            None => return cx.err(t.span(), value("t0", "is not a finite frame time")),
        },
        None => lane_model.map_or(0, |m| m.path_times().0),
    };
    let speed_f = ri.speed.as_ref().map_or(1.0, |s| *s.get_ref());
    let speed = match Q16::from_f64(speed_f).map(|q| q.0) {
        Some(s) => s,
        None => {
            let span = ri.speed.as_ref().map_or(ri.model.span(), |s| s.span());
            return cx.err(span, value("speed", "is not a finite speed"));
        }
    };
    let offset = match &ri.offset {
        Some(o) => {
            let [dx, dy] = *o.get_ref();
            match (
                Q16::from_f64(dx).map(|q| q.0),
                Q16::from_f64(dy).map(|q| q.0),
            ) {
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
            (Some(k), _) => {
                return cx.err(ev.span(), ScenarioFault::UnknownKind(crate::text::shown(k)))
            }
        };
        let Some(q) = Q16::from_f64(sp).map(|q| q.0) else {
            return cx.err(ev.span(), value("speed", "is not a finite speed"));
        };
        events.push((e.at as u64, q));
    }
    if let Some(t) = &ri.t0 {
        if t0 < path.0 || t0 > path.1 {
            return cx.err(
                t.span(),
                value(
                    "t0",
                    format!(
                        "{} lies outside the path of lane \"{}\" (source frames {} to {}): \
                         the instance would not be drawn there",
                        t.get_ref(),
                        cx.names.get(lane as usize).map_or("", |n| n.as_str()),
                        path.0 / FRAME,
                        path.1 / FRAME
                    ),
                ),
            );
        }
    }
    let time = TimeMap::new(start as u64, t0, speed, &events).map_err(|e| match e {
        TimeMapError::TooManyEvents => ScenarioError {
            line: Some(cx.lines.line(ri.model.span().start)),
            fault: ScenarioFault::TooManyEvents(events.len()),
        },
        other => ScenarioError {
            line: Some(cx.lines.line(ri.model.span().start)),
            fault: value("events", other.to_string()),
        },
    })?;
    // On its path at `start` (t0 is within it), so the span is never empty.
    let span = live_frames(start as u64, t0, speed, &events, path).unwrap_or((start as u64, None));
    Ok((
        Instance {
            model,
            lane,
            time,
            offset,
            placed: None,
        },
        span,
    ))
}

pub(super) fn value(field: &'static str, what: impl Into<String>) -> ScenarioFault {
    ScenarioFault::Value {
        field,
        what: what.into(),
    }
}
