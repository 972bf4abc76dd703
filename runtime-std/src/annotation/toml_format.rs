//! The annotation TOML format: reading it (with the line of every vehicle,
//! key and vertex for error messages) and writing it back.

use super::*;
use crate::text::LineIndex;
use ::toml::Spanned;
use serde::Deserialize;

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
    dash_cycle_m: Option<f64>,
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

pub(super) fn parse_toml(
    text: &str,
    file: &Path,
) -> Result<(Annotations, SourceMap), AnnotationError> {
    // One index for every span: a file with a million vertices is not
    // scanned a million times.
    let lines = LineIndex::new(text);
    let at = |pos: Option<usize>| Location {
        file: file.to_path_buf(),
        line: pos.map(|p| lines.line(p)),
    };
    let raw: RawFile = ::toml::from_str(text).map_err(|e| AnnotationError::Parse {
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
        if !(ok(r.lane_width_m)
            && ok(r.focal_px)
            && ok(r.dash_cycle_m)
            && r.principal_y.is_none_or(f64::is_finite))
        {
            return Err(AnnotationError::Parse {
                at: at(Some(span.start)),
                message: "[road]: lane_width_m, focal_px and dash_cycle_m must be positive, principal_y finite"
                    .into(),
            });
        }
        annotations.road = RoadHints {
            lane_width_m: r.lane_width_m,
            focal_px: r.focal_px,
            principal_y: r.principal_y,
            dash_cycle_m: r.dash_cycle_m,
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

impl Annotations {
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
