//! The renderer: a whole frame, or rows `[y0, y1)` of it, from a parsed pack
//! and a [frame plan](crate::plan) — byte-identical either way — or a whole
//! frame streamed band by band into an [`embedded_io::Write`] sink.
//!
//! Per band, for each planned instance back to front that has rows in the
//! band: its still-cache slot if it has one (a fully stored instance is only
//! composited), else the planned weights → polygon → for each plane, the
//! plane path (`render/plane.rs`: reconstruct, rasterise, mask static
//! pixels, sample, composite) over the window's rows inside the band.
//!
//! Memory is the caller's: the band buffer and an `i32` scratch slice of
//! [`scratch_words`] words. Nothing here allocates or panics on pack data.
//!
//! The older entry points ([`render_band`], [`render_band_with`],
//! [`render_frame`]) plan the frame themselves on every call; code that
//! renders a frame in several bands, or also labels it, plans it once with
//! [`FramePlan`] and calls [`render_plan`] per band.

mod bilinear;
mod hidden;
mod occlusion;
mod plane;

pub use crate::band::{band_bytes, plane_rows, Band};
pub use crate::plan::{place, polygon, Placement, MAX_INSTANCES};

use crate::appearance::Prepared;
use crate::band::{band_planes, BandPlane};
use crate::frame::Layout;
use crate::lod::Lod;
use crate::pack::{ScenePack, VehicleView, MAX_VERTICES};
use crate::plan::{normalised_polygon, window_polygon, Detail, FramePlan, InstancePlan, PlaneClip};
use crate::resample::Resample;
use crate::scenario::Instance;
use crate::still::{Key, SlotLayout, StillCache};
use core::fmt;
use embedded_io::Error as _;
use hidden::{Hidden, MAX_OCCLUDERS};
use plane::{DrawPlane, Region, Scratch, Twin};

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
    /// Level of detail: per instance and frame, drop the trailing
    /// components that together add less than a threshold in grey levels
    /// RMS to its luma ([`Lod`]); `None` (the default) draws `levels`.
    pub lod: Option<Lod>,
    /// Skip the pixels a nearer instance paints over at full alpha, and
    /// the rows it covers whole (the same bytes: `render/hidden.rs`); on by
    /// default, off only to measure what it saves.
    pub cull_hidden: bool,
    /// Draw the instances of one model one after another where their clips
    /// do not meet nearer ones drawn in between, so that its basis is read
    /// while still in cache ([`FramePlan::in_exec_order`]; the same bytes);
    /// on by default, off only to measure what it saves.
    pub group_models: bool,
}

impl RenderOptions {
    /// The PCA levels these options draw, for [`FramePlan::set_detail`].
    pub fn detail(&self) -> Detail {
        Detail {
            lod: self.lod,
            levels: self.levels,
        }
    }
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            levels: usize::MAX,
            resample: Resample::Bicubic,
            fill_background: true,
            lod: None,
            cull_hidden: true,
            group_models: true,
        }
    }
}

/// `i32` words of scratch the renderer needs for `pack`. Per part (sprite,
/// shadow): 4 cached common-size rows at the widest common width; then one
/// alpha row and the precomputed column taps (5 words a column) of the
/// frame width: `8·W_max + 6·width`.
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
    plan.set_detail(opts.detail());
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
/// what `buf` holds — the previous band's bytes — so a stream is meant to
/// fill the background.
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
    // Found once for the frame by the plan when it was made at these
    // options (every renderer here sets them), else per band.
    let detail = opts.detail();
    // One of the two orders, each with the instance's back-to-front place.
    let grouped = opts.group_models.then(|| plan.in_exec_order());
    let plain = (!opts.group_models).then(|| plan.in_draw_order().enumerate());
    let order = grouped
        .into_iter()
        .flatten()
        .chain(plain.into_iter().flatten());
    for (d, ip) in order {
        if !meets(ip, planes) {
            continue;
        }
        let Some(model) = pack.vehicle(ip.model() as usize) else {
            continue;
        };
        let still = still.as_mut().map(|(c, d)| (&mut **c, &mut **d));
        let levels = plan.levels_at(ip, &model, detail);
        draw_instance(
            pack,
            &model,
            ip,
            levels,
            opts,
            plan.frame(),
            planes,
            band,
            &mut scratch,
            still,
            Nearer {
                plan,
                at: d,
                detail,
            },
        );
    }
    plan.len()
}

/// Whether `ip` has rows in the band's planes.
fn meets(ip: &InstancePlan, planes: &[BandPlane]) -> bool {
    planes.iter().any(|bp| {
        let (lo, hi) = ip.clip(bp.plane).rows_in(bp.rows.0, bp.rows.1);
        lo < hi
    })
}

/// Where an instance is in its frame's draw order, to find what is drawn
/// over it.
struct Nearer<'p, const N: usize> {
    plan: &'p FramePlan<N>,
    /// Its place in the draw order.
    at: usize,
    detail: Detail,
}

impl<const N: usize> Nearer<'_, N> {
    /// The instances drawn after `ip` in the band whose luma clip covers
    /// at least [`MIN_OVERLAP`] of its own (the first few in draw order):
    /// a smaller overlap cannot save what finding its cover costs.
    fn occluders(
        &self,
        pack: &ScenePack<'_>,
        ip: &InstancePlan,
        planes: &[BandPlane],
    ) -> heapless::Vec<Occluder, MAX_OCCLUDERS> {
        let mut found = heapless::Vec::new();
        let v = ip.visible();
        let area = v.cols() * v.rows();
        for f in self.plan.in_draw_order().skip(self.at + 1) {
            let c = f.visible();
            let w = c.x1.min(v.x1).saturating_sub(c.x0.max(v.x0)) as usize;
            let h = c.y1.min(v.y1).saturating_sub(c.y0.max(v.y0)) as usize;
            if w * h * MIN_OVERLAP.1 < area * MIN_OVERLAP.0 || !meets(f, planes) {
                continue;
            }
            if let Some(o) = Occluder::of(pack, self.plan, f, self.detail) {
                if found.push(o).is_err() {
                    break;
                }
            }
        }
        found
    }
}

/// Least share of an instance's luma clip a nearer clip must cover to be
/// looked at as an occluder (numerator, denominator).
const MIN_OVERLAP: (usize, usize) = (1, 8);

/// A nearer instance as [`draw_instance`] draws it: its outline
/// (window-normalised vertices of its drawn model at its drawn levels),
/// window and clips.
struct Occluder {
    outline: [i32; 2 * MAX_VERTICES],
    n: usize,
    win: crate::trajectory::Window,
    clips: [PlaneClip; 3],
}

impl Occluder {
    /// `ip`'s outline as drawn, or `None` when it is not drawn (no model).
    fn of<const N: usize>(
        pack: &ScenePack<'_>,
        plan: &FramePlan<N>,
        ip: &InstancePlan,
        detail: Detail,
    ) -> Option<Occluder> {
        let model = pack.vehicle(ip.model() as usize)?;
        let levels = plan.levels_at(ip, &model, detail);
        let drawn = drawn_model(pack, &model, ip);
        let mut outline = [0i32; 2 * MAX_VERTICES];
        let n = normalised_polygon(&drawn, &ip.weights(levels), &mut outline).len();
        let mut clips = [PlaneClip::default(); 3];
        for (p, c) in clips.iter_mut().enumerate() {
            *c = ip.clip(p);
        }
        Some(Occluder {
            outline,
            n,
            win: ip.window(),
            clips,
        })
    }
}

/// The model an instance is sampled from: its planned pyramid level's
/// (the same weights; level 0 is `model`).
fn drawn_model<'a>(
    pack: &ScenePack<'a>,
    model: &VehicleView<'a>,
    ip: &InstancePlan,
) -> VehicleView<'a> {
    match ip.pyramid_level() {
        0 => *model,
        l => pack.vehicle_level(model.index(), l).unwrap_or(*model),
    }
}

/// Draw one planned instance's rows of the band: from its still-cache slot
/// when every one is stored there, else plane by plane (storing into the
/// slot when it has one).
#[allow(clippy::too_many_arguments)]
fn draw_instance<const N: usize>(
    pack: &ScenePack<'_>,
    model: &VehicleView<'_>,
    ip: &InstancePlan,
    levels: usize,
    opts: &RenderOptions,
    frame: u64,
    planes: &[BandPlane],
    band: &mut [u8],
    scratch: &mut Scratch<'_>,
    still: Option<(&mut StillCache, &mut [i16])>,
    nearer: Nearer<'_, N>,
) {
    let layout = pack.layout();
    // The planned pyramid level's model: what is sampled below. Level of
    // detail reads level 0.
    let drawn = drawn_model(pack, model, ip);
    let model = &drawn;
    let mut clips = [PlaneClip::default(); 3];
    for (p, c) in clips.iter_mut().enumerate() {
        *c = ip.clip(p);
    }
    let slot_layout = SlotLayout::of(&clips[..layout.planes()]);
    let mut slot = still.and_then(|(c, data)| {
        let key = Key::new(pack, ip, levels, opts.resample, model.level());
        c.slot(data, key, frame, slot_layout)
    });
    if let Some(s) = &mut slot {
        if s.composite_band(planes, band) {
            return;
        }
    }
    let weights = ip.weights(levels);
    let prepared = Prepared::new(&weights);
    let mut poly_n = [0i32; 2 * MAX_VERTICES];
    let poly_n = normalised_polygon(model, &weights, &mut poly_n);
    let win = ip.window();
    // What nearer instances cover of the last plane's region (shared by
    // planes of the same geometry: U and V). Not with a still-cache slot,
    // whose rows must hold every pixel.
    let occluders = match slot {
        None if opts.cull_hidden => nearer.occluders(pack, ip, planes),
        _ => heapless::Vec::new(),
    };
    let cull = !occluders.is_empty();
    let mut covered: Option<(u32, Region, Hidden)> = None;
    // 4:2:0 without a still-cache slot: V is drawn with U's alpha rows (the
    // same geometry, no shadow), rasterised once ([`Twin`]).
    let twin_v = match (layout, &slot, planes) {
        (Layout::Yuv420, None, [_, u, v]) if u.plane == 1 && v.plane == 2 && u.rows == v.rows => {
            let (su, sv) = (model.plane_part(1), model.plane_part(2));
            (su.width == sv.width && su.height == sv.height && clips[1] == clips[2]).then_some(
                Twin {
                    plane: v.offset,
                    sprite: sv,
                },
            )
        }
        _ => None,
    };
    for bp in planes {
        let p = bp.plane;
        if p == 2 && twin_v.is_some() {
            continue;
        }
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
        if cull && !matches!(&covered, Some((cs, cr, _)) if *cs == s && *cr == region) {
            let mut h = Hidden::new(region.cx0, region.cx1, region.cy0, region.cy1);
            for o in &occluders {
                h.add(&window_polygon(&o.outline[..o.n], &o.win, s), o.clips[p]);
            }
            covered = Some((s, region, h));
        }
        let hidden = covered
            .as_ref()
            .map(|(_, _, h)| h)
            .filter(|h| cull && !h.is_empty());
        let dp = DrawPlane {
            pack,
            model,
            weights: &prepared,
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
            hidden,
        };
        dp.draw(
            opts.resample,
            band,
            scratch,
            slot.as_mut().map(|s| s.plane(p)),
            twin_v.filter(|_| p == 1),
        );
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // pixel coordinates read best as indices
mod tests {
    use super::*;
    use crate::band::plane_offsets;
    use crate::frame::Layout;
    use crate::testpack::{build, replay, scene, VehicleSpec};

    const LAYOUTS: [Layout; 3] = [Layout::Mono, Layout::Yuv420, Layout::Rgb];
    const KERNELS: [Resample; 3] = [Resample::Nearest, Resample::Bilinear, Resample::Bicubic];
    /// Bytes of the largest test frame.
    const FRAME: usize = 4096;

    fn opts(resample: Resample) -> RenderOptions {
        RenderOptions {
            resample,
            ..RenderOptions::default()
        }
    }

    /// Frame `f` rendered whole.
    fn whole(pack: &ScenePack<'_>, inst: &[Instance], f: u64, o: &RenderOptions) -> [u8; FRAME] {
        let mut buf = [0u8; FRAME];
        let n = pack.layout().frame_bytes(pack.width(), pack.height());
        let mut scratch = [0i32; 1024];
        render_frame(pack, inst, f, o, &mut buf[..n], &mut scratch).expect("renders");
        buf
    }

    /// Frame `f` rendered in bands of `rows` from one plan, reassembled.
    fn banded(
        pack: &ScenePack<'_>,
        inst: &[Instance],
        f: u64,
        o: &RenderOptions,
        rows: usize,
    ) -> [u8; FRAME] {
        let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
        let plan = FramePlan::<8>::of(pack, inst, f).expect("plan");
        let off = plane_offsets(layout, w, h);
        let mut out = [0u8; FRAME];
        let mut scratch = [0i32; 1024];
        let mut y0 = 0;
        while y0 < h {
            let y1 = (y0 + rows).min(h);
            let mut buf = [0u8; FRAME];
            let n = band_bytes(layout, w, h, y0, y1);
            let data = &mut buf[..n];
            render_plan(pack, &plan, o, Band { y0, y1, data }, &mut scratch, None)
                .expect("renders");
            for bp in band_planes(layout, w, h, y0, y1) {
                out[bp.frame_span(off[bp.plane])].copy_from_slice(&buf[bp.span()]);
            }
            y0 = y1;
        }
        out
    }

    #[test]
    fn bands_equal_the_whole_frame() {
        for layout in LAYOUTS {
            let b = build(&scene(layout));
            let pack = b.pack();
            let inst = replay(&pack);
            for k in KERNELS {
                for f in [0, 7, 19, 33] {
                    let want = whole(&pack, &inst, f, &opts(k));
                    for rows in [1, 2, 3, 7, 16, 30] {
                        let got = banded(&pack, &inst, f, &opts(k), rows);
                        assert!(got == want, "{layout:?} {k:?} frame {f} bands of {rows}");
                    }
                }
            }
        }
    }

    /// Level of detail found once in the plan (options set on it) draws
    /// the same bytes as found per band (a plan made without them), and
    /// the plan's levels are the rule's.
    #[test]
    fn planned_level_of_detail_equals_per_band() {
        let mut dropped = false;
        for layout in LAYOUTS {
            let b = build(&scene(layout));
            let pack = b.pack();
            let inst = replay(&pack);
            for (t, levels) in [(0.05f32, usize::MAX), (0.5, 3), (2.0, usize::MAX), (8.0, 2)] {
                let o = RenderOptions {
                    lod: Lod::new(t),
                    levels,
                    ..opts(Resample::Bilinear)
                };
                for f in [0, 7, 19] {
                    let mut plan = FramePlan::<8>::new();
                    plan.set_detail(o.detail());
                    plan.update(&pack, &inst, f).expect("plan");
                    for ip in plan.instances() {
                        let m = pack.vehicle(ip.model() as usize).expect("model");
                        let want = crate::lod::drawn_levels(o.lod, &m, ip.all_weights(), levels);
                        assert_eq!(ip.levels(), want, "{layout:?} T {t} frame {f}");
                        dropped |= want < m.components().min(levels);
                    }
                    // A new detail counts from the next update only.
                    plan.set_detail(RenderOptions::default().detail());
                    assert_eq!(plan.detail(), o.detail());
                    let planned = whole(&pack, &inst, f, &o);
                    let per_band = banded(&pack, &inst, f, &o, 7);
                    assert!(planned == per_band, "{layout:?} T {t} frame {f}");
                }
            }
        }
        assert!(dropped, "some threshold drops components");
    }

    #[test]
    fn instances_change_only_pixels_of_their_clips() {
        for layout in LAYOUTS {
            let b = build(&scene(layout));
            let pack = b.pack();
            let (w, h) = (pack.width(), pack.height());
            let inst = replay(&pack);
            let empty = whole(&pack, &[], 0, &opts(Resample::Bicubic));
            let off = plane_offsets(layout, w, h);
            for f in [3, 21] {
                let plan = FramePlan::<8>::of(&pack, &inst, f).expect("plan");
                assert!(!plan.is_empty(), "frame {f} draws something");
                let got = whole(&pack, &inst, f, &opts(Resample::Bicubic));
                let mut changed = 0;
                for p in 0..layout.planes() {
                    let (pw, ph) = layout.plane_size(p, w, h);
                    for y in 0..ph {
                        for x in 0..pw {
                            let i = off[p] + y * pw + x;
                            let inside = plan.instances().iter().any(|ip| {
                                let c = ip.clip(p);
                                (c.x0 as usize..c.x1 as usize).contains(&x)
                                    && (c.y0 as usize..c.y1 as usize).contains(&y)
                            });
                            if got[i] != empty[i] {
                                assert!(inside, "{layout:?} frame {f} plane {p} ({x}, {y})");
                                changed += 1;
                            }
                        }
                    }
                }
                assert!(changed > 0, "{layout:?} frame {f}");
            }
        }
    }

    #[test]
    fn static_pixels_stay_in_front() {
        for layout in LAYOUTS {
            let b = build(&scene(layout));
            let pack = b.pack();
            let (w, h) = (pack.width(), pack.height());
            let off = plane_offsets(layout, w, h);
            let empty = whole(&pack, &[], 0, &opts(Resample::Bilinear));
            // Vehicles 0 and 1 cross the gantry's rows 12..15.
            let inst = replay(&pack);
            let mut covered = 0;
            for f in 10..24 {
                let got = whole(&pack, &inst, f, &opts(Resample::Bilinear));
                for p in 0..layout.planes() {
                    let s = layout.shift(p);
                    let (pw, ph) = layout.plane_size(p, w, h);
                    for y in 0..ph {
                        for x in 0..pw {
                            let i = off[p] + y * pw + x;
                            if pack.is_static(x << s, y << s) {
                                assert_eq!(got[i], empty[i], "{layout:?} {f} plane {p} ({x}, {y})");
                            } else if (12..15).contains(&(y << s)) && got[i] != empty[i] {
                                covered += 1;
                            }
                        }
                    }
                }
            }
            // Non-static pixels of the gantry's rows are drawn over: the
            // vehicles do cross it.
            assert!(covered > 0, "{layout:?}");
        }
    }

    /// Two instances of vehicle 0, the second `dy` px lower (nearer) and
    /// `dx` px to the right.
    fn pair(dx: i32, dy: i32) -> [Instance; 2] {
        let a = Instance::replay(0, 0, 0);
        let mut b = a.clone();
        b.offset = (dx << 16, dy << 16);
        [a, b]
    }

    /// `first` rendered alone, then `second` composited onto it.
    fn one_then_other(
        pack: &ScenePack<'_>,
        first: &Instance,
        second: &Instance,
        f: u64,
    ) -> [u8; FRAME] {
        let mut buf = whole(
            pack,
            core::slice::from_ref(first),
            f,
            &RenderOptions::default(),
        );
        let n = pack.layout().frame_bytes(pack.width(), pack.height());
        let onto = RenderOptions {
            fill_background: false,
            ..RenderOptions::default()
        };
        let mut scratch = [0i32; 1024];
        render_frame(
            pack,
            core::slice::from_ref(second),
            f,
            &onto,
            &mut buf[..n],
            &mut scratch,
        )
        .expect("renders");
        buf
    }

    #[test]
    fn nearer_instances_are_drawn_over_farther_ones() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let f = 8;
        let [far, near] = pair(2, 3);
        let plan = FramePlan::<8>::of(&pack, &[near.clone(), far.clone()], f).expect("plan");
        let order: heapless::Vec<usize, 8> = plan.in_draw_order().map(|ip| ip.index()).collect();
        assert_eq!(order.as_slice(), &[1, 0], "the far one (index 1) first");
        let want = one_then_other(&pack, &far, &near, f);
        let other = one_then_other(&pack, &near, &far, f);
        assert!(want != other, "the overlap shows which is on top");
        for inst in [[far.clone(), near.clone()], [near.clone(), far.clone()]] {
            assert!(whole(&pack, &inst, f, &RenderOptions::default()) == want);
        }
    }

    #[test]
    fn ties_are_drawn_in_instance_order() {
        let b = build(&scene(Layout::Mono));
        let pack = b.pack();
        let f = 8;
        let [a, b2] = pair(3, 0);
        let ab = one_then_other(&pack, &a, &b2, f);
        let ba = one_then_other(&pack, &b2, &a, f);
        assert!(ab != ba, "the overlap shows the order");
        assert!(
            whole(
                &pack,
                &[a.clone(), b2.clone()],
                f,
                &RenderOptions::default()
            ) == ab
        );
        assert!(whole(&pack, &[b2, a], f, &RenderOptions::default()) == ba);
    }

    /// A sink that takes at most `take` bytes a write and fails after
    /// `limit` bytes in all.
    struct Sink<'b> {
        out: &'b mut [u8],
        at: usize,
        take: usize,
        limit: usize,
    }

    #[derive(Debug)]
    struct Full;

    impl embedded_io::Error for Full {
        fn kind(&self) -> embedded_io::ErrorKind {
            embedded_io::ErrorKind::OutOfMemory
        }
    }

    impl core::fmt::Display for Full {
        fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("full")
        }
    }

    impl core::error::Error for Full {}

    impl embedded_io::ErrorType for Sink<'_> {
        type Error = Full;
    }

    impl embedded_io::Write for Sink<'_> {
        fn write(&mut self, buf: &[u8]) -> Result<usize, Full> {
            if self.at >= self.limit {
                return Err(Full);
            }
            let n = buf.len().min(self.take).min(self.limit - self.at);
            self.out[self.at..self.at + n].copy_from_slice(&buf[..n]);
            self.at += n;
            Ok(n)
        }

        fn flush(&mut self) -> Result<(), Full> {
            Ok(())
        }
    }

    #[test]
    fn a_streamed_frame_is_its_bands_in_order() {
        for layout in LAYOUTS {
            let b = build(&scene(layout));
            let pack = b.pack();
            let (w, h) = (pack.width(), pack.height());
            let inst = replay(&pack);
            let off = plane_offsets(layout, w, h);
            for rows in [1, 5, 8, 30, 100] {
                let f = 17;
                let want = whole(&pack, &inst, f, &RenderOptions::default());
                let plan = FramePlan::<8>::of(&pack, &inst, f).expect("plan");
                let mut out = [0u8; FRAME];
                let mut sink = Sink {
                    out: &mut out,
                    at: 0,
                    take: 33,
                    limit: FRAME,
                };
                let mut buf = [0u8; FRAME];
                let mut scratch = [0i32; 1024];
                let n = render_frame_to(
                    &pack,
                    &plan,
                    &RenderOptions::default(),
                    rows,
                    &mut buf,
                    &mut scratch,
                    None,
                    &mut sink,
                )
                .expect("streams");
                assert_eq!(n, plan.len());
                let total = sink.at;
                assert_eq!(total, layout.frame_bytes(w, h));
                // Band after band, each plane after plane.
                let (mut at, mut y0) = (0, 0);
                while y0 < h {
                    let y1 = (y0 + rows).min(h);
                    for bp in band_planes(layout, w, h, y0, y1) {
                        assert_eq!(
                            out[at + bp.offset..at + bp.offset + bp.len()],
                            want[bp.frame_span(off[bp.plane])],
                            "{layout:?} rows {rows} band {y0}"
                        );
                    }
                    at += band_bytes(layout, w, h, y0, y1);
                    y0 = y1;
                }
            }
        }
    }

    #[test]
    fn sink_and_buffer_faults_are_errors() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let plan = FramePlan::<8>::of(&pack, &replay(&pack), 5).expect("plan");
        let o = RenderOptions::default();
        let mut out = [0u8; FRAME];
        let mut buf = [0u8; 2048];
        let mut scratch = [0i32; 1024];
        let mut run = |take: usize, limit: usize, rows: usize, buf: &mut [u8]| {
            let mut sink = Sink {
                out: &mut out,
                at: 0,
                take,
                limit,
            };
            render_frame_to(&pack, &plan, &o, rows, buf, &mut scratch, None, &mut sink)
        };
        assert_eq!(
            run(64, 100, 4, &mut buf),
            Err(RenderError::Sink(embedded_io::ErrorKind::OutOfMemory))
        );
        assert_eq!(
            run(0, FRAME, 4, &mut buf),
            Err(RenderError::Sink(embedded_io::ErrorKind::WriteZero))
        );
        assert_eq!(
            run(64, FRAME, 0, &mut buf),
            Err(RenderError::Rows { y0: 0, y1: 0 })
        );
        let need = band_bytes(pack.layout(), pack.width(), pack.height(), 0, 8);
        assert_eq!(
            run(64, FRAME, 8, &mut buf[..need - 1]),
            Err(RenderError::Band {
                need,
                have: need - 1
            })
        );
    }

    #[test]
    fn caller_misuse_is_an_error_not_a_panic() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
        let inst = replay(&pack);
        let o = RenderOptions::default();
        let mut buf = [0u8; FRAME];
        let mut scratch = [0i32; 1024];
        let n = band_bytes(layout, w, h, 2, 9);
        let mut band = |y0: usize, y1: usize, len: usize, words: usize, inst: &[Instance]| {
            let data = &mut buf[..len];
            render_band(
                &pack,
                inst,
                0,
                &o,
                Band { y0, y1, data },
                &mut scratch[..words],
            )
        };
        assert_eq!(
            band(9, 9, 0, 1024, &inst),
            Err(RenderError::Rows { y0: 9, y1: 9 })
        );
        assert_eq!(
            band(2, 31, n, 1024, &inst),
            Err(RenderError::Rows { y0: 2, y1: 31 })
        );
        assert_eq!(
            band(2, 9, n + 1, 1024, &inst),
            Err(RenderError::Band {
                need: n,
                have: n + 1
            })
        );
        let need = scratch_words(&pack);
        assert_eq!(
            band(2, 9, n, need - 1, &inst),
            Err(RenderError::ScratchTooSmall {
                need,
                have: need - 1
            })
        );
        let mut unknown = inst[0].clone();
        unknown.lane = 3;
        assert_eq!(
            band(2, 9, n, need, &[unknown]),
            Err(RenderError::UnknownVehicle(3))
        );
        let many: [Instance; MAX_INSTANCES + 1] = core::array::from_fn(|_| inst[0].clone());
        assert_eq!(
            band(2, 9, n, need, &many),
            Err(RenderError::TooManyInstances(MAX_INSTANCES + 1))
        );
        // A plan holds at most its capacity on screen, and only its pack.
        assert_eq!(
            FramePlan::<2>::of(
                &pack,
                &[inst[0].clone(), inst[0].clone(), inst[0].clone()],
                9
            )
            .map(|p| p.len()),
            Err(RenderError::TooManyVisible {
                visible: 3,
                capacity: 2
            })
        );
        // A plan whose update failed is empty in both orders, and renders
        // nothing.
        let mut draw = |plan: &FramePlan<8>| {
            let data = &mut buf[..n];
            render_plan(
                &pack,
                plan,
                &o,
                Band { y0: 2, y1: 9, data },
                &mut scratch,
                None,
            )
        };
        let mut plan = FramePlan::<8>::of(&pack, &inst, 9).expect("plan");
        assert!(plan.in_exec_order().len() > 0);
        let mut unknown = inst[0].clone();
        unknown.model = 7;
        assert!(plan.update(&pack, &[unknown], 9).is_err());
        assert_eq!((plan.len(), plan.in_exec_order().len()), (0, 0));
        assert_eq!(draw(&plan), Ok(0));
        let other = build(&crate::testpack::PackSpec {
            vehicles: &[VehicleSpec::new(
                "one",
                (4, 4),
                (1.0, 1.0, 9.0, 9.0),
                (0.0, 0.0),
            )],
            ..scene(Layout::Yuv420)
        });
        let plan =
            FramePlan::<8>::of(&other.pack(), &[Instance::replay(0, 0, 0)], 0).expect("plan");
        assert!(plan.is_for(&other.pack()) && !plan.is_for(&pack));
        assert_eq!(draw(&plan), Err(RenderError::PlanMismatch));
    }
}
