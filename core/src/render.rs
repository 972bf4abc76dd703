//! The renderer: a whole frame, or rows `[y0, y1)` of it, from a parsed pack
//! and a set of instances — byte-identical either way.
//!
//! Per frame, for each instance back to front (farther first: smaller window
//! bottom edge): source time from its time map → window from its lane's
//! trajectory → PCA weights from the model's track → polygon → for each
//! plane and each row of the window inside the band: reconstruct the few
//! common-size rows the resampler needs (cached), rasterise the polygon row to
//! alpha, then per pixel `lerp(bg · shadow, sprite, alpha)`, leaving static
//! pixels of the occlusion map untouched (occluders stay in front).
//!
//! Memory is the caller's: the band buffer and an `i32` scratch slice of
//! [`scratch_words`] words. Nothing here allocates or panics on pack data.

use crate::appearance::{reconstruct, reconstruct_row, Weights};
use crate::composite::{paste, shade, SHADOW_MAX};
use crate::fixed::{Time, SAMPLE_MAX, UNIT_BITS};
use crate::frame::Layout;
use crate::pack::{Part, ScenePack, VehicleModel, MAX_VERTICES};
use crate::raster::coverage_row;
use crate::resample::{apply, mapping, Resample, Taps, WEIGHT_BITS};
use crate::scenario::Instance;
use crate::trajectory::Window;
use core::fmt;
use heapless::Vec;

/// Most instances drawn in one frame.
pub const MAX_INSTANCES: usize = 256;

/// Rows of common-size reconstruction cached per part (the bicubic support).
const CACHE_ROWS: usize = 4;

/// Caller misuse the renderer reports instead of panicking. Pack data never
/// causes one: it was validated by [`ScenePack::parse`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
#[non_exhaustive]
pub enum RenderError {
    /// The scratch slice is shorter than [`scratch_words`].
    ScratchTooSmall {
        /// Words needed.
        need: usize,
        /// Words given.
        have: usize,
    },
    /// The band buffer does not match the pack's frame geometry.
    Band {
        /// Bytes needed for the band.
        need: usize,
        /// Bytes given.
        have: usize,
    },
    /// Band rows outside the frame or empty.
    Rows {
        /// First row.
        y0: usize,
        /// End row.
        y1: usize,
    },
    /// An instance names a vehicle the pack does not have.
    UnknownVehicle(u16),
    /// More than [`MAX_INSTANCES`] instances.
    TooManyInstances(usize),
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            RenderError::ScratchTooSmall { need, have } => {
                write!(f, "scratch of {have} words, the pack needs {need}")
            }
            RenderError::Band { need, have } => {
                write!(f, "band buffer of {have} bytes, need {need}")
            }
            RenderError::Rows { y0, y1 } => {
                write!(f, "band rows {y0}..{y1} are empty or outside the frame")
            }
            RenderError::UnknownVehicle(v) => {
                write!(f, "instance names vehicle {v}, not in the pack")
            }
            RenderError::TooManyInstances(n) => {
                write!(f, "{n} instances, at most {MAX_INSTANCES} are drawn")
            }
        }
    }
}

/// Rendering choices a user trades speed for accuracy with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct RenderOptions {
    /// PCA levels used (`K`); capped per vehicle at what the pack stores.
    pub levels: usize,
    /// Resampling kernel from common size to window.
    pub resample: Resample,
    /// Fill the band with the pack's background first (else composite onto
    /// what the band holds: an incoming camera frame).
    pub fill_background: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            levels: usize::MAX,
            resample: Resample::Bicubic,
            fill_background: true,
        }
    }
}

/// Rows `[r0, r1)` of plane `p` that belong to the luma band `[y0, y1)`:
/// a subsampled row `c` belongs to the band holding luma row `c << shift`.
pub fn plane_rows(layout: Layout, p: usize, height: usize, y0: usize, y1: usize) -> (usize, usize) {
    let s = layout.shift(p);
    let ph = layout.plane_size(p, 1, height).1;
    let up = |y: usize| ((y + (1 << s) - 1) >> s).min(ph);
    (up(y0), up(y1))
}

/// Bytes of the band buffer for luma rows `[y0, y1)`: each plane's rows of
/// the band, packed, plane after plane.
pub fn band_bytes(layout: Layout, width: usize, height: usize, y0: usize, y1: usize) -> usize {
    (0..layout.planes())
        .map(|p| {
            let (r0, r1) = plane_rows(layout, p, height, y0, y1);
            layout.plane_size(p, width, height).0 * (r1 - r0)
        })
        .sum()
}

/// `i32` words of scratch the renderer needs for `pack`: four cached rows of
/// sprite and of shadow at the widest common size, and one alpha row of the
/// frame width.
pub fn scratch_words(pack: &ScenePack<'_>) -> usize {
    2 * CACHE_ROWS * pack.max_common_width() + pack.width()
}

/// Where an instance is at an output frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Placement {
    /// Window in Q15.16 frame pixels (offset applied).
    pub window: Window,
    /// Source time on the lane's path.
    pub lane_time: Time,
    /// Source time on the model's own track.
    pub model_time: Time,
}

/// Where `inst` is drawn at output frame `frame`: `None` when its time lies
/// outside its lane's drawable path, near a pole, or its window misses the
/// frame.
pub fn place(pack: &ScenePack<'_>, inst: &Instance, frame: u64) -> Option<Placement> {
    let lane = pack.vehicle(inst.lane as usize)?;
    let model = pack.vehicle(inst.model as usize)?;
    let t = inst.time.source_time(frame)?;
    let (p0, p1) = lane.path_times();
    if t < p0 || t > p1 {
        return None;
    }
    let window = lane
        .trajectory()
        .window(t)?
        .offset(inst.offset.0, inst.offset.1);
    if !window.meets_frame(pack.width(), pack.height()) {
        return None;
    }
    let model_time = if inst.model == inst.lane {
        t
    } else {
        // Same fraction of the model's own path as of the lane's.
        let (m0, m1) = model.path_times();
        let span = (p1 - p0).max(1) as i128;
        m0 + ((t - p0) as i128 * (m1 - m0) as i128 / span) as i64
    };
    Some(Placement {
        window,
        lane_time: t,
        model_time,
    })
}

/// A band of a frame: luma rows `[y0, y1)` and the buffer holding each
/// plane's rows of it, packed plane after plane ([`band_bytes`] long).
#[derive(Debug)]
pub struct Band<'a> {
    /// First luma row.
    pub y0: usize,
    /// End luma row (exclusive).
    pub y1: usize,
    /// The band's samples.
    pub data: &'a mut [u8],
}

/// The polygon of `inst` at output frame `frame` in luma frame pixels
/// (Q15.16), reconstructed with `levels` PCA levels; `None` when not drawn.
/// Labels measure visibility with it.
pub fn polygon(
    pack: &ScenePack<'_>,
    inst: &Instance,
    frame: u64,
    levels: usize,
) -> Option<Vec<(i32, i32), MAX_VERTICES>> {
    let pl = place(pack, inst, frame)?;
    let model = pack.vehicle(inst.model as usize)?;
    let weights = Weights::at(&model, pl.model_time, levels);
    let nv = model.vertices();
    let mut n = [0i32; 2 * MAX_VERTICES];
    reconstruct(&model, 0, &weights, &mut n[..2 * nv]);
    Some(window_polygon(&n[..2 * nv], &pl.window, 0))
}

/// Window-normalised Q2.13 vertices → Q15.16 pixels of a plane subsampled by `2^s`.
fn window_polygon(n: &[i32], win: &Window, s: u32) -> Vec<(i32, i32), MAX_VERTICES> {
    let wx0 = (win.x0 as i64) >> s;
    let wy0 = (win.y0 as i64) >> s;
    let ww = (win.width() as i64) >> s;
    let wh = (win.height() as i64) >> s;
    let mut poly = Vec::new();
    for v in n.chunks_exact(2) {
        let x = wx0 + ((v[0] as i64 * ww + (1 << (UNIT_BITS - 1))) >> UNIT_BITS);
        let y = wy0 + ((v[1] as i64 * wh + (1 << (UNIT_BITS - 1))) >> UNIT_BITS);
        let _ = poly.push((clamp_i32(x), clamp_i32(y))); // ≤ MAX_VERTICES pairs
    }
    poly
}

/// Render output frame `frame` into `band`. Returns how many instances were
/// drawn.
pub fn render_band(
    pack: &ScenePack<'_>,
    instances: &[Instance],
    frame: u64,
    opts: &RenderOptions,
    band: Band<'_>,
    scratch: &mut [i32],
) -> Result<usize, RenderError> {
    let Band { y0, y1, data: band } = band;
    let layout = pack.layout();
    let (w, h) = (pack.width(), pack.height());
    if y0 >= y1 || y1 > h {
        return Err(RenderError::Rows { y0, y1 });
    }
    let need = band_bytes(layout, w, h, y0, y1);
    if band.len() != need {
        return Err(RenderError::Band {
            need,
            have: band.len(),
        });
    }
    let need = scratch_words(pack);
    if scratch.len() < need {
        return Err(RenderError::ScratchTooSmall {
            need,
            have: scratch.len(),
        });
    }
    if instances.len() > MAX_INSTANCES {
        return Err(RenderError::TooManyInstances(instances.len()));
    }
    for inst in instances {
        for v in [inst.model, inst.lane] {
            if v as usize >= pack.vehicle_count() {
                return Err(RenderError::UnknownVehicle(v));
            }
        }
    }

    if opts.fill_background {
        let mut off = 0;
        for p in 0..layout.planes() {
            let (r0, r1) = plane_rows(layout, p, h, y0, y1);
            let pw = layout.plane_size(p, w, h).0;
            let n = pw * (r1 - r0);
            band[off..off + n].copy_from_slice(&pack.background(p)[r0 * pw..r1 * pw]);
            off += n;
        }
    }

    // Draw order: farther (smaller window bottom) first; ties by index.
    let mut order: Vec<(i32, u16), MAX_INSTANCES> = Vec::new();
    for (i, inst) in instances.iter().enumerate() {
        if let Some(pl) = place(pack, inst, frame) {
            let _ = order.push((pl.window.y1, i as u16)); // ≤ MAX_INSTANCES
        }
    }
    order.sort_unstable();

    let (cache, rest) = scratch.split_at_mut(2 * CACHE_ROWS * pack.max_common_width());
    let alpha = &mut rest[..w];
    for &(_, i) in order.iter() {
        let inst = &instances[i as usize];
        let (Some(pl), Some(model)) = (place(pack, inst, frame), pack.vehicle(inst.model as usize))
        else {
            continue;
        };
        draw(pack, &model, &pl, opts, y0, y1, band, cache, alpha);
    }
    Ok(order.len())
}

/// Render a whole frame (`band` holds all rows).
pub fn render_frame(
    pack: &ScenePack<'_>,
    instances: &[Instance],
    frame: u64,
    opts: &RenderOptions,
    buf: &mut [u8],
    scratch: &mut [i32],
) -> Result<usize, RenderError> {
    render_band(
        pack,
        instances,
        frame,
        opts,
        Band {
            y0: 0,
            y1: pack.height(),
            data: buf,
        },
        scratch,
    )
}

/// A few reconstructed common-size rows of one part, tagged by row index.
struct RowCache<'s> {
    rows: &'s mut [i32],
    tags: [i64; CACHE_ROWS],
    width: usize,
    lo: i32,
    hi: i32,
}

impl<'s> RowCache<'s> {
    fn new(rows: &'s mut [i32], width: usize, lo: i32, hi: i32) -> Self {
        RowCache {
            rows,
            tags: [-1; CACHE_ROWS],
            width,
            lo,
            hi,
        }
    }

    fn row(&mut self, model: &VehicleModel<'_>, part: Part, r: usize, w: &Weights) -> &[i32] {
        let slot = r % CACHE_ROWS;
        let buf = &mut self.rows[slot * self.width..(slot + 1) * self.width];
        if self.tags[slot] != r as i64 {
            reconstruct_row(model, part, r, w, buf);
            for v in buf.iter_mut() {
                *v = (*v).clamp(self.lo, self.hi);
            }
            self.tags[slot] = r as i64;
        }
        buf
    }

    /// Sample at column taps `tx`, row taps `ty`.
    fn sample(
        &mut self,
        model: &VehicleModel<'_>,
        part: Part,
        w: &Weights,
        tx: &Taps,
        ty: &Taps,
    ) -> i32 {
        let last = part.height as i64 - 1;
        let mut acc = 0i32;
        for j in 0..ty.n {
            let r = (ty.first + j as i64).clamp(0, last) as usize;
            let h = apply(self.row(model, part, r, w), tx);
            // |h| < 2^16 after clamping and one tap pass; Σ|w| ≤ 5120.
            acc += h * ty.weights[j];
        }
        (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
    }
}

#[allow(clippy::too_many_arguments)]
fn draw(
    pack: &ScenePack<'_>,
    model: &VehicleModel<'_>,
    pl: &Placement,
    opts: &RenderOptions,
    y0: usize,
    y1: usize,
    band: &mut [u8],
    cache: &mut [i32],
    alpha: &mut [i32],
) {
    let layout = pack.layout();
    let (fw, fh) = (pack.width(), pack.height());
    let weights = Weights::at(model, pl.model_time, opts.levels);

    // Polygon, window-normalised Q2.13.
    let nv = model.vertices();
    let mut poly_n = [0i32; 2 * MAX_VERTICES];
    reconstruct(model, 0, &weights, &mut poly_n[..2 * nv]);

    let win = pl.window;
    let mut band_off = 0;
    for p in 0..layout.planes() {
        let s = layout.shift(p);
        let (pw, _) = layout.plane_size(p, fw, fh);
        let (r0, r1) = plane_rows(layout, p, fh, y0, y1);
        let plane = band_off;
        band_off += pw * (r1 - r0);

        // Window in this plane's pixels, Q16 (i64).
        let wx0 = (win.x0 as i64) >> s;
        let wy0 = (win.y0 as i64) >> s;
        let ww = (win.width() as i64) >> s;
        let wh = (win.height() as i64) >> s;
        if ww <= 0 || wh <= 0 {
            continue;
        }
        let cx0 = (wx0 >> 16).max(0);
        let cx1 = ((wx0 + ww + 0xFFFF) >> 16).min(pw as i64);
        let cy0 = (wy0 >> 16).max(r0 as i64);
        let cy1 = ((wy0 + wh + 0xFFFF) >> 16).min(r1 as i64);
        if cx0 >= cx1 || cy0 >= cy1 {
            continue;
        }

        let poly = window_polygon(&poly_n[..2 * nv], &win, s);

        let sprite = model.plane_part(p);
        let shadow = if layout.shadowed(p) {
            model.shadow_part()
        } else {
            None
        };
        let (sprite_rows, shadow_rows) = cache.split_at_mut(CACHE_ROWS * pack.max_common_width());
        let mut sprite_cache = RowCache::new(
            &mut sprite_rows[..CACHE_ROWS * sprite.width],
            sprite.width,
            0,
            SAMPLE_MAX,
        );
        let mut shadow_cache = shadow.map(|sp| {
            RowCache::new(
                &mut shadow_rows[..CACHE_ROWS * sp.width],
                sp.width,
                0,
                SHADOW_MAX,
            )
        });

        let (sx0, sx_step) = mapping(cx0, wx0, ww, sprite.width);
        let n = (cx1 - cx0) as usize;
        for y in cy0..cy1 {
            let (sy, _) = mapping(y, wy0, wh, sprite.height);
            let ty = opts.resample.taps(sy);
            coverage_row(&poly, y, cx0, &mut alpha[..n]);
            let row = plane + (y as usize - r0) * pw;
            let occ = pack.occlusion_row((y as usize) << s);
            for (i, &a) in alpha[..n].iter().enumerate() {
                let x = cx0 as usize + i;
                if let Some(bits) = occ {
                    let lx = x << s;
                    if lx < fw && (bits[lx / 8] >> (lx % 8)) & 1 != 0 {
                        continue;
                    }
                }
                if a == 0 && shadow_cache.is_none() {
                    continue;
                }
                let tx = opts.resample.taps(sx0 + i as i64 * sx_step);
                let px = &mut band[row + x];
                let under = match (&mut shadow_cache, shadow) {
                    (Some(sc), Some(sp)) => shade(*px, sc.sample(model, sp, &weights, &tx, &ty)),
                    _ => *px,
                };
                *px = if a == 0 {
                    under
                } else {
                    paste(
                        under,
                        sprite_cache.sample(model, sprite, &weights, &tx, &ty),
                        a as u16,
                    )
                };
            }
        }
    }
}

fn clamp_i32(v: i64) -> i32 {
    v.clamp(i32::MIN as i64, i32::MAX as i64) as i32
}
