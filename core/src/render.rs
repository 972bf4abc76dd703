//! The renderer: a whole frame, or rows `[y0, y1)` of it, from a parsed pack
//! and a [frame plan](crate::plan) — byte-identical either way — or a whole
//! frame streamed band by band into an [`embedded_io::Write`] sink.
//!
//! Per band, for each planned instance back to front that has rows in the
//! band: its still-cache slot if it has one (a fully stored instance is only
//! composited), else the planned weights → polygon → for each plane, the
//! plane path ([`plane`]: reconstruct, rasterise, mask static pixels,
//! sample, composite) over the window's rows inside the band.
//!
//! Memory is the caller's: the band buffer and an `i32` scratch slice of
//! [`scratch_words`] words. Nothing here allocates or panics on pack data.
//!
//! The older entry points ([`render_band`], [`render_band_with`],
//! [`render_frame`]) plan the frame themselves on every call; code that
//! renders a frame in several bands, or also labels it, plans it once with
//! [`FramePlan`] and calls [`render_plan`] per band.

mod occlusion;
mod plane;

pub use crate::band::{band_bytes, plane_rows, Band};
pub use crate::plan::{place, polygon, Placement, MAX_INSTANCES};

use crate::band::{band_planes, BandPlane};
use crate::pack::{ScenePack, VehicleModel, MAX_VERTICES};
use crate::plan::{normalised_polygon, window_polygon, FramePlan, InstancePlan, PlaneClip};
use crate::resample::Resample;
use crate::scenario::Instance;
use crate::still::{Key, SlotLayout, StillCache};
use core::fmt;
use embedded_io::Error as _;
use plane::{DrawPlane, Region, Scratch};

/// Caller misuse the renderer reports instead of panicking, and a failing
/// sink. Pack data never causes one: it was validated by
/// [`ScenePack::parse`].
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
    /// More instances on screen than the frame plan holds.
    TooManyVisible {
        /// Instances on screen.
        visible: usize,
        /// The plan's capacity.
        capacity: usize,
    },
    /// The frame plan was made with another pack.
    PlanMismatch,
    /// The sink refused the rows.
    Sink(embedded_io::ErrorKind),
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
            RenderError::TooManyVisible { visible, capacity } => {
                write!(
                    f,
                    "{visible} instances on screen, the frame plan holds {capacity}"
                )
            }
            RenderError::PlanMismatch => write!(f, "the frame plan was made with another pack"),
            RenderError::Sink(kind) => write!(f, "the row sink failed: {kind:?}"),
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

/// `i32` words of scratch the renderer needs for `pack`. Per part (sprite,
/// shadow): 4 cached common-size rows at the widest common width
/// and as many words of per-column row tags; then one alpha row and the
/// precomputed column taps (5 words a column) of the frame
/// width: `16·W_max + 6·width`.
pub fn scratch_words(pack: &ScenePack<'_>) -> usize {
    plane::scratch_words(pack.max_common_width(), pack.width())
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
/// from the cache (same bytes, less work). Plans the frame on every call
/// (at most [`MAX_INSTANCES`] instances); [`render_plan`] reuses one plan.
pub fn render_band_with(
    pack: &ScenePack<'_>,
    instances: &[Instance],
    frame: u64,
    opts: &RenderOptions,
    band: Band<'_>,
    scratch: &mut [i32],
    still: Option<(&mut StillCache, &mut [i16])>,
) -> Result<usize, RenderError> {
    check_band(pack, &band, scratch)?;
    if instances.len() > MAX_INSTANCES {
        return Err(RenderError::TooManyInstances(instances.len()));
    }
    let mut plan = FramePlan::<MAX_INSTANCES>::new();
    plan.update(pack, instances, frame)?;
    Ok(draw_band(pack, &plan, opts, band, scratch, still))
}

/// Render a whole frame (`buf` holds all rows).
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

/// Render the band `band` of the frame `plan` was made for (with the same
/// `pack`), optionally through a still cache. Returns how many instances
/// the frame draws. Every band of a frame can use the same plan.
pub fn render_plan<const N: usize>(
    pack: &ScenePack<'_>,
    plan: &FramePlan<N>,
    opts: &RenderOptions,
    band: Band<'_>,
    scratch: &mut [i32],
    still: Option<(&mut StillCache, &mut [i16])>,
) -> Result<usize, RenderError> {
    check_band(pack, &band, scratch)?;
    if !plan.is_for(pack) {
        return Err(RenderError::PlanMismatch);
    }
    Ok(draw_band(pack, plan, opts, band, scratch, still))
}

/// Render the whole frame `plan` was made for in bands of `band_rows` rows
/// through `buf` (at least [`band_bytes`]`(layout, w, h, 0, band_rows)`
/// bytes: the first band is the largest) and write each finished band to
/// `sink`, then flush it. Returns how many instances the frame draws.
///
/// The stream is band after band, each band as its buffer holds it: every
/// plane's rows of the band, plane after plane ([`crate::band::band_planes`]
/// says where). For a one-plane layout that is the frame row by row; for a
/// frame packed plane by plane, reorder with the same geometry or hash one
/// plane per pass. With `fill_background` off, each band is composited onto
/// what `buf` holds (the previous band, unless the sink refills it).
///
/// A sink error, or a write that takes no byte, is
/// [`RenderError::Sink`]; the bands before it were written.
#[allow(clippy::too_many_arguments)]
pub fn render_frame_to<W: embedded_io::Write, const N: usize>(
    pack: &ScenePack<'_>,
    plan: &FramePlan<N>,
    opts: &RenderOptions,
    band_rows: usize,
    buf: &mut [u8],
    scratch: &mut [i32],
    mut still: Option<(&mut StillCache, &mut [i16])>,
    sink: &mut W,
) -> Result<usize, RenderError> {
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    if band_rows == 0 {
        return Err(RenderError::Rows { y0: 0, y1: 0 });
    }
    let rows = band_rows.min(h);
    let need = band_bytes(layout, w, h, 0, rows);
    if buf.len() < need {
        return Err(RenderError::Band {
            need,
            have: buf.len(),
        });
    }
    let mut y0 = 0;
    while y0 < h {
        let y1 = (y0 + rows).min(h);
        let n = band_bytes(layout, w, h, y0, y1);
        let data = &mut buf[..n];
        render_plan(
            pack,
            plan,
            opts,
            Band { y0, y1, data },
            scratch,
            still.as_mut().map(|(c, d)| (&mut **c, &mut **d)),
        )?;
        write_all(sink, &buf[..n])?;
        y0 = y1;
    }
    sink.flush().map_err(|e| RenderError::Sink(e.kind()))?;
    Ok(plan.len())
}

/// `bytes` into `sink`, every byte: a write that takes none is
/// [`embedded_io::ErrorKind::WriteZero`] (where `write_all` would panic).
fn write_all<W: embedded_io::Write>(sink: &mut W, mut bytes: &[u8]) -> Result<(), RenderError> {
    while !bytes.is_empty() {
        match sink.write(bytes) {
            Ok(0) => return Err(RenderError::Sink(embedded_io::ErrorKind::WriteZero)),
            Ok(n) => bytes = &bytes[n.min(bytes.len())..],
            Err(e) => return Err(RenderError::Sink(e.kind())),
        }
    }
    Ok(())
}

/// The band's rows, buffer and the scratch against the pack's geometry.
fn check_band(pack: &ScenePack<'_>, band: &Band<'_>, scratch: &[i32]) -> Result<(), RenderError> {
    let (y0, y1) = (band.y0, band.y1);
    let (w, h) = (pack.width(), pack.height());
    if y0 >= y1 || y1 > h {
        return Err(RenderError::Rows { y0, y1 });
    }
    let need = band_bytes(pack.layout(), w, h, y0, y1);
    if band.data.len() != need {
        return Err(RenderError::Band {
            need,
            have: band.data.len(),
        });
    }
    let need = scratch_words(pack);
    if scratch.len() < need {
        return Err(RenderError::ScratchTooSmall {
            need,
            have: scratch.len(),
        });
    }
    Ok(())
}

/// Draw a checked band of a planned frame: background, then every planned
/// instance with rows in the band, back to front. Returns the plan's size.
fn draw_band<const N: usize>(
    pack: &ScenePack<'_>,
    plan: &FramePlan<N>,
    opts: &RenderOptions,
    band: Band<'_>,
    scratch: &mut [i32],
    mut still: Option<(&mut StillCache, &mut [i16])>,
) -> usize {
    let Band { y0, y1, data: band } = band;
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut planes = [BandPlane::default(); 3];
    for bp in band_planes(layout, w, h, y0, y1) {
        planes[bp.plane] = bp;
    }
    let planes = &planes[..layout.planes()];
    if opts.fill_background {
        for bp in planes {
            let bg = pack.background(bp.plane);
            band[bp.span()].copy_from_slice(&bg[bp.frame_span(0)]);
        }
    }
    let mut scratch = Scratch::split(scratch, pack.max_common_width(), w);
    for ip in plan.in_draw_order() {
        let meets = planes.iter().any(|bp| {
            let (lo, hi) = ip.clip(bp.plane).rows_in(bp.rows.0, bp.rows.1);
            lo < hi
        });
        if !meets {
            continue;
        }
        let Some(model) = pack.vehicle(ip.model() as usize) else {
            continue;
        };
        let still = still.as_mut().map(|(c, d)| (&mut **c, &mut **d));
        draw_instance(
            pack,
            &model,
            ip,
            opts,
            plan.frame(),
            planes,
            band,
            &mut scratch,
            still,
        );
    }
    plan.len()
}

/// Draw one planned instance's rows of the band: from its still-cache slot
/// when every one is stored there, else plane by plane (storing into the
/// slot when it has one).
#[allow(clippy::too_many_arguments)]
fn draw_instance(
    pack: &ScenePack<'_>,
    model: &VehicleModel<'_>,
    ip: &InstancePlan,
    opts: &RenderOptions,
    frame: u64,
    planes: &[BandPlane],
    band: &mut [u8],
    scratch: &mut Scratch<'_>,
    still: Option<(&mut StillCache, &mut [i16])>,
) {
    let layout = pack.layout();
    let levels = opts.levels.min(model.components());
    let mut clips = [PlaneClip::default(); 3];
    for (p, c) in clips.iter_mut().enumerate() {
        *c = ip.clip(p);
    }
    let slot_layout = SlotLayout::of(&clips[..layout.planes()]);
    let mut slot = still.and_then(|(c, data)| {
        let key = Key::new(pack, ip, levels, opts.resample);
        c.slot(data, key, frame, slot_layout)
    });
    if let Some(s) = &mut slot {
        if s.composite_band(planes, band) {
            return;
        }
    }
    let weights = ip.weights(levels);
    let mut poly_n = [0i32; 2 * MAX_VERTICES];
    let poly_n = normalised_polygon(model, &weights, &mut poly_n);
    let win = ip.window();
    for bp in planes {
        let p = bp.plane;
        let fc = ip.clip(p);
        let (cy0, cy1) = fc.rows_in(bp.rows.0, bp.rows.1);
        // An empty clip (also what a degenerate window gives) draws nothing.
        if cy0 >= cy1 {
            continue;
        }
        let s = layout.shift(p);
        // Window in this plane's pixels, Q16 (i64).
        let region = Region {
            cx0: fc.x0 as i64,
            cx1: fc.x1 as i64,
            cy0: cy0 as i64,
            cy1: cy1 as i64,
            wx0: (win.x0 as i64) >> s,
            wy0: (win.y0 as i64) >> s,
            ww: (win.width() as i64) >> s,
            wh: (win.height() as i64) >> s,
        };
        let poly = window_polygon(poly_n, &win, s);
        let dp = DrawPlane {
            pack,
            model,
            weights: &weights,
            poly: &poly,
            s,
            pw: bp.width,
            r0: bp.rows.0,
            plane: bp.offset,
            region,
            sprite: model.plane_part(p),
            shadow: if layout.shadowed(p) {
                model.shadow_part()
            } else {
                None
            },
        };
        dp.draw(
            opts.resample,
            band,
            scratch,
            slot.as_mut().map(|s| s.plane(p)),
        );
    }
}
