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
//! - `name`: non-empty, unique in the file; scenarios refer to it.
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

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::limits::{
    self, TooLarge, MAX_ANNOTATED_VEHICLES, MAX_ANNOTATION_BYTES, MAX_KEYS, MAX_LABELME_FILES,
    MAX_MASK_VERTICES,
};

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
/// `principal_y = 360.0`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RoadHints {
    /// Lane width, metres.
    pub lane_width_m: Option<f64>,
    /// Focal length, pixels.
    pub focal_px: Option<f64>,
    /// Principal point row, pixels (above the frame for a shift lens).
    pub principal_y: Option<f64>,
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
    #[error("{at}vehicle \"{vehicle}\": {fault}")]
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
                files.push(p);
                limits::check(
                    "LabelMe files",
                    files.len() as u64,
                    MAX_LABELME_FILES as u64,
                    "MAX_LABELME_FILES",
                )
                .map_err(|limit| AnnotationError::TooLarge {
                    at: Location {
                        file: path.to_path_buf(),
                        line: None,
                    },
                    limit,
                })?;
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
        labelme_files(&files, path)
    } else if has_extension(path, "toml") {
        let text = read_text(path)?;
        parse_toml(&text, path)
    } else if has_extension(path, "json") {
        labelme_files(&[path.to_path_buf()], path)
    } else {
        Err(AnnotationError::UnknownFormat {
            file: path.to_path_buf(),
        })
    }
}

/// Parses and validates annotations in the TOML format; `file` is only used
/// to name the source in errors.
pub fn from_toml_str(text: &str, file: &Path) -> Result<Annotations, AnnotationError> {
    parse_toml(text, file).map(|(a, _)| a)
}

/// Imports and validates a list of LabelMe JSON files (one per frame).
pub fn load_labelme(files: &[PathBuf]) -> Result<Annotations, AnnotationError> {
    let first = files.first().cloned().unwrap_or_default();
    labelme_files(files, &first).map(|(a, _)| a)
}

fn has_extension(p: &Path, ext: &str) -> bool {
    p.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// Reads a text file of at most [`MAX_ANNOTATION_BYTES`], refused from its
/// size before it is read.
fn read_text(path: &Path) -> Result<String, AnnotationError> {
    let io_err = |source| AnnotationError::Io {
        file: path.to_path_buf(),
        source,
    };
    let bytes = limits::read_file_limited(path, MAX_ANNOTATION_BYTES, "MAX_ANNOTATION_BYTES")
        .map_err(io_err)?;
    String::from_utf8(bytes).map_err(|_| {
        io_err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "stream did not contain valid UTF-8",
        ))
    })
}

/// 1-based line of byte offset `pos` in `text`.
fn line_of(text: &str, pos: usize) -> usize {
    let pos = pos.min(text.len());
    text.as_bytes()[..pos]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

// ---------------------------------------------------------------- TOML

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    vehicle: Vec<RawVehicle>,
    road: Option<Spanned<RawRoad>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRoad {
    lane_width_m: Option<f64>,
    focal_px: Option<f64>,
    principal_y: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    name: Spanned<String>,
    keys: Vec<Spanned<RawKey>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawKey {
    frame: u32,
    window: [f64; 4],
    #[serde(default)]
    mask: Option<Vec<Spanned<[f64; 2]>>>,
}

fn parse_toml(text: &str, file: &Path) -> Result<(Annotations, SourceMap), AnnotationError> {
    let at = |pos: Option<usize>| Location {
        file: file.to_path_buf(),
        line: pos.map(|p| line_of(text, p)),
    };
    let raw: RawFile = toml::from_str(text).map_err(|e| AnnotationError::Parse {
        at: at(e.span().map(|s| s.start)),
        message: one_line(e.message()),
    })?;
    if raw.vehicle.is_empty() {
        return Err(AnnotationError::NoVehicles { at: at(None) });
    }
    let mut annotations = Annotations::default();
    if let Some(r) = &raw.road {
        let (span, r) = (r.span(), r.get_ref());
        let ok = |v: Option<f64>| v.is_none_or(|v| v.is_finite() && v > 0.0);
        if !(ok(r.lane_width_m) && ok(r.focal_px) && r.principal_y.is_none_or(f64::is_finite)) {
            return Err(AnnotationError::Parse {
                at: at(Some(span.start)),
                message: "[road]: lane_width_m and focal_px must be positive, principal_y finite"
                    .into(),
            });
        }
        annotations.road = RoadHints {
            lane_width_m: r.lane_width_m,
            focal_px: r.focal_px,
            principal_y: r.principal_y,
        };
    }
    let mut map = SourceMap::default();
    let mut mask_lines = Vec::new();
    for v in raw.vehicle {
        let name_at = at(Some(v.name.span().start));
        let mut keys = Vec::new();
        let mut key_at = Vec::new();
        let mut vertex_at = Vec::new();
        for k in v.keys {
            key_at.push(at(Some(k.span().start)));
            let k = k.into_inner();
            vertex_at.push(
                k.mask
                    .as_ref()
                    .map(|m| m.iter().map(|p| at(Some(p.span().start))).collect())
                    .unwrap_or_else(Vec::new),
            );
            keys.push(Key {
                frame: k.frame,
                window: k.window,
                mask: k
                    .mask
                    .map(|m| m.into_iter().map(Spanned::into_inner).collect()),
            });
        }
        annotations.vehicles.push(VehicleAnnotation {
            name: v.name.into_inner(),
            keys,
        });
        map.vehicles.push(VehicleSource {
            at: name_at,
            keys: key_at,
        });
        mask_lines.push(vertex_at);
    }
    finish(annotations, map, &mask_lines)
}

/// Validates, then sorts every vehicle's keys by frame (with their sources).
fn finish(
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

impl Annotations {
    /// The vehicle called `name`.
    pub fn vehicle(&self, name: &str) -> Option<&VehicleAnnotation> {
        self.vehicles.iter().find(|v| v.name == name)
    }

    /// Checks everything that does not need the video: names, key counts,
    /// repeated frames, windows, masks. [`load`] already does this.
    pub fn validate(&self) -> Result<(), AnnotationError> {
        self.validate_with(&SourceMap::default(), &[])
    }

    fn validate_with(
        &self,
        map: &SourceMap,
        vertex_at: &[Vec<Vec<Location>>],
    ) -> Result<(), AnnotationError> {
        let mut seen: HashMap<&str, Option<usize>> = HashMap::new();
        limits::check(
            "annotated vehicles",
            self.vehicles.len() as u64,
            MAX_ANNOTATED_VEHICLES as u64,
            "MAX_ANNOTATED_VEHICLES",
        )
        .map_err(|limit| AnnotationError::TooLarge {
            at: map.vehicle(MAX_ANNOTATED_VEHICLES),
            limit,
        })?;
        for (vi, v) in self.vehicles.iter().enumerate() {
            let invalid = |at: Location, fault: Fault| AnnotationError::Invalid {
                at,
                vehicle: v.name.clone(),
                fault: Box::new(fault),
            };
            let v_at = map.vehicle(vi);
            if v.name.trim().is_empty() {
                return Err(invalid(v_at, Fault::EmptyName));
            }
            if let Some(first) = seen.get(v.name.as_str()) {
                return Err(invalid(v_at, Fault::DuplicateName { first: *first }));
            }
            seen.insert(&v.name, v_at.line);
            if v.keys.len() < MIN_KEYS {
                return Err(invalid(
                    v_at,
                    Fault::TooFewKeys {
                        count: v.keys.len(),
                    },
                ));
            }
            let too_large = |at: Location, what, value: usize, limit: usize, name| {
                limits::check(what, value as u64, limit as u64, name)
                    .map_err(|limit| AnnotationError::TooLarge { at, limit })
            };
            too_large(
                v_at.clone(),
                "keys of one vehicle",
                v.keys.len(),
                MAX_KEYS,
                "MAX_KEYS",
            )?;
            let mut frames: std::collections::HashSet<u32> =
                std::collections::HashSet::with_capacity(v.keys.len());
            for (ki, k) in v.keys.iter().enumerate() {
                let k_at = map.key(vi, ki);
                let frame = k.frame;
                if !frames.insert(frame) {
                    return Err(invalid(k_at, Fault::DuplicateFrame { frame }));
                }
                let w = k.window;
                if w.iter().any(|c| !c.is_finite()) {
                    return Err(invalid(k_at, Fault::NotFinite { frame }));
                }
                if w[2] <= w[0] || w[3] <= w[1] {
                    return Err(invalid(k_at, Fault::EmptyWindow { frame, window: w }));
                }
                let Some(mask) = &k.mask else { continue };
                too_large(
                    k_at.clone(),
                    "mask vertices",
                    mask.len(),
                    MAX_MASK_VERTICES,
                    "MAX_MASK_VERTICES",
                )?;
                if mask.len() < 3 {
                    return Err(invalid(
                        k_at,
                        Fault::MaskTooFewVertices {
                            frame,
                            count: mask.len(),
                        },
                    ));
                }
                for (pi, p) in mask.iter().enumerate() {
                    let p_at = vertex_at
                        .get(vi)
                        .and_then(|v| v.get(ki))
                        .and_then(|k| k.get(pi))
                        .cloned()
                        .unwrap_or_else(|| k_at.clone());
                    if !p[0].is_finite() || !p[1].is_finite() {
                        return Err(invalid(p_at, Fault::NotFinite { frame }));
                    }
                    let dx = (w[0] - p[0]).max(p[0] - w[2]);
                    let dy = (w[1] - p[1]).max(p[1] - w[3]);
                    let distance = dx.max(dy);
                    if distance > MASK_TOLERANCE {
                        return Err(invalid(
                            p_at,
                            Fault::MaskOutsideWindow {
                                frame,
                                vertex: *p,
                                window: w,
                                distance,
                            },
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks the keys against a video of `frames` frames of
    /// `width` x `height`: no key frame past the end, no window entirely
    /// outside the frame (partly outside is fine).
    pub fn check_against_video(
        &self,
        frames: usize,
        width: usize,
        height: usize,
    ) -> Result<(), AnnotationError> {
        self.check_against_video_with(frames, width, height, &SourceMap::default())
    }

    /// [`Annotations::check_against_video`] naming file and line from `map`
    /// (as [`load_with_sources`] returns it).
    pub fn check_against_video_with(
        &self,
        frames: usize,
        width: usize,
        height: usize,
        map: &SourceMap,
    ) -> Result<(), AnnotationError> {
        for (vi, v) in self.vehicles.iter().enumerate() {
            for (ki, k) in v.keys.iter().enumerate() {
                let fault = if k.frame as usize >= frames {
                    Some(Fault::FramePastEnd {
                        frame: k.frame,
                        frames,
                    })
                } else {
                    let w = k.window;
                    let outside =
                        w[2] <= 0.0 || w[3] <= 0.0 || w[0] >= width as f64 || w[1] >= height as f64;
                    outside.then_some(Fault::WindowOutsideFrame {
                        frame: k.frame,
                        window: w,
                        width,
                        height,
                    })
                };
                if let Some(fault) = fault {
                    return Err(AnnotationError::Invalid {
                        at: map.key(vi, ki),
                        vehicle: v.name.clone(),
                        fault: Box::new(fault),
                    });
                }
            }
        }
        Ok(())
    }

    /// The annotations in the TOML format above (one key per line), which
    /// [`from_toml_str`] reads back to the same values.
    pub fn to_toml_string(&self) -> String {
        let mut s = String::new();
        for v in &self.vehicles {
            s.push_str("[[vehicle]]\n");
            s.push_str(&format!("name = {}\n", toml_string(&v.name)));
            s.push_str("keys = [\n");
            for k in &v.keys {
                let w = k.window;
                s.push_str(&format!(
                    "  {{ frame = {}, window = [{}, {}, {}, {}]",
                    k.frame,
                    num(w[0]),
                    num(w[1]),
                    num(w[2]),
                    num(w[3])
                ));
                if let Some(m) = &k.mask {
                    let pts: Vec<String> = m
                        .iter()
                        .map(|p| format!("[{}, {}]", num(p[0]), num(p[1])))
                        .collect();
                    s.push_str(&format!(", mask = [{}]", pts.join(", ")));
                }
                s.push_str(" },\n");
            }
            s.push_str("]\n\n");
        }
        s
    }

    /// Writes one LabelMe JSON file per key frame into `dir` (created if
    /// missing), named `NNNNNN.json` after the frame, with `imagePath`
    /// `NNNNNN.png`: a `rectangle` per key window and a `polygon` per mask.
    pub fn write_labelme(
        &self,
        dir: &Path,
        width: usize,
        height: usize,
    ) -> Result<(), AnnotationError> {
        let io = |file: &Path| {
            let file = file.to_path_buf();
            move |source| AnnotationError::Io { file, source }
        };
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let mut per_frame: std::collections::BTreeMap<u32, Vec<serde_json::Value>> =
            Default::default();
        for v in &self.vehicles {
            for k in &v.keys {
                let w = k.window;
                let shapes = per_frame.entry(k.frame).or_default();
                shapes.push(serde_json::json!({
                    "label": v.name,
                    "points": [[w[0], w[1]], [w[2], w[3]]],
                    "group_id": null,
                    "shape_type": "rectangle",
                    "flags": {},
                }));
                if let Some(m) = &k.mask {
                    shapes.push(serde_json::json!({
                        "label": v.name,
                        "points": m,
                        "group_id": null,
                        "shape_type": "polygon",
                        "flags": {},
                    }));
                }
            }
        }
        for (frame, shapes) in per_frame {
            let doc = serde_json::json!({
                "version": "5.0.1",
                "flags": {},
                "shapes": shapes,
                "imagePath": format!("{frame:06}.png"),
                "imageData": null,
                "imageHeight": height,
                "imageWidth": width,
            });
            let file = dir.join(format!("{frame:06}.json"));
            let text = serde_json::to_string_pretty(&doc).map_err(|e| AnnotationError::Parse {
                at: Location {
                    file: file.clone(),
                    line: None,
                },
                message: e.to_string(),
            })?;
            std::fs::write(&file, text).map_err(io(&file))?;
        }
        Ok(())
    }
}

fn toml_string(s: &str) -> String {
    // A TOML basic string is a JSON string for everything we write.
    serde_json::to_string(s).unwrap_or_else(|_| format!("\"{s}\""))
}

fn num(x: f64) -> String {
    // `{}` on f64 is the shortest text that reads back to the same value;
    // whole numbers come out without a point, which TOML reads as integers.
    format!("{x}")
}

// ---------------------------------------------------------------- LabelMe

#[derive(Deserialize)]
struct LabelMeFile {
    #[serde(default)]
    shapes: Vec<LabelMeShape>,
    #[serde(default, rename = "imagePath")]
    image_path: Option<String>,
}

#[derive(Deserialize)]
struct LabelMeShape {
    label: String,
    points: Vec<[f64; 2]>,
    #[serde(default)]
    shape_type: Option<String>,
}

/// The last run of ASCII digits in the file stem of `name`.
fn frame_digits(name: &str) -> Option<u32> {
    let stem = Path::new(name).file_stem()?.to_str()?;
    let bytes = stem.as_bytes();
    let end = bytes.iter().rposition(|b| b.is_ascii_digit())? + 1;
    let start = bytes[..end]
        .iter()
        .rposition(|b| !b.is_ascii_digit())
        .map_or(0, |p| p + 1);
    stem[start..end].parse().ok()
}

/// Line of the first `"label": "<name>"` in a JSON text, if any.
fn label_line(text: &str, name: &str) -> Option<usize> {
    let quoted = serde_json::to_string(name).ok()?;
    text.lines()
        .position(|l| l.contains("\"label\"") && l.contains(&quoted))
        .map(|i| i + 1)
}

/// Per label in one LabelMe file: (label, rectangle, polygon).
type Found = (String, Option<[f64; 4]>, Option<Vec<[f64; 2]>>);

fn labelme_files(
    files: &[PathBuf],
    origin: &Path,
) -> Result<(Annotations, SourceMap), AnnotationError> {
    let mut docs = Vec::with_capacity(files.len());
    for file in files {
        docs.push((file.clone(), read_text(file)?));
    }
    labelme_texts(docs, origin)
}

/// Imports and validates LabelMe JSON texts, each with the file name it
/// would have (the frame number comes from it or from its `imagePath`).
pub fn from_labelme_strs(docs: &[(PathBuf, String)]) -> Result<Annotations, AnnotationError> {
    let origin = docs.first().map(|d| d.0.clone()).unwrap_or_default();
    labelme_texts(docs.to_vec(), &origin).map(|(a, _)| a)
}

fn labelme_texts(
    docs: Vec<(PathBuf, String)>,
    origin: &Path,
) -> Result<(Annotations, SourceMap), AnnotationError> {
    struct Entry {
        frame: u32,
        file: PathBuf,
        text: String,
        doc: LabelMeFile,
    }
    let mut entries = Vec::with_capacity(docs.len());
    for (file, text) in docs {
        let file = &file;
        let doc: LabelMeFile = serde_json::from_str(&text).map_err(|e| AnnotationError::Parse {
            at: Location {
                file: file.clone(),
                line: Some(e.line()),
            },
            message: one_line(&e.to_string()),
        })?;
        let name = file.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let frame = frame_digits(name)
            .or_else(|| doc.image_path.as_deref().and_then(frame_digits))
            .ok_or_else(|| AnnotationError::LabelMe {
                at: Location {
                    file: file.clone(),
                    line: None,
                },
                message: "no frame number in the file name or its imagePath".into(),
            })?;
        entries.push(Entry {
            frame,
            file: file.clone(),
            text,
            doc,
        });
    }
    entries.sort_by_key(|e| e.frame);
    for pair in entries.windows(2) {
        if pair[0].frame == pair[1].frame {
            return Err(AnnotationError::LabelMe {
                at: Location {
                    file: pair[1].file.clone(),
                    line: None,
                },
                message: format!(
                    "frame {} is also annotated in {}",
                    pair[1].frame,
                    pair[0].file.display()
                ),
            });
        }
    }

    let mut annotations = Annotations::default();
    let mut map = SourceMap::default();
    let mut index: HashMap<String, usize> = HashMap::new();
    for e in &entries {
        // Per label in this file: (rectangle, polygon), and where each label
        // is first written (looked up once per label: a file with many
        // shapes must not be rescanned per shape).
        let mut found: Vec<Found> = Vec::new();
        let mut slots: HashMap<&str, usize> = HashMap::new();
        let mut lines: HashMap<&str, Option<usize>> = HashMap::new();
        let mut new_labels = 0usize;
        for shape in &e.doc.shapes {
            let label = shape.label.as_str();
            let line = *lines
                .entry(label)
                .or_insert_with(|| label_line(&e.text, label));
            let at = Location {
                file: e.file.clone(),
                line,
            };
            let bad = |message: String| AnnotationError::LabelMe {
                at: at.clone(),
                message: format!("vehicle {:?}: {message}", shape.label),
            };
            let slot = *slots.entry(label).or_insert_with(|| {
                found.push((shape.label.clone(), None, None));
                if !index.contains_key(label) {
                    new_labels += 1;
                }
                found.len() - 1
            });
            if index.len() + new_labels > MAX_ANNOTATED_VEHICLES {
                return Err(AnnotationError::TooLarge {
                    at: at.clone(),
                    limit: TooLarge {
                        what: "annotated vehicles",
                        value: (index.len() + new_labels) as u64,
                        limit: MAX_ANNOTATED_VEHICLES as u64,
                        name: "MAX_ANNOTATED_VEHICLES",
                    },
                });
            }
            let kind = shape.shape_type.as_deref().unwrap_or("polygon");
            match kind {
                "rectangle" => {
                    let [a, b] = shape.points[..] else {
                        return Err(bad(format!(
                            "rectangle has {} points (need 2)",
                            shape.points.len()
                        )));
                    };
                    if found[slot].1.is_some() {
                        return Err(bad("two rectangles in one frame".into()));
                    }
                    found[slot].1 = Some([
                        a[0].min(b[0]),
                        a[1].min(b[1]),
                        a[0].max(b[0]),
                        a[1].max(b[1]),
                    ]);
                }
                "polygon" => {
                    if found[slot].2.is_some() {
                        return Err(bad("two polygons in one frame".into()));
                    }
                    found[slot].2 = Some(shape.points.clone());
                }
                other => {
                    return Err(bad(format!(
                        "shape type {other:?} is not supported (use rectangle and polygon)"
                    )));
                }
            }
        }
        for (label, rect, poly) in found {
            let window = match (rect, &poly) {
                (Some(r), _) => r,
                (None, Some(p)) => bounding_box(p),
                (None, None) => continue,
            };
            let vi = *index.entry(label.clone()).or_insert_with(|| {
                annotations.vehicles.push(VehicleAnnotation {
                    name: label.clone(),
                    keys: Vec::new(),
                });
                map.vehicles.push(VehicleSource {
                    at: Location {
                        file: origin.to_path_buf(),
                        line: None,
                    },
                    keys: Vec::new(),
                });
                annotations.vehicles.len() - 1
            });
            annotations.vehicles[vi].keys.push(Key {
                frame: e.frame,
                window,
                mask: poly,
            });
            map.vehicles[vi].keys.push(Location {
                file: e.file.clone(),
                line: lines.get(label.as_str()).copied().flatten(),
            });
        }
    }
    if annotations.vehicles.is_empty() {
        return Err(AnnotationError::NoVehicles {
            at: Location {
                file: origin.to_path_buf(),
                line: None,
            },
        });
    }
    finish(annotations, map, &[])
}

fn bounding_box(p: &[[f64; 2]]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for q in p {
        b[0] = b[0].min(q[0]);
        b[1] = b[1].min(q[1]);
        b[2] = b[2].max(q[0]);
        b[3] = b[3].max(q[1]);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Annotations, AnnotationError> {
        from_toml_str(text, Path::new("cars.toml"))
    }

    fn err(text: &str) -> String {
        match parse(text) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    const GOOD: &str = r#"
[[vehicle]]
name = "car-1"
keys = [
  { frame = 12, window = [300, 40, 330, 62], mask = [[302,44],[328,44],[329,61],[301,61]] },
  { frame = 40, window = [280, 90, 330, 130] },
  { frame = 70, window = [230.5, 190, 320, 260.25] },
]

[[vehicle]]
name = "car-2"
keys = [
  { frame = 30, window = [10, 10, 20, 20] },
  { frame = 5, window = [10, 10, 20, 20] },
  { frame = 20, window = [10, 10, 20, 20] },
]
"#;

    #[test]
    fn reads_design_example() {
        let a = parse(GOOD).expect("valid");
        assert_eq!(a.vehicles.len(), 2);
        let v = &a.vehicles[0];
        assert_eq!(v.name, "car-1");
        assert_eq!(v.keys[0].frame, 12);
        assert_eq!(v.keys[0].window, [300.0, 40.0, 330.0, 62.0]);
        assert_eq!(v.keys[0].mask.as_ref().map(Vec::len), Some(4));
        assert_eq!(v.keys[1].mask, None);
        assert_eq!(v.keys[2].window, [230.5, 190.0, 320.0, 260.25]);
        // Keys come back sorted by frame.
        let frames: Vec<u32> = a.vehicles[1].keys.iter().map(|k| k.frame).collect();
        assert_eq!(frames, [5, 20, 30]);
    }

    #[test]
    fn toml_round_trip() {
        let a = parse(GOOD).expect("valid");
        let b = parse(&a.to_toml_string()).expect("re-read");
        assert_eq!(a, b);
    }

    #[test]
    fn too_few_keys() {
        let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [{ frame = 1, window = [0,0,5,5] }]\n\n[[vehicle]]\nname = \"car-3\"\nkeys = [\n  { frame = 1, window = [0,0,5,5] },\n  { frame = 2, window = [0,0,5,5] },\n]\n";
        let e = parse(text).expect_err("too few");
        assert_eq!(e.fault(), Some(&Fault::TooFewKeys { count: 1 }));
        assert_eq!(
            e.to_string(),
            "cars.toml:2: vehicle \"car-1\": only 1 keys (need at least 3)"
        );
        let text2 = text.replacen("keys = [{ frame = 1, window = [0,0,5,5] }]", "keys = [{ frame = 1, window = [0,0,5,5] }, { frame = 2, window = [0,0,5,5] }, { frame = 3, window = [0,0,5,5] }]", 1);
        assert_eq!(
            err(&text2),
            "cars.toml:6: vehicle \"car-3\": only 2 keys (need at least 3)"
        );
    }

    #[test]
    fn duplicate_frames() {
        let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [0,0,5,5] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 1, window = [0,0,6,6] },\n]\n";
        let e = parse(text).expect_err("dup");
        assert_eq!(e.fault(), Some(&Fault::DuplicateFrame { frame: 1 }));
        assert!(e
            .to_string()
            .starts_with("cars.toml:6: vehicle \"car-1\": "));
    }

    #[test]
    fn empty_windows() {
        for w in ["[5,0,5,5]", "[0,5,5,5]", "[6,0,5,5]", "[0,0,5,-1]"] {
            let text = format!("[[vehicle]]\nname = \"car-1\"\nkeys = [\n  {{ frame = 1, window = [0,0,5,5] }},\n  {{ frame = 2, window = {w} }},\n  {{ frame = 3, window = [0,0,6,6] }},\n]\n");
            let e = parse(&text).expect_err("empty");
            assert!(
                matches!(e.fault(), Some(Fault::EmptyWindow { frame: 2, .. })),
                "{e}"
            );
            assert!(e.to_string().starts_with("cars.toml:5: "), "{e}");
        }
    }

    #[test]
    fn non_finite_window() {
        let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [0,0,nan,5] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 3, window = [0,0,6,6] },\n]\n";
        let e = parse(text).expect_err("nan");
        assert_eq!(e.fault(), Some(&Fault::NotFinite { frame: 1 }));
    }

    #[test]
    fn duplicate_and_empty_names() {
        let keys = "keys = [{ frame = 1, window = [0,0,5,5] }, { frame = 2, window = [0,0,5,5] }, { frame = 3, window = [0,0,5,5] }]\n";
        let text =
            format!("[[vehicle]]\nname = \"car-1\"\n{keys}[[vehicle]]\nname = \"car-1\"\n{keys}");
        assert_eq!(
            err(&text),
            "cars.toml:5: vehicle \"car-1\": name used twice (first at line 2)"
        );
        let text = format!("[[vehicle]]\nname = \"  \"\n{keys}");
        assert_eq!(err(&text), "cars.toml:2: vehicle \"  \": empty name");
    }

    #[test]
    fn mask_faults() {
        let key = |mask: &str| {
            format!("[[vehicle]]\nname = \"car-1\"\nkeys = [\n  {{ frame = 1, window = [10,10,20,20], mask = {mask} }},\n  {{ frame = 2, window = [0,0,5,5] }},\n  {{ frame = 3, window = [0,0,6,6] }},\n]\n")
        };
        let e = parse(&key("[[10,10],[20,20]]")).expect_err("2 vertices");
        assert_eq!(
            e.fault(),
            Some(&Fault::MaskTooFewVertices { frame: 1, count: 2 })
        );
        assert_eq!(
            e.to_string(),
            "cars.toml:4: vehicle \"car-1\": key at frame 1: mask has 2 vertices (need at least 3)"
        );
        // 2 px outside is tolerated ...
        parse(&key("[[8,8],[22,10],[20,22]]")).expect("within 2 px");
        // ... 2.5 px is not.
        let e = parse(&key("[[10,10],[22.5,10],[20,20]]")).expect_err("outside");
        match e.fault() {
            Some(Fault::MaskOutsideWindow {
                frame: 1,
                vertex,
                distance,
                ..
            }) => {
                assert_eq!(*vertex, [22.5, 10.0]);
                assert!((distance - 2.5).abs() < 1e-9);
            }
            other => panic!("{other:?}"),
        }
        // A multi-line mask names the vertex's own line.
        let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 1, window = [10,10,20,20], mask = [\n    [10,10],\n    [10,20],\n    [30,20],\n  ] },\n  { frame = 2, window = [0,0,5,5] },\n  { frame = 3, window = [0,0,6,6] },\n]\n";
        assert!(err(text).starts_with("cars.toml:7: vehicle \"car-1\": key at frame 1: mask vertex [30, 20] lies 10.0 px outside"));
    }

    #[test]
    fn syntax_and_shape_errors_are_one_line() {
        for (text, line) in [
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = -1, window = [0,0,5,5] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = 1, window = [0,0,5] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\nkeys = [ { frame = 1, window = [0,0,5,5], maks = [] } ]\n", 3),
            ("[[vehicle]]\nname = \"car-1\"\n\nkeys = [ { frame = 1, window = [0,0,5,5] }\n", 4),
        ] {
            let e = parse(text).expect_err("bad");
            let s = e.to_string();
            assert!(matches!(e, AnnotationError::Parse { .. }), "{s}");
            assert!(!s.contains('\n'), "{s}");
            assert!(s.starts_with(&format!("cars.toml:{line}: ")), "{s}");
        }
        assert_eq!(err("# nothing\n"), "cars.toml: no vehicles annotated");
    }

    #[test]
    fn video_checks() {
        let text = "[[vehicle]]\nname = \"car-1\"\nkeys = [\n  { frame = 0, window = [-10,-10,1,1] },\n  { frame = 50, window = [310,200,330,250] },\n  { frame = 99, window = [0,0,6,6] },\n]\n";
        let a = parse(text).expect("valid");
        a.check_against_video(100, 320, 240)
            .expect("partly outside is fine");
        let e = a.check_against_video(99, 320, 240).expect_err("past end");
        assert_eq!(
            e.to_string(),
            "vehicle \"car-1\": key frame 99 is past the end of the video (99 frames, last is 98)"
        );
        let e = a.check_against_video(100, 310, 240).expect_err("outside");
        assert!(matches!(
            e.fault(),
            Some(Fault::WindowOutsideFrame { frame: 50, .. })
        ));
        let e = a.check_against_video(100, 320, 200).expect_err("outside");
        assert!(matches!(
            e.fault(),
            Some(Fault::WindowOutsideFrame { frame: 50, .. })
        ));
        let a2 = parse(&text.replace("[-10,-10,1,1]", "[-10,-10,0,5]")).expect("valid");
        assert!(a2.check_against_video(100, 320, 240).is_err());

        // Through a file, the error names file and line.
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("cars.toml");
        std::fs::write(&file, text).expect("write");
        let e = load_for_video(&file, 60, 320, 240).expect_err("past end");
        assert_eq!(
            e.to_string(),
            format!(
                "{}:6: vehicle \"car-1\": key frame 99 is past the end of the video (60 frames, last is 59)",
                file.display()
            )
        );
    }

    #[test]
    fn load_dispatch() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("cars.toml");
        std::fs::write(&file, GOOD).expect("write");
        assert_eq!(load(&file).expect("toml").vehicles.len(), 2);
        let e = load(&dir.path().join("missing.toml")).expect_err("missing");
        assert!(matches!(e, AnnotationError::Io { .. }));
        let e = load(&dir.path().join("cars.txt")).expect_err("unknown");
        assert!(matches!(e, AnnotationError::UnknownFormat { .. }));
        let empty = dir.path().join("empty");
        std::fs::create_dir(&empty).expect("mkdir");
        assert!(matches!(
            load(&empty).expect_err("empty"),
            AnnotationError::NoVehicles { .. }
        ));
    }

    fn labelme(shapes: &str, image: &str) -> String {
        format!(
            r#"{{
  "version": "5.0.1",
  "flags": {{}},
  "shapes": [{shapes}],
  "imagePath": "{image}",
  "imageData": null,
  "imageHeight": 240,
  "imageWidth": 320
}}"#
        )
    }

    fn rect(label: &str, p: [f64; 4]) -> String {
        format!(
            r#"
    {{
      "label": "{label}",
      "points": [[{}, {}], [{}, {}]],
      "group_id": null,
      "shape_type": "rectangle",
      "flags": {{}}
    }}"#,
            p[0], p[1], p[2], p[3]
        )
    }

    fn poly(label: &str, p: &[[f64; 2]]) -> String {
        let pts: Vec<String> = p.iter().map(|q| format!("[{}, {}]", q[0], q[1])).collect();
        format!(
            r#"
    {{
      "label": "{label}",
      "points": [{}],
      "group_id": null,
      "shape_type": "polygon",
      "flags": {{}}
    }}"#,
            pts.join(", ")
        )
    }

    #[test]
    fn labelme_import() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let m1 = [[101.0, 21.0], [118.0, 21.0], [119.0, 38.0], [100.0, 38.0]];
        // Frame 12: car-1 rectangle (corners swapped) + polygon, car-2 polygon only.
        std::fs::write(
            d.join("frame_0012.json"),
            labelme(
                &[
                    rect("car-1", [120.0, 40.0, 100.0, 20.0]),
                    poly("car-1", &m1),
                    poly("car-2", &[[5.0, 5.0], [15.0, 6.0], [10.0, 14.5]]),
                ]
                .join(","),
                "frame_0012.png",
            ),
        )
        .expect("write");
        // No digits in the file name: the frame comes from imagePath.
        std::fs::write(
            d.join("later.json"),
            labelme(
                &[
                    rect("car-1", [90.0, 50.0, 115.0, 75.5]),
                    rect("car-2", [4.0, 4.0, 17.0, 16.0]),
                ]
                .join(","),
                "../frames/0040.png",
            ),
        )
        .expect("write");
        std::fs::write(
            d.join("0070.json"),
            labelme(
                &[
                    rect("car-2", [3.0, 3.0, 18.0, 17.0]),
                    rect("car-1", [80.0, 90.0, 112.0, 120.0]),
                ]
                .join(","),
                "0070.png",
            ),
        )
        .expect("write");
        std::fs::write(d.join("0100.json"), labelme("", "0100.png")).expect("write");
        std::fs::write(d.join("notes.txt"), "ignored").expect("write");

        let a = load(d).expect("labelme dir");
        let expected = Annotations {
            road: RoadHints::default(),
            vehicles: vec![
                VehicleAnnotation {
                    name: "car-1".into(),
                    keys: vec![
                        Key {
                            frame: 12,
                            window: [100.0, 20.0, 120.0, 40.0],
                            mask: Some(m1.to_vec()),
                        },
                        Key {
                            frame: 40,
                            window: [90.0, 50.0, 115.0, 75.5],
                            mask: None,
                        },
                        Key {
                            frame: 70,
                            window: [80.0, 90.0, 112.0, 120.0],
                            mask: None,
                        },
                    ],
                },
                VehicleAnnotation {
                    name: "car-2".into(),
                    keys: vec![
                        Key {
                            frame: 12,
                            window: [5.0, 5.0, 15.0, 14.5],
                            mask: Some(vec![[5.0, 5.0], [15.0, 6.0], [10.0, 14.5]]),
                        },
                        Key {
                            frame: 40,
                            window: [4.0, 4.0, 17.0, 16.0],
                            mask: None,
                        },
                        Key {
                            frame: 70,
                            window: [3.0, 3.0, 18.0, 17.0],
                            mask: None,
                        },
                    ],
                },
            ],
        };
        assert_eq!(a, expected);

        // The same through TOML, and back out to LabelMe and in again.
        assert_eq!(
            from_toml_str(&a.to_toml_string(), Path::new("x.toml")).expect("toml"),
            a
        );
        let out = d.join("export");
        a.write_labelme(&out, 320, 240).expect("export");
        assert_eq!(load(&out).expect("re-import"), a);

        // A single file is too few keys; the error names the vehicle.
        let e = load(&d.join("0070.json")).expect_err("one frame");
        assert!(matches!(e.fault(), Some(Fault::TooFewKeys { count: 1 })));
        // An explicit list.
        let list = [
            d.join("0070.json"),
            d.join("later.json"),
            d.join("frame_0012.json"),
        ];
        assert_eq!(load_labelme(&list).expect("list"), a);
    }

    #[test]
    fn labelme_errors() {
        let dir = tempfile::tempdir().expect("tempdir");
        let d = dir.path();
        let f = d.join("0001.json");
        std::fs::write(
            &f,
            labelme(&poly("car-1", &[[1.0, 1.0], [2.0, 2.0]]), "0001.png"),
        )
        .expect("write");
        std::fs::write(
            d.join("0002.json"),
            labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0002.png"),
        )
        .expect("write");
        std::fs::write(
            d.join("0003.json"),
            labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0003.png"),
        )
        .expect("write");
        let e = load(d).expect_err("2-vertex mask");
        assert_eq!(
            e.to_string(),
            format!(
                "{}:6: vehicle \"car-1\": key at frame 1: mask has 2 vertices (need at least 3)",
                f.display()
            )
        );
        std::fs::write(
            &f,
            labelme(&rect("car-1", [0.0, 0.0, 0.0, 4.0]), "0001.png"),
        )
        .expect("write");
        assert!(matches!(
            load(d).expect_err("empty").fault(),
            Some(Fault::EmptyWindow { frame: 1, .. })
        ));
        std::fs::write(
            &f,
            labelme(&rect("car-1", [0.0, 0.0, 4.0, 4.0]), "0001.png")
                .replace("rectangle", "circle"),
        )
        .expect("write");
        let s = load(d).expect_err("circle").to_string();
        assert!(s.contains("\"circle\" is not supported"), "{s}");
        std::fs::write(d.join("x0001.json"), labelme("", "")).expect("write");
        let s = load(d).expect_err("same frame").to_string();
        assert!(s.contains("frame 1 is also annotated in"), "{s}");
        std::fs::write(d.join("x0001.json"), "{ \"shapes\": [ oops ] }").expect("write");
        let e = load(d).expect_err("bad json");
        assert!(matches!(
            e,
            AnnotationError::Parse {
                at: Location { line: Some(1), .. },
                ..
            }
        ));
        let nodigits = d.join("sub");
        std::fs::create_dir(&nodigits).expect("mkdir");
        std::fs::write(nodigits.join("frame.json"), labelme("", "img.png")).expect("write");
        let s = load(&nodigits).expect_err("no digits").to_string();
        assert!(
            s.ends_with("no frame number in the file name or its imagePath"),
            "{s}"
        );
    }

    #[test]
    fn fixtures_load() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/annotations");
        for (file, at_least, frames) in [
            ("cdnet-highway.toml", 6, 1699),
            ("uk-motorway-cctv.toml", 4, 750),
        ] {
            let path = root.join(file);
            let a = match load_for_video(&path, frames, 320, 240) {
                Ok(a) => a,
                Err(e) => panic!("{e}"),
            };
            assert!(a.vehicles.len() >= at_least, "{file}: {}", a.vehicles.len());
            for v in &a.vehicles {
                assert!((3..=5).contains(&v.keys.len()), "{file}: {}", v.name);
                for k in &v.keys {
                    let m = k.mask.as_ref().map_or(0, Vec::len);
                    assert!(
                        (6..=12).contains(&m),
                        "{file}: {} frame {}",
                        v.name,
                        k.frame
                    );
                    // Fully visible keys.
                    let w = k.window;
                    assert!(w[0] >= 0.0 && w[1] >= 0.0 && w[2] <= 320.0 && w[3] <= 240.0);
                }
            }
        }
    }
}
