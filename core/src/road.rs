//! The pack's optional road section: the lanes analysis found in the
//! traffic and the ground-plane homography, so a device can run the traffic
//! engine on the pack's own road.
//!
//! # Layout (pack header flag bit 1; offset `u32` at 48, bytes `u32` at 52)
//!
//! | off | type | field |
//! |---|---|---|
//! | 0 | `u16` | lane count `L` (1..=[`MAX_ROAD_LANES`]) |
//! | 2 | `u8` | lane width source: 0 assumed, 1 declared |
//! | 3 | `u8` | reserved, zero |
//! | 4 | `f32` | lane width, metres (> 0) |
//! | 8 | `9 × f32` | homography road → image, row-major (road metres → luma pixels) |
//! | 44 | `f32` | focal length the homography assumes, pixels (> 0) |
//! | 48 | lane records | `L` of them, back to back |
//!
//! Lane record: `u8` direction, `u8` point count `P` (2..=[`MAX_ROAD_POINTS`]),
//! `u16` member count `M`, `f32`,`f32` observed extent (lane metres from its
//! entry, first ≤ last), `P × (f32 x, f32 y)` centre line in road metres from
//! entry to exit, `M × u16` indices of the vehicles whose paths made it.
//! Every float is finite; the section's length is exactly its records'.

use crate::pack::PackError;

/// Most lanes in a road section.
pub const MAX_ROAD_LANES: usize = 8;

/// Most centre-line points per lane.
pub const MAX_ROAD_POINTS: usize = 32;

/// Bytes before the first lane record.
pub const ROAD_HEADER_BYTES: usize = 48;

/// Bytes of a lane record before its points.
pub const LANE_HEADER_BYTES: usize = 12;

#[inline]
fn u16_at(b: &[u8], off: usize) -> u16 {
    u16::from_le_bytes([b[off], b[off + 1]])
}

#[inline]
fn f32_at(b: &[u8], off: usize) -> f32 {
    f32::from_le_bytes([b[off], b[off + 1], b[off + 2], b[off + 3]])
}

fn invalid(field: &'static str, value: i64) -> PackError {
    PackError::Invalid { field, value }
}

fn truncated(need: usize, have: usize) -> PackError {
    PackError::Truncated {
        section: "road",
        need: need as u64,
        have: have as u64,
    }
}

/// Checks a road section `s` (already in bounds) for a pack of `vehicles`.
pub(crate) fn validate(s: &[u8], vehicles: usize) -> Result<(), PackError> {
    if s.len() < ROAD_HEADER_BYTES {
        return Err(truncated(ROAD_HEADER_BYTES, s.len()));
    }
    let lanes = u16_at(s, 0) as usize;
    if lanes == 0 || lanes > MAX_ROAD_LANES {
        return Err(invalid("road lane count", lanes as i64));
    }
    if s[2] > 1 || s[3] != 0 {
        return Err(invalid("road lane width source", s[2] as i64));
    }
    let width = f32_at(s, 4);
    if !(width.is_finite() && width > 0.0) {
        return Err(invalid("road lane width", width as i64));
    }
    for k in 0..10 {
        if !f32_at(s, 8 + 4 * k).is_finite() {
            return Err(invalid("road homography", k as i64));
        }
    }
    if f32_at(s, 44) <= 0.0 {
        return Err(invalid("road focal length", 0));
    }
    let mut off = ROAD_HEADER_BYTES;
    for lane in 0..lanes {
        if s.len() < off + LANE_HEADER_BYTES {
            return Err(truncated(off + LANE_HEADER_BYTES, s.len()));
        }
        let points = s[off + 1] as usize;
        if !(2..=MAX_ROAD_POINTS).contains(&points) {
            return Err(invalid("road lane points", points as i64));
        }
        let members = u16_at(s, off + 2) as usize;
        let len = LANE_HEADER_BYTES + 8 * points + 2 * members;
        if s.len() < off + len {
            return Err(truncated(off + len, s.len()));
        }
        let (a, b) = (f32_at(s, off + 4), f32_at(s, off + 8));
        if !(a.is_finite() && b.is_finite() && a <= b) {
            return Err(invalid("road lane extent", lane as i64));
        }
        for k in 0..2 * points {
            if !f32_at(s, off + LANE_HEADER_BYTES + 4 * k).is_finite() {
                return Err(invalid("road lane point", lane as i64));
            }
        }
        for m in 0..members {
            let v = u16_at(s, off + LANE_HEADER_BYTES + 8 * points + 2 * m) as usize;
            if v >= vehicles {
                return Err(invalid("road lane member", v as i64));
            }
        }
        off += len;
    }
    if off != s.len() {
        return Err(invalid("road section length", s.len() as i64));
    }
    Ok(())
}

/// A validated road section.
#[derive(Clone, Copy, Debug)]
pub struct RoadSection<'a> {
    s: &'a [u8],
}

impl<'a> RoadSection<'a> {
    /// The section over validated bytes.
    pub(crate) fn new(s: &'a [u8]) -> RoadSection<'a> {
        RoadSection { s }
    }

    /// Number of lanes.
    pub fn lane_count(&self) -> usize {
        u16_at(self.s, 0) as usize
    }

    /// Lane width, metres, and whether it was declared (else assumed).
    pub fn lane_width(&self) -> (f32, bool) {
        (f32_at(self.s, 4), self.s[2] == 1)
    }

    /// The road → image homography, rows first.
    pub fn homography(&self) -> [[f32; 3]; 3] {
        core::array::from_fn(|r| core::array::from_fn(|c| f32_at(self.s, 8 + 4 * (3 * r + c))))
    }

    /// The focal length the homography assumes, pixels.
    pub fn focal_px(&self) -> f32 {
        f32_at(self.s, 44)
    }

    /// Lane `i` (`None` past the count).
    pub fn lane(&self, i: usize) -> Option<RoadLane<'a>> {
        let mut off = ROAD_HEADER_BYTES;
        for k in 0..self.lane_count() {
            let points = self.s[off + 1] as usize;
            let members = u16_at(self.s, off + 2) as usize;
            let len = LANE_HEADER_BYTES + 8 * points + 2 * members;
            if k == i {
                return Some(RoadLane {
                    r: &self.s[off..off + len],
                });
            }
            off += len;
        }
        None
    }
}

/// One lane of a road section.
#[derive(Clone, Copy, Debug)]
pub struct RoadLane<'a> {
    r: &'a [u8],
}

impl<'a> RoadLane<'a> {
    /// Direction-of-travel label (lanes that share it carry traffic one way).
    pub fn direction(&self) -> u8 {
        self.r[0]
    }

    /// Number of centre-line points.
    pub fn point_count(&self) -> usize {
        self.r[1] as usize
    }

    /// Centre-line point `k`, road metres (entry first).
    pub fn point(&self, k: usize) -> [f32; 2] {
        let o = LANE_HEADER_BYTES + 8 * k.min(self.point_count() - 1);
        [f32_at(self.r, o), f32_at(self.r, o + 4)]
    }

    /// The lane metres (from its entry) where vehicles were observed.
    pub fn observed(&self) -> (f32, f32) {
        (f32_at(self.r, 4), f32_at(self.r, 8))
    }

    /// Number of vehicles whose paths made the lane.
    pub fn member_count(&self) -> usize {
        u16_at(self.r, 2) as usize
    }

    /// Member `m`'s vehicle index.
    pub fn member(&self, m: usize) -> u16 {
        let o = LANE_HEADER_BYTES
            + 8 * self.point_count()
            + 2 * m.min(self.member_count().saturating_sub(1));
        u16_at(self.r, o)
    }
}
