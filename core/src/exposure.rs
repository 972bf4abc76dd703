//! A replay at its source frame's exposure: the camera's gain per input
//! frame (the pack's exposure track) applied to a rendered band.
//!
//! The analysis models every vehicle at exposure 1 (the median
//! background's), so vehicles sit on the background without a box where the
//! camera's automatic gain drifted; a replay of input frame `f` multiplies
//! the whole frame — background and vehicles alike — by that frame's gain
//! and so matches the real frame again. Scenarios of new traffic stay at
//! exposure 1.

use crate::composite::shade;
use crate::fixed::UNIT;
use crate::pack::ScenePack;
use crate::render::{plane_rows, Band};

/// Multiply the brightness planes of `band` (the planes a shadow map
/// multiplies: luma, or every RGB channel) by `gain` (Q2.13, 1.0 = 8192,
/// clamped as a shadow ratio is), rounded and saturated per sample. A gain
/// of exactly 1.0 leaves the band untouched. A band of the wrong size
/// (see [`crate::render::band_bytes`]) is left as it is.
pub fn expose_band(pack: &ScenePack<'_>, band: Band<'_>, gain: i32) {
    if gain == UNIT {
        return;
    }
    let Band { y0, y1, data } = band;
    let layout = pack.layout();
    let (w, h) = (pack.width(), pack.height());
    if y0 >= y1 || y1 > h || data.len() != crate::render::band_bytes(layout, w, h, y0, y1) {
        return;
    }
    let mut off = 0;
    for p in 0..layout.planes() {
        let (r0, r1) = plane_rows(layout, p, h, y0, y1);
        let n = layout.plane_size(p, w, h).0 * (r1 - r0);
        if layout.shadowed(p) {
            for px in data[off..off + n].iter_mut() {
                *px = shade(*px, gain);
            }
        }
        off += n;
    }
}
