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
use crate::fixed::{Time, ALPHA_ONE, SAMPLE_MAX, UNIT, UNIT_BITS};
use crate::frame::Layout;
use crate::pack::{Part, ScenePack, VehicleModel, MAX_VERTICES};
use crate::raster::coverage_row;
use crate::resample::{apply, mapping, Resample, Taps, WEIGHT_BITS};
use crate::scenario::Instance;
use crate::still::{row_words, Key, StillCache};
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

/// Most taps of a kernel ([`Resample::Bicubic`]).
const MAX_TAPS: usize = 4;

/// Words per output column in the precomputed column taps: the first source
/// column and up to [`MAX_TAPS`] folded Q0.12 weights.
const COL_STRIDE: usize = 1 + MAX_TAPS;

/// `i32` words of scratch the renderer needs for `pack`. Per part (sprite,
/// shadow): 4 cached common-size rows at the widest common width
/// and as many words of per-column row tags; then one alpha row and the
/// precomputed column taps (5 words a column) of the frame
/// width: `16·W_max + 6·width`.
pub fn scratch_words(pack: &ScenePack<'_>) -> usize {
    4 * CACHE_ROWS * pack.max_common_width() + (1 + COL_STRIDE) * pack.width()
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
    let model_time = if inst.model == inst.lane {
        t
    } else {
        // Same fraction of the model's own path as of the lane's.
        let (m0, m1) = model.path_times();
        let span = (p1 - p0).max(1) as i128;
        m0 + ((t - p0) as i128 * (m1 - m0) as i128 / span) as i64
    };
    // The model's registration: where its sprite sits against the window.
    let c = model.correction_at(model_time);
    let w = lane.trajectory().window(t)?;
    let window = Window {
        x0: w.x0.saturating_add(c[0]),
        y0: w.y0.saturating_add(c[1]),
        x1: w.x1.saturating_add(c[2]),
        y1: w.y1.saturating_add(c[3]),
    }
    .offset(inst.offset.0, inst.offset.1);
    if !window.meets_frame(pack.width(), pack.height()) {
        return None;
    }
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
    render_band_with(pack, instances, frame, opts, band, scratch, None)
}

/// [`render_band`] with a [`StillCache`] and its arena: instances whose
/// source time and window stay the same from frame to frame are composited
/// from the cache (same bytes, less work).
pub fn render_band_with(
    pack: &ScenePack<'_>,
    instances: &[Instance],
    frame: u64,
    opts: &RenderOptions,
    band: Band<'_>,
    scratch: &mut [i32],
    mut still: Option<(&mut StillCache, &mut [i16])>,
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
    let mut order: Vec<(i32, u16, Placement), MAX_INSTANCES> = Vec::new();
    for (i, inst) in instances.iter().enumerate() {
        if let Some(pl) = place(pack, inst, frame) {
            let _ = order.push((pl.window.y1, i as u16, pl)); // ≤ MAX_INSTANCES
        }
    }
    order.sort_unstable_by_key(|&(y, i, _)| (y, i));

    let (cache, rest) = scratch.split_at_mut(4 * CACHE_ROWS * pack.max_common_width());
    let (alpha, cols) = rest.split_at_mut(w);
    let cols = &mut cols[..COL_STRIDE * w];
    for &(_, i, pl) in order.iter() {
        let inst = &instances[i as usize];
        let Some(model) = pack.vehicle(inst.model as usize) else {
            continue;
        };
        let still = still
            .as_mut()
            .map(|(c, d)| (&mut **c, &mut **d, frame, inst.model));
        draw(
            pack, &model, &pl, opts, y0, y1, band, cache, alpha, cols, still,
        );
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

/// One plane's geometry of an instance: the clipped output rectangle and the
/// window it maps from, in the plane's pixels.
#[derive(Clone, Copy)]
struct PlaneClip {
    /// Clipped output columns `cx0..cx1` and rows `cy0..cy1` (plane pixels).
    cx0: i64,
    cx1: i64,
    cy0: i64,
    cy1: i64,
    /// Window origin and size, Q16 plane pixels.
    wx0: i64,
    wy0: i64,
    ww: i64,
    wh: i64,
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
    cols: &mut [i32],
    still: Option<(&mut StillCache, &mut [i16], u64, u16)>,
) {
    let layout = pack.layout();
    let (fw, fh) = (pack.width(), pack.height());
    // Each plane's whole-frame clip (not the band's), and where its rows sit
    // in a still-cache slot: plane after plane, `row_words(cols)` per row.
    let mut clips = [FrameClip::default(); 3];
    let mut need = 0usize;
    for (p, c) in clips.iter_mut().enumerate().take(layout.planes()) {
        *c = frame_clip(&pl.window, layout.shift(p), layout.plane_size(p, fw, fh));
        c.base = need;
        // Saturating: a slot that would overflow `usize` is never granted.
        need = need.saturating_add(c.slot_words());
    }
    let clips = &clips[..layout.planes()];
    let mut slot = still.and_then(|(c, data, frame, m)| {
        let key = Key {
            pack: pack.checksum(),
            model: m,
            time: pl.model_time,
            window: pl.window,
            levels: opts.levels.min(model.components()),
            resample: opts.resample,
        };
        c.slot(data, key, frame, need)
    });
    if let Some((d, hits)) = &mut slot {
        if composite_slot(pack, clips, y0, y1, band, d, hits) {
            return;
        }
    }
    let weights = Weights::at(model, pl.model_time, opts.levels);

    // Polygon, window-normalised Q2.13.
    let nv = model.vertices();
    let mut poly_n = [0i32; 2 * MAX_VERTICES];
    reconstruct(model, 0, &weights, &mut poly_n[..2 * nv]);

    let win = pl.window;
    let mut band_off = 0;
    let wmax = pack.max_common_width();
    for (p, fc) in clips.iter().enumerate() {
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
        let (cx0, cx1) = (fc.x0, fc.x1);
        let cy0 = fc.y0.max(r0 as i64);
        let cy1 = fc.y1.min(r1 as i64);
        // An empty clip (also what a degenerate window gives) draws nothing.
        if cx0 >= cx1 || cy0 >= cy1 {
            continue;
        }
        let still_rows = slot.as_mut().map(|(d, hits)| StillRows {
            data: &mut d[fc.base..fc.base + fc.slot_words()],
            fy0: fc.y0,
            hits,
        });
        let clip = PlaneClip {
            cx0,
            cx1,
            cy0,
            cy1,
            wx0,
            wy0,
            ww,
            wh,
        };

        let poly = window_polygon(&poly_n[..2 * nv], &win, s);

        let sprite = model.plane_part(p);
        let shadow = if layout.shadowed(p) {
            model.shadow_part()
        } else {
            None
        };
        let (rows, tags) = cache.split_at_mut(2 * CACHE_ROWS * wmax);
        let (sprite_rows, shadow_rows) = rows.split_at_mut(CACHE_ROWS * wmax);
        let (sprite_tags, shadow_tags) = tags.split_at_mut(CACHE_ROWS * wmax);
        let cx = DrawPlane {
            pack,
            model,
            weights: &weights,
            poly: &poly,
            s,
            pw,
            r0,
            plane,
            clip,
        };
        let sup = opts.resample.support();
        if sprite.width >= sup && sprite.height >= sup {
            let sprite_cache = ColCache::new(sprite_rows, sprite_tags, sprite, 0, SAMPLE_MAX);
            let shadow_cache =
                shadow.map(|sp| ColCache::new(shadow_rows, shadow_tags, sp, 0, SHADOW_MAX));
            match opts.resample {
                Resample::Nearest => cx.fast::<1>(
                    opts.resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still_rows,
                ),
                Resample::Bilinear => cx.fast::<2>(
                    opts.resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still_rows,
                ),
                Resample::Bicubic => cx.fast::<4>(
                    opts.resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still_rows,
                ),
            }
        } else {
            let sprite_cache = RowCache::new(
                &mut sprite_rows[..CACHE_ROWS * sprite.width],
                sprite.width,
                0,
                SAMPLE_MAX,
            );
            let shadow_cache = shadow.map(|sp| {
                RowCache::new(
                    &mut shadow_rows[..CACHE_ROWS * sp.width],
                    sp.width,
                    0,
                    SHADOW_MAX,
                )
            });
            cx.generic(
                opts.resample,
                band,
                alpha,
                sprite,
                sprite_cache,
                shadow,
                shadow_cache,
            );
        }
    }
}

/// The columns `x0..x1` and rows `y0..y1` of one plane that a window
/// touches in the whole frame, and where those rows start in a still-cache
/// slot (`base`, words).
#[derive(Clone, Copy, Default)]
struct FrameClip {
    x0: i64,
    x1: i64,
    y0: i64,
    y1: i64,
    base: usize,
}

impl FrameClip {
    /// Columns of the clip.
    fn cols(&self) -> usize {
        (self.x1 - self.x0) as usize
    }

    /// Words of a still-cache slot the clip's rows take (saturating).
    fn slot_words(&self) -> usize {
        ((self.y1 - self.y0) as usize).saturating_mul(row_words(self.cols()))
    }
}

/// The clip of window `win` in a plane subsampled by `2^s` of `size`
/// pixels (empty for a degenerate window); `base` left at 0.
fn frame_clip(win: &Window, s: u32, size: (usize, usize)) -> FrameClip {
    let wx0 = (win.x0 as i64) >> s;
    let wy0 = (win.y0 as i64) >> s;
    let ww = (win.width() as i64) >> s;
    let wh = (win.height() as i64) >> s;
    if ww <= 0 || wh <= 0 {
        return FrameClip::default();
    }
    let x0 = (wx0 >> 16).max(0);
    let x1 = ((wx0 + ww + 0xFFFF) >> 16).min(size.0 as i64);
    let y0 = (wy0 >> 16).max(0);
    let y1 = ((wy0 + wh + 0xFFFF) >> 16).min(size.1 as i64);
    FrameClip {
        x0,
        x1: x1.max(x0),
        y0,
        y1: y1.max(y0),
        base: 0,
    }
}

/// Composite every row of window `win` inside the band `[y0, y1)` from a
/// still-cache slot when all of them are valid there (then nothing else of
/// the instance is computed: no weights, polygon or taps); `false`, touching
/// nothing, when some row still has to be rendered.
fn composite_slot(
    pack: &ScenePack<'_>,
    clips: &[FrameClip],
    y0: usize,
    y1: usize,
    band: &mut [u8],
    slot: &[i16],
    hits: &mut u64,
) -> bool {
    let layout = pack.layout();
    let (fw, fh) = (pack.width(), pack.height());
    for pass in 0..2 {
        let mut band_off = 0usize;
        for (p, c) in clips.iter().enumerate() {
            let pw = layout.plane_size(p, fw, fh).0;
            let (r0, r1) = plane_rows(layout, p, fh, y0, y1);
            let (n, rw) = (c.cols(), row_words(c.cols()));
            if n > 0 {
                for y in c.y0.max(r0 as i64)..c.y1.min(r1 as i64) {
                    let at = c.base + (y - c.y0) as usize * rw;
                    if pass == 0 {
                        if slot[at] != 1 {
                            return false;
                        }
                    } else {
                        let row = band_off + (y as usize - r0) * pw + c.x0 as usize;
                        composite_cached(&mut band[row..row + n], &slot[at + 1..at + rw]);
                        *hits += 1;
                    }
                }
            }
            band_off += pw * (r1 - r0);
        }
    }
    true
}

/// One plane's rows of a still-cache slot: row `y` of the plane at
/// `(y − fy0) · row_words(n)`, `[flag, alpha × n, sprite × n, shadow × n]`.
struct StillRows<'s> {
    data: &'s mut [i16],
    fy0: i64,
    hits: &'s mut u64,
}

/// Composite one row from its cached `alpha`, `sprite` (Q8.7, clamped) and
/// `shadow` (Q2.13, clamped; `UNIT` where none applies): the same operators
/// as the uncached loop, written without branches so that the loop
/// vectorises. Equal bytes because `shade(px, UNIT) == px` and
/// `paste(under, _, 0) == under` for every byte (composite.rs tests both).
#[inline]
fn composite_cached(out: &mut [u8], rec: &[i16]) {
    let n = out.len();
    let (a, rest) = rec.split_at(n);
    let (sp, sh) = rest.split_at(n);
    for (((px, &a), &sp), &sh) in out.iter_mut().zip(a).zip(sp).zip(sh) {
        let v = paste(shade(*px, sh as i32), sp as i32, a.max(0) as u16);
        *px = if a < 0 { *px } else { v };
    }
}

/// The composite-ready values of a row of pixels, into `rec` as
/// `[alpha × m, sprite × m, shadow × m]` (`m = alpha.len()`): the sprite
/// (Q8.7, clamped as `paste` clamps) where alpha > 0, else 0; the shadow
/// (Q2.13, clamped as `shade` clamps) where the frame shows through,
/// 0 ≤ alpha < 256 (at 256 `paste` does not look underneath), else `UNIT`.
/// Static pixels (alpha −1) are never sampled.
#[inline(always)]
fn row_samples<const N: usize>(
    alpha: &[i32],
    cols: &[i32],
    sprite_rows: &[&[i32]; N],
    shadow_rows: Option<&[&[i32]; N]>,
    wy: &[i32; N],
    rec: &mut [i16],
) {
    let m = alpha.len();
    let (ra, rest) = rec.split_at_mut(m);
    let (rs, rsh) = rest.split_at_mut(m);
    for (i, (&a, col)) in alpha.iter().zip(cols.chunks_exact(COL_STRIDE)).enumerate() {
        let mut sh = UNIT;
        let mut sp = 0;
        if a >= 0 {
            if let Some(sr) = shadow_rows {
                if a < ALPHA_ONE as i32 {
                    sh = sample::<N>(sr, col, wy).clamp(0, SHADOW_MAX);
                }
            }
            if a > 0 {
                sp = sample::<N>(sprite_rows, col, wy).clamp(0, SAMPLE_MAX);
            }
        }
        ra[i] = a as i16;
        rs[i] = sp as i16;
        rsh[i] = sh as i16;
    }
}

/// Pixels per chunk of the uncached per-row composite (a stack buffer of
/// `3·SPAN` i16).
const SPAN: usize = 64;

/// Set `alpha[i] = −1` where plane pixel `x0 + i` (subsampled by `2^s`) lies
/// on a static luma pixel of occlusion row `bits` (`fw` luma pixels, LSB
/// first). Only the non-zero bytes of the row's span are looked at: most rows
/// have no static pixel under a given window.
fn mark_static(bits: &[u8], s: u32, x0: usize, fw: usize, alpha: &mut [i32]) {
    let n = alpha.len();
    let lx0 = x0 << s;
    let lx1 = ((x0 + n) << s).min(fw);
    if lx0 >= lx1 {
        return;
    }
    for (j, &b) in bits.iter().enumerate().take(lx1.div_ceil(8)).skip(lx0 / 8) {
        if b == 0 {
            continue;
        }
        for k in 0..8 {
            let lx = 8 * j + k;
            // Only luma columns that are a plane pixel's first column count.
            if (b >> k) & 1 != 0 && lx >= lx0 && lx < lx1 && lx & ((1 << s) - 1) == 0 {
                alpha[(lx >> s) - x0] = -1;
            }
        }
    }
}

/// What drawing one plane of one instance needs.
struct DrawPlane<'p, 'a> {
    pack: &'p ScenePack<'a>,
    model: &'p VehicleModel<'a>,
    weights: &'p Weights,
    poly: &'p [(i32, i32)],
    /// Subsampling shift of the plane.
    s: u32,
    /// Plane width.
    pw: usize,
    /// First plane row of the band.
    r0: usize,
    /// Offset of the plane in the band buffer.
    plane: usize,
    clip: PlaneClip,
}

/// Taps of `t` folded onto `n_eff = N` distinct, in-range, consecutive source
/// indices `first..first + N` of a `len`-sample line (`len ≥ N`): taps that
/// clamp to the same edge sample have their weights added. The weighted sum
/// over the folded taps is the same integer as over the clamped ones (no
/// rounding in between), so the result is exactly [`apply`]'s. Folded
/// weights keep `Σ|w| ≤ 5120`.
#[inline]
fn fold<const N: usize>(t: &Taps, len: usize) -> (usize, [i32; N]) {
    let last = len as i64 - 1;
    let first = t.first.clamp(0, len as i64 - N as i64);
    let mut w = [0i32; N];
    for j in 0..t.n {
        let c = (t.first + j as i64).clamp(0, last);
        // c − first ∈ 0..N: if t.first ≤ 0, first = 0 and
        // c ≤ t.first + N − 1 ≤ N − 1; if t.first ≥ len − N, first = len − N
        // and c ≥ min(t.first, last) ≥ len − N; otherwise nothing clamps.
        let m = ((c - first) as usize).min(N - 1);
        w[m] += t.weights[j];
    }
    (first as usize, w)
}

/// Columns between two stretches to reconstruct that are reconstructed too
/// rather than starting a new stretch.
const MERGE_GAP: usize = 8;

/// Reconstructed common-size rows of one part with a per-column tag: column
/// `c` of slot `r mod CACHE_ROWS` holds row `r` when `tags[slot·W + c] == r`.
/// Only the columns some output pixel's taps read are reconstructed, so a
/// far (small) instance costs in proportion to its window, not its common
/// size; every value is the one a whole-row reconstruction would give.
struct ColCache<'s> {
    rows: &'s mut [i32],
    tags: &'s mut [i32],
    part: Part,
    lo: i32,
    hi: i32,
}

impl<'s> ColCache<'s> {
    fn new(rows: &'s mut [i32], tags: &'s mut [i32], part: Part, lo: i32, hi: i32) -> Self {
        let n = CACHE_ROWS * part.width;
        for t in tags[..n].iter_mut() {
            *t = -1;
        }
        ColCache {
            rows: &mut rows[..n],
            tags: &mut tags[..n],
            part,
            lo,
            hi,
        }
    }

    /// Make columns `fe..fe + N` of row `r` valid for every output column
    /// `i` with `need(alpha[i])`, `fe` from the column taps.
    #[allow(clippy::too_many_arguments)]
    fn ensure<const N: usize>(
        &mut self,
        model: &VehicleModel<'_>,
        w: &Weights,
        r: usize,
        cols: &[i32],
        alpha: &[i32],
        need: impl Fn(i32) -> bool,
    ) {
        let width = self.part.width;
        let slot = (r % CACHE_ROWS) * width;
        let tag = r as i32;
        let start = self.part.start + r * width;
        // Columns below `next` were looked at already; `run` is the pending
        // stretch to reconstruct. Valid columns or unneeded ones closer than
        // `MERGE_GAP` to the run join it (recomputed to the same values):
        // fewer, longer runs.
        let mut next = 0usize;
        let mut run: Option<(usize, usize)> = None;
        for (i, &a) in alpha.iter().enumerate() {
            if !need(a) {
                continue;
            }
            let fe = cols[i * COL_STRIDE] as usize;
            for c in fe.max(next)..fe + N {
                if self.tags[slot + c] != tag {
                    run = match run {
                        Some((c0, c1)) if c <= c1 + MERGE_GAP => Some((c0, c + 1)),
                        Some((c0, c1)) => {
                            self.fill(model, w, start, slot, tag, c0, c1);
                            Some((c, c + 1))
                        }
                        None => Some((c, c + 1)),
                    };
                }
            }
            next = next.max(fe + N);
        }
        if let Some((c0, c1)) = run {
            self.fill(model, w, start, slot, tag, c0, c1);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn fill(
        &mut self,
        model: &VehicleModel<'_>,
        w: &Weights,
        start: usize,
        slot: usize,
        tag: i32,
        c0: usize,
        c1: usize,
    ) {
        let buf = &mut self.rows[slot + c0..slot + c1];
        reconstruct(model, start + c0, w, buf);
        for v in buf.iter_mut() {
            *v = (*v).clamp(self.lo, self.hi);
        }
        for t in self.tags[slot + c0..slot + c1].iter_mut() {
            *t = tag;
        }
    }

    fn row(&self, r: usize) -> &[i32] {
        let width = self.part.width;
        let slot = (r % CACHE_ROWS) * width;
        &self.rows[slot..slot + width]
    }
}

/// `round(Σ_m row[fe + m] · w[m] / 2^12)`: one horizontal pass.
/// Bound: `|row| ≤ 2^15`, `Σ|w| ≤ 5120`: `|Σ| < 2^28`.
#[inline(always)]
fn hpass<const N: usize>(row: &[i32], fe: usize, w: &[i32]) -> i32 {
    let src = &row[fe..fe + N];
    let mut acc = 0i32;
    for m in 0..N {
        acc += src[m] * w[m];
    }
    (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
}

/// Horizontal passes on the `N` rows, then the vertical pass, rounded: the
/// same integers as [`RowCache::sample`].
/// Bound: `|h| < 2^16` after clamping and one pass; `Σ|wy| ≤ 5120`.
#[inline(always)]
fn sample<const N: usize>(rows: &[&[i32]; N], col: &[i32], wy: &[i32; N]) -> i32 {
    let fe = col[0] as usize;
    let wx = &col[1..1 + N];
    let mut acc = 0i32;
    for j in 0..N {
        acc += hpass::<N>(rows[j], fe, wx) * wy[j];
    }
    (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
}

impl DrawPlane<'_, '_> {
    /// The per-plane loop with precomputed, folded column taps and
    /// column-restricted reconstruction; needs common sizes of at least `N`.
    #[allow(clippy::too_many_arguments)]
    fn fast<const N: usize>(
        &self,
        resample: Resample,
        band: &mut [u8],
        alpha: &mut [i32],
        cols: &mut [i32],
        mut sprite_cache: ColCache<'_>,
        mut shadow_cache: Option<ColCache<'_>>,
        mut still: Option<StillRows<'_>>,
    ) {
        let c = self.clip;
        let sprite = sprite_cache.part;
        let n = (c.cx1 - c.cx0) as usize;
        let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, sprite.width);
        let cols = &mut cols[..n * COL_STRIDE];
        for (i, col) in cols.chunks_exact_mut(COL_STRIDE).enumerate() {
            let (fe, w) = fold::<N>(&resample.taps(sx0 + i as i64 * sx_step), sprite.width);
            col[0] = fe as i32;
            col[1..1 + N].copy_from_slice(&w);
        }
        let cols = &*cols;
        let fw = self.pack.width();
        let alpha = &mut alpha[..n];
        for y in c.cy0..c.cy1 {
            let row = self.plane + (y as usize - self.r0) * self.pw + c.cx0 as usize;
            let mut rec = None;
            if let Some(st) = &mut still {
                let rw = row_words(n);
                let at = (y - st.fy0) as usize * rw;
                let r = &mut st.data[at..at + rw];
                if r[0] == 1 {
                    composite_cached(&mut band[row..row + n], &r[1..]);
                    *st.hits += 1;
                    continue;
                }
                rec = Some(r);
            }
            let (sy, _) = mapping(y, c.wy0, c.wh, sprite.height);
            let (ry, wy) = fold::<N>(&resample.taps(sy), sprite.height);
            coverage_row(self.poly, y, c.cx0, alpha);
            // Static pixels stay: marked −1, never sampled.
            if let Some(bits) = self.pack.occlusion_row((y as usize) << self.s) {
                mark_static(bits, self.s, c.cx0 as usize, fw, alpha);
            }
            // The sprite is read where alpha > 0; the shadow where the
            // frame shows through, 0 ≤ alpha < 256 (at alpha 256 `paste`
            // does not look at the pixel underneath).
            for j in 0..N {
                sprite_cache.ensure::<N>(self.model, self.weights, ry + j, cols, alpha, |a| a > 0);
                if let Some(sc) = &mut shadow_cache {
                    sc.ensure::<N>(self.model, self.weights, ry + j, cols, alpha, |a| {
                        (0..ALPHA_ONE as i32).contains(&a)
                    });
                }
            }
            let sprite_rows: [&[i32]; N] = core::array::from_fn(|j| sprite_cache.row(ry + j));
            let shadow_rows: Option<[&[i32]; N]> = shadow_cache
                .as_ref()
                .map(|sc| core::array::from_fn(|j| sc.row(ry + j)));
            let out = &mut band[row..row + n];
            let shadow_rows = shadow_rows.as_ref();
            if let Some(r) = rec {
                // Store this row's values in the slot, then composite them.
                row_samples::<N>(alpha, cols, &sprite_rows, shadow_rows, &wy, &mut r[1..]);
                r[0] = 1;
                composite_cached(out, &r[1..]);
                continue;
            }
            // In chunks of `SPAN` pixels through a stack buffer.
            let mut rec = [0i16; 3 * SPAN];
            for ((out, al), cl) in out
                .chunks_mut(SPAN)
                .zip(alpha.chunks(SPAN))
                .zip(cols.chunks(SPAN * COL_STRIDE))
            {
                let rec = &mut rec[..3 * out.len()];
                row_samples::<N>(al, cl, &sprite_rows, shadow_rows, &wy, rec);
                composite_cached(out, rec);
            }
        }
    }

    /// The reference per-pixel loop, for common sizes smaller than the
    /// kernel's support.
    #[allow(clippy::too_many_arguments)]
    fn generic(
        &self,
        resample: Resample,
        band: &mut [u8],
        alpha: &mut [i32],
        sprite: Part,
        mut sprite_cache: RowCache<'_>,
        shadow: Option<Part>,
        mut shadow_cache: Option<RowCache<'_>>,
    ) {
        let c = self.clip;
        let (model, weights) = (self.model, self.weights);
        let fw = self.pack.width();
        let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, sprite.width);
        let n = (c.cx1 - c.cx0) as usize;
        for y in c.cy0..c.cy1 {
            let (sy, _) = mapping(y, c.wy0, c.wh, sprite.height);
            let ty = resample.taps(sy);
            coverage_row(self.poly, y, c.cx0, &mut alpha[..n]);
            let row = self.plane + (y as usize - self.r0) * self.pw;
            let occ = self.pack.occlusion_row((y as usize) << self.s);
            for (i, &a) in alpha[..n].iter().enumerate() {
                let x = c.cx0 as usize + i;
                if let Some(bits) = occ {
                    let lx = x << self.s;
                    if lx < fw && (bits[lx / 8] >> (lx % 8)) & 1 != 0 {
                        continue;
                    }
                }
                if a == 0 && shadow_cache.is_none() {
                    continue;
                }
                let tx = resample.taps(sx0 + i as i64 * sx_step);
                let px = &mut band[row + x];
                let under = match (&mut shadow_cache, shadow) {
                    (Some(sc), Some(sp)) => shade(*px, sc.sample(model, sp, weights, &tx, &ty)),
                    _ => *px,
                };
                *px = if a == 0 {
                    under
                } else {
                    paste(
                        under,
                        sprite_cache.sample(model, sprite, weights, &tx, &ty),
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
