//! Tiny scene packs for the core's own unit tests, built without std or
//! alloc into a fixed buffer from a [`PackSpec`], with the byte layout of
//! [`crate::pack::layout`]: the core can test its renderer alone.
//!
//! Contents are deterministic (an LCG from the spec's seed): a textured
//! background, an optional occlusion map, and per vehicle an octagon-ish
//! polygon, random sprite planes, an optional shadow map, a random basis and
//! coefficient track, and a trajectory given in the spec.

use crate::checksum::crc32;
use crate::fixed::FRAME;
use crate::frame::Layout;
use crate::pack::layout::{header as hd, rational as rt, table as tb, vehicle as vh};
use crate::pack::{basis_index, ScenePack, MAGIC, VERSION, VFLAG_BASIS_I8, VFLAG_SHADOW};
use crate::scenario::{Instance, TimeMap};
use crate::trajectory::Rational;

/// Buffer size of [`Built`]: enough for every pack the tests build.
pub(crate) const CAP: usize = 48 * 1024;

/// One vehicle of a test pack.
#[derive(Clone, Copy, Debug)]
pub(crate) struct VehicleSpec {
    pub(crate) name: &'static str,
    /// Common sprite size `(W, H)`.
    pub(crate) common: (usize, usize),
    pub(crate) vertices: usize,
    pub(crate) components: usize,
    pub(crate) shadow: bool,
    pub(crate) basis_i8: bool,
    /// Window `(x0, y0, x1, y1)` in px at frame 0 and its velocity in px per
    /// frame (uniform motion), and a perspective term `r` (Q1.30).
    pub(crate) window: (f32, f32, f32, f32),
    pub(crate) velocity: (f32, f32),
    pub(crate) r: i32,
    /// Drawable path, first and last input frame.
    pub(crate) path: (i32, i32),
    pub(crate) track_len: usize,
}

impl VehicleSpec {
    /// A vehicle of common size `common` starting at `window`, moving by
    /// `velocity`, with a shadow, an `i16` basis of 3 components and a
    /// 40-frame path.
    pub(crate) const fn new(
        name: &'static str,
        common: (usize, usize),
        window: (f32, f32, f32, f32),
        velocity: (f32, f32),
    ) -> VehicleSpec {
        VehicleSpec {
            name,
            common,
            vertices: 6,
            components: 3,
            shadow: true,
            basis_i8: false,
            window,
            velocity,
            r: 0,
            path: (0, 39),
            track_len: 40,
        }
    }
}

/// A test pack.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PackSpec<'v> {
    pub(crate) layout: Layout,
    pub(crate) width: usize,
    pub(crate) height: usize,
    /// Static luma pixels (a gantry), if any: columns `[x0, x1)` of rows
    /// `[y0, y1)`.
    pub(crate) gantry: Option<((usize, usize), (usize, usize))>,
    pub(crate) vehicles: &'v [VehicleSpec],
    pub(crate) seed: u64,
}

/// The three vehicles most tests use: a normal one, a wide one overlapping
/// it, and a tiny one (common size below the bicubic support: the clamped
/// sampler), all crossing the gantry.
pub(crate) const VEHICLES: [VehicleSpec; 3] = [
    VehicleSpec::new("car", (8, 6), (-6.0, 4.0, 6.5, 13.25), (1.25, 0.5)),
    VehicleSpec {
        basis_i8: true,
        shadow: false,
        ..VehicleSpec::new("van", (10, 7), (30.0, 2.5, 44.0, 15.0), (-0.75, 0.375))
    },
    VehicleSpec {
        components: 2,
        vertices: 4,
        ..VehicleSpec::new("bike", (3, 2), (12.0, 18.0, 16.5, 22.0), (0.5, -0.25))
    },
];

/// The default test scene in `layout`: 40 × 30 px, a gantry over columns
/// 4..30 of rows 12..15, [`VEHICLES`].
pub(crate) fn scene(layout: Layout) -> PackSpec<'static> {
    PackSpec {
        layout,
        width: 40,
        height: 30,
        gantry: Some(((4, 30), (12, 15))),
        vehicles: &VEHICLES,
        seed: 3,
    }
}

/// A built pack: its bytes in a fixed buffer.
pub(crate) struct Built {
    pub(crate) buf: [u8; CAP],
    pub(crate) len: usize,
}

impl Built {
    /// The pack's bytes.
    pub(crate) fn bytes(&self) -> &[u8] {
        &self.buf[..self.len]
    }

    /// The parsed pack (the builder writes valid packs).
    pub(crate) fn pack(&self) -> ScenePack<'_> {
        ScenePack::parse(self.bytes()).expect("test pack parses")
    }

    /// The bytes with `f` applied, then length and CRC written anew.
    pub(crate) fn patched(&self, f: impl FnOnce(&mut [u8])) -> Built {
        let mut b = Built {
            buf: self.buf,
            len: self.len,
        };
        f(&mut b.buf[..b.len]);
        reseal(&mut b.buf[..b.len]);
        b
    }

    /// Where vehicle `v`'s record starts.
    pub(crate) fn record(&self, v: usize) -> usize {
        let table = u32_at(&self.buf, hd::TABLE);
        u32_at(&self.buf, table + v * tb::BYTES + tb::RECORD)
    }
}

fn u32_at(b: &[u8], at: usize) -> usize {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]) as usize
}

/// Write the total length and the CRC of `b` into its header.
pub(crate) fn reseal(b: &mut [u8]) {
    let n = b.len() as u32;
    put(b, hd::TOTAL_BYTES, &n.to_le_bytes());
    put(b, hd::CRC, &[0; 4]);
    let c = crc32(b);
    put(b, hd::CRC, &c.to_le_bytes());
}

fn put(b: &mut [u8], at: usize, v: &[u8]) {
    b[at..at + v.len()].copy_from_slice(v);
}

/// The tests' deterministic pseudo-random stream: a 64-bit LCG (Knuth's
/// MMIX constants), one copy for every test module of the crate.
pub(crate) struct Lcg(pub(crate) u64);

impl Lcg {
    /// The next state, all 64 bits (callers take the high ones).
    pub(crate) fn step(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// The high 32 bits of the next state.
    pub(crate) fn next(&mut self) -> u32 {
        (self.step() >> 32) as u32
    }

    /// An `i16`, often one of the extremes.
    pub(crate) fn i16(&mut self) -> i16 {
        match self.next() % 8 {
            0 => i16::MIN,
            1 => i16::MAX,
            2 => 0,
            _ => self.next() as i16,
        }
    }

    /// Uniform in `lo..=hi`.
    pub(crate) fn range(&mut self, lo: i32, hi: i32) -> i32 {
        lo + ((self.step() >> 33) % (hi - lo + 1) as u64) as i32
    }
}

/// Q15.16 of `v` px.
fn q16(v: f32) -> i32 {
    (v * 65536.0) as i32
}

/// Build `spec` into a fixed buffer.
pub(crate) fn build(spec: &PackSpec<'_>) -> Built {
    let mut out = Built {
        buf: [0; CAP],
        len: 0,
    };
    let b = &mut out.buf;
    let (layout, w, h) = (spec.layout, spec.width, spec.height);
    let mut rng = Lcg(spec.seed);
    let mut at = hd::BYTES;
    // Background: a gradient with noise.
    let background = at;
    for p in 0..layout.planes() {
        let (pw, ph) = layout.plane_size(p, w, h);
        for y in 0..ph {
            for x in 0..pw {
                b[at] = (40 + 3 * x + 5 * y + 20 * p) as u8 ^ rng.range(0, 7) as u8;
                at += 1;
            }
        }
    }
    let occlusion = match spec.gantry {
        Some(((x0, x1), (y0, y1))) => {
            let off = at;
            let stride = w.div_ceil(8);
            for y in y0..y1.min(h) {
                for x in x0..x1.min(w) {
                    b[off + y * stride + x / 8] |= 1 << (x % 8);
                }
            }
            at += stride * h;
            off
        }
        None => 0,
    };
    let table = at;
    at += spec.vehicles.len() * tb::BYTES;
    for (i, v) in spec.vehicles.iter().enumerate() {
        let rec = at;
        let (cw, ch) = v.common;
        let mut elements = 2 * v.vertices;
        for p in 0..layout.planes() {
            let (pw, ph) = layout.plane_size(p, cw, ch);
            elements += pw * ph;
        }
        let shadow_len = if v.shadow { cw * ch } else { 0 };
        elements += shadow_len;
        let k = v.components;
        // Header.
        put(b, rec + vh::NAME, v.name.as_bytes());
        put(b, rec + vh::COMMON_WIDTH, &(cw as u16).to_le_bytes());
        put(b, rec + vh::COMMON_HEIGHT, &(ch as u16).to_le_bytes());
        put(b, rec + vh::VERTICES, &(v.vertices as u16).to_le_bytes());
        put(b, rec + vh::COMPONENTS, &(k as u16).to_le_bytes());
        let flags =
            if v.shadow { VFLAG_SHADOW } else { 0 } | if v.basis_i8 { VFLAG_BASIS_I8 } else { 0 };
        put(b, rec + vh::FLAGS, &flags.to_le_bytes());
        put(b, rec + vh::T_REF, &0i32.to_le_bytes());
        let (x0, y0, x1, y1) = v.window;
        let (vx, vy) = v.velocity;
        for (c, (q, p)) in [(x0, vx), (y0, vy), (x1, vx), (y1, vy)].iter().enumerate() {
            let rat = Rational {
                p: q16(*p),
                q: q16(*q),
                r: v.r,
            };
            let o = rec + vh::TRAJECTORY + c * rt::BYTES;
            put(b, o + rt::P, &rat.p.to_le_bytes());
            put(b, o + rt::Q, &rat.q.to_le_bytes());
            put(b, o + rt::R, &rat.r.to_le_bytes());
        }
        put(b, rec + vh::PATH_START, &v.path.0.to_le_bytes());
        put(b, rec + vh::PATH_END, &v.path.1.to_le_bytes());
        put(b, rec + vh::OBSERVED_START, &v.path.0.to_le_bytes());
        put(b, rec + vh::OBSERVED_END, &v.path.1.to_le_bytes());
        put(b, rec + vh::TRACK_START, &v.path.0.to_le_bytes());
        put(b, rec + vh::TRACK_LEN, &(v.track_len as u32).to_le_bytes());
        // Mean: polygon (Q2.13), sprite (Q8.7), shadow (Q2.13).
        let mut a = rec + vh::ARRAYS;
        let nv = v.vertices;
        for j in 0..nv {
            // A convex polygon inside the unit square, corners cut.
            let (u, w) = match (j * 8 / nv) % 8 {
                0 => (0.25, 0.05),
                1 => (0.75, 0.05),
                2 => (0.97, 0.4),
                3 => (0.97, 0.8),
                4 => (0.75, 0.97),
                5 => (0.25, 0.97),
                6 => (0.03, 0.8),
                _ => (0.03, 0.4),
            };
            put(b, a, &((u * 8192.0) as i16).to_le_bytes());
            put(b, a + 2, &((w * 8192.0) as i16).to_le_bytes());
            a += 4;
        }
        for _ in 2 * nv..elements - shadow_len {
            put(b, a, &((rng.range(30, 220) << 7) as i16).to_le_bytes());
            a += 2;
        }
        for _ in 0..shadow_len {
            put(b, a, &(rng.range(5000, 9800) as i16).to_le_bytes());
            a += 2;
        }
        // Basis: small for the polygon, larger for the pixels; drawn
        // component by component, stored in pairs (`basis_index`).
        let es = if v.basis_i8 { 1 } else { 2 };
        for c in 0..k {
            for e in 0..elements {
                let lim = if e < 2 * nv { 200 } else { 8000 };
                let x = rng.range(-lim, lim);
                let o = a + es * basis_index(true, k, elements, c, e);
                if v.basis_i8 {
                    b[o] = (x >> 8) as i8 as u8;
                } else {
                    put(b, o, &(x as i16).to_le_bytes());
                }
            }
        }
        a += es * k * elements;
        for c in 0..k {
            put(b, a, &(1.0f32 / (c + 1) as f32).to_le_bytes()); // scale
            put(b, a + 4 * k, &(100.0f32 / (c + 1) as f32).to_le_bytes()); // eigenvalue
            a += 4;
        }
        a += 4 * k;
        for _ in 0..v.track_len * k {
            put(b, a, &(rng.range(-3000, 3000) as i16).to_le_bytes());
            a += 2;
        }
        at = a;
        put(
            b,
            table + i * tb::BYTES + tb::RECORD,
            &(rec as u32).to_le_bytes(),
        );
        put(
            b,
            table + i * tb::BYTES + tb::RECORD_BYTES,
            &((a - rec) as u32).to_le_bytes(),
        );
    }
    // Header.
    put(b, hd::MAGIC, &MAGIC);
    put(b, hd::VERSION, &VERSION.to_le_bytes());
    put(b, hd::HEADER_BYTES, &(hd::BYTES as u16).to_le_bytes());
    put(b, hd::WIDTH, &(w as u16).to_le_bytes());
    put(b, hd::HEIGHT, &(h as u16).to_le_bytes());
    b[hd::LAYOUT] = layout.code();
    b[hd::FLAGS] = spec.gantry.is_some() as u8;
    put(b, hd::VEHICLES, &(spec.vehicles.len() as u16).to_le_bytes());
    put(b, hd::FPS_NUM, &25u32.to_le_bytes());
    put(b, hd::FPS_DEN, &1u32.to_le_bytes());
    put(b, hd::SOURCE_FRAMES, &40u32.to_le_bytes());
    put(b, hd::BACKGROUND, &(background as u32).to_le_bytes());
    put(b, hd::OCCLUSION, &(occlusion as u32).to_le_bytes());
    put(b, hd::TABLE, &(table as u32).to_le_bytes());
    out.len = at;
    reseal(&mut out.buf[..at]);
    out
}

/// Every vehicle of `pack` replayed from output frame 0 (at most 8).
pub(crate) fn replay(pack: &ScenePack<'_>) -> heapless::Vec<Instance, 8> {
    (0..pack.vehicle_count().min(8) as u16)
        .map(|v| Instance::replay(v, 0, 0))
        .collect()
}

/// Vehicle `v` on its own path standing still at input frame `t`.
pub(crate) fn standing(v: u16, t: i64) -> Instance {
    Instance {
        model: v,
        lane: v,
        time: TimeMap::new(0, t * FRAME, 0, &[]).expect("no events"),
        offset: (0, 0),
        placed: None,
    }
}
