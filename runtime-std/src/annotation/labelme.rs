//! LabelMe JSON: importing one file per frame (rectangles as windows,
//! polygons as masks, matched by label) and exporting for review.

use super::*;
use serde::Deserialize;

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

/// Line of the first `"label": "<name>"` of every label in a JSON text, in
/// one pass over it (linear time, however many shapes and labels).
fn label_lines(text: &str) -> HashMap<String, usize> {
    let mut first = HashMap::new();
    for (i, line) in text.lines().enumerate() {
        let mut rest = line;
        while let Some(k) = rest.find("\"label\"") {
            rest = &rest[k + "\"label\"".len()..];
            let Some(v) = rest.trim_start().strip_prefix(':') else {
                continue;
            };
            let mut strings = serde_json::Deserializer::from_str(v).into_iter::<String>();
            if let Some(Ok(label)) = strings.next() {
                first.entry(label).or_insert(i + 1);
            }
        }
    }
    first
}

/// Per label in one LabelMe file: (label, rectangle, polygon).
type Found = (String, Option<[f64; 4]>, Option<Vec<[f64; 2]>>);

pub(super) fn labelme_files(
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
        // is first written (one pass over the file for all labels).
        let mut found: Vec<Found> = Vec::new();
        let mut slots: HashMap<&str, usize> = HashMap::new();
        let lines = label_lines(&e.text);
        let mut new_labels = 0usize;
        for shape in &e.doc.shapes {
            let label = shape.label.as_str();
            let line = lines.get(label).copied();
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
                line: lines.get(label.as_str()).copied(),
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

impl Annotations {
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
