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

pub mod cost;
mod file;
pub mod generate;
pub mod lanes;
pub mod rng;
pub mod timeline;
pub mod traffic;

pub use file::{parse, parse_within};
pub use generate::{Budget, GeneratorKind};
pub use lanes::{distinct_lanes, fits_lane, lane_geometry, window_at, LaneGeometry};
pub use timeline::{Timeline, View};

use crate::limits::{MAX_SCENARIO_BYTES, MAX_SCENARIO_FRAMES};
use crate::text::shown;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::scenario::{Instance, MAX_EVENTS, SPEED_ONE};
use std::fmt;
use std::ops::Range;

/// A compiled scenario: what to render and for how long.
///
/// Instances known up front (the file's, a jam's, the one stopped or
/// wrong-way vehicle) are held here; generated normal traffic is held as
/// one seeded cursor per lane and produced as the frames reach it. A
/// [`Timeline`] gives the instances on their paths frame by frame.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Output length in frames.
    pub frames: u64,
    /// Output frame rate, when the scenario sets one (else the pack's).
    pub fps: Option<(u32, u32)>,
    /// The seed generators used.
    pub seed: u64,
    /// The instances known up front, in id order.
    pub instances: Vec<Instance>,
    /// Their label ids (1-based: file order, then generated order), parallel.
    pub ids: Vec<usize>,
    /// What the labels need to know per instance, parallel to `instances`.
    pub info: Vec<InstanceInfo>,
    /// Their live spans (output frames on their paths), parallel; a span
    /// that never starts is `(u64::MAX, Some(0))`.
    live: Vec<timeline::Span>,
    /// Indices of `instances` that are ever live, by first live frame.
    by_start: Vec<usize>,
    /// Generated normal traffic on a pack without a road, one cursor per
    /// lane.
    lanes: Vec<generate::LaneTraffic>,
    /// The next label id to hand out.
    next_id: usize,
    /// Most instances on their paths at once, and the first frame with
    /// that many.
    peak: (usize, u64),
    /// Generated traffic on the pack's road, stepped per frame by the
    /// traffic engine (packs with a road section; else `None` and the
    /// generators compile into `instances`).
    pub traffic: Option<traffic::TrafficScene>,
    /// Output frame `f` is input frame `f` (the built-in replay): drawn at
    /// the camera's exposure of that frame when the pack stores it.
    pub source_exposure: bool,
}

impl Scenario {
    /// An empty scenario of `frames` frames.
    pub fn new(frames: u64, fps: Option<(u32, u32)>, seed: u64) -> Scenario {
        Scenario {
            frames,
            fps,
            seed,
            instances: Vec::new(),
            ids: Vec::new(),
            info: Vec::new(),
            live: Vec::new(),
            by_start: Vec::new(),
            lanes: Vec::new(),
            next_id: 1,
            traffic: None,
            source_exposure: false,
            peak: (0, 0),
        }
    }

    /// Adds an instance known up front with its live span (`None`: never
    /// on its path; it keeps an id but is never drawn). Call
    /// [`Scenario::seal`] when done.
    pub fn push(&mut self, inst: Instance, info: InstanceInfo, span: Option<timeline::Span>) {
        self.instances.push(inst);
        self.info.push(info);
        self.ids.push(self.next_id);
        self.next_id += 1;
        self.live.push(span.unwrap_or((u64::MAX, Some(0))));
    }

    /// Adds a lane of generated traffic (its ids follow).
    pub(crate) fn push_traffic(&mut self, mut t: generate::LaneTraffic) {
        t.first_id = self.next_id;
        self.next_id += t.count;
        self.lanes.push(t);
    }

    /// Orders the instances by start and counts the most on their paths at
    /// once (walking the generated lanes once).
    pub fn seal(&mut self) {
        let mut by_start: Vec<usize> = (0..self.instances.len())
            .filter(|&i| self.live[i].0 != u64::MAX)
            .collect();
        by_start.sort_by_key(|&i| (self.live[i].0, i));
        self.by_start = by_start;
        let mut sources: Vec<Box<dyn Iterator<Item = timeline::Span> + '_>> =
            vec![Box::new(self.by_start.iter().map(|&i| self.live[i]))];
        for t in &self.lanes {
            sources.push(Box::new(t.spans()));
        }
        self.peak = timeline::peak(sources, self.frames);
    }

    /// The most instances on their paths at once within the scenario's
    /// frames, and the first frame with that many (an upper bound of those
    /// on screen).
    pub fn peak(&self) -> (usize, u64) {
        self.peak
    }

    /// Instances in all (label ids run from 1 to this).
    pub fn len(&self) -> usize {
        self.next_id - 1
    }

    /// Whether the scenario has no instance at all.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The instances on their paths frame by frame.
    pub fn timeline(&self) -> Timeline<'_> {
        Timeline::new(self)
    }

    /// Every instance in id order (entry `id - 1`), generated ones built:
    /// for tests and tools on short scenarios (memory grows with the
    /// scenario; rendering never calls this).
    pub fn every_instance(&self) -> Vec<(Instance, InstanceInfo)> {
        let mut all: Vec<Option<(Instance, InstanceInfo)>> = vec![None; self.len()];
        for (k, inst) in self.instances.iter().enumerate() {
            all[self.ids[k] - 1] = Some((inst.clone(), self.info[k].clone()));
        }
        for t in &self.lanes {
            for p in t.cursor() {
                all[p.id - 1] = Some((p.instance, InstanceInfo::default()));
            }
        }
        // A generated vehicle never on its path has no instance: a
        // placeholder that is never drawn (source time far past any path).
        all.into_iter()
            .map(|e| {
                e.unwrap_or_else(|| {
                    (
                        Instance::replay(0, u64::MAX, i64::MIN),
                        InstanceInfo::default(),
                    )
                })
            })
            .collect()
    }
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
    /// `frames` is below 1 or over [`MAX_SCENARIO_FRAMES`].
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
    /// An event or generator kind that does not exist (as shown in the
    /// message: escaped and cut by [`shown`]).
    UnknownKind(String),
}

impl fmt::Display for ScenarioFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ScenarioFault::Syntax(m) => write!(f, "{m}"),
            ScenarioFault::UnknownModel { name, known } => {
                write!(
                    f,
                    "unknown model \"{}\" (the pack has {})",
                    shown(name),
                    list(known)
                )
            }
            ScenarioFault::UnknownLane { name, known } => {
                write!(
                    f,
                    "unknown lane \"{}\" (lanes are {})",
                    shown(name),
                    list(known)
                )
            }
            ScenarioFault::Frames(n) => write!(
                f,
                "frames = {n}: must be from 1 to {MAX_SCENARIO_FRAMES} (MAX_SCENARIO_FRAMES; \
                 longer runs use --loop)"
            ),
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
        .map(|n| shown(n))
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
    let mut sc = Scenario::new(u64::from(pack.source_frames()).max(1), None, 0);
    for v in 0..n {
        let path = pack.vehicle(v as usize).map_or((0, -1), |m| m.path_times());
        let span = timeline::live_frames(0, 0, SPEED_ONE, &[], path);
        sc.push(Instance::replay(v, 0, 0), InstanceInfo::default(), span);
    }
    sc.source_exposure = true;
    sc.seal();
    sc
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
    /// The memory to parse it could not be had (not the file's fault).
    OutOfMemory(crate::memory::OutOfMemory),
}

impl fmt::Display for LoadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.fault {
            LoadFault::NotFound => write!(f, "{}: not found", self.path),
            LoadFault::Io(e) => write!(f, "{}: {e}", self.path),
            LoadFault::Scenario(e) => f.write_str(&e.message(&self.path)),
            LoadFault::OutOfMemory(e) => write!(f, "{}: {e}", self.path),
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
    // Refused from its size before it is read (and cut off at the limit
    // when it declares none, as `/dev/zero` does).
    let bytes = crate::limits::read_file_limited(
        std::path::Path::new(path),
        MAX_SCENARIO_BYTES,
        "MAX_SCENARIO_BYTES",
    )
    .map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            err(LoadFault::NotFound)
        } else {
            err(LoadFault::Io(e))
        }
    })?;
    let text = String::from_utf8(bytes).map_err(|_| {
        err(LoadFault::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        )))
    })?;
    crate::memory::probe_toml(text.len(), "parsing the scenario")
        .map_err(|e| err(LoadFault::OutOfMemory(e)))?;
    parse(&text, pack).map_err(|e| err(LoadFault::Scenario(e)))
}
