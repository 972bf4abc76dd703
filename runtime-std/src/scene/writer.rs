//! The scene pack writer: quantises a [`SceneModel`] into the byte layout the
//! core reads (`lanesprite_core::pack` documents it), atomically.
//!
//! Quantisation. Every element is expressed in its unit (Q2.13 polygon and
//! shadow, Q8.7 sprite). Component `k`'s basis is scaled so its largest
//! element uses the full stored range (`β_k = max |b_k| / 32767`, or `/ 127`
//! for `i8`); the per-frame weight is `w_k = round(c_k · β_k · 2^S)`
//! (`S` = 15 or 7), saturated to `i16`, so the core's `round(w_k · b / 2^S)`
//! gives back `c_k · b_k`. The core sums `Σ w_k · b` in `i32` and rounds
//! once; a vehicle whose worst-case sum
//! (`lanesprite_core::appearance::accumulator_bound`) passes `i32` is summed
//! in `i64` by the core, so the writer has nothing to refuse. Trajectory `p`,
//! `q` round to Q15.16, `r` to Q1.30. Window corrections round to Q7.8 pixels
//! and exposure gains to Q2.13, both saturated to `i16` (gains at 0 from
//! below).
//!
//! Pyramid ([`pack_bytes_with`]): levels `1..=N` are made from the stored
//! (quantised) level-0 mean and basis by `lanesprite_core::pyramid`'s
//! exact integer area average, rounded to nearest once and saturated to
//! the stored type, in the same Q formats and with the same basis scales;
//! a vehicle gets at most the levels that still shrink its common size.

use crate::scene::model::{PartKind, SceneModel};
use lanesprite_core::checksum::Crc32;
use lanesprite_core::fixed::PIXEL;
use lanesprite_core::pack::layout::{header as hd, rational as rt, table as tb, vehicle as vh};
use lanesprite_core::pack::{
    pair_basis, CORRECTION_BITS, FLAG_EXPOSURE, FLAG_OCCLUSION, FLAG_ROAD, HEADER_BYTES, MAGIC,
    MAX_COMPONENTS, MAX_VERTICES, NAME_BYTES, VEHICLE_HEADER_BYTES, VERSION, VFLAG_BASIS_I8,
    VFLAG_CORRECTIONS, VFLAG_PYRAMID, VFLAG_SHADOW,
};
use lanesprite_core::pyramid;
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

/// Serialise `model` into pack bytes (no pyramid).
pub fn pack_bytes(model: &SceneModel, precision: Precision) -> Result<Vec<u8>, PackWriteError> {
    pack_bytes_with(model, precision, 0)
}

/// Serialise `model` into pack bytes with a mip pyramid of up to `pyramid`
/// levels above level 0 per vehicle (0: none, the bytes of
/// [`pack_bytes`]; at most `lanesprite_core::pyramid::MAX_LEVELS`).
pub fn pack_bytes_with(
    model: &SceneModel,
    precision: Precision,
    pyramid: usize,
) -> Result<Vec<u8>, PackWriteError> {
    let pyramid = pyramid.min(pyramid::MAX_LEVELS);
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
    let exposure = if model.exposure.is_empty() {
        0
    } else {
        if model.exposure.len() != model.source_frames as usize {
            return Err(scene_err(
                "exposure track length differs from the input's frames",
            ));
        }
        let off = out.len();
        for &g in &model.exposure {
            let q = (g as f64 * 8192.0).round().clamp(0.0, i16::MAX as f64) as i16;
            out.extend_from_slice(&q.to_le_bytes());
        }
        off
    };
    let table = out.len();
    out.resize(table + tb::BYTES * model.vehicles.len(), 0);
    for i in 0..model.vehicles.len() {
        let rec = vehicle_record(model, i, precision, pyramid)?;
        let off = out.len() as u32;
        let entry = table + tb::BYTES * i;
        put(&mut out, entry + tb::RECORD, &off.to_le_bytes());
        put(
            &mut out,
            entry + tb::RECORD_BYTES,
            &(rec.len() as u32).to_le_bytes(),
        );
        out.extend_from_slice(&rec);
    }
    let (road_off, road_len) = match &model.road {
        Some(r) => {
            if r.lanes.is_empty()
                || r.lanes.len() > lanesprite_core::road::MAX_ROAD_LANES
                || r.lanes.iter().any(|l| {
                    !(2..=lanesprite_core::road::MAX_ROAD_POINTS).contains(&l.points.len())
                        || l.members
                            .iter()
                            .any(|&m| m as usize >= model.vehicles.len())
                })
            {
                return Err(scene_err(
                    "road: lane count, points or members out of range",
                ));
            }
            let bytes = crate::scene::road::road_bytes(r);
            let off = out.len();
            out.extend_from_slice(&bytes);
            (off, bytes.len())
        }
        None => (0, 0),
    };
    let total = out.len();
    if total > u32::MAX as usize {
        return Err(PackWriteError::OutOfRange {
            vehicle: String::new(),
            what: "pack bytes",
            value: total as f64,
        });
    }
    let h = &mut out[..HEADER_BYTES];
    put(h, hd::MAGIC, &MAGIC);
    // The lowest version that holds the content, so that a pack without the
    // newer sections keeps its bytes (and older readers): a road needs
    // version 2, an exposure track or window corrections version 3, a
    // pyramid version 4, a basis of two or more components version 5 (its
    // pair order differs from the component-major order before; with one
    // component or none the two orders are the same bytes).
    let pyramids = model
        .vehicles
        .iter()
        .any(|v| useful_levels(v.common, pyramid) > 0);
    let paired = model.vehicles.iter().any(|v| v.components() >= 2);
    let version: u16 = if paired {
        VERSION
    } else if pyramids {
        4
    } else if exposure != 0 || model.vehicles.iter().any(|v| !v.corrections.is_empty()) {
        3
    } else if model.road.is_some() {
        2
    } else {
        1
    };
    put(h, hd::VERSION, &version.to_le_bytes());
    put(h, hd::HEADER_BYTES, &(HEADER_BYTES as u16).to_le_bytes());
    put(h, hd::TOTAL_BYTES, &(total as u32).to_le_bytes());
    put(h, hd::WIDTH, &(model.width as u16).to_le_bytes());
    put(h, hd::HEIGHT, &(model.height as u16).to_le_bytes());
    h[hd::LAYOUT] = layout.code();
    h[hd::FLAGS] = if model.occlusion.is_some() {
        FLAG_OCCLUSION
    } else {
        0
    } | if model.road.is_some() { FLAG_ROAD } else { 0 }
        | if exposure != 0 { FLAG_EXPOSURE } else { 0 };
    put(
        h,
        hd::VEHICLES,
        &(model.vehicles.len() as u16).to_le_bytes(),
    );
    put(h, hd::FPS_NUM, &model.fps.0.to_le_bytes());
    put(h, hd::FPS_DEN, &model.fps.1.to_le_bytes());
    put(h, hd::SOURCE_FRAMES, &model.source_frames.to_le_bytes());
    put(h, hd::BACKGROUND, &(background as u32).to_le_bytes());
    put(h, hd::OCCLUSION, &(occlusion as u32).to_le_bytes());
    put(h, hd::TABLE, &(table as u32).to_le_bytes());
    put(h, hd::ROAD, &(road_off as u32).to_le_bytes());
    put(h, hd::ROAD_BYTES, &(road_len as u32).to_le_bytes());
    put(h, hd::EXPOSURE, &(exposure as u32).to_le_bytes());
    // The CRC field is still zero: the checksum of the pack with it as 0.
    let mut crc = Crc32::new();
    crc.update(&out);
    let sum = crc.finish();
    put(&mut out, hd::CRC, &sum.to_le_bytes());
    Ok(out)
}

/// `bytes` into `buf` at `at` (a field of `lanesprite_core::pack::layout`).
fn put(buf: &mut [u8], at: usize, bytes: &[u8]) {
    buf[at..at + bytes.len()].copy_from_slice(bytes);
}

/// Pyramid levels (at most `wanted`) that still shrink a `common`-sized
/// model: level `L` is stored while level `L − 1` is larger than 1 × 1.
fn useful_levels(common: (usize, usize), wanted: usize) -> usize {
    (1..=wanted)
        .take_while(|&l| pyramid::level_size(common.0, common.1, l - 1) != (1, 1))
        .count()
}

fn vehicle_record(
    model: &SceneModel,
    i: usize,
    precision: Precision,
    pyramid: usize,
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
        return Err(shape("more components than a pack holds (MAX_COMPONENTS)"));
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
    if !v.corrections.is_empty() && v.corrections.len() != v.coeffs.len() {
        return Err(shape(
            "correction track length differs from the coefficient track's",
        ));
    }
    let units: Vec<f64> = (0..n).map(|e| unit(v.kind(layout, e))).collect();
    let (qmax, shift) = match precision {
        Precision::I16 => (32767.0, 15),
        Precision::I8 => (127.0, 7),
    };

    let mut r = vec![0u8; VEHICLE_HEADER_BYTES];
    put(&mut r, vh::NAME, name.as_bytes());
    put(&mut r, vh::COMMON_WIDTH, &(v.common.0 as u16).to_le_bytes());
    put(
        &mut r,
        vh::COMMON_HEIGHT,
        &(v.common.1 as u16).to_le_bytes(),
    );
    put(&mut r, vh::VERTICES, &(v.vertices as u16).to_le_bytes());
    put(&mut r, vh::COMPONENTS, &(k as u16).to_le_bytes());
    let mut flags = 0u16;
    if v.has_shadow {
        flags |= VFLAG_SHADOW;
    }
    if precision == Precision::I8 {
        flags |= VFLAG_BASIS_I8;
    }
    if !v.corrections.is_empty() {
        flags |= VFLAG_CORRECTIONS;
    }
    let levels = useful_levels(v.common, pyramid);
    if levels > 0 {
        flags |= VFLAG_PYRAMID;
        put(&mut r, vh::PYRAMID_LEVELS, &(levels as u16).to_le_bytes());
    }
    put(&mut r, vh::FLAGS, &flags.to_le_bytes());
    put(&mut r, vh::T_REF, &(v.t_ref as i32).to_le_bytes());
    for c in 0..4 {
        let [p, qq, rr] = v.traj[c];
        let o = vh::TRAJECTORY + rt::BYTES * c;
        let pq = q(p, PIXEL as f64, name, "trajectory p")?;
        put(&mut r, o + rt::P, &pq.to_le_bytes());
        let qq = q(qq, PIXEL as f64, name, "trajectory q")?;
        put(&mut r, o + rt::Q, &qq.to_le_bytes());
        if rr.abs() >= 2.0 {
            return Err(PackWriteError::OutOfRange {
                vehicle: name.into(),
                what: "trajectory r",
                value: rr,
            });
        }
        let rq = q(rr, (1u64 << 30) as f64, name, "trajectory r")?;
        put(&mut r, o + rt::R, &rq.to_le_bytes());
    }
    let frames = [
        (vh::PATH_START, v.path.0),
        (vh::PATH_END, v.path.1),
        (vh::OBSERVED_START, v.observed.0),
        (vh::OBSERVED_END, v.observed.1),
        (vh::TRACK_START, v.track_first),
    ];
    for (at, f) in frames {
        let f32_ = i32::try_from(f).map_err(|_| PackWriteError::OutOfRange {
            vehicle: name.into(),
            what: "frame number",
            value: f as f64,
        })?;
        put(&mut r, at, &f32_.to_le_bytes());
    }
    put(
        &mut r,
        vh::TRACK_LEN,
        &(v.coeffs.len() as u32).to_le_bytes(),
    );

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
    let unit = (1u32 << CORRECTION_BITS) as f64;
    for c in &v.corrections {
        for &x in c {
            r.extend_from_slice(&sat16(x as f64 * unit).to_le_bytes());
        }
    }
    // Levels are downsampled from the component-major level-0 basis, then
    // every basis goes into version 5's pair order.
    let es = match precision {
        Precision::I16 => 2,
        Precision::I8 => 1,
    };
    let basis0 = VEHICLE_HEADER_BYTES + 2 * n..VEHICLE_HEADER_BYTES + 2 * n + es * k * n;
    let mut pyramid_bytes = Vec::new();
    for l in 1..=levels {
        let level = level_vectors(
            &r,
            layout,
            v.common,
            v.vertices,
            v.has_shadow,
            k,
            n,
            precision,
            l,
        );
        pyramid_bytes.extend_from_slice(&level);
    }
    let src = r[basis0.clone()].to_vec();
    pair_basis(&src, &mut r[basis0], es, k, n);
    r.extend_from_slice(&pyramid_bytes);
    Ok(r)
}

/// Level `level` of a record `r` whose level-0 mean (`n` elements) and
/// basis (`k` rows, `precision`) follow its header: the level's mean and
/// basis bytes, area-averaged from the stored values
/// (`lanesprite_core::pyramid::downsample_vector`).
#[allow(clippy::too_many_arguments)]
fn level_vectors(
    r: &[u8],
    layout: lanesprite_core::frame::Layout,
    common: (usize, usize),
    vertices: usize,
    shadow: bool,
    k: usize,
    n: usize,
    precision: Precision,
    level: usize,
) -> Vec<u8> {
    let nl = pyramid::level_elements(layout, common, vertices, shadow, level);
    let mean_at = VEHICLE_HEADER_BYTES;
    let basis_at = mean_at + 2 * n;
    let i16_at = |o: usize| i16::from_le_bytes([r[o], r[o + 1]]) as i32;
    // One stored vector (read element by element) downsampled to level
    // `level`, saturated to `range`.
    let down = |range: (i32, i32), read: &dyn Fn(usize) -> i32| {
        let mut vals = vec![0i32; nl];
        pyramid::downsample_vector(
            layout,
            common,
            vertices,
            shadow,
            level,
            range,
            read,
            |e, x| vals[e] = x,
        );
        vals
    };
    let mut out = Vec::new();
    let i16_bytes = |vals: Vec<i32>| vals.into_iter().flat_map(|x| (x as i16).to_le_bytes());
    out.extend(i16_bytes(down((i16::MIN as i32, i16::MAX as i32), &|e| {
        i16_at(mean_at + 2 * e)
    })));
    let mut basis = Vec::new();
    for c in 0..k {
        match precision {
            Precision::I16 => {
                let row = basis_at + 2 * c * n;
                basis.extend(i16_bytes(down((-32767, 32767), &|e| i16_at(row + 2 * e))));
            }
            Precision::I8 => {
                let row = basis_at + c * n;
                let vals = down((-127, 127), &|e| r[row + e] as i8 as i32);
                basis.extend(vals.iter().map(|&x| x as i8 as u8));
            }
        }
    }
    let es = basis.len() / (k * nl).max(1);
    let at = out.len();
    out.resize(at + basis.len(), 0);
    pair_basis(&basis, &mut out[at..], es, k, nl);
    out
}
