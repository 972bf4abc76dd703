//! Ground-truth labels: MOTChallenge-style CSV rows
//! `frame,id,x,y,w,h,visibility,model,event`, one per visible instance per
//! output frame.
//!
//! - `frame` is 1-based (MOT), `id` is the instance index + 1.
//! - The box is the instance's window clipped to the frame, in pixels with
//!   two decimals.
//! - `visibility` is the fraction of the vehicle's polygon area (rasterised
//!   with the core's soft-edged [`coverage_row`]) that is neither outside the
//!   frame, nor under a static pixel of the occlusion map, nor under a nearer
//!   instance (one drawn later in the renderer's back-to-front order).
//! - `event` is `stopped` (speed 0), `reversing` (speed < 0), `queued` (held
//!   up by the jam's car-following model), else `moving`.
//! - `model` is the vehicle's name, quoted by RFC 4180 when it holds a
//!   comma, a quote or a line break (a quote doubled inside). A name that
//!   starts with `=`, `+`, `-` or `@` (which a spreadsheet would run as a
//!   formula) is written quoted with a `'` in front, `"'=SUM(A1)"`, as
//!   spreadsheets themselves mark text; [`Label::parse`] removes it again.
//!   Names with control characters are refused when annotated.
//!
//! A label file is written one of two ways ([`LabelFile`]): atomically
//! (complete or absent, committed with a `.y4m` file or a PNG folder), or
//! streamed beside a stream output (stdout, V4L2, a device), flushed after
//! every frame, so it always holds the labels of exactly the frames sent
//! so far, however the run ends.

use crate::fixed::Q16;
use crate::io::{TempFile, VideoError};
use lanesprite_core::fixed::ALPHA_ONE;
use lanesprite_core::lod::Lod;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::{Detail, FramePlan};
use lanesprite_core::raster::coverage_row;
use lanesprite_core::scenario::Instance;
use std::fmt;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The CSV header line (without newline).
pub const HEADER: &str = "frame,id,x,y,w,h,visibility,model,event";

/// The header of labels on a pack with a road: three more columns.
pub const HEADER_ROAD: &str = "frame,id,x,y,w,h,visibility,model,event,lane,distance_m,speed_kmh";

/// What a labelled vehicle is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// Driving forwards.
    Moving,
    /// Speed 0.
    Stopped,
    /// Negative speed: driving against its lane.
    Reversing,
    /// Held up in a queue by the car-following model.
    Queued,
}

impl fmt::Display for Event {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Event::Moving => "moving",
            Event::Stopped => "stopped",
            Event::Reversing => "reversing",
            Event::Queued => "queued",
        })
    }
}

/// One label row.
#[derive(Clone, Debug, PartialEq)]
pub struct Label {
    /// Output frame, 1-based.
    pub frame: u64,
    /// Instance index + 1.
    pub id: usize,
    /// Box left, pixels.
    pub x: f64,
    /// Box top, pixels.
    pub y: f64,
    /// Box width, pixels.
    pub w: f64,
    /// Box height, pixels.
    pub h: f64,
    /// Visible fraction of the polygon, 0..=1.
    pub visibility: f64,
    /// Model (appearance) name (shared: a label costs no allocation).
    pub model: Arc<str>,
    /// What it is doing.
    pub event: Event,
    /// On a pack with a road: `(lane, distance_m, speed_kmh)`; the columns
    /// are empty for vehicles that follow a path rather than the engine.
    pub road: Option<Option<(u8, f64, f64)>>,
}

/// Characters a spreadsheet takes as the start of a formula.
const FORMULA_START: [char; 4] = ['=', '+', '-', '@'];

/// `field` as one CSV field: RFC 4180 quoting where needed, and a `'` in
/// front of a leading formula character (inside quotes).
pub fn csv_field(field: &str) -> std::borrow::Cow<'_, str> {
    let formula = field.starts_with(FORMULA_START);
    let special = field.contains([',', '"', '\r', '\n']);
    if !formula && !special {
        return field.into();
    }
    let mut s = String::with_capacity(field.len() + 4);
    s.push('"');
    if formula {
        s.push('\'');
    }
    s.push_str(&field.replace('"', "\"\""));
    s.push('"');
    s.into()
}

/// Splits one CSV row into fields (RFC 4180 quotes), undoing
/// [`csv_field`]'s formula mark; `None` for an unterminated quote.
pub fn csv_fields(line: &str) -> Option<Vec<String>> {
    let mut fields = Vec::new();
    let mut chars = line.chars().peekable();
    loop {
        let mut f = String::new();
        if chars.peek() == Some(&'"') {
            chars.next();
            loop {
                match chars.next()? {
                    '"' if chars.peek() == Some(&'"') => {
                        chars.next();
                        f.push('"');
                    }
                    '"' => break,
                    c => f.push(c),
                }
            }
            if f.starts_with('\'') && f[1..].starts_with(FORMULA_START) {
                f.remove(0);
            }
        }
        // Up to the next comma.
        let mut more = false;
        for c in chars.by_ref() {
            if c == ',' {
                more = true;
                break;
            }
            f.push(c);
        }
        fields.push(f);
        if !more {
            return Some(fields);
        }
    }
}

impl Label {
    /// Writes the row (with newline).
    pub fn write(&self, w: &mut dyn Write) -> io::Result<()> {
        write!(
            w,
            "{},{},{:.2},{:.2},{:.2},{:.2},{:.3},{},{}",
            self.frame,
            self.id,
            self.x,
            self.y,
            self.w,
            self.h,
            self.visibility,
            csv_field(&self.model),
            self.event
        )?;
        match self.road {
            None => writeln!(w),
            Some(None) => writeln!(w, ",,,"),
            Some(Some((lane, d, v))) => writeln!(w, ",{lane},{d:.2},{v:.2}"),
        }
    }

    /// Parses a row written by [`Label::write`] (for tests and tools).
    pub fn parse(line: &str) -> Option<Label> {
        let f = csv_fields(line.trim_end_matches(['\r', '\n']))?;
        if f.len() != 9 && f.len() != 12 {
            return None;
        }
        let road = if f.len() == 12 {
            Some(if f[9].is_empty() {
                None
            } else {
                Some((f[9].parse().ok()?, f[10].parse().ok()?, f[11].parse().ok()?))
            })
        } else {
            None
        };
        let event = match f[8].as_str() {
            "moving" => Event::Moving,
            "stopped" => Event::Stopped,
            "reversing" => Event::Reversing,
            "queued" => Event::Queued,
            _ => return None,
        };
        Some(Label {
            frame: f[0].parse().ok()?,
            id: f[1].parse().ok()?,
            x: f[2].parse().ok()?,
            y: f[3].parse().ok()?,
            w: f[4].parse().ok()?,
            h: f[5].parse().ok()?,
            visibility: f[6].parse().ok()?,
            model: f[7].as_str().into(),
            event,
            road,
        })
    }
}

/// What the labels of a frame describe besides its plan: the instances the
/// plan was made of, what the scenario knows of those on their paths, and
/// the engine's road facts of the rest.
#[derive(Clone, Copy, Debug)]
pub struct Described<'a> {
    /// The frame's instances (the plan's indices point here): the
    /// scenario's on their paths first (`ids.len()` of them), then the
    /// engine's.
    pub instances: &'a [Instance],
    /// Label ids (1-based) of the scenario's instances, parallel to the
    /// first `ids.len()` instances.
    pub ids: &'a [usize],
    /// Whether each of those is queued at this frame, parallel to `ids`.
    pub queued: &'a [bool],
    /// Engine vehicle `n` is labelled with id `engine_ids_from + n` (the
    /// scenario's own ids end at `engine_ids_from`).
    pub engine_ids_from: usize,
    /// On a pack with a road: the engine's lane, distance and speed of the
    /// instances after `ids`, in order (`Some(&[])` when none are driven).
    pub road: Option<&'a [crate::scenario::traffic::RoadLabel]>,
}

/// Computes labels frame by frame, reusing its buffers.
pub struct Labeller {
    levels: usize,
    /// The render's level of detail: each polygon is measured with the
    /// levels it was drawn with.
    lod: Option<Lod>,
    /// Coverage (0..=1) of nearer instances per frame pixel.
    nearer: Vec<f32>,
    row: Vec<i32>,
    names: Vec<Arc<str>>,
}

impl Labeller {
    /// A labeller for `pack`, measuring polygons reconstructed with `levels`.
    pub fn new(pack: &ScenePack<'_>, levels: usize) -> Labeller {
        Labeller {
            levels,
            lod: None,
            nearer: vec![0.0; pack.width() * pack.height()],
            row: Vec::new(),
            names: (0..pack.vehicle_count())
                .map(|v| {
                    pack.vehicle(v)
                        .map_or(Arc::from(""), |m| Arc::from(m.name()))
                })
                .collect(),
        }
    }

    /// Measures each polygon with the levels the render's level of detail
    /// `lod` draws it with (`None`: `levels` for every instance).
    pub fn with_lod(mut self, lod: Option<Lod>) -> Labeller {
        self.lod = lod;
        self
    }

    /// Appends the labels of the frame `plan` was made for (written 1-based
    /// as `label_frame`) to `out`, in id order: exactly the instances the
    /// plan draws, with the windows and polygons it draws them at.
    pub fn frame(
        &mut self,
        pack: &ScenePack<'_>,
        plan: &FramePlan,
        what: Described<'_>,
        label_frame: u64,
        out: &mut Vec<Label>,
    ) {
        let Described {
            instances,
            ids,
            queued,
            engine_ids_from,
            road,
        } = what;
        let (fw, fh) = (pack.width(), pack.height());
        let frame = plan.frame();
        self.nearer.iter_mut().for_each(|v| *v = 0.0);
        let first = out.len();
        // Nearest first, so `nearer` holds what covers each one.
        let detail = Detail {
            lod: self.lod,
            levels: self.levels,
        };
        for ip in plan.in_draw_order().rev() {
            let i = ip.index();
            let Some(inst) = instances.get(i) else {
                continue;
            };
            let win = ip.window();
            let px = |q: i32| Q16(q).to_f64();
            let (x0, y0) = (px(win.x0).max(0.0), px(win.y0).max(0.0));
            let (x1, y1) = (px(win.x1).min(fw as f64), px(win.y1).min(fh as f64));
            if x1 <= x0 || y1 <= y0 {
                continue;
            }
            let mut total = 0f64;
            let mut visible = 0f64;
            let levels = pack
                .vehicle(ip.model() as usize)
                .map_or(self.levels, |m| plan.levels_at(ip, &m, detail));
            if let Some(poly) = ip.polygon(pack, levels) {
                let (mut bx0, mut by0, mut bx1, mut by1) = (i32::MAX, i32::MAX, i32::MIN, i32::MIN);
                for &(x, y) in poly.iter() {
                    bx0 = bx0.min(x >> 16);
                    by0 = by0.min(y >> 16);
                    bx1 = bx1.max((x >> 16) + 1);
                    by1 = by1.max((y >> 16) + 1);
                }
                let wide = (bx1 - bx0).max(0) as usize;
                // Polygons far outside the frame are clipped to a margin.
                let (by0, by1) = (by0.max(-(fh as i32)), by1.min(2 * fh as i32));
                if wide > 0 && wide <= 4 * fw + 64 {
                    self.row.resize(wide, 0);
                    for y in by0..by1 {
                        coverage_row(&poly, y as i64, bx0 as i64, &mut self.row);
                        let inside_y = y >= 0 && (y as usize) < fh;
                        for (j, &a) in self.row.iter().enumerate() {
                            if a <= 0 {
                                continue;
                            }
                            let a = a as f32 / ALPHA_ONE as f32;
                            total += a as f64;
                            let x = bx0 as i64 + j as i64;
                            if !inside_y || x < 0 || x as usize >= fw {
                                continue;
                            }
                            let (xu, yu) = (x as usize, y as usize);
                            let n = &mut self.nearer[yu * fw + xu];
                            if !pack.is_static(xu, yu) {
                                visible += (a * (1.0 - *n)) as f64;
                            }
                            *n = 1.0 - (1.0 - *n) * (1.0 - a);
                        }
                    }
                }
            }
            let visibility = if total > 0.0 {
                (visible / total).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let speed = inst.time.speed(frame);
            let is_queued = queued.get(i).copied().unwrap_or(false);
            // Instances past `ids` are the engine's, `road` parallel to them.
            let engine = road.and_then(|r| i.checked_sub(ids.len()).and_then(|k| r.get(k)));
            let event = if let Some(e) = engine {
                use lanesprite_traffic::Status;
                match e.status {
                    Status::Moving => Event::Moving,
                    Status::Queued => Event::Queued,
                    Status::Stopped => Event::Stopped,
                    Status::WrongWay => Event::Reversing,
                }
            } else if is_queued {
                Event::Queued
            } else if speed == 0 {
                Event::Stopped
            } else if speed < 0 {
                Event::Reversing
            } else {
                Event::Moving
            };
            out.push(Label {
                frame: label_frame,
                id: match engine {
                    Some(e) => engine_ids_from + e.id as usize,
                    None => ids.get(i).copied().unwrap_or(i + 1),
                },
                road: road.map(|_| engine.map(|e| (e.lane, e.distance_m, e.speed_kmh))),
                x: x0,
                y: y0,
                w: x1 - x0,
                h: y1 - y0,
                visibility,
                model: self
                    .names
                    .get(inst.model as usize)
                    .cloned()
                    .unwrap_or_else(|| Arc::from("")),
                event,
            });
        }
        out[first..].sort_by_key(|l| l.id);
    }
}

/// A labels CSV being written: atomically (a temporary beside the target,
/// renamed into place by [`LabelFile::commit`]: complete or absent) or
/// streamed (the target itself, flushed at every [`LabelFile::end_frame`]:
/// always the labels of exactly the frames sent).
pub struct LabelFile {
    /// The temporary, when written atomically.
    temp: Option<TempFile>,
    out: BufWriter<std::fs::File>,
    path: PathBuf,
}

impl LabelFile {
    /// Starts `path` atomically with the CSV header.
    pub fn create(path: &Path) -> Result<LabelFile, VideoError> {
        LabelFile::create_for(path, false)
    }

    /// Starts `path` with the CSV header, with the road columns
    /// (`lane,distance_m,speed_kmh`) when the pack has a road.
    pub fn create_for(path: &Path, road: bool) -> Result<LabelFile, VideoError> {
        let temp = TempFile::create(path)?;
        let file = temp.try_clone().map_err(|e| VideoError::io(path, e))?;
        LabelFile::start(Some(temp), file, path, road)
    }

    /// Starts `path` itself (replacing what it held) with the CSV header
    /// (road columns when `road`), for the labels of a stream.
    pub fn streamed(path: &Path, road: bool) -> Result<LabelFile, VideoError> {
        if path.is_dir() {
            return Err(VideoError::BadOutput {
                path: path.to_path_buf(),
                what: "is a folder, not a file".into(),
            });
        }
        let file = std::fs::File::create(path).map_err(|e| {
            if e.kind() == io::ErrorKind::NotFound {
                VideoError::NoOutputFolder {
                    dir: crate::io::parent_dir(path),
                }
            } else {
                VideoError::io(path, e)
            }
        })?;
        let mut lf = LabelFile::start(None, file, path, road)?;
        lf.end_frame()?;
        Ok(lf)
    }

    fn start(
        temp: Option<TempFile>,
        file: std::fs::File,
        path: &Path,
        road: bool,
    ) -> Result<LabelFile, VideoError> {
        let mut out = BufWriter::new(file);
        let header = if road { HEADER_ROAD } else { HEADER };
        writeln!(out, "{header}").map_err(|e| VideoError::io(path, e))?;
        Ok(LabelFile {
            temp,
            out,
            path: path.to_path_buf(),
        })
    }

    /// Appends rows.
    pub fn write(&mut self, rows: &[Label]) -> Result<(), VideoError> {
        for r in rows {
            r.write(&mut self.out)
                .map_err(|e| VideoError::io(&self.path, e))?;
        }
        Ok(())
    }

    /// A frame's rows are all written: a streamed file is flushed, so it
    /// ends on a whole frame whenever the run stops.
    pub fn end_frame(&mut self) -> Result<(), VideoError> {
        if self.temp.is_none() {
            self.out
                .flush()
                .map_err(|e| VideoError::io(&self.path, e))?;
        }
        Ok(())
    }

    /// Flushes and fsyncs (an atomic file's temporary): a full disk or an
    /// I/O error shows here, before the video it goes with is committed.
    pub fn sync(&mut self) -> Result<(), VideoError> {
        self.out
            .flush()
            .map_err(|e| VideoError::io(&self.path, e))?;
        match self.temp.as_mut() {
            Some(t) => t.sync(),
            None => Ok(()),
        }
    }

    /// Flushes, fsyncs and (written atomically) renames into place.
    pub fn commit(mut self) -> Result<(), VideoError> {
        self.sync()?;
        let LabelFile { temp, out, .. } = self;
        drop(out);
        match temp {
            Some(t) => t.commit(),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn label(model: &str) -> Label {
        Label {
            frame: 3,
            id: 7,
            x: 1.0,
            y: 2.5,
            w: 10.0,
            h: 4.25,
            visibility: 0.5,
            model: model.into(),
            event: Event::Moving,
            road: None,
        }
    }

    fn row(model: &str) -> String {
        let mut v = Vec::new();
        label(model).write(&mut v).unwrap();
        String::from_utf8(v).unwrap()
    }

    #[test]
    fn names_are_quoted_by_rfc_4180_and_formulas_neutralised() {
        assert_eq!(
            row("car-1"),
            "3,7,1.00,2.50,10.00,4.25,0.500,car-1,moving\n"
        );
        assert_eq!(
            row("a,b \"c\""),
            "3,7,1.00,2.50,10.00,4.25,0.500,\"a,b \"\"c\"\"\",moving\n"
        );
        for f in ["=SUM(A1)", "+1", "-2", "@cmd"] {
            let r = row(f);
            assert!(r.contains(&format!(",\"'{f}\",")), "{r}");
        }
        assert!(row("line\nbreak").contains("\"line\nbreak\""));
        for name in [
            "car-1",
            "a,b \"c\"",
            "=SUM(A1)",
            "'quoted",
            "",
            "x,",
            "\"",
            "-",
        ] {
            let back = Label::parse(&row(name)).unwrap_or_else(|| panic!("{name:?}"));
            assert_eq!(back, label(name), "{name:?}");
        }
        assert_eq!(
            csv_fields("a,,\"b,c\","),
            Some(vec!["a".into(), "".into(), "b,c".into(), "".into()])
        );
        assert_eq!(csv_fields("\"open"), None);
    }
}
