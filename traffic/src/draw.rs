//! Where an engine vehicle is drawn in the picture, and whether it is
//! drawn at all: the appearance side of the engine, no_std like the rest,
//! so a device can place endless traffic with no host. The renderer feeds
//! the window to its compositor; the caller builds each model's [`Look`]
//! from the scene pack once.
//!
//! - The anchor is the body's bottom centre (a fraction of the model's
//!   window, from its mask, not the window's shadow-wide extent), put on
//!   the footprint's image point nearest the camera (front bumper when
//!   approaching, rear when receding).
//! - The scale is the road's across-scale there (pixels per metre through
//!   the homography) over the scale where the model was observed closest
//!   to it; the window is the model's window at that observed frame,
//!   scaled, and the appearance is the model's at that frame.
//! - It is drawn only where that scale lies within `scale_extension` of the
//!   scales the model was observed at and its lane position within the
//!   lane's drawn extent; elsewhere it is neither drawn nor labelled.

use crate::homography::Homography;
use crate::view::Placement;

/// One frame a model was observed at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// The road's across-scale at the model's anchor there, px per metre.
    pub scale: f64,
    /// The input frame.
    pub frame: i64,
    /// Window width, px.
    pub w: f64,
    /// Window height, px.
    pub h: f64,
}

/// How a model is drawn.
#[derive(Clone, Copy, Debug)]
pub struct Look<'a> {
    /// Body anchor, fractions of the window across and down.
    pub anchor: [f64; 2],
    /// Where it was observed, sorted by scale (at least one entry, else
    /// it is never drawn).
    pub seen: &'a [Seen],
}

/// A window to draw: top-left corner and size in pixels, and the observed
/// frame whose appearance it shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drawn {
    /// Left edge, px.
    pub x0: f64,
    /// Top edge, px.
    pub y0: f64,
    /// Width, px.
    pub w: f64,
    /// Height, px.
    pub h: f64,
    /// The observed frame of the model drawn.
    pub frame: i64,
}

/// Across-scale (px per metre) of the road at road point `p`: the image
/// distance between points half a metre either side of it across x, or
/// `None` beyond the horizon.
pub fn across_scale(h: &Homography, p: [f32; 2]) -> Option<f64> {
    let a = h.to_image([p[0] - 0.5, p[1]])?;
    let b = h.to_image([p[0] + 0.5, p[1]])?;
    let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
    Some(libm::sqrt((dx * dx + dy * dy) as f64))
}

/// Where a vehicle at `pl` of lane extent `drawn` (lane metres) with look
/// `look` is drawn through `h`, or `None` where it is not plausible (see
/// the module).
pub fn window(
    h: &Homography,
    pl: &Placement,
    look: &Look<'_>,
    drawn: (f32, f32),
    scale_extension: f64,
) -> Option<Drawn> {
    let (d0, d1) = drawn;
    if pl.s_m < d0 || pl.s_m > d1 || look.seen.is_empty() {
        return None;
    }
    let (fi, ri) = (h.to_image(pl.front)?, h.to_image(pl.rear)?);
    let (a_img, a_road) = if fi[1] >= ri[1] {
        (fi, pl.front)
    } else {
        (ri, pl.rear)
    };
    let k = across_scale(h, a_road)?;
    let seen = look.seen;
    let (kmin, kmax) = (seen[0].scale, seen[seen.len() - 1].scale);
    if k < kmin / scale_extension || k > kmax * scale_extension {
        return None;
    }
    let j = seen.partition_point(|s| s.scale < k).min(seen.len() - 1);
    let j = if j > 0 && libm::fabs(seen[j - 1].scale - k) < libm::fabs(seen[j].scale - k) {
        j - 1
    } else {
        j
    };
    let s = seen[j];
    let ratio = k / s.scale;
    let (w, hh) = (s.w * ratio, s.h * ratio);
    Some(Drawn {
        x0: a_img[0] as f64 - look.anchor[0] * w,
        y0: a_img[1] as f64 - look.anchor[1] * hh,
        w,
        h: hh,
        frame: s.frame,
    })
}
