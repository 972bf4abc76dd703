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

mod file;
pub mod generate;
pub mod lanes;
pub mod rng;
pub mod traffic;

pub use file::parse;
pub use generate::GeneratorKind;
pub use lanes::{distinct_lanes, fits_lane, lane_geometry, window_at, LaneGeometry};

use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::{Instance, MAX_EVENTS};
use std::fmt;
use std::ops::Range;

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
    /// Output frame `f` is input frame `f` (the built-in replay): drawn at
    /// the camera's exposure of that frame when the pack stores it.
    pub source_exposure: bool,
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

pub(crate) fn list(names: &[String]) -> String {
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
        source_exposure: true,
    }
}

/// A scenario file that could not be used, and why.
#[derive(Debug)]
pub struct LoadError {
    /// The file as named on the command line.
    pub path: String,
    /// What is wrong.
    pub fault: LoadFault,
}

/// What is wrong with a scenario file.
#[derive(Debug)]
pub enum LoadFault {
    /// There is no such file.
    NotFound,
    /// It could not be read.
    Io(std::io::Error),
    /// Its contents do not compile against the pack.
    Scenario(ScenarioError),
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.fault {
            LoadFault::NotFound => write!(f, "{}: not found", self.path),
            LoadFault::Io(e) => write!(f, "{}: {e}", self.path),
            LoadFault::Scenario(e) => f.write_str(&e.message(&self.path)),
        }
    }
}

impl std::error::Error for LoadError {}

/// Reads and compiles the scenario `path` (`replay` is built in); the error
/// says `file:line: fault`.
pub fn load(path: &str, pack: &ScenePack<'_>) -> Result<Scenario, LoadError> {
    if path == "replay" {
        return Ok(replay(pack));
    }
    let err = |fault| LoadError {
        path: path.to_string(),
        fault,
    };
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            err(LoadFault::NotFound)
        } else {
            err(LoadFault::Io(e))
        }
    })?;
    parse(&text, pack).map_err(|e| err(LoadFault::Scenario(e)))
}
