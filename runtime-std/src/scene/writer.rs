//! The scene pack writer: quantises a [`SceneModel`] into the byte layout the
//! core reads (`lanesprite_core::pack` documents it), atomically.
//!
//! Quantisation. Every element is expressed in its unit (Q2.13 polygon and
//! shadow, Q8.7 sprite). Component `k`'s basis is scaled so its largest
//! element uses the full stored range (`β_k = max |b_k| / 32767`, or `/ 127`
//! for `i8`); the per-frame weight is `w_k = round(c_k · β_k · 2^S)`
//! (`S` = 15 or 7), saturated to `i16`, so the core's `round(w_k · b / 2^S)`
//! gives back `c_k · b_k`. Trajectory `p`, `q` round to Q15.16, `r` to Q1.30.

use crate::scene::model::{PartKind, SceneModel};
use lanesprite_core::checksum::Crc32;
use lanesprite_core::pack::{
    FLAG_OCCLUSION, HEADER_BYTES, MAGIC, MAX_COMPONENTS, MAX_VERTICES, NAME_BYTES,
    VEHICLE_HEADER_BYTES, VERSION, VFLAG_BASIS_I8, VFLAG_SHADOW,
};
use std::fmt;

/// How the basis is stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Precision {
    /// 16-bit basis: within a few 1/1000 grey level of the f32 model.
    #[default]
    I16,
    /// 8-bit basis: half the bytes, visibly coarser at high K.
    I8,
}

/// Why a model cannot be written as a pack.
#[derive(Debug, Clone, PartialEq)]
pub enum PackWriteError {
    /// A value does not fit the format.
    OutOfRange {
        /// Vehicle name (empty for the scene).
        vehicle: String,
        /// What.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// Array sizes disagree with the declared geometry.
    Shape {
        /// Vehicle name (empty for the scene).
        vehicle: String,
        /// What.
        what: &'static str,
    },
}

impl fmt::Display for PackWriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PackWriteError::OutOfRange {
                vehicle,
                what,
                value,
            } => {
                write!(
                    f,
                    "vehicle \"{vehicle}\": {what} {value} does not fit the pack format"
                )
            }
            PackWriteError::Shape { vehicle, what } => write!(f, "vehicle \"{vehicle}\": {what}"),
        }
    }
}

impl std::error::Error for PackWriteError {}

fn unit(kind: PartKind) -> f64 {
    match kind {
        PartKind::Polygon | PartKind::Shadow => 8192.0,
        PartKind::Sprite => 128.0,
    }
}

fn q(v: f64, scale: f64, vehicle: &str, what: &'static str) -> Result<i32, PackWriteError> {
    let x = (v * scale).round();
    if !x.is_finite() || x > i32::MAX as f64 || x < i32::MIN as f64 {
        return Err(PackWriteError::OutOfRange {
            vehicle: vehicle.into(),
            what,
            value: v,
        });
    }
    Ok(x as i32)
}

fn sat16(x: f64) -> i16 {
    x.round().clamp(i16::MIN as f64, i16::MAX as f64) as i16
}

/// Serialise `model` into pack bytes.
pub fn pack_bytes(model: &SceneModel, precision: Precision) -> Result<Vec<u8>, PackWriteError> {
    let layout = model.layout;
    let scene_err = |what| PackWriteError::Shape {
        vehicle: String::new(),
        what,
    };
    if model.background.layout != layout
        || model.background.width != model.width
        || model.background.height != model.height
    {
        return Err(scene_err("background does not match the scene geometry"));
    }
    if let Some(o) = &model.occlusion {
        if o.len() != model.width * model.height {
            return Err(scene_err("occlusion map size"));
        }
    }
    let mut out = vec![0u8; HEADER_BYTES];
    let background = out.len();
    for p in &model.background.planes {
        out.extend_from_slice(p);
    }
    let occlusion = if let Some(map) = &model.occlusion {
        let off = out.len();
        let stride = model.width.div_ceil(8);
        let mut bits = vec![0u8; stride * model.height];
        for y in 0..model.height {
            for x in 0..model.width {
                if map[y * model.width + x] {
                    bits[y * stride + x / 8] |= 1 << (x % 8);
                }
            }
        }
        out.extend_from_slice(&bits);
        off
    } else {
        0
    };
    let table = out.len();
    out.resize(table + 8 * model.vehicles.len(), 0);
    for (i, v) in model.vehicles.iter().enumerate() {
        let rec = vehicle_record(model, i, precision)?;
        let off = out.len() as u32;
        out[table + 8 * i..table + 8 * i + 4].copy_from_slice(&off.to_le_bytes());
        out[table + 8 * i + 4..table + 8 * i + 8]
            .copy_from_slice(&(rec.len() as u32).to_le_bytes());
        out.extend_from_slice(&rec);
        let _ = v;
    }
    let total = out.len();
    if total > u32::MAX as usize {
        return Err(PackWriteError::OutOfRange {
            vehicle: String::new(),
            what: "pack bytes",
            value: total as f64,
        });
    }
    let h = &mut out[..HEADER_BYTES];
    h[0..4].copy_from_slice(&MAGIC);
    h[4..6].copy_from_slice(&VERSION.to_le_bytes());
    h[6..8].copy_from_slice(&(HEADER_BYTES as u16).to_le_bytes());
    h[8..12].copy_from_slice(&(total as u32).to_le_bytes());
    h[16..18].copy_from_slice(&(model.width as u16).to_le_bytes());
    h[18..20].copy_from_slice(&(model.height as u16).to_le_bytes());
    h[20] = layout.code();
    h[21] = if model.occlusion.is_some() {
        FLAG_OCCLUSION
    } else {
        0
    };
    h[22..24].copy_from_slice(&(model.vehicles.len() as u16).to_le_bytes());
    h[24..28].copy_from_slice(&model.fps.0.to_le_bytes());
    h[28..32].copy_from_slice(&model.fps.1.to_le_bytes());
    h[32..36].copy_from_slice(&model.source_frames.to_le_bytes());
    h[36..40].copy_from_slice(&(background as u32).to_le_bytes());
    h[40..44].copy_from_slice(&(occlusion as u32).to_le_bytes());
    h[44..48].copy_from_slice(&(table as u32).to_le_bytes());
    let mut crc = Crc32::new();
    crc.update(&out);
    let sum = crc.finish();
    out[12..16].copy_from_slice(&sum.to_le_bytes());
    Ok(out)
}

fn vehicle_record(
    model: &SceneModel,
    i: usize,
    precision: Precision,
) -> Result<Vec<u8>, PackWriteError> {
    let layout = model.layout;
    let v = &model.vehicles[i];
    let name = v.name.as_str();
    let shape = |what| PackWriteError::Shape {
        vehicle: name.into(),
        what,
    };
    let n = v.elements(layout);
    let k = v.components();
    if v.name.is_empty() || v.name.len() > NAME_BYTES || v.name.contains('\0') {
        return Err(shape("name must be 1 to 24 bytes without NUL"));
    }
    if v.vertices < 3 || v.vertices > MAX_VERTICES {
        return Err(shape("polygon vertex count must be 3..=64"));
    }
    if k > MAX_COMPONENTS {
        return Err(shape("more than 64 components"));
    }
    if v.mean.len() != n || v.basis.iter().any(|b| b.len() != n) {
        return Err(shape(
            "mean or basis length differs from the appearance vector",
        ));
    }
    if v.coeffs.is_empty() || v.coeffs.iter().any(|c| c.len() != k) {
        return Err(shape("coefficient track empty or of the wrong width"));
    }
    if v.eigenvalues.len() != k {
        return Err(shape("eigenvalue count differs from the component count"));
    }
    let units: Vec<f64> = (0..n).map(|e| unit(v.kind(layout, e))).collect();
    let (qmax, shift) = match precision {
        Precision::I16 => (32767.0, 15),
        Precision::I8 => (127.0, 7),
    };

    let mut r = vec![0u8; VEHICLE_HEADER_BYTES];
    r[..name.len()].copy_from_slice(name.as_bytes());
    r[24..26].copy_from_slice(&(v.common.0 as u16).to_le_bytes());
    r[26..28].copy_from_slice(&(v.common.1 as u16).to_le_bytes());
    r[28..30].copy_from_slice(&(v.vertices as u16).to_le_bytes());
    r[30..32].copy_from_slice(&(k as u16).to_le_bytes());
    let mut flags = 0u16;
    if v.has_shadow {
        flags |= VFLAG_SHADOW;
    }
    if precision == Precision::I8 {
        flags |= VFLAG_BASIS_I8;
    }
    r[32..34].copy_from_slice(&flags.to_le_bytes());
    r[36..40].copy_from_slice(&(v.t_ref as i32).to_le_bytes());
    for c in 0..4 {
        let [p, qq, rr] = v.traj[c];
        let o = 40 + 12 * c;
        r[o..o + 4].copy_from_slice(&q(p, 65536.0, name, "trajectory p")?.to_le_bytes());
        r[o + 4..o + 8].copy_from_slice(&q(qq, 65536.0, name, "trajectory q")?.to_le_bytes());
        if rr.abs() >= 2.0 {
            return Err(PackWriteError::OutOfRange {
                vehicle: name.into(),
                what: "trajectory r",
                value: rr,
            });
        }
        r[o + 8..o + 12]
            .copy_from_slice(&q(rr, (1u64 << 30) as f64, name, "trajectory r")?.to_le_bytes());
    }
    let frames = [
        v.path.0,
        v.path.1,
        v.observed.0,
        v.observed.1,
        v.track_first,
    ];
    for (j, f) in frames.iter().enumerate() {
        let f32_ = i32::try_from(*f).map_err(|_| PackWriteError::OutOfRange {
            vehicle: name.into(),
            what: "frame number",
            value: *f as f64,
        })?;
        r[88 + 4 * j..92 + 4 * j].copy_from_slice(&f32_.to_le_bytes());
    }
    r[108..112].copy_from_slice(&(v.coeffs.len() as u32).to_le_bytes());

    for (e, &m) in v.mean.iter().enumerate() {
        r.extend_from_slice(&sat16(m as f64 * units[e]).to_le_bytes());
    }
    let mut scales = Vec::with_capacity(k);
    for b in &v.basis {
        let peak = b
            .iter()
            .zip(&units)
            .map(|(&x, &u)| (x as f64 * u).abs())
            .fold(0.0, f64::max);
        let beta = if peak > 0.0 { peak / qmax } else { 1.0 };
        scales.push(beta);
        for (&x, &u) in b.iter().zip(&units) {
            let s = (x as f64 * u / beta).round().clamp(-qmax, qmax);
            match precision {
                Precision::I16 => r.extend_from_slice(&(s as i16).to_le_bytes()),
                Precision::I8 => r.push(s as i8 as u8),
            }
        }
    }
    for &s in &scales {
        r.extend_from_slice(&(s as f32).to_bits().to_le_bytes());
    }
    for &e in &v.eigenvalues {
        r.extend_from_slice(&(e as f32).to_bits().to_le_bytes());
    }
    let gain = (1u32 << shift) as f64;
    for c in &v.coeffs {
        for (kk, &ck) in c.iter().enumerate() {
            r.extend_from_slice(&sat16(ck as f64 * scales[kk] * gain).to_le_bytes());
        }
    }
    Ok(r)
}
