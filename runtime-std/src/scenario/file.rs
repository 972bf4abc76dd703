//! Scenario TOML → instances: the file's fields checked one by one, each
//! error with the line it is on.

use super::generate;
use super::{InstanceInfo, Scenario, ScenarioError, ScenarioFault};
use crate::fixed::{SourceTime, Q16};
use crate::text::{line_of, one_line};
use lanesprite_core::pack::ScenePack;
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

pub(super) struct Ctx<'t, 'p> {
    pub(super) text: &'t str,
    pub(super) pack: &'p ScenePack<'p>,
    pub(super) names: Vec<String>,
}

impl Ctx<'_, '_> {
    pub(super) fn err<T>(
        &self,
        span: Range<usize>,
        fault: ScenarioFault,
    ) -> Result<T, ScenarioError> {
        Err(ScenarioError {
            line: Some(line_of(self.text, span.start)),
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
        source_exposure: false,
    };
    for ri in &raw.instance {
        let inst = compile_instance(&cx, ri, lanes.as_deref())?;
        sc.instances.push(inst);
        sc.info.push(InstanceInfo::default());
    }
    if let Some(g) = &raw.generate {
        match super::traffic::RoadBasis::of(pack) {
            Some(basis) => sc.traffic = Some(generate::generate_traffic(&cx, g, basis, &sc)?),
            None => generate::generate(&cx, g, lanes.as_deref(), &mut sc)?,
        }
    }
    Ok(sc)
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

pub(super) fn names_to_lanes(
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
            (Some(k), _) => return cx.err(ev.span(), ScenarioFault::UnknownKind(k.into())),
        };
        let Some(q) = Q16::from_f64(sp).map(|q| q.0) else {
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

pub(super) fn value(field: &'static str, what: impl Into<String>) -> ScenarioFault {
    ScenarioFault::Value {
        field,
        what: what.into(),
    }
}
