//! Vehicle annotations: the user's key windows and masks, read from TOML or
//! imported from LabelMe JSON, and validated.
//!
//! # TOML format
//!
//! One `[[vehicle]]` table per vehicle:
//!
//! ```toml
//! [[vehicle]]
//! name = "car-1"
//! keys = [
//!   { frame = 12, window = [300, 40, 330, 62], mask = [[302,44],[328,44],[329,61],[301,61]] },
//!   { frame = 40, window = [280, 90, 330, 130] },
//!   { frame = 70, window = [230, 190, 320, 260] },
//! ]
//! ```
//!
//! - `name`: unique in the file; scenarios refer to it and the labels CSV
//!   carries it. 1 to [`NAME_BYTES`] (24) bytes of UTF-8 with no control
//!   character (no tab, newline, ESC, DEL or C1 control); any other
//!   character is allowed, spaces, commas and quotes included (the labels
//!   CSV quotes them, see `runtime::labels`).
//! - `keys`: at least three key windows, each at a different frame. Their
//!   order in the file does not matter; [`load`] returns them sorted by frame.
//! - `frame`: 0-based index in decode order (frame 0 is the first decoded
//!   frame).
//! - `window = [x0, y0, x1, y1]`: pixel coordinates of the box edges, x to the
//!   right and y down from the top-left corner of the frame; `x1`/`y1` are
//!   exclusive, so `[0, 0, 320, 240]` is the whole of a 320x240 frame.
//!   Integers or floats (sub-pixel windows are fine). Need `x1 > x0` and
//!   `y1 > y0`. A window may lie partly outside the frame (vehicles enter and
//!   leave at the edges) but not entirely.
//! - `mask` (optional per key): polygon `[[x, y], ...]` around the vehicle
//!   body, in the same frame coordinates as the window, at least three
//!   vertices, none more than 2 px outside the window. Without it the mask is
//!   proposed automatically from the difference to the background.
//!
//! Unknown fields are errors (a misspelt `mask` would otherwise be dropped
//! silently).
//!
//! # LabelMe import
//!
//! A directory (or a list) of LabelMe JSON files, one per annotated frame.
//! The frame index is the last run of digits in the JSON file's name
//! (`frame_0012.json` is frame 12), or, when the name has none, in its
//! `imagePath`. Each shape's `label` names the vehicle; a vehicle has at most
//! one `rectangle` (two corner points, any order: the key window) and at
//! most one `polygon` (the mask) per file. A polygon without a rectangle
//! gives a key whose window is the polygon's bounding box. Other shape types
//! are errors. Files without shapes are allowed.
//!
//! # Errors
//!
//! Every [`AnnotationError`] displays as one line naming the file, the line
//! when known, the vehicle and the fault, e.g.
//! `cars.toml:14: vehicle "car-3": only 2 keys (need at least 3)`.

use crate::text::one_line;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::limits::{
    self, TooLarge, MAX_ANNOTATED_VEHICLES, MAX_ANNOTATION_BYTES, MAX_ANNOTATION_TOML_BYTES,
    MAX_KEYS, MAX_LABELME_FILES, MAX_LABELME_FOLDER_BYTES, MAX_MASK_VERTICES,
};

mod labelme;
pub use labelme::from_labelme_strs;
#[cfg(test)]
mod tests;
mod toml_format;
mod validate;

pub use lanesprite_core::pack::NAME_BYTES;

/// The minimum number of key windows per vehicle.
pub const MIN_KEYS: usize = 3;

/// How far (in pixels) a mask vertex may lie outside its key window.
pub const MASK_TOLERANCE: f64 = 2.0;

/// All vehicles annotated in one file (or one LabelMe folder).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Annotations {
    /// The vehicles in file order.
    pub vehicles: Vec<VehicleAnnotation>,
    /// What the optional `[road]` table declares about lanes and camera.
    pub road: RoadHints,
}

/// The optional `[road]` table: what the road analysis may be told instead
/// of assuming it (`lane_width_m = 3.5`, `focal_px = 1280.0`,
/// `principal_y = 360.0`, `dash_cycle_m = 12.0`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadHints {
    /// Lane width, metres.
    pub lane_width_m: Option<f64>,
    /// Focal length, pixels.
    pub focal_px: Option<f64>,
    /// Principal point row, pixels (above the frame for a shift lens).
    pub principal_y: Option<f64>,
    /// Length of one dash plus one gap of the lane lines, metres.
    pub dash_cycle_m: Option<f64>,
}

/// One vehicle: its name and its key windows.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleAnnotation {
    /// Unique, non-empty name, e.g. `car-1`.
    pub name: String,
    /// Key windows sorted by frame.
    pub keys: Vec<Key>,
}

/// One key window of a vehicle.
#[derive(Clone, Debug, PartialEq)]
pub struct Key {
    /// 0-based frame index in decode order.
    pub frame: u32,
    /// `[x0, y0, x1, y1]` in pixels, `x1`/`y1` exclusive.
    pub window: [f64; 4],
    /// Optional polygon `[x, y]` around the vehicle body, frame coordinates.
    pub mask: Option<Vec<[f64; 2]>>,
}

/// Where something is: a file and, when known, a 1-based line.
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Location {
    /// The file (or directory) as the user named it; empty when unknown.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let file = self.file.display().to_string();
        match (file.is_empty(), self.line) {
            (true, None) => Ok(()),
            (true, Some(l)) => write!(f, "line {l}: "),
            (false, None) => write!(f, "{file}: "),
            (false, Some(l)) => write!(f, "{file}:{l}: "),
        }
    }
}

/// What is wrong with a vehicle's annotation.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Fault {
    /// Fewer than [`MIN_KEYS`] keys.
    #[error("only {count} keys (need at least {MIN_KEYS})")]
    TooFewKeys {
        /// Number of keys found.
        count: usize,
    },
    /// Two keys at the same frame.
    #[error("two keys at frame {frame}")]
    DuplicateFrame {
        /// The repeated frame.
        frame: u32,
    },
    /// A window with `x1 <= x0` or `y1 <= y0`.
    #[error("key at frame {frame}: window {} is empty (need x1 > x0 and y1 > y0)", fmt_window(.window))]
    EmptyWindow {
        /// The key's frame.
        frame: u32,
        /// The window.
        window: [f64; 4],
    },
    /// A window or mask coordinate that is NaN or infinite.
    #[error("key at frame {frame}: coordinate is not a finite number")]
    NotFinite {
        /// The key's frame.
        frame: u32,
    },
    /// The name is used by an earlier vehicle.
    #[error("name used twice{}", .first.map(|l| format!(" (first at line {l})")).unwrap_or_default())]
    DuplicateName {
        /// Line of the first vehicle with this name, when known.
        first: Option<usize>,
    },
    /// The name is empty.
    #[error("empty name")]
    EmptyName,
    /// The name holds a control character (it would break the labels CSV
    /// or reach a terminal as an escape sequence).
    #[error("name holds a control character ({}); names are 1 to {NAME_BYTES} bytes of printable UTF-8", .character.escape_unicode())]
    ControlInName {
        /// The first control character.
        character: char,
    },
    /// The name is longer than a pack stores.
    #[error("name is {bytes} bytes long; names are 1 to {NAME_BYTES} bytes of printable UTF-8")]
    NameTooLong {
        /// Its length in bytes.
        bytes: usize,
    },
    /// A mask with fewer than three vertices.
    #[error("key at frame {frame}: mask has {count} vertices (need at least 3)")]
    MaskTooFewVertices {
        /// The key's frame.
        frame: u32,
        /// Number of vertices.
        count: usize,
    },
    /// A mask vertex more than [`MASK_TOLERANCE`] px outside its window.
    #[error(
        "key at frame {frame}: mask vertex [{}, {}] lies {distance:.1} px outside window {} (at most {MASK_TOLERANCE})",
        .vertex[0], .vertex[1], fmt_window(.window)
    )]
    MaskOutsideWindow {
        /// The key's frame.
        frame: u32,
        /// The offending vertex.
        vertex: [f64; 2],
        /// Its window.
        window: [f64; 4],
        /// How far outside, in pixels (largest of the x and y excess).
        distance: f64,
    },
    /// A key frame at or past the end of the video.
    #[error("key frame {frame} is past the end of the video ({frames} frames, last is {})", .frames.saturating_sub(1))]
    FramePastEnd {
        /// The key's frame.
        frame: u32,
        /// Number of frames in the video.
        frames: usize,
    },
    /// A window or mask coordinate beyond
    /// [`MAX_COORDINATE`](crate::limits::MAX_COORDINATE) in magnitude.
    #[error(
        "key at frame {frame}: coordinate {value} is beyond ±{} px (MAX_COORDINATE)",
        crate::limits::MAX_COORDINATE
    )]
    CoordinateTooLarge {
        /// The key's frame.
        frame: u32,
        /// The coordinate.
        value: f64,
    },
    /// A window reaching further beyond the frame's edges than the frame's
    /// own size ([`MAX_WINDOW_MARGIN`](crate::limits::MAX_WINDOW_MARGIN)).
    #[error("key at frame {frame}: window {} reaches more than the frame's own size beyond the {width}x{height} frame (MAX_WINDOW_MARGIN)", fmt_window(.window))]
    WindowFarOutside {
        /// The key's frame.
        frame: u32,
        /// The window.
        window: [f64; 4],
        /// Frame width.
        width: usize,
        /// Frame height.
        height: usize,
    },
    /// A window that does not overlap the frame at all.
    #[error("key at frame {frame}: window {} lies entirely outside the {width}x{height} frame", fmt_window(.window))]
    WindowOutsideFrame {
        /// The key's frame.
        frame: u32,
        /// The window.
        window: [f64; 4],
        /// Frame width.
        width: usize,
        /// Frame height.
        height: usize,
    },
}

fn fmt_window(w: &[f64; 4]) -> String {
    format!("[{}, {}, {}, {}]", w[0], w[1], w[2], w[3])
}

/// An annotation file that cannot be read, parsed or accepted.
#[derive(Debug, thiserror::Error)]
pub enum AnnotationError {
    /// The file or directory could not be read.
    #[error("{}: {source}", .file.display())]
    Io {
        /// The path.
        file: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// The TOML or JSON is malformed, or does not have the expected shape.
    #[error("{at}{message}")]
    Parse {
        /// Where.
        at: Location,
        /// What the parser said, on one line.
        message: String,
    },
    /// A LabelMe file that cannot be mapped to keys (no frame number,
    /// repeated frame, bad shape).
    #[error("{at}{message}")]
    LabelMe {
        /// Where.
        at: Location,
        /// What is wrong.
        message: String,
    },
    /// A file without any vehicle.
    #[error("{at}no vehicles annotated")]
    NoVehicles {
        /// Where.
        at: Location,
    },
    /// A vehicle's annotation is invalid.
    #[error("{at}vehicle \"{}\": {fault}", crate::text::shown(.vehicle))]
    Invalid {
        /// Where.
        at: Location,
        /// The vehicle's name.
        vehicle: String,
        /// What is wrong (boxed to keep the error small).
        fault: Box<Fault>,
    },
    /// A file, or a count in it, over one of the [`crate::limits`].
    #[error("{at}{limit}")]
    TooLarge {
        /// Where.
        at: Location,
        /// Which limit.
        limit: TooLarge,
    },
    /// The memory to parse the file could not be had (a memory limit: not
    /// the file's fault, exit status 1).
    #[error("{}: {source}", .file.display())]
    OutOfMemory {
        /// The file.
        file: PathBuf,
        /// What could not be allocated.
        source: crate::memory::OutOfMemory,
    },
    /// A path that is neither a `.toml` file, a `.json` file nor a directory.
    #[error("{}: not an annotation file (expected .toml, .json or a directory of .json files)", .file.display())]
    UnknownFormat {
        /// The path.
        file: PathBuf,
    },
}

impl AnnotationError {
    /// The fault, when the error is about a vehicle's annotation.
    pub fn fault(&self) -> Option<&Fault> {
        match self {
            AnnotationError::Invalid { fault, .. } => Some(fault.as_ref()),
            _ => None,
        }
    }
}

/// Source locations of the parts of an [`Annotations`], parallel to it, so
/// later checks can name file and line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SourceMap {
    /// Per vehicle (same order as [`Annotations::vehicles`]).
    pub vehicles: Vec<VehicleSource>,
}

/// Where one vehicle and its keys were written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VehicleSource {
    /// The vehicle (its name).
    pub at: Location,
    /// Per key, same order as [`VehicleAnnotation::keys`].
    pub keys: Vec<Location>,
}

impl SourceMap {
    fn vehicle(&self, v: usize) -> Location {
        self.vehicles
            .get(v)
            .map(|s| s.at.clone())
            .unwrap_or_default()
    }

    fn key(&self, v: usize, k: usize) -> Location {
        self.vehicles
            .get(v)
            .and_then(|s| s.keys.get(k).cloned())
            .unwrap_or_default()
    }
}

/// Reads annotations from a `.toml` file, a LabelMe `.json` file or a
/// directory of LabelMe `.json` files, and validates them.
pub fn load(path: &Path) -> Result<Annotations, AnnotationError> {
    load_with_sources(path).map(|(a, _)| a)
}

/// Like [`load`], then [`Annotations::check_against_video`] with file and
/// line in the errors.
pub fn load_for_video(
    path: &Path,
    frames: usize,
    width: usize,
    height: usize,
) -> Result<Annotations, AnnotationError> {
    let (a, map) = load_with_sources(path)?;
    a.check_against_video_with(frames, width, height, &map)?;
    Ok(a)
}

/// Like [`load`], also returning where each vehicle and key was written.
pub fn load_with_sources(path: &Path) -> Result<(Annotations, SourceMap), AnnotationError> {
    if path.is_dir() {
        let mut files = Vec::new();
        let mut bytes = 0u64;
        let entries = std::fs::read_dir(path).map_err(|source| AnnotationError::Io {
            file: path.to_path_buf(),
            source,
        })?;
        for entry in entries {
            let entry = entry.map_err(|source| AnnotationError::Io {
                file: path.to_path_buf(),
                source,
            })?;
            let p = entry.path();
            if p.is_file() && has_extension(&p, "json") {
                bytes = bytes.saturating_add(std::fs::metadata(&p).map_or(0, |m| m.len()));
                files.push(p);
                let too_large = |limit| AnnotationError::TooLarge {
                    at: Location {
                        file: path.to_path_buf(),
                        line: None,
                    },
                    limit,
                };
                limits::check(
                    "LabelMe files",
                    files.len() as u64,
                    MAX_LABELME_FILES as u64,
                    "MAX_LABELME_FILES",
                )
                .map_err(too_large)?;
                limits::check(
                    "LabelMe bytes in the folder",
                    bytes,
                    MAX_LABELME_FOLDER_BYTES,
                    "MAX_LABELME_FOLDER_BYTES",
                )
                .map_err(too_large)?;
            }
        }
        if files.is_empty() {
            return Err(AnnotationError::NoVehicles {
                at: Location {
                    file: path.to_path_buf(),
                    line: None,
                },
            });
        }
        files.sort();
        labelme::labelme_files(&files, path)
    } else if has_extension(path, "toml") {
        let text = read_text(path)?;
        crate::memory::probe_toml(text.len(), "parsing the annotations").map_err(|source| {
            AnnotationError::OutOfMemory {
                file: path.to_path_buf(),
                source,
            }
        })?;
        toml_format::parse_toml(&text, path)
    } else if has_extension(path, "json") {
        labelme::labelme_files(&[path.to_path_buf()], path)
    } else {
        Err(AnnotationError::UnknownFormat {
            file: path.to_path_buf(),
        })
    }
}

/// Parses and validates annotations in the TOML format; `file` is only used
/// to name the source in errors.
pub fn from_toml_str(text: &str, file: &Path) -> Result<Annotations, AnnotationError> {
    toml_format::parse_toml(text, file).map(|(a, _)| a)
}

/// Imports and validates a list of LabelMe JSON files (one per frame).
pub fn load_labelme(files: &[PathBuf]) -> Result<Annotations, AnnotationError> {
    let first = files.first().cloned().unwrap_or_default();
    labelme::labelme_files(files, &first).map(|(a, _)| a)
}

fn has_extension(p: &Path, ext: &str) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// Reads a text file of at most [`MAX_ANNOTATION_BYTES`] (JSON) or
/// [`MAX_ANNOTATION_TOML_BYTES`] (anything else), refused from its size
/// before it is read.
fn read_text(path: &Path) -> Result<String, AnnotationError> {
    let io_err = |source| AnnotationError::Io {
        file: path.to_path_buf(),
        source,
    };
    let (limit, name) = if has_extension(path, "json") {
        (MAX_ANNOTATION_BYTES, "MAX_ANNOTATION_BYTES")
    } else {
        (MAX_ANNOTATION_TOML_BYTES, "MAX_ANNOTATION_TOML_BYTES")
    };
    let bytes = limits::read_file_limited(path, limit, name).map_err(io_err)?;
    String::from_utf8(bytes).map_err(|_| {
        io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        ))
    })
}

/// Validates, then sorts every vehicle's keys by frame (with their sources).
pub(super) fn finish(
    mut a: Annotations,
    mut map: SourceMap,
    vertex_at: &[Vec<Vec<Location>>],
) -> Result<(Annotations, SourceMap), AnnotationError> {
    a.validate_with(&map, vertex_at)?;
    for (v, src) in a.vehicles.iter_mut().zip(map.vehicles.iter_mut()) {
        let mut pairs: Vec<(Key, Location)> = v.keys.drain(..).zip(src.keys.drain(..)).collect();
        pairs.sort_by_key(|(k, _)| k.frame);
        for (k, l) in pairs {
            v.keys.push(k);
            src.keys.push(l);
        }
    }
    Ok((a, map))
}
