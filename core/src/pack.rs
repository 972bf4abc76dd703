//! The scene pack: a versioned, checksummed, little-endian byte layout read in
//! place (zero-copy, no allocation) from `&[u8]` — flash, `include_bytes!`, or
//! a memory-mapped file.
//!
//! [`ScenePack::parse`] validates every length, offset and field once; after
//! that, every accessor is infallible and in bounds, so rendering a parsed
//! pack has no data-dependent failure.
//!
//! # Layout, version 5
//!
//! Versions: 1 is the base layout; 2 adds the road section (header flag bit
//! 1: lanes and ground plane); 3 adds, each optional and flagged, the
//! camera's exposure per input frame (header flag bit 2: a replay is drawn at
//! its source frame's exposure) and each vehicle's registration corrections
//! (vehicle flag bit 2: an array after its coefficient track, added to the
//! trajectory's window where the model is drawn); 4 adds a vehicle's mip
//! pyramid (vehicle flag bit 3: levels `1..=N` of its mean and basis after
//! everything else, [`crate::pyramid`]); 5 stores every basis (level 0 and
//! each pyramid level) in component pairs ([`basis_index`]): components
//! `2j` and `2j + 1` element by element, so that reconstruction reads half
//! as many streams and each read is the `pmaddwd` operand as it stands. An
//! odd last component is stored alone, so a basis has the same bytes in
//! either order. All are read; a field is only valid in the version that
//! introduced it or later.
//!
//! All integers little-endian. Offsets are from the start of the pack. The
//! offsets below are named in [`layout`]; code uses those names.
//!
//! Header, [`HEADER_BYTES`] = 64 bytes:
//!
//! | off | type | field |
//! |---|---|---|
//! | 0 | `[u8; 4]` | magic `b"LSPK"` |
//! | 4 | `u16` | version, [`VERSION`] |
//! | 6 | `u16` | header bytes (64) |
//! | 8 | `u32` | total pack bytes |
//! | 12 | `u32` | CRC-32 of the whole pack with this field read as 0 |
//! | 16 | `u16`,`u16` | frame width, height |
//! | 20 | `u8` | layout ([`Layout::code`]) |
//! | 21 | `u8` | flags: bit 0 occlusion map present, bit 1 road section present, bit 2 exposure track present |
//! | 22 | `u16` | vehicle count |
//! | 24 | `u32`,`u32` | frame rate numerator, denominator |
//! | 32 | `u32` | frames in the analysed input |
//! | 36 | `u32` | background offset (`Layout::frame_bytes(w, h)` bytes, planes packed) |
//! | 40 | `u32` | occlusion map offset (0 when absent): `ceil(w/8) · h` bytes, one bit a luma pixel, LSB first, 1 = static (drawn on top) |
//! | 44 | `u32` | vehicle table offset: count × (`u32` record offset, `u32` record bytes) |
//! | 48 | `u32` | road section offset (version ≥ 2, flag bit 1; else 0): see [`crate::road`] |
//! | 52 | `u32` | road section bytes (0 when absent) |
//! | 56 | `u32` | exposure track offset (version 3, flag bit 2; else 0): `source_frames × i16`, per input frame the camera's gain against the background, Q2.13 (1.0 = 8192), not negative |
//! | 60 | 4 bytes | reserved, zero |
//!
//! Vehicle record, [`VEHICLE_HEADER_BYTES`] = 128 bytes, then its arrays:
//!
//! | off | type | field |
//! |---|---|---|
//! | 0 | `[u8; 24]` | name, UTF-8, NUL-padded |
//! | 24 | `u16`,`u16` | common sprite width `W`, height `H` |
//! | 28 | `u16` | polygon vertex count `nv` |
//! | 30 | `u16` | stored components `K` |
//! | 32 | `u16` | flags: bit 0 shadow part present, bit 1 basis is `i8` (else `i16`), bit 2 corrections present, bit 3 pyramid present (version 4) |
//! | 34 | `u16` | pyramid levels `N` above level 0 (flag bit 3: `1..=8`; else 0; reserved before version 4) |
//! | 36 | `i32` | `t_ref`: the input frame at trajectory time 0 |
//! | 40 | 4 × (`i32` p Q15.16, `i32` q Q15.16, `i32` r Q1.30) | trajectory of x0, y0, x1, y1 |
//! | 88 | `i32`,`i32` | drawable path, first and last input frame (inclusive; observed plus extrapolated) |
//! | 96 | `i32`,`i32` | observed frames, first and last |
//! | 104 | `i32` | first frame of the coefficient track |
//! | 108 | `u32` | track length in frames |
//! | 112 | 16 bytes | reserved, zero |
//! | 128 | `V × i16` | mean |
//! | … | `K × V × (i16 or i8)` | basis: in pairs from version 5 ([`basis_index`]), component-major before |
//! | … | `K × f32` | basis scale (real value = stored × scale), for tools |
//! | … | `K × f32` | eigenvalues, descending, for tools |
//! | … | `len × K × i16` | coefficient track: per frame the weights `w_k` |
//! | … | `len × 4 × i16` | when flagged, corrections: per track frame the registration's shift of the window's edges `x0, y0, x1, y1`, luma pixels Q7.8 ([`CORRECTION_BITS`]), linear between frames like the weights |
//! | … | per level `L = 1..=N`: `V_L × i16`, `K × V_L × (i16 or i8)` | when flagged, the pyramid: level `L`'s mean and basis (ordered as level 0's), `V_L` elements at the common size `⌈W/2^L⌉ × ⌈H/2^L⌉` ([`crate::pyramid::level_elements`]); the weights, scales and eigenvalues above serve every level |
//!
//! The appearance vector of `V` elements is, in order: the polygon (`2·nv`
//! values `u0, v0, u1, v1, …`, window-normalised, Q2.13), the sprite planes of
//! the layout at the common size (plane `p` is `Layout::plane_size(p, W, H)`,
//! Q8.7), and, when flagged, the shadow map (`W × H`, Q2.13, 1.0 = no
//! change). See [`crate::appearance`] for how the weights rebuild it.

use crate::checksum::Crc32;
use crate::fixed::{Time, FRAME};
use crate::frame::Layout;
use crate::trajectory::{Rational, Trajectory};
use core::fmt;
use layout::{header as hd, rational as rt, table as tb, vehicle as vh};

pub mod layout;

/// Magic bytes at the start of every pack.
pub const MAGIC: [u8; 4] = *b"LSPK";
/// The pack version this reader understands.
pub const VERSION: u16 = 5;

/// Where component `k`'s element `e` sits in a basis of `components` rows
/// of `elements` values, counted in values (times 1 byte for `i8`, 2 for
/// `i16`). `paired` (version 5): pair `j` = components `2j`, `2j + 1`
/// occupies values `2j·V ..` as `b_2j[0], b_2j+1[0], b_2j[1], …`, and an odd
/// last component follows alone, as do all components when not `paired`
/// (component-major, `k·V + e`).
#[inline]
pub fn basis_index(paired: bool, components: usize, elements: usize, k: usize, e: usize) -> usize {
    if paired && k < components & !1 {
        (k & !1) * elements + 2 * e + (k & 1)
    } else {
        k * elements + e
    }
}

/// A component-major basis `src` (`components` rows of `elements` values,
/// `es` bytes each) written into `dst` in version 5's pair order
/// ([`basis_index`]): what a pack writer stores. `dst` has `src`'s length;
/// values past either end are left alone.
pub fn pair_basis(src: &[u8], dst: &mut [u8], es: usize, components: usize, elements: usize) {
    for k in 0..components {
        for e in 0..elements {
            let from = es * (k * elements + e);
            let to = es * basis_index(true, components, elements, k, e);
            if let (Some(a), Some(b)) = (src.get(from..from + es), dst.get_mut(to..to + es)) {
                b.copy_from_slice(a);
            }
        }
    }
}
/// One basis component's `V` values in a pack, wherever the layout puts
/// them ([`VehicleView::basis_component`]).
#[derive(Clone, Copy, Debug)]
pub struct BasisComponent<'a> {
    /// From the component's element 0 on.
    bytes: &'a [u8],
    /// Bytes from one element to the next (1 or 2 per value, times 2 in a
    /// pair).
    step: usize,
    i8: bool,
    elements: usize,
}

impl BasisComponent<'_> {
    /// Element `e`'s stored value, `None` past the component's `V`.
    #[inline]
    pub fn get(&self, e: usize) -> Option<i16> {
        if e >= self.elements {
            return None;
        }
        let o = e * self.step;
        if self.i8 {
            self.bytes.get(o).map(|&b| i16::from(b as i8))
        } else {
            self.bytes
                .get(o..o + 2)
                .map(|b| i16::from_le_bytes([b[0], b[1]]))
        }
    }
}

/// Bytes of the pack header ([`layout::header::BYTES`]).
pub const HEADER_BYTES: usize = hd::BYTES;
/// Bytes of a vehicle record's fixed header ([`layout::vehicle::ARRAYS`]).
pub const VEHICLE_HEADER_BYTES: usize = vh::ARRAYS;
/// Bytes of a vehicle name field ([`layout::vehicle::NAME_BYTES`]).
pub const NAME_BYTES: usize = vh::NAME_BYTES;
/// Largest frame width or height a pack may declare.
pub const MAX_FRAME_DIM: usize = 8192;
/// Largest common sprite width or height.
pub const MAX_COMMON_DIM: usize = 1024;
/// Most vehicles in one pack.
pub const MAX_VEHICLES: usize = 1024;
/// Most polygon vertices of one vehicle.
pub const MAX_VERTICES: usize = 64;
/// Most PCA components of one vehicle: a full-rank model of a track of up
/// to 513 frames (the renderer keeps one weight per component on the stack,
/// 1 KiB).
pub const MAX_COMPONENTS: usize = 512;
/// Longest coefficient track, in frames.
pub const MAX_TRACK: usize = 1 << 20;
/// Largest absolute input frame number (paths, `t_ref`), so times stay far
/// inside `i32` frames.
pub const MAX_FRAME_NUMBER: i64 = 1 << 24;
/// Smallest trajectory denominator `1 + r·t` (Q1.30) allowed on a drawable
/// path: 1/1024. Closer to the pole the window is meaningless.
pub const MIN_DENOMINATOR: i64 = 1 << 20;

/// Header flag: an occlusion map is present.
pub const FLAG_OCCLUSION: u8 = 1;
/// Header flag: a road section (lanes, ground plane) is present (version ≥ 2).
pub const FLAG_ROAD: u8 = 2;
/// Header flag: an exposure track is present (version 3).
pub const FLAG_EXPOSURE: u8 = 4;
/// Fraction bits of a stored window correction (Q7.8 luma pixels).
pub const CORRECTION_BITS: u32 = 8;
/// Vehicle flag: the appearance has a shadow part.
pub const VFLAG_SHADOW: u16 = 1;
/// Vehicle flag: the basis is stored as `i8` (else `i16`).
pub const VFLAG_BASIS_I8: u16 = 2;
/// Vehicle flag: window corrections follow the coefficient track.
pub const VFLAG_CORRECTIONS: u16 = 4;
/// Vehicle flag: a mip pyramid of the mean and basis ends the record
/// (version 4; [`crate::pyramid`]).
pub const VFLAG_PYRAMID: u16 = 8;

/// What is wrong with a pack. The CLI prints it after the file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum PackError {
    /// The bytes do not start with [`MAGIC`].
    BadMagic,
    /// A version this reader does not know.
    Version(u16),
    /// A section reaches past the end of the data.
    Truncated {
        /// Which section.
        section: &'static str,
        /// Bytes it needs from the start of the pack.
        need: u64,
        /// Bytes there are.
        have: u64,
    },
    /// The declared total size differs from the data's.
    Length {
        /// Declared bytes.
        declared: u64,
        /// Bytes given.
        have: u64,
    },
    /// The CRC-32 does not match.
    Checksum {
        /// Stored checksum.
        stored: u32,
        /// Checksum of the data.
        computed: u32,
    },
    /// A field is outside what the format allows.
    Invalid {
        /// Which field.
        field: &'static str,
        /// Its value.
        value: i64,
    },
    /// A size exceeds this reader's limit.
    TooLarge {
        /// Which quantity.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The limit.
        limit: u64,
    },
    /// A vehicle's trajectory has its pole on its drawable path.
    PoleInPath {
        /// Vehicle index.
        vehicle: u16,
        /// Window coordinate (0 x0, 1 y0, 2 x1, 3 y1).
        coord: u8,
    },
}

impl fmt::Display for PackError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            PackError::BadMagic => write!(f, "not a scene pack (bad magic)"),
            PackError::Version(v) => {
                write!(f, "pack version {v} is not supported (this reader knows {VERSION})")
            }
            PackError::Truncated { section, need, have } => {
                write!(f, "truncated: {section} needs {need} bytes, the pack has {have}")
            }
            PackError::Length { declared, have } => {
                write!(f, "pack declares {declared} bytes but has {have}")
            }
            PackError::Checksum { stored, computed } => write!(
                f,
                "checksum mismatch (stored {stored:08x}, computed {computed:08x}): the pack is corrupt"
            ),
            PackError::Invalid { field, value } => write!(f, "invalid {field}: {value}"),
            PackError::TooLarge { what, value, limit } => {
                write!(f, "{what} {value} exceeds the limit {limit}")
            }
            PackError::PoleInPath { vehicle, coord } => write!(
                f,
                "vehicle {vehicle}: trajectory coordinate {coord} has its pole on the drawable path"
            ),
        }
    }
}

#[inline]
fn u16_at(b: &[u8], off: usize) -> u16 {
    u16::from_le_bytes([b[off], b[off + 1]])
}
#[inline]
fn u32_at(b: &[u8], off: usize) -> u32 {
    u32::from_le_bytes([b[off], b[off + 1], b[off + 2], b[off + 3]])
}
#[inline]
fn i32_at(b: &[u8], off: usize) -> i32 {
    u32_at(b, off) as i32
}

/// A validated scene pack borrowed from its bytes.
#[derive(Clone, Copy, Debug)]
pub struct ScenePack<'a> {
    data: &'a [u8],
    layout: Layout,
    width: usize,
    height: usize,
    vehicles: usize,
    fps: (u32, u32),
    source_frames: u32,
    background: usize,
    occlusion: Option<usize>,
    exposure: Option<usize>,
    /// Format version read (1 to [`VERSION`]): which flags are valid.
    version: u16,
    table: usize,
    road: Option<(usize, usize)>,
    max_common_width: usize,
    /// Bit `v`: vehicle `v`'s reconstruction sum could pass `i32` (its
    /// [`crate::appearance::accumulator_bound`] does, at some pyramid
    /// level), so it is summed in `i64`.
    wide: [u64; MAX_VEHICLES / 64],
    /// How much larger than a window a pyramid level must stay to be drawn,
    /// Q4 (0: levels hidden; see [`ScenePack::with_pyramid_margin`]).
    pyramid_margin: u16,
}

fn section(data: &[u8], name: &'static str, off: u64, len: u64) -> Result<(), PackError> {
    let need = off.checked_add(len).ok_or(PackError::TooLarge {
        what: name,
        value: u64::MAX,
        limit: data.len() as u64,
    })?;
    if need > data.len() as u64 {
        return Err(PackError::Truncated {
            section: name,
            need,
            have: data.len() as u64,
        });
    }
    Ok(())
}

fn limit(what: &'static str, value: usize, max: usize) -> Result<(), PackError> {
    if value > max {
        Err(PackError::TooLarge {
            what,
            value: value as u64,
            limit: max as u64,
        })
    } else {
        Ok(())
    }
}

/// Bytes of the NUL-padded name at the start of record `r`.
fn name_len(r: &[u8]) -> usize {
    r[vh::NAME..vh::NAME + NAME_BYTES]
        .iter()
        .position(|&b| b == 0)
        .unwrap_or(NAME_BYTES)
}

/// The four trajectory coordinates of record `r`.
fn trajectory_of(r: &[u8]) -> Trajectory {
    let mut coords = [Rational { p: 0, q: 0, r: 0 }; 4];
    for (c, rat) in coords.iter_mut().enumerate() {
        let o = vh::TRAJECTORY + c * rt::BYTES;
        *rat = Rational {
            p: i32_at(r, o + rt::P),
            q: i32_at(r, o + rt::Q),
            r: i32_at(r, o + rt::R),
        };
    }
    Trajectory {
        t_ref: i32_at(r, vh::T_REF) as i64 * FRAME,
        coords,
    }
}

/// Where a vehicle record's arrays sit (offsets from the record's start)
/// and how long the record is, from its header fields.
struct Arrays {
    plane_len: [usize; 3],
    elements: usize,
    mean: usize,
    basis: usize,
    scale: usize,
    eigen: usize,
    track: usize,
    /// Offset of the window corrections, when the vehicle flags them.
    corrections: Option<usize>,
    /// Offset of pyramid level 1 (the end of level 0's arrays).
    pyramid: usize,
    /// Bytes of the whole record, in `u64`: compared with the record's
    /// length before any offset is used.
    total: u64,
}

/// One level's arrays inside a record: its common size, plane lengths,
/// elements, and where its mean and basis sit.
#[derive(Clone, Copy)]
struct LevelArrays {
    size: (usize, usize),
    plane_len: [usize; 3],
    elements: usize,
    mean: usize,
    basis: usize,
}

/// Bytes of one element of the basis: 1 for `i8`, else 2.
fn basis_bytes_per(vflags: u16) -> u64 {
    if vflags & VFLAG_BASIS_I8 != 0 {
        1
    } else {
        2
    }
}

/// Plane lengths and elements of a `(width, height)` appearance vector.
fn vector_geometry(
    layout: Layout,
    (width, height): (usize, usize),
    vertices: usize,
    shadow: bool,
) -> ([usize; 3], u64) {
    let mut plane_len = [0usize; 3];
    let mut elements = 2 * vertices as u64;
    for (p, pl) in plane_len.iter_mut().enumerate().take(layout.planes()) {
        let (w, h) = layout.plane_size(p, width, height);
        *pl = w * h;
        elements += (w * h) as u64;
    }
    if shadow {
        elements += (width * height) as u64;
    }
    (plane_len, elements)
}

/// Level `level` (`1..=levels`) of a record whose pyramid starts at
/// `pyramid`, and the offset just past it. Bound as in [`Arrays::of`]: a
/// level is at most level 0's size, so eight of them stay below `2^36`
/// bytes in `u64`.
fn level_arrays(
    layout: Layout,
    common: (usize, usize),
    vertices: usize,
    components: usize,
    vflags: u16,
    pyramid: u64,
    level: usize,
) -> (LevelArrays, u64) {
    let shadow = vflags & VFLAG_SHADOW != 0;
    let es = basis_bytes_per(vflags);
    let mut at = pyramid;
    let mut l = 1;
    loop {
        let size = crate::pyramid::level_size(common.0, common.1, l);
        let (plane_len, elements) = vector_geometry(layout, size, vertices, shadow);
        let basis = at + 2 * elements;
        let end = basis + es * components as u64 * elements;
        if l >= level {
            let arrays = LevelArrays {
                size,
                plane_len,
                elements: elements as usize,
                mean: at as usize,
                basis: basis as usize,
            };
            return (arrays, end);
        }
        at = end;
        l += 1;
    }
}

impl Arrays {
    /// Called only after the limits are checked (`W, H ≤ 1024`, `nv ≤ 64`,
    /// `K ≤ 512`, track `≤ 2^20`, pyramid levels `≤ 8`). Bound: `V ≤ 128 +
    /// 3·2^20`, so the basis is at most `512 · V · 2 < 2^32` bytes, the
    /// track `2 · 2^20 · 512 = 2^30` and the pyramid at most eight more
    /// level-0 sizes: the sums are made in `u64`, which cannot overflow.
    /// The `usize` offsets are only used once `total` has matched the
    /// record's length, so they fit the platform's `usize`.
    fn of(
        layout: Layout,
        (width, height): (usize, usize),
        vertices: usize,
        components: usize,
        vflags: u16,
        track_len: usize,
        levels: usize,
    ) -> Arrays {
        let shadow = vflags & VFLAG_SHADOW != 0;
        let (plane_len, elements) = vector_geometry(layout, (width, height), vertices, shadow);
        let es = basis_bytes_per(vflags);
        let (k, len) = (components as u64, track_len as u64);
        let mean = VEHICLE_HEADER_BYTES as u64;
        let basis = mean + 2 * elements;
        let scale = basis + es * k * elements;
        let eigen = scale + 4 * k;
        let track = eigen + 4 * k;
        let after_track = track + 2 * len * k;
        let corrected = vflags & VFLAG_CORRECTIONS != 0;
        let pyramid = after_track + if corrected { 8 * len } else { 0 };
        let total = if levels == 0 {
            pyramid
        } else {
            level_arrays(
                layout,
                (width, height),
                vertices,
                components,
                vflags,
                pyramid,
                levels,
            )
            .1
        };
        Arrays {
            plane_len,
            elements: elements as usize,
            mean: mean as usize,
            basis: basis as usize,
            scale: scale as usize,
            eigen: eigen as usize,
            track: track as usize,
            corrections: corrected.then_some(after_track as usize),
            pyramid: pyramid as usize,
            total,
        }
    }
}

/// Pyramid levels of record `r` with flags `vflags`: the field when the
/// flag is set, else 0 (the field is reserved before version 4).
fn levels_of(r: &[u8], vflags: u16) -> usize {
    if vflags & VFLAG_PYRAMID != 0 {
        u16_at(r, vh::PYRAMID_LEVELS) as usize
    } else {
        0
    }
}

/// The reconstruction bound of record `r` (arrays at `a`): the largest
/// stored `|w_k|` per component over the track, then
/// [`crate::appearance::accumulator_bound`] over its basis and over every
/// pyramid level's basis (`levels` of them, `common` the record's common
/// size, `vflags` its flags); the largest.
#[allow(clippy::too_many_arguments)]
fn accumulator_bound_of(
    r: &[u8],
    a: &Arrays,
    layout: Layout,
    common: (usize, usize),
    vertices: usize,
    vflags: u16,
    components: usize,
    track_len: usize,
    levels: usize,
    paired: bool,
) -> u64 {
    let i8_basis = vflags & VFLAG_BASIS_I8 != 0;
    let mut wmax = [0u32; MAX_COMPONENTS];
    let track = &r[a.track..a.track + 2 * track_len * components];
    for frame in track.chunks_exact(2 * components.max(1)) {
        for (m, w) in wmax.iter_mut().zip(frame.chunks_exact(2)) {
            *m = (*m).max(i16::from_le_bytes([w[0], w[1]]).unsigned_abs() as u32);
        }
    }
    let mut worst = crate::appearance::accumulator_bound(
        &r[a.basis..a.scale],
        i8_basis,
        paired,
        components,
        a.elements,
        &wmax[..components],
    );
    for l in 1..=levels {
        let (la, end) = level_arrays(
            layout,
            common,
            vertices,
            components,
            vflags,
            a.pyramid as u64,
            l,
        );
        worst = worst.max(crate::appearance::accumulator_bound(
            &r[la.basis..end as usize],
            i8_basis,
            paired,
            components,
            la.elements,
            &wmax[..components],
        ));
    }
    worst
}

impl<'a> ScenePack<'a> {
    /// Validate `data` as a scene pack: magic, version, length, checksum, then
    /// every section's bounds and every field's range.
    pub fn parse(data: &'a [u8]) -> Result<ScenePack<'a>, PackError> {
        let have = data.len() as u64;
        if data.len() < 8 {
            if data.len() >= 4 && data[..4] != MAGIC {
                return Err(PackError::BadMagic);
            }
            return Err(PackError::Truncated {
                section: "header",
                need: HEADER_BYTES as u64,
                have,
            });
        }
        if data[hd::MAGIC..hd::MAGIC + 4] != MAGIC {
            return Err(PackError::BadMagic);
        }
        let version = u16_at(data, hd::VERSION);
        if version == 0 || version > VERSION {
            return Err(PackError::Version(version));
        }
        section(data, "header", 0, HEADER_BYTES as u64)?;
        let header = u16_at(data, hd::HEADER_BYTES) as usize;
        if header != HEADER_BYTES {
            return Err(PackError::Invalid {
                field: "header size",
                value: header as i64,
            });
        }
        let declared = u32_at(data, hd::TOTAL_BYTES) as u64;
        if declared != have {
            return Err(PackError::Length { declared, have });
        }
        let stored = u32_at(data, hd::CRC);
        let mut crc = Crc32::new();
        crc.update(&data[..hd::CRC]);
        crc.update(&[0; 4]);
        crc.update(&data[hd::CRC + 4..]);
        let computed = crc.finish();
        if stored != computed {
            return Err(PackError::Checksum { stored, computed });
        }

        let width = u16_at(data, hd::WIDTH) as usize;
        let height = u16_at(data, hd::HEIGHT) as usize;
        if width == 0 {
            return Err(PackError::Invalid {
                field: "frame width",
                value: 0,
            });
        }
        if height == 0 {
            return Err(PackError::Invalid {
                field: "frame height",
                value: 0,
            });
        }
        limit("frame width", width, MAX_FRAME_DIM)?;
        limit("frame height", height, MAX_FRAME_DIM)?;
        let layout = Layout::from_code(data[hd::LAYOUT]).ok_or(PackError::Invalid {
            field: "layout",
            value: data[hd::LAYOUT] as i64,
        })?;
        let flags = data[hd::FLAGS];
        let allowed = match version {
            1 => FLAG_OCCLUSION,
            2 => FLAG_OCCLUSION | FLAG_ROAD,
            _ => FLAG_OCCLUSION | FLAG_ROAD | FLAG_EXPOSURE,
        };
        if flags & !allowed != 0 {
            return Err(PackError::Invalid {
                field: "pack flags",
                value: flags as i64,
            });
        }
        let vehicles = u16_at(data, hd::VEHICLES) as usize;
        limit("vehicle count", vehicles, MAX_VEHICLES)?;
        let fps = (u32_at(data, hd::FPS_NUM), u32_at(data, hd::FPS_DEN));
        if fps.0 == 0 || fps.1 == 0 {
            return Err(PackError::Invalid {
                field: "frame rate",
                value: fps.0 as i64,
            });
        }
        let source_frames = u32_at(data, hd::SOURCE_FRAMES);

        let background = u32_at(data, hd::BACKGROUND) as usize;
        section(
            data,
            "background",
            background as u64,
            layout.frame_bytes(width, height) as u64,
        )?;
        let occ_off = u32_at(data, hd::OCCLUSION) as usize;
        let occlusion = if flags & FLAG_OCCLUSION != 0 {
            section(
                data,
                "occlusion map",
                occ_off as u64,
                (width.div_ceil(8) * height) as u64,
            )?;
            Some(occ_off)
        } else if occ_off != 0 {
            return Err(PackError::Invalid {
                field: "occlusion offset",
                value: occ_off as i64,
            });
        } else {
            None
        };
        let table = u32_at(data, hd::TABLE) as usize;
        section(
            data,
            "vehicle table",
            table as u64,
            (vehicles * tb::BYTES) as u64,
        )?;
        let (road_off, road_len) = (
            u32_at(data, hd::ROAD) as usize,
            u32_at(data, hd::ROAD_BYTES) as usize,
        );
        let road = if flags & FLAG_ROAD != 0 {
            section(data, "road", road_off as u64, road_len as u64)?;
            crate::road::validate(&data[road_off..road_off + road_len], vehicles)?;
            Some((road_off, road_len))
        } else if road_off != 0 || road_len != 0 {
            return Err(PackError::Invalid {
                field: "road offset",
                value: road_off as i64,
            });
        } else {
            None
        };
        let exp_off = u32_at(data, hd::EXPOSURE) as usize;
        let exposure = if flags & FLAG_EXPOSURE != 0 {
            if exp_off < HEADER_BYTES {
                return Err(PackError::Invalid {
                    field: "exposure offset",
                    value: exp_off as i64,
                });
            }
            section(
                data,
                "exposure track",
                exp_off as u64,
                2 * source_frames as u64,
            )?;
            let track = &data[exp_off..exp_off + 2 * source_frames as usize];
            for (f, g) in track.chunks_exact(2).enumerate() {
                let g = i16::from_le_bytes([g[0], g[1]]);
                if g < 0 {
                    return Err(PackError::Invalid {
                        field: "exposure gain",
                        value: f as i64,
                    });
                }
            }
            Some(exp_off)
        } else if exp_off != 0 {
            return Err(PackError::Invalid {
                field: "exposure offset",
                value: exp_off as i64,
            });
        } else {
            None
        };

        let mut pack = ScenePack {
            data,
            layout,
            width,
            height,
            vehicles,
            fps,
            source_frames,
            background,
            occlusion,
            exposure,
            version,
            table,
            road,
            max_common_width: 0,
            wide: [0; MAX_VEHICLES / 64],
            pyramid_margin: crate::pyramid::DEFAULT_MARGIN_Q4,
        };
        for v in 0..vehicles {
            let (width, wide) = pack.check_vehicle(v)?;
            if wide {
                pack.wide[v / 64] |= 1 << (v % 64);
            }
            pack.max_common_width = pack.max_common_width.max(width);
        }
        Ok(pack)
    }

    /// Where vehicle `v`'s record is: `(offset, bytes)` from its table entry.
    fn record_span(&self, v: usize) -> (usize, usize) {
        let e = self.table + v * tb::BYTES;
        (
            u32_at(self.data, e + tb::RECORD) as usize,
            u32_at(self.data, e + tb::RECORD_BYTES) as usize,
        )
    }

    /// Validate vehicle `v`'s record (bounds, every field, its arrays'
    /// size, the trajectory's poles); its common width on success, and
    /// whether its reconstruction sum needs `i64`.
    fn check_vehicle(&self, v: usize) -> Result<(usize, bool), PackError> {
        let d = self.data;
        let (off, len) = self.record_span(v);
        section(d, "vehicle record", off as u64, len as u64)?;
        if len < VEHICLE_HEADER_BYTES {
            return Err(PackError::Truncated {
                section: "vehicle record",
                need: VEHICLE_HEADER_BYTES as u64,
                have: len as u64,
            });
        }
        let r = &d[off..off + len];
        let name_end = name_len(r);
        if name_end == 0 || core::str::from_utf8(&r[vh::NAME..vh::NAME + name_end]).is_err() {
            return Err(PackError::Invalid {
                field: "vehicle name",
                value: v as i64,
            });
        }
        if r[vh::NAME + name_end..vh::NAME + NAME_BYTES]
            .iter()
            .any(|&b| b != 0)
        {
            return Err(PackError::Invalid {
                field: "vehicle name padding",
                value: v as i64,
            });
        }
        let width = u16_at(r, vh::COMMON_WIDTH) as usize;
        let height = u16_at(r, vh::COMMON_HEIGHT) as usize;
        if width == 0 || height == 0 {
            return Err(PackError::Invalid {
                field: "common size",
                value: (width * height) as i64,
            });
        }
        limit("common width", width, MAX_COMMON_DIM)?;
        limit("common height", height, MAX_COMMON_DIM)?;
        let vertices = u16_at(r, vh::VERTICES) as usize;
        if vertices < 3 {
            return Err(PackError::Invalid {
                field: "polygon vertex count",
                value: vertices as i64,
            });
        }
        limit("polygon vertex count", vertices, MAX_VERTICES)?;
        let components = u16_at(r, vh::COMPONENTS) as usize;
        limit("component count", components, MAX_COMPONENTS)?;
        let vflags = u16_at(r, vh::FLAGS);
        let allowed = match self.version {
            1 | 2 => VFLAG_SHADOW | VFLAG_BASIS_I8,
            3 => VFLAG_SHADOW | VFLAG_BASIS_I8 | VFLAG_CORRECTIONS,
            _ => VFLAG_SHADOW | VFLAG_BASIS_I8 | VFLAG_CORRECTIONS | VFLAG_PYRAMID,
        };
        if vflags & !allowed != 0 {
            return Err(PackError::Invalid {
                field: "vehicle flags",
                value: vflags as i64,
            });
        }
        let levels_field = u16_at(r, vh::PYRAMID_LEVELS) as usize;
        let levels = levels_of(r, vflags);
        if vflags & VFLAG_PYRAMID != 0 {
            if levels == 0 {
                return Err(PackError::Invalid {
                    field: "pyramid levels",
                    value: 0,
                });
            }
            limit("pyramid levels", levels, crate::pyramid::MAX_LEVELS)?;
        } else if self.version >= 4 && levels_field != 0 {
            return Err(PackError::Invalid {
                field: "pyramid levels",
                value: levels_field as i64,
            });
        }
        let t_ref = i32_at(r, vh::T_REF) as i64;
        let frame_field = |field: &'static str, at: usize| -> Result<i64, PackError> {
            let x = i32_at(r, at) as i64;
            if x.abs() > MAX_FRAME_NUMBER {
                Err(PackError::Invalid { field, value: x })
            } else {
                Ok(x)
            }
        };
        frame_field("t_ref", vh::T_REF)?;
        let path = (
            frame_field("path start", vh::PATH_START)?,
            frame_field("path end", vh::PATH_END)?,
        );
        let observed = (
            frame_field("observed start", vh::OBSERVED_START)?,
            frame_field("observed end", vh::OBSERVED_END)?,
        );
        frame_field("track start", vh::TRACK_START)?;
        let track_len = u32_at(r, vh::TRACK_LEN) as usize;
        if path.1 < path.0 {
            return Err(PackError::Invalid {
                field: "path end",
                value: path.1,
            });
        }
        if observed.1 < observed.0 {
            return Err(PackError::Invalid {
                field: "observed end",
                value: observed.1,
            });
        }
        if track_len == 0 {
            return Err(PackError::Invalid {
                field: "track length",
                value: 0,
            });
        }
        limit("track length", track_len, MAX_TRACK)?;

        let arrays = Arrays::of(
            self.layout,
            (width, height),
            vertices,
            components,
            vflags,
            track_len,
            levels,
        );
        let need = arrays.total;
        if need != len as u64 {
            return Err(PackError::Truncated {
                section: "vehicle arrays",
                need: off as u64 + need,
                have: off as u64 + len as u64,
            });
        }
        // Either precision can pass the i32 sum at K ≤ 512 (appearance.rs):
        // such a vehicle is summed in i64, exactly (a full-rank model of a
        // long track on real footage does pass the worst-case bound). The
        // bound is taken over every pyramid level too: a level's basis is
        // free data in a hostile pack.
        let wide = accumulator_bound_of(
            r,
            &arrays,
            self.layout,
            (width, height),
            vertices,
            vflags,
            components,
            track_len,
            levels,
            self.version >= 5,
        ) > i32::MAX as u64;
        let trajectory = trajectory_of(r);
        for (c, rat) in trajectory.coords.iter().enumerate() {
            for end in [path.0, path.1] {
                if rat.denominator((end - t_ref) * FRAME) < MIN_DENOMINATOR {
                    return Err(PackError::PoleInPath {
                        vehicle: v as u16,
                        coord: c as u8,
                    });
                }
            }
        }
        Ok((width, wide))
    }

    /// The view of vehicle `v` (`v` < the count) at pyramid level `level`
    /// (at most its stored levels): its record read without checks, which
    /// [`ScenePack::parse`] made once. Cheap: a few header fields and
    /// offset sums.
    fn view(&self, v: usize, level: usize) -> VehicleView<'a> {
        let (off, len) = self.record_span(v);
        let r = &self.data[off..off + len];
        let width = u16_at(r, vh::COMMON_WIDTH) as usize;
        let height = u16_at(r, vh::COMMON_HEIGHT) as usize;
        let vertices = u16_at(r, vh::VERTICES) as usize;
        let components = u16_at(r, vh::COMPONENTS) as usize;
        let vflags = u16_at(r, vh::FLAGS);
        let track_len = u32_at(r, vh::TRACK_LEN) as usize;
        let levels = if self.pyramid_margin > 0 {
            levels_of(r, vflags)
        } else {
            0
        };
        let arrays = Arrays::of(
            self.layout,
            (width, height),
            vertices,
            components,
            vflags,
            track_len,
            0,
        );
        let mut at = LevelArrays {
            size: (width, height),
            plane_len: arrays.plane_len,
            elements: arrays.elements,
            mean: arrays.mean,
            basis: arrays.basis,
        };
        let level = level.min(levels);
        if level > 0 {
            at = level_arrays(
                self.layout,
                (width, height),
                vertices,
                components,
                vflags,
                arrays.pyramid as u64,
                level,
            )
            .0;
        }
        let frame_at = |at: usize| i32_at(r, at) as i64;
        VehicleView {
            record: r,
            index: v,
            name_len: name_len(r),
            width: at.size.0,
            height: at.size.1,
            levels,
            level,
            vertices,
            components,
            shadow: vflags & VFLAG_SHADOW != 0,
            basis_i8: vflags & VFLAG_BASIS_I8 != 0,
            paired: self.version >= 5,
            wide: self.wide[v / 64] & (1 << (v % 64)) != 0,
            elements: at.elements,
            plane_len: at.plane_len,
            layout: self.layout,
            trajectory: trajectory_of(r),
            path: (frame_at(vh::PATH_START), frame_at(vh::PATH_END)),
            observed: (frame_at(vh::OBSERVED_START), frame_at(vh::OBSERVED_END)),
            track_first: frame_at(vh::TRACK_START),
            track_len,
            mean: at.mean,
            basis: at.basis,
            scale: arrays.scale,
            eigen: arrays.eigen,
            track: arrays.track,
            corrections: arrays.corrections,
        }
    }

    /// The same pack with its mip pyramids hidden: every vehicle reports
    /// 0 [`VehicleView::pyramid_levels`], so the plan draws level 0 (what
    /// `render --no-pyramid` uses). A view, not a setting, so that the plan
    /// and every band read one source.
    pub fn without_pyramid(mut self) -> ScenePack<'a> {
        self.pyramid_margin = 0;
        self
    }

    /// The same pack drawing a pyramid level only while it is at least
    /// `margin_q4 / 16` times the window in both axes (Q4, at least 16 =
    /// 1×; default [`crate::pyramid::DEFAULT_MARGIN_Q4`], 1.5×): larger margins
    /// keep more detail and save less (`render --pyramid-margin`).
    pub fn with_pyramid_margin(mut self, margin_q4: u16) -> ScenePack<'a> {
        self.pyramid_margin = margin_q4.max(16);
        self
    }

    /// The pyramid margin in force, Q4 (0: pyramid hidden).
    pub fn pyramid_margin(&self) -> u16 {
        self.pyramid_margin
    }

    /// Whether some vehicle offers pyramid levels (stored, not hidden).
    pub fn has_pyramid(&self) -> bool {
        (0..self.vehicles).any(|v| self.view(v, 0).levels > 0)
    }

    /// Pixel layout of frames and sprites.
    pub fn layout(&self) -> Layout {
        self.layout
    }
    /// Frame width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }
    /// Frame height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }
    /// Frame rate of the analysed input, `(numerator, denominator)`.
    pub fn fps(&self) -> (u32, u32) {
        self.fps
    }
    /// Number of frames of the analysed input.
    pub fn source_frames(&self) -> u32 {
        self.source_frames
    }
    /// The road section (lanes and ground plane), when analysis found one.
    pub fn road(&self) -> Option<crate::road::RoadSection<'a>> {
        self.road
            .map(|(o, n)| crate::road::RoadSection::new(&self.data[o..o + n]))
    }
    /// Number of vehicle models.
    pub fn vehicle_count(&self) -> usize {
        self.vehicles
    }
    /// The widest common sprite width of any vehicle (sizes scratch).
    pub fn max_common_width(&self) -> usize {
        self.max_common_width
    }
    /// The pack's stored CRC-32: identifies its contents (caches key on it).
    pub fn checksum(&self) -> u32 {
        u32_at(self.data, hd::CRC)
    }
    /// The pack's bytes.
    pub fn bytes(&self) -> &'a [u8] {
        self.data
    }

    /// Background plane `p`, packed rows at `Layout::plane_size(p, w, h)`.
    pub fn background(&self, p: usize) -> &'a [u8] {
        let mut off = self.background;
        for q in 0..p.min(self.layout.planes()) {
            let (w, h) = self.layout.plane_size(q, self.width, self.height);
            off += w * h;
        }
        let (w, h) = self.layout.plane_size(p, self.width, self.height);
        if p >= self.layout.planes() {
            return &[];
        }
        &self.data[off..off + w * h]
    }

    /// The camera's exposure gain at input frame `f` (Q2.13, 1.0 = 8192,
    /// not negative), or `None` when no exposure track is stored or `f` is
    /// past the analysed input.
    pub fn exposure(&self, f: u64) -> Option<i16> {
        let off = self.exposure?;
        if f >= u64::from(self.source_frames) {
            return None;
        }
        let o = off + 2 * f as usize;
        Some(i16::from_le_bytes([self.data[o], self.data[o + 1]]))
    }

    /// Whether an occlusion map is stored.
    pub fn has_occlusion(&self) -> bool {
        self.occlusion.is_some()
    }

    /// Whether luma pixel `(x, y)` is static (drawn on top of vehicles).
    /// `false` outside the frame and when there is no map.
    #[inline]
    pub fn is_static(&self, x: usize, y: usize) -> bool {
        match self.occlusion {
            Some(off) if x < self.width && y < self.height => {
                let stride = self.width.div_ceil(8);
                (self.data[off + y * stride + x / 8] >> (x % 8)) & 1 != 0
            }
            _ => false,
        }
    }

    /// Row `y` of the occlusion map as packed bits (LSB first), if present.
    pub fn occlusion_row(&self, y: usize) -> Option<&'a [u8]> {
        let off = self.occlusion?;
        if y >= self.height {
            return None;
        }
        let stride = self.width.div_ceil(8);
        Some(&self.data[off + y * stride..off + (y + 1) * stride])
    }

    /// Vehicle model `v`, or `None` past the count. Validated once in
    /// [`ScenePack::parse`]; this only reads the record's header (the pack
    /// stays `Copy`, without a table of views).
    pub fn vehicle(&self, v: usize) -> Option<VehicleView<'a>> {
        if v >= self.vehicles {
            return None;
        }
        Some(self.view(v, 0))
    }

    /// Vehicle model `v` at pyramid level `level` ([`crate::pyramid`]):
    /// the same weights, trajectory and track, the level's common size,
    /// mean and basis. `None` past the count or past its stored levels;
    /// level 0 is [`ScenePack::vehicle`].
    pub fn vehicle_level(&self, v: usize, level: usize) -> Option<VehicleView<'a>> {
        let view = self.vehicle(v)?;
        if level > view.levels {
            return None;
        }
        Some(if level == 0 {
            view
        } else {
            self.view(v, level)
        })
    }

    /// The index of the vehicle named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        (0..self.vehicles).find(|&v| self.vehicle(v).is_some_and(|m| m.name() == name))
    }
}

/// A validated vehicle model inside a pack.
#[derive(Clone, Copy, Debug)]
pub struct VehicleView<'a> {
    record: &'a [u8],
    index: usize,
    name_len: usize,
    /// Common size of this view's level.
    width: usize,
    height: usize,
    /// Pyramid levels stored above level 0.
    levels: usize,
    /// The level this view shows (0 = the full-size model).
    level: usize,
    vertices: usize,
    components: usize,
    shadow: bool,
    basis_i8: bool,
    /// The basis is in component pairs (version 5, [`basis_index`]).
    paired: bool,
    /// Summed in `i64`: its reconstruction bound passes `i32::MAX`.
    wide: bool,
    elements: usize,
    plane_len: [usize; 3],
    layout: Layout,
    trajectory: Trajectory,
    path: (i64, i64),
    observed: (i64, i64),
    track_first: i64,
    track_len: usize,
    mean: usize,
    basis: usize,
    scale: usize,
    eigen: usize,
    track: usize,
    corrections: Option<usize>,
}

/// A contiguous part of the appearance vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Part {
    /// First element.
    pub start: usize,
    /// Width of one row of the part (elements).
    pub width: usize,
    /// Rows.
    pub height: usize,
}

impl<'a> VehicleView<'a> {
    /// Index in the pack.
    pub fn index(&self) -> usize {
        self.index
    }
    /// Vehicle name.
    pub fn name(&self) -> &'a str {
        core::str::from_utf8(&self.record[..self.name_len]).unwrap_or("")
    }
    /// Common sprite size `(W, H)` (of this view's pyramid level).
    pub fn common_size(&self) -> (usize, usize) {
        (self.width, self.height)
    }
    /// Pyramid levels stored above level 0 (0 without a pyramid).
    pub fn pyramid_levels(&self) -> usize {
        self.levels
    }
    /// The pyramid level this view shows (0: the full-size model).
    pub fn level(&self) -> usize {
        self.level
    }
    /// Polygon vertex count.
    pub fn vertices(&self) -> usize {
        self.vertices
    }
    /// Stored PCA components `K_max`.
    pub fn components(&self) -> usize {
        self.components
    }
    /// Whether the appearance has a shadow map.
    pub fn has_shadow(&self) -> bool {
        self.shadow
    }
    /// Whether the basis is stored as `i8`.
    pub fn basis_is_i8(&self) -> bool {
        self.basis_i8
    }
    /// Whether its reconstruction sum is made in `i64` (its
    /// [`crate::appearance::accumulator_bound`] passes `i32::MAX`).
    pub fn wide_sum(&self) -> bool {
        self.wide
    }
    /// Appearance vector length `V`.
    pub fn elements(&self) -> usize {
        self.elements
    }
    /// The trajectory.
    pub fn trajectory(&self) -> &Trajectory {
        &self.trajectory
    }
    /// Drawable path, first and last input frame (inclusive).
    pub fn path(&self) -> (i64, i64) {
        self.path
    }
    /// Drawable path as times.
    pub fn path_times(&self) -> (Time, Time) {
        (self.path.0 * FRAME, self.path.1 * FRAME)
    }
    /// Observed frames, first and last (inclusive).
    pub fn observed(&self) -> (i64, i64) {
        self.observed
    }
    /// First frame of the coefficient track and its length.
    pub fn track_range(&self) -> (i64, usize) {
        (self.track_first, self.track_len)
    }

    /// The polygon part (`2·nv` elements, one row).
    pub fn polygon_part(&self) -> Part {
        Part {
            start: 0,
            width: 2 * self.vertices,
            height: 1,
        }
    }
    /// Sprite plane `p` at the common size.
    pub fn plane_part(&self, p: usize) -> Part {
        let mut start = 2 * self.vertices;
        for q in 0..p {
            start += self.plane_len[q];
        }
        let (w, h) = self.layout.plane_size(p, self.width, self.height);
        Part {
            start,
            width: w,
            height: h,
        }
    }
    /// The shadow map part, if present.
    pub fn shadow_part(&self) -> Option<Part> {
        if !self.shadow {
            return None;
        }
        let start = 2 * self.vertices + self.plane_len.iter().sum::<usize>();
        Some(Part {
            start,
            width: self.width,
            height: self.height,
        })
    }

    /// Mean element `e` (element units: Q2.13 polygon/shadow, Q8.7 sprite).
    #[inline]
    pub fn mean(&self, e: usize) -> i16 {
        let o = self.mean + 2 * e;
        i16::from_le_bytes([self.record[o], self.record[o + 1]])
    }
    /// Mean elements `start..start+len` as raw little-endian bytes.
    #[inline]
    pub fn mean_bytes(&self, start: usize, len: usize) -> &'a [u8] {
        &self.record[self.mean + 2 * start..self.mean + 2 * (start + len)]
    }
    /// Whether the basis is stored in component pairs (version 5): see
    /// [`basis_index`].
    #[inline]
    pub fn basis_is_paired(&self) -> bool {
        self.paired
    }
    /// The whole basis as stored: component `k`'s element `e` is value
    /// [`basis_index`] (times 2 bytes, little-endian, for an `i16` basis).
    #[inline]
    pub fn basis_all(&self) -> &'a [u8] {
        let es = if self.basis_i8 { 1 } else { 2 };
        &self.record[self.basis..self.basis + es * self.components * self.elements]
    }
    /// Basis element `(k, e)` as stored (`k < K`, `e < V`).
    #[inline]
    pub fn basis(&self, k: usize, e: usize) -> i16 {
        let i = basis_index(self.paired, self.components, self.elements, k, e);
        if self.basis_i8 {
            self.record[self.basis + i] as i8 as i16
        } else {
            let o = self.basis + 2 * i;
            i16::from_le_bytes([self.record[o], self.record[o + 1]])
        }
    }
    /// Component `k`'s values as stored (`k < K`): a strided view, so that
    /// a reader of many elements of one component finds each without
    /// [`basis_index`]'s arithmetic.
    #[inline]
    pub fn basis_component(&self, k: usize) -> BasisComponent<'a> {
        let es = if self.basis_i8 { 1 } else { 2 };
        let first = basis_index(self.paired, self.components, self.elements, k, 0);
        let step = basis_index(self.paired, self.components, self.elements, k, 1) - first;
        let all = self.basis_all();
        BasisComponent {
            bytes: all.get(es * first..).unwrap_or(&[]),
            step: es * step,
            i8: self.basis_i8,
            elements: self.elements,
        }
    }
    /// Scale of component `k`: real basis value = stored × scale (tools only).
    pub fn scale(&self, k: usize) -> f32 {
        f32::from_bits(u32_at(self.record, self.scale + 4 * k))
    }
    /// Eigenvalue of component `k` (tools only).
    pub fn eigenvalue(&self, k: usize) -> f32 {
        f32::from_bits(u32_at(self.record, self.eigen + 4 * k))
    }
    /// Stored weight `w_k` at track frame index `i` (`0..len`).
    #[inline]
    pub fn weight(&self, i: usize, k: usize) -> i16 {
        let o = self.track + 2 * (i * self.components + k);
        i16::from_le_bytes([self.record[o], self.record[o + 1]])
    }

    /// Whether window corrections are stored.
    pub fn has_corrections(&self) -> bool {
        self.corrections.is_some()
    }

    /// Stored correction of window edge `c` (0 x0, 1 y0, 2 x1, 3 y1) at
    /// track frame index `i` (`0..len`), Q7.8 luma pixels; 0 without
    /// corrections.
    #[inline]
    pub fn correction(&self, i: usize, c: usize) -> i16 {
        match self.corrections {
            Some(off) if i < self.track_len && c < 4 => {
                let o = off + 2 * (4 * i + c);
                i16::from_le_bytes([self.record[o], self.record[o + 1]])
            }
            _ => 0,
        }
    }

    /// The window correction at source time `t` (Q47.16 on the model's own
    /// track), Q15.16 luma pixels per edge: linear between stored frames,
    /// held at the ends, as [`crate::appearance::Weights::at`] interpolates
    /// the weights; all zero without corrections. Bound: a stored value is
    /// below `2^15` in Q7.8, `2^23` in Q15.16, and a difference of two times
    /// a Q0.16 fraction stays below `2^40` in `i64`.
    pub fn correction_at(&self, t: Time) -> [i32; 4] {
        if self.corrections.is_none() {
            return [0; 4];
        }
        let len = self.track_len;
        let last = (len as i64 - 1) * FRAME;
        let rel = t
            .saturating_sub(self.track_first.saturating_mul(FRAME))
            .clamp(0, last);
        let i = (rel >> 16) as usize;
        let frac = rel & 0xFFFF;
        let up = 16 - CORRECTION_BITS;
        core::array::from_fn(|c| {
            let a = (self.correction(i, c) as i64) << up;
            if frac == 0 || i + 1 >= len {
                return a as i32;
            }
            let b = (self.correction(i + 1, c) as i64) << up;
            (a + (((b - a) * frac + (1 << 15)) >> 16)) as i32
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testpack::{build, scene, Built, VEHICLES};

    fn yuv() -> Built {
        build(&scene(Layout::Yuv420))
    }

    fn err(b: &Built) -> PackError {
        ScenePack::parse(b.bytes()).expect_err("must not parse")
    }

    #[test]
    fn pairs_hold_every_component_once_and_views_agree() {
        // The pair order is a permutation of the component-major one.
        for (k, v) in [(0usize, 5usize), (1, 5), (2, 3), (3, 4), (5, 7)] {
            let mut seen = [false; 64];
            for c in 0..k {
                for e in 0..v {
                    let i = basis_index(true, k, v, c, e);
                    assert!(i < k * v && !seen[i], "k {k} v {v} c {c} e {e}");
                    seen[i] = true;
                    assert_eq!(basis_index(false, k, v, c, e), c * v + e);
                }
            }
        }
        // Odd and even K, i16 and i8: the strided view is `basis(k, e)`.
        let b = yuv();
        let pack = b.pack();
        for v in 0..pack.vehicle_count() {
            let m = pack.vehicle(v).expect("vehicle");
            assert!(m.basis_is_paired());
            for c in 0..m.components() {
                let comp = m.basis_component(c);
                for e in 0..m.elements() {
                    assert_eq!(comp.get(e), Some(m.basis(c, e)), "v {v} c {c} e {e}");
                }
                assert_eq!(comp.get(m.elements()), None);
            }
        }
    }

    #[test]
    fn a_good_pack_reads_back_its_fields() {
        for layout in [Layout::Mono, Layout::Yuv420, Layout::Rgb] {
            let b = build(&scene(layout));
            let pack = b.pack();
            assert_eq!(pack.layout(), layout);
            assert_eq!((pack.width(), pack.height()), (40, 30));
            assert_eq!(pack.fps(), (25, 1));
            assert_eq!(pack.vehicle_count(), VEHICLES.len());
            assert!(pack.has_occlusion());
            assert!(pack.is_static(4, 12) && pack.is_static(29, 14));
            assert!(!pack.is_static(5, 11) && !pack.is_static(5, 15));
            assert!(!pack.is_static(3, 12) && !pack.is_static(30, 14));
            assert!(!pack.is_static(40, 12), "outside the frame");
            let widest = VEHICLES.iter().map(|v| v.common.0).max();
            assert_eq!(Some(pack.max_common_width()), widest);
            for (i, spec) in VEHICLES.iter().enumerate() {
                let m = pack.vehicle(i).expect("vehicle");
                assert_eq!(m.index(), i);
                assert_eq!(m.name(), spec.name);
                assert_eq!(pack.find(spec.name), Some(i));
                assert_eq!(m.common_size(), spec.common);
                assert_eq!(m.vertices(), spec.vertices);
                assert_eq!(m.components(), spec.components);
                assert_eq!(m.has_shadow(), spec.shadow);
                assert_eq!(m.basis_is_i8(), spec.basis_i8);
                assert_eq!(m.path(), (spec.path.0 as i64, spec.path.1 as i64));
                assert_eq!(m.track_range(), (spec.path.0 as i64, spec.track_len));
                let win = m.trajectory().window(0).expect("window at 0");
                assert_eq!(win.x0, (spec.window.0 * 65536.0) as i32);
                assert_eq!(win.y1, (spec.window.3 * 65536.0) as i32);
                // The parts tile the appearance vector.
                let mut next = m.polygon_part().width;
                for p in 0..layout.planes() {
                    let part = m.plane_part(p);
                    assert_eq!(part.start, next);
                    next += part.width * part.height;
                }
                if let Some(s) = m.shadow_part() {
                    assert_eq!(s.start, next);
                    next += s.width * s.height;
                }
                assert_eq!(next, m.elements());
            }
            assert!(pack.vehicle(VEHICLES.len()).is_none());
            assert!(pack.find("nobody").is_none());
        }
    }

    #[test]
    fn every_truncation_and_a_flipped_bit_are_errors() {
        let b = yuv();
        for n in 0..b.len {
            assert!(ScenePack::parse(&b.bytes()[..n]).is_err(), "{n} bytes");
        }
        let mut flipped = Built {
            buf: b.buf,
            len: b.len,
        };
        flipped.buf[b.len / 2] ^= 0x10;
        assert!(matches!(err(&flipped), PackError::Checksum { .. }));
        let mut longer = Built {
            buf: b.buf,
            len: b.len + 1,
        };
        longer.buf[b.len] = 0;
        assert!(matches!(err(&longer), PackError::Length { .. }));
    }

    #[test]
    fn broken_header_fields_are_named() {
        let b = yuv();
        let magic = b.patched(|d| d[hd::MAGIC] = b'X');
        assert_eq!(err(&magic), PackError::BadMagic);
        let version = b.patched(|d| d[hd::VERSION] = 99);
        assert_eq!(err(&version), PackError::Version(99));
        type Patch = fn(&mut [u8]);
        let cases: [(&str, Patch, &str); 8] = [
            (
                "width 0",
                |d| d[hd::WIDTH..hd::WIDTH + 2].fill(0),
                "frame width",
            ),
            ("layout 9", |d| d[hd::LAYOUT] = 9, "layout"),
            ("flag bit 3", |d| d[hd::FLAGS] |= 8, "pack flags"),
            (
                "exposure flag in version 2",
                |d| {
                    d[hd::FLAGS] |= FLAG_EXPOSURE;
                    d[hd::VERSION..hd::VERSION + 2].copy_from_slice(&2u16.to_le_bytes());
                },
                "pack flags",
            ),
            (
                "road flag in version 1",
                |d| {
                    d[hd::FLAGS] |= FLAG_ROAD;
                    d[hd::VERSION..hd::VERSION + 2].copy_from_slice(&1u16.to_le_bytes());
                },
                "pack flags",
            ),
            (
                "fps 0",
                |d| d[hd::FPS_DEN..hd::FPS_DEN + 4].fill(0),
                "frame rate",
            ),
            ("header bytes", |d| d[hd::HEADER_BYTES] = 60, "header size"),
            (
                "occlusion offset without the flag",
                |d| d[hd::FLAGS] = 0,
                "occlusion offset",
            ),
        ];
        for (what, f, field) in cases {
            match err(&b.patched(f)) {
                PackError::Invalid { field: got, .. } => assert_eq!(got, field, "{what}"),
                e => panic!("{what}: {e:?}"),
            }
        }
        let many = b
            .patched(|d| d[hd::VEHICLES..hd::VEHICLES + 2].copy_from_slice(&2000u16.to_le_bytes()));
        assert!(matches!(
            err(&many),
            PackError::TooLarge {
                what: "vehicle count",
                ..
            }
        ));
        let table =
            b.patched(|d| d[hd::TABLE..hd::TABLE + 4].copy_from_slice(&u32::MAX.to_le_bytes()));
        assert!(matches!(
            err(&table),
            PackError::Truncated {
                section: "vehicle table",
                ..
            }
        ));
    }

    #[test]
    fn broken_vehicle_fields_are_named() {
        let b = yuv();
        let r = b.record(0);
        let field = |f: &dyn Fn(&mut [u8])| match ScenePack::parse(b.patched(f).bytes()) {
            Err(PackError::Invalid { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(&|d| d[r + vh::NAME] = 0), "vehicle name");
        assert_eq!(
            field(&|d| d[r + vh::NAME + 20] = b'x'),
            "vehicle name padding"
        );
        assert_eq!(field(&|d| d[r + vh::VERTICES] = 2), "polygon vertex count");
        assert_eq!(field(&|d| d[r + vh::FLAGS] |= 16), "vehicle flags");
        // The pyramid is a version-4 field, and a flagged one has levels.
        assert_eq!(
            field(&|d| {
                d[r + vh::FLAGS] |= 8;
                d[hd::VERSION..hd::VERSION + 2].copy_from_slice(&3u16.to_le_bytes());
            }),
            "vehicle flags"
        );
        assert_eq!(field(&|d| d[r + vh::FLAGS] |= 8), "pyramid levels");
        assert_eq!(field(&|d| d[r + vh::PYRAMID_LEVELS] = 1), "pyramid levels");
        // Corrections are a version-3 field: a version-2 pack may not flag them.
        assert_eq!(
            field(&|d| {
                d[r + vh::FLAGS] |= 4;
                d[hd::VERSION..hd::VERSION + 2].copy_from_slice(&2u16.to_le_bytes());
            }),
            "vehicle flags"
        );
        assert_eq!(
            field(&|d| d[r + vh::TRACK_LEN..r + vh::TRACK_LEN + 4].fill(0)),
            "track length"
        );
        assert_eq!(
            field(&|d| d[r + vh::PATH_END..r + vh::PATH_END + 4]
                .copy_from_slice(&(-1i32).to_le_bytes())),
            "path end"
        );
        assert_eq!(
            field(&|d| d[r + vh::T_REF..r + vh::T_REF + 4]
                .copy_from_slice(&(1i32 << 25).to_le_bytes())),
            "t_ref"
        );
        // More components than the record's arrays hold.
        let more = b.patched(|d| d[r + vh::COMPONENTS] += 1);
        assert!(matches!(
            err(&more),
            PackError::Truncated {
                section: "vehicle arrays",
                ..
            }
        ));
        let huge = b.patched(|d| {
            d[r + vh::COMPONENTS..r + vh::COMPONENTS + 2]
                .copy_from_slice(&(MAX_COMPONENTS as u16 + 1).to_le_bytes())
        });
        assert!(matches!(
            err(&huge),
            PackError::TooLarge {
                what: "component count",
                ..
            }
        ));
        // Full-scale basis and weights: K = 3 terms of 2^30 overflow i32.
        let m = b.pack().vehicle(0).expect("vehicle");
        let (v_, k) = (m.elements(), m.components());
        let basis = r + VEHICLE_HEADER_BYTES + 2 * v_;
        let track = basis + 2 * k * v_ + 8 * k;
        let len = m.track_range().1;
        let hostile = b.patched(|d| {
            for c in 0..k {
                let o = basis + 2 * basis_index(true, k, v_, c, 5);
                d[o..o + 2].copy_from_slice(&i16::MIN.to_le_bytes());
            }
            let o = track + 2 * (len - 1) * k;
            for c in 0..k {
                d[o + 2 * c..o + 2 * c + 2].copy_from_slice(&i16::MIN.to_le_bytes());
            }
        });
        let wide = ScenePack::parse(hostile.bytes()).expect("a wide vehicle parses");
        let wm = wide.vehicle(0).expect("vehicle");
        assert!(wm.wide_sum());
        // Its element 5 at the last track frame: k full-scale terms of 2^30,
        // summed exactly (an i32 sum would wrap).
        let (first, len) = wm.track_range();
        let w = crate::appearance::Weights::at(&wm, (first + len as i64 - 1) * FRAME, usize::MAX);
        let mut out = [0i32; 1];
        crate::appearance::reconstruct(&wm, 5, &w, &mut out);
        let mb = wm.mean_bytes(5, 1);
        let mean = i16::from_le_bytes([mb[0], mb[1]]) as i64;
        let exact = mean + ((k as i64 * (1 << 30) + (1 << 14)) >> 15);
        assert_eq!(out[0] as i64, exact);
        assert!(!b.pack().vehicle(0).expect("vehicle").wide_sum());
        // One full-scale term (the others from the small test weights) fits.
        let fits = b.patched(|d| {
            for c in 0..k {
                let o = basis + 2 * basis_index(true, k, v_, c, 5);
                d[o..o + 2].copy_from_slice(&i16::MIN.to_le_bytes());
            }
            let o = track + 2 * (len - 1) * k;
            d[o..o + 2].copy_from_slice(&i16::MIN.to_le_bytes());
        });
        assert!(
            ScenePack::parse(fits.bytes()).is_ok(),
            "one full-scale term fits"
        );
        // A pole inside the path: 1 + r·t reaches 0 at t = 20 frames.
        let pole = b.patched(|d| {
            let o = r + vh::TRAJECTORY + rt::R;
            d[o..o + 4].copy_from_slice(&(-(1i32 << 30) / 20).to_le_bytes())
        });
        assert!(matches!(
            err(&pole),
            PackError::PoleInPath {
                vehicle: 0,
                coord: 0
            }
        ));
    }
}
