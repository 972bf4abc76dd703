//! Drawing one plane of one instance inside a band: for each row of the
//! clipped window, reconstruct the few common-size rows the resampler needs
//! (cached), rasterise the polygon row to alpha, mark static pixels, sample
//! the sprite and shadow, composite.
//!
//! One row loop ([`DrawPlane::rows`]) serves both kernels' paths: it takes
//! a row from the still cache or has a [`Sampler`] turn the row's pixels
//! into composite-ready values (which the still cache stores), then
//! composites them in one branch-free loop. Two samplers give the same
//! integers:
//! - [`Folded`], for common sizes of at least the kernel's support: column
//!   taps computed once per plane and folded into range
//!   ([`Taps::folded`]); per output row the spans of pixels that read the
//!   sprite (alpha > 0) and the shadow (0 ≤ alpha < 256), and per cached
//!   source row one valid column interval ([`SpanCache`]): only the
//!   columns under those spans are reconstructed; inside a span every
//!   pixel is sampled and the value kept or dropped by its alpha without a
//!   branch;
//! - [`Clamped`], the reference, for smaller common sizes: taps clamped per
//!   pixel, whole rows reconstructed ([`RowCache`]).

use super::hidden::Hidden;
use super::occlusion::{mark_static, STATIC};
use crate::appearance::{reconstruct_prepared, Prepared};
use crate::composite::{composite_row, SHADOW_MAX};
use crate::fixed::{ALPHA_ONE, SAMPLE_MAX, UNIT};
use crate::pack::{Part, ScenePack, VehicleView};
use crate::raster::coverage_row;
use crate::resample::{apply, apply_folded, mapping, Resample, Taps, WEIGHT_BITS};
use crate::still::{SlotRow, SlotRows};

/// Rows of common-size reconstruction cached per part (the bicubic support).
pub(crate) const CACHE_ROWS: usize = 4;

/// Most taps of a kernel ([`Resample::Bicubic`]).
const MAX_TAPS: usize = 4;

/// Words per output column in the precomputed column taps: the first source
/// column and up to [`MAX_TAPS`] folded Q0.12 weights (with two taps, the
/// next word holds both weights as one `i16` pair).
pub(crate) const COL_STRIDE: usize = 1 + MAX_TAPS;

/// Columns between a cached row's valid interval and a new one that are
/// reconstructed too (one interval) rather than starting the row anew.
const MERGE_GAP: usize = 8;

/// Pixels per chunk of the uncached per-row composite (a stack buffer of
/// `3·SPAN` i16).
const SPAN: usize = 64;

/// `i32` words of scratch for a pack whose widest common width is `wmax`
/// and frame width `width`. Per part (sprite, shadow): [`CACHE_ROWS`]
/// cached common-size rows; then one alpha row and the precomputed column
/// taps ([`COL_STRIDE`] words a column) of the frame width:
/// `8·W_max + 6·width`.
pub(crate) const fn scratch_words(wmax: usize, width: usize) -> usize {
    2 * CACHE_ROWS * wmax + (1 + COL_STRIDE) * width
}

/// The caller's scratch cut into its parts (see [`scratch_words`]).
pub(crate) struct Scratch<'s> {
    sprite_rows: &'s mut [i32],
    shadow_rows: &'s mut [i32],
    alpha: &'s mut [i32],
    cols: &'s mut [i32],
}

impl<'s> Scratch<'s> {
    /// Cut `scratch` (at least [`scratch_words`]`(wmax, width)` words).
    pub(crate) fn split(scratch: &'s mut [i32], wmax: usize, width: usize) -> Scratch<'s> {
        let part = CACHE_ROWS * wmax;
        let (sprite_rows, rest) = scratch.split_at_mut(part);
        let (shadow_rows, rest) = rest.split_at_mut(part);
        let (alpha, rest) = rest.split_at_mut(width);
        let cols = &mut rest[..COL_STRIDE * width];
        Scratch {
            sprite_rows,
            shadow_rows,
            alpha,
            cols,
        }
    }
}

/// One plane's geometry of an instance in a band: the clipped output
/// rectangle and the window it maps from, in the plane's pixels.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(crate) struct Region {
    /// Clipped output columns `cx0..cx1` and rows `cy0..cy1` (plane pixels;
    /// rows inside the band).
    pub(crate) cx0: i64,
    pub(crate) cx1: i64,
    pub(crate) cy0: i64,
    pub(crate) cy1: i64,
    /// Window origin and size, Q16 plane pixels.
    pub(crate) wx0: i64,
    pub(crate) wy0: i64,
    pub(crate) ww: i64,
    pub(crate) wh: i64,
}

/// What drawing one plane of one instance needs.
pub(crate) struct DrawPlane<'p, 'a> {
    pub(crate) pack: &'p ScenePack<'a>,
    pub(crate) model: &'p VehicleView<'a>,
    /// The instance's weights, laid out for the reconstruction.
    pub(crate) weights: &'p Prepared<'p>,
    /// The polygon in this plane's Q15.16 pixels.
    pub(crate) poly: &'p [(i32, i32)],
    /// Subsampling shift of the plane.
    pub(crate) s: u32,
    /// Plane width.
    pub(crate) pw: usize,
    /// First plane row of the band.
    pub(crate) r0: usize,
    /// Offset of the plane in the band buffer.
    pub(crate) plane: usize,
    pub(crate) region: Region,
    /// The sprite plane at the common size.
    pub(crate) sprite: Part,
    /// The shadow map, when it applies to this plane.
    pub(crate) shadow: Option<Part>,
    /// What nearer instances paint over at full alpha (never with a
    /// still-cache slot).
    pub(crate) hidden: Option<&'p Hidden>,
}

/// A second plane drawn with the first one's alpha: the V plane of 4:2:0,
/// which has U's geometry (region, polygon, occlusion, hidden pixels) and
/// no shadow, so its alpha rows are U's and are rasterised once for both.
#[derive(Clone, Copy)]
pub(crate) struct Twin {
    /// Offset of the twin plane in the band buffer (same width and rows).
    pub(crate) plane: usize,
    /// The twin's sprite plane at the common size (the same size as the
    /// first plane's).
    pub(crate) sprite: Part,
}

impl<'a> DrawPlane<'_, 'a> {
    /// Draw the plane into `band`, storing rows into (or serving them from)
    /// the instance's still-cache rows when given; and `twin` with the same
    /// alpha (only without a still cache and a shadow, at the same sprite
    /// size: the caller checks).
    pub(crate) fn draw(
        &self,
        resample: Resample,
        band: &mut [u8],
        scratch: &mut Scratch<'_>,
        still: Option<SlotRows<'_>>,
        twin: Option<Twin>,
    ) {
        let (sprite, shadow) = (self.sprite, self.shadow);
        let sup = resample.support();
        if sprite.width >= sup && sprite.height >= sup {
            let sprite_cache = SpanCache::new(scratch.sprite_rows, sprite, 0, SAMPLE_MAX);
            // The shadow's rows, or (no shadow) the twin's sprite rows.
            let (shadow_cache, twin_cache) = match (shadow, twin) {
                (Some(sp), _) => (
                    Some(SpanCache::new(scratch.shadow_rows, sp, 0, SHADOW_MAX)),
                    None,
                ),
                (None, Some(t)) => (
                    None,
                    Some((
                        t.plane,
                        SpanCache::new(scratch.shadow_rows, t.sprite, 0, SAMPLE_MAX),
                    )),
                ),
                (None, None) => (None, None),
            };
            let alpha = &mut *scratch.alpha;
            match resample {
                Resample::Nearest => {
                    let cols = fill_cols::<1>(self, resample, scratch.cols);
                    let f = Folded::<1>::new(resample, cols, sprite_cache, shadow_cache);
                    let t = twin_cache.map(|(o, c)| (o, Folded::<1>::new(resample, cols, c, None)));
                    self.rows(band, alpha, f, still, t)
                }
                Resample::Bilinear => {
                    let cols = fill_cols::<2>(self, resample, scratch.cols);
                    let f = Folded::<2>::new(resample, cols, sprite_cache, shadow_cache);
                    let t = twin_cache.map(|(o, c)| (o, Folded::<2>::new(resample, cols, c, None)));
                    self.rows(band, alpha, f, still, t)
                }
                Resample::Bicubic => {
                    let cols = fill_cols::<4>(self, resample, scratch.cols);
                    let f = Folded::<4>::new(resample, cols, sprite_cache, shadow_cache);
                    let t = twin_cache.map(|(o, c)| (o, Folded::<4>::new(resample, cols, c, None)));
                    self.rows(band, alpha, f, still, t)
                }
            }
        } else {
            let sprite_cache = RowCache::new(
                &mut scratch.sprite_rows[..CACHE_ROWS * sprite.width],
                sprite.width,
                0,
                SAMPLE_MAX,
            );
            let shadow_cache = shadow.map(|sp| {
                RowCache::new(
                    &mut scratch.shadow_rows[..CACHE_ROWS * sp.width],
                    sp.width,
                    0,
                    SHADOW_MAX,
                )
            });
            let c = Clamped::new(self, resample, sprite_cache, shadow_cache);
            self.rows(band, scratch.alpha, c, still, None);
            // The reference path draws the twin on its own (same alpha).
            if let Some(t) = twin {
                let dv = DrawPlane {
                    sprite: t.sprite,
                    plane: t.plane,
                    ..*self
                };
                dv.draw(resample, band, scratch, None, None);
            }
        }
    }

    /// The row loop both samplers share: per row of the region, the stored
    /// row from the still cache, or coverage → static pixels → the
    /// sampler's composite-ready values (stored when the slot wants them) →
    /// [`composite_row`]; then the twin plane's values from the same alpha.
    #[inline(always)]
    fn rows<S: Sampler<'a>>(
        &self,
        band: &mut [u8],
        alpha: &mut [i32],
        mut sampler: S,
        mut still: Option<SlotRows<'_>>,
        mut twin: Option<(usize, S)>,
    ) {
        let c = self.region;
        let n = (c.cx1 - c.cx0) as usize;
        let alpha = &mut alpha[..n];
        // The uncached rows' values, in chunks of `SPAN` pixels: one stack
        // buffer for all rows (every value a chunk reads is written first).
        let mut buf = [0i16; 3 * SPAN];
        for y in c.cy0..c.cy1 {
            let at = (y as usize - self.r0) * self.pw + c.cx0 as usize;
            let row = self.plane + at;
            let mut rec = None;
            if let Some(st) = &mut still {
                match st.row(y as usize) {
                    SlotRow::Stored(v) => {
                        composite_row(&mut band[row..row + n], v);
                        continue;
                    }
                    SlotRow::Empty(r) => rec = Some(r),
                }
            }
            // Pixels a nearer instance paints over stay too: a row covered
            // whole is skipped; the covered ends are not rasterised.
            let covered = self.hidden.map_or(&[][..], |h| h.row(y));
            let (mut v0, mut v1) = (0, n);
            for &(a, b) in covered {
                let (a, b) = ((a - c.cx0) as usize, (b - c.cx0) as usize);
                if a <= v0 && b > v0 {
                    v0 = b;
                }
            }
            for &(a, b) in covered.iter().rev() {
                let (a, b) = ((a - c.cx0) as usize, (b - c.cx0) as usize);
                if b >= v1 && a < v1 {
                    v1 = a;
                }
            }
            if v0 >= v1 {
                continue;
            }
            coverage_row(self.poly, y, c.cx0 + v0 as i64, &mut alpha[v0..v1]);
            // Static pixels stay: marked, never sampled.
            mark_static(
                self.pack,
                self.s,
                y as usize,
                c.cx0 as usize + v0,
                &mut alpha[v0..v1],
            );
            alpha[..v0].fill(STATIC);
            alpha[v1..].fill(STATIC);
            for &(a, b) in covered {
                let (a, b) = ((a - c.cx0) as usize, (b - c.cx0) as usize);
                alpha[a.max(v0)..b.min(v1).max(a.max(v0))].fill(STATIC);
            }
            let span = sampler.prepare(self, y, alpha);
            let out = &mut band[row..row + n];
            if let Some(mut r) = rec {
                // Store this row's values in the slot, then composite them.
                sampler.values(self, 0, alpha, r.values());
                composite_row(out, r.store());
                continue;
            }
            self.composite_span(&mut sampler, span, alpha, out, &mut buf);
            if let Some((plane, ts)) = &mut twin {
                let span = ts.prepare(self, y, alpha);
                let out = &mut band[*plane + at..*plane + at + n];
                self.composite_span(ts, span, alpha, out, &mut buf);
            }
        }
    }

    /// Composite the pixels `u0..u1` of a row (outside them no pixel
    /// changes) in chunks of `SPAN` pixels through the stack buffer `buf`.
    #[inline(always)]
    fn composite_span<S: Sampler<'a>>(
        &self,
        sampler: &mut S,
        (u0, u1): (usize, usize),
        alpha: &[i32],
        out: &mut [u8],
        buf: &mut [i16; 3 * SPAN],
    ) {
        let (out, alpha) = (&mut out[u0..u1], &alpha[u0..u1]);
        for (k, (out, al)) in out.chunks_mut(SPAN).zip(alpha.chunks(SPAN)).enumerate() {
            let rec = &mut buf[..3 * out.len()];
            sampler.values(self, u0 + k * SPAN, al, rec);
            composite_row(out, rec);
        }
    }
}

/// How a path samples a row's sprite and shadow into composite-ready
/// values: `[alpha × m, sprite × m, shadow × m]`, the sprite (Q8.7, clamped
/// as `paste` clamps) where alpha > 0, else 0; the shadow (Q2.13, clamped as
/// `shade` clamps) where the frame shows through, 0 ≤ alpha < 256 (at 256
/// `paste` does not look underneath), else `UNIT`. Static pixels (alpha
/// −1) are never sampled. Composited by [`composite_row`], these give the
/// bytes of shading then pasting pixel by pixel.
trait Sampler<'a> {
    /// Ready plane row `y` whose alpha is `alpha` (the region's columns):
    /// reconstruct what its pixels read. Returns the pixels `u0..u1` that
    /// can change (outside them alpha is −1, or 0 where no shadow applies).
    fn prepare(&mut self, dp: &DrawPlane<'_, 'a>, y: i64, alpha: &[i32]) -> (usize, usize);

    /// The values of the region's pixels `i0..i0 + alpha.len()` into `rec`.
    fn values(&mut self, dp: &DrawPlane<'_, 'a>, i0: usize, alpha: &[i32], rec: &mut [i16]);
}

/// The fast sampler, for common sizes of at least the kernel's support
/// `N`: column taps computed once per plane and folded into range; per row
/// the sprite and shadow spans, and only the source columns under them
/// reconstructed.
struct Folded<'c, const N: usize> {
    resample: Resample,
    /// Per region column: the first source column and `N` folded weights.
    cols: &'c [i32],
    sprite: SpanCache<'c>,
    shadow: Option<SpanCache<'c>>,
    /// The current row's first source row and folded row weights.
    ry: usize,
    wy: [i32; N],
    /// The current row's sprite span (alpha > 0) and shadow span
    /// (0 ≤ alpha < 256; empty without a shadow), region pixels.
    sprite_span: (usize, usize),
    shadow_span: (usize, usize),
}

/// The column taps of `dp`'s region for kernel `N` into `cols` (per region
/// column the first source column and `N` folded weights, [`COL_STRIDE`]
/// words), computed once per plane and shared by planes of the same
/// geometry ([`Twin`]).
fn fill_cols<'c, const N: usize>(
    dp: &DrawPlane<'_, '_>,
    resample: Resample,
    cols: &'c mut [i32],
) -> &'c [i32] {
    let c = dp.region;
    let n = (c.cx1 - c.cx0) as usize;
    let width = dp.sprite.width;
    let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, width);
    let cols = &mut cols[..n * COL_STRIDE];
    for (i, col) in cols.chunks_exact_mut(COL_STRIDE).enumerate() {
        let (fe, w) = resample.taps(sx0 + i as i64 * sx_step).folded::<N>(width);
        col[0] = fe as i32;
        col[1..1 + N].copy_from_slice(&w);
        if N == 2 {
            // The bilinear weights as one pmaddwd pair (super::bilinear).
            col[3] = w[0] | (w.get(1).copied().unwrap_or(0) << 16);
        }
    }
    cols
}

impl<'c, const N: usize> Folded<'c, N> {
    /// A sampler of `sprite` (and `shadow`) at the column taps `cols`
    /// ([`fill_cols`] for this sprite size).
    fn new(
        resample: Resample,
        cols: &'c [i32],
        sprite: SpanCache<'c>,
        shadow: Option<SpanCache<'c>>,
    ) -> Self {
        Folded {
            resample,
            cols,
            sprite,
            shadow,
            ry: 0,
            wy: [0; N],
            sprite_span: (0, 0),
            shadow_span: (0, 0),
        }
    }

    /// Source columns `fe(i0)..fe(i1 − 1) + N` the pixels `i0..i1` read
    /// (`fe` is non-decreasing in the pixel).
    fn columns(&self, (i0, i1): (usize, usize)) -> (usize, usize) {
        let fe = |i: usize| self.cols[i * COL_STRIDE] as usize;
        (fe(i0), fe(i1 - 1) + N)
    }
}

/// The first and one past the last index of `alpha` with `keep(a)`;
/// `(0, 0)` when none. Scanned eight at a time from each end (a test of
/// the whole group, which compiles to a few vector compares), then pixel
/// by pixel inside the first group that holds one.
#[inline(always)]
fn span(alpha: &[i32], keep: impl Fn(i32) -> bool + Copy) -> (usize, usize) {
    let any = |g: &[i32; 8]| g.iter().fold(false, |h, &a| h | keep(a));
    let (head, tail) = alpha.as_chunks::<8>();
    let i0 = match head.iter().position(any) {
        Some(j) => 8 * j + head[j].iter().position(|&a| keep(a)).unwrap_or(0),
        None => match tail.iter().position(|&a| keep(a)) {
            Some(i) => 8 * head.len() + i,
            None => return (0, 0),
        },
    };
    let (rest, whole) = alpha.as_rchunks::<8>();
    // `as_rchunks`: the remainder first, the groups at the end.
    let i1 = match whole.iter().rposition(any) {
        Some(j) => {
            rest.len() + 8 * j + whole[j].iter().rposition(|&a| keep(a)).map_or(1, |i| i + 1)
        }
        None => rest
            .iter()
            .rposition(|&a| keep(a))
            .map_or(i0 + 1, |i| i + 1),
    };
    (i0, i1.max(i0 + 1))
}

impl<'a, const N: usize> Sampler<'a> for Folded<'_, N> {
    #[inline(always)]
    fn prepare(&mut self, dp: &DrawPlane<'_, 'a>, y: i64, alpha: &[i32]) -> (usize, usize) {
        let c = dp.region;
        let height = self.sprite.part.height;
        let (sy, _) = mapping(y, c.wy0, c.wh, height);
        let (ry, wy) = self.resample.taps(sy).folded::<N>(height);
        (self.ry, self.wy) = (ry, wy);
        // The sprite is read where alpha > 0; the shadow where the frame
        // shows through, 0 ≤ alpha < 256.
        self.sprite_span = span(alpha, |a| a > 0);
        self.shadow_span = if self.shadow.is_some() {
            span(alpha, |a| (0..ALPHA_ONE as i32).contains(&a))
        } else {
            (0, 0)
        };
        let (m, w) = (dp.model, dp.weights);
        if self.sprite_span.0 < self.sprite_span.1 {
            let (c0, c1) = self.columns(self.sprite_span);
            for j in 0..N {
                self.sprite.ensure(m, w, ry + j, c0, c1);
            }
        }
        if self.shadow_span.0 < self.shadow_span.1 {
            let (c0, c1) = self.columns(self.shadow_span);
            if let Some(sc) = &mut self.shadow {
                for j in 0..N {
                    sc.ensure(m, w, ry + j, c0, c1);
                }
            }
        }
        let (s, h) = (self.sprite_span, self.shadow_span);
        match (s.0 < s.1, h.0 < h.1) {
            (true, true) => (s.0.min(h.0), s.1.max(h.1)),
            (true, false) => s,
            (false, true) => h,
            (false, false) => (0, 0),
        }
    }

    #[inline(always)]
    fn values(&mut self, _dp: &DrawPlane<'_, 'a>, i0: usize, alpha: &[i32], rec: &mut [i16]) {
        let ry = self.ry;
        let sprite_rows: [&[i32]; N] = core::array::from_fn(|j| self.sprite.row(ry + j));
        let shadow_rows: Option<[&[i32]; N]> = self
            .shadow
            .as_ref()
            .map(|sc| core::array::from_fn(|j| sc.row(ry + j)));
        row_samples::<N>(
            i0,
            alpha,
            self.cols,
            (&sprite_rows, self.sprite_span),
            shadow_rows.as_ref().map(|r| (r, self.shadow_span)),
            &self.wy,
            rec,
        );
    }
}

/// The reference sampler, for common sizes smaller than the kernel's
/// support: taps clamped per pixel ([`apply`]), whole rows reconstructed.
struct Clamped<'c> {
    resample: Resample,
    sprite: RowCache<'c>,
    shadow: Option<RowCache<'c>>,
    /// Source column of the region's first pixel and the step, Q16.
    sx0: i64,
    sx_step: i64,
    /// The current row's taps.
    ty: Taps,
}

impl<'c> Clamped<'c> {
    fn new(
        dp: &DrawPlane<'_, '_>,
        resample: Resample,
        sprite: RowCache<'c>,
        shadow: Option<RowCache<'c>>,
    ) -> Self {
        let c = dp.region;
        let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, dp.sprite.width);
        Clamped {
            resample,
            sprite,
            shadow,
            sx0,
            sx_step,
            ty: resample.taps(0),
        }
    }
}

impl<'a> Sampler<'a> for Clamped<'_> {
    fn prepare(&mut self, dp: &DrawPlane<'_, 'a>, y: i64, alpha: &[i32]) -> (usize, usize) {
        let c = dp.region;
        let (sy, _) = mapping(y, c.wy0, c.wh, dp.sprite.height);
        self.ty = self.resample.taps(sy);
        (0, alpha.len())
    }

    fn values(&mut self, dp: &DrawPlane<'_, 'a>, i0: usize, alpha: &[i32], rec: &mut [i16]) {
        let m = alpha.len();
        let (ra, rest) = rec.split_at_mut(m);
        let (rs, rsh) = rest.split_at_mut(m);
        let (model, weights, ty) = (dp.model, dp.weights, self.ty);
        for (i, &a) in alpha.iter().enumerate() {
            let mut sh = UNIT;
            let mut sp = 0;
            let shaded = a >= 0 && a < ALPHA_ONE as i32 && self.shadow.is_some();
            if shaded || a > 0 {
                let tx = self
                    .resample
                    .taps(self.sx0 + (i0 + i) as i64 * self.sx_step);
                if let (true, Some(sc), Some(part)) = (shaded, &mut self.shadow, dp.shadow) {
                    sh = sc
                        .sample(model, part, weights, &tx, &ty)
                        .clamp(0, SHADOW_MAX);
                }
                if a > 0 {
                    sp = self
                        .sprite
                        .sample(model, dp.sprite, weights, &tx, &ty)
                        .clamp(0, SAMPLE_MAX);
                }
            }
            ra[i] = a as i16;
            rs[i] = sp as i16;
            rsh[i] = sh as i16;
        }
    }
}

/// A part's `N` cached source rows and the span of region pixels to sample
/// from them.
type PartRows<'r, const N: usize> = (&'r [&'r [i32]; N], (usize, usize));

/// The composite-ready values of the region's pixels `i0..i0 + m`
/// (`m = alpha.len()`), into `rec` as `[alpha × m, sprite × m, shadow × m]`:
/// the sprite (Q8.7, clamped as `paste` clamps) where alpha > 0, else 0;
/// the shadow (Q2.13, clamped as `shade` clamps) where the frame shows
/// through, 0 ≤ alpha < 256 (at 256 `paste` does not look underneath), else
/// `UNIT`. Each part is sampled at every pixel of its span (whose source
/// columns are valid) and kept by a select on alpha; static pixels
/// (alpha −1) are never kept.
#[inline(always)]
fn row_samples<const N: usize>(
    i0: usize,
    alpha: &[i32],
    cols: &[i32],
    sprite: PartRows<'_, N>,
    shadow: Option<PartRows<'_, N>>,
    wy: &[i32; N],
    rec: &mut [i16],
) {
    let m = alpha.len();
    let (ra, rest) = rec.split_at_mut(m);
    let (rs, rsh) = rest.split_at_mut(m);
    for (r, &a) in ra.iter_mut().zip(alpha) {
        *r = a as i16;
    }
    // Pixels `lo..hi` of this chunk inside the span `(s0, s1)`.
    let part = |(s0, s1): (usize, usize)| {
        let lo = s0.clamp(i0, i0 + m) - i0;
        let hi = s1.clamp(i0, i0 + m) - i0;
        (lo, hi.max(lo))
    };
    let (rows, sspan) = sprite;
    let (lo, hi) = part(sspan);
    rs[..lo].fill(0);
    rs[hi..].fill(0);
    let at = |lo: usize| &cols[(i0 + lo) * COL_STRIDE..];
    part_values::<N>(
        rows,
        at(lo),
        wy,
        &alpha[lo..hi],
        &mut rs[lo..hi],
        Keep::Sprite,
    );
    match shadow {
        Some((rows, hspan)) => {
            let (lo, hi) = part(hspan);
            rsh[..lo].fill(UNIT as i16);
            rsh[hi..].fill(UNIT as i16);
            part_values::<N>(
                rows,
                at(lo),
                wy,
                &alpha[lo..hi],
                &mut rsh[lo..hi],
                Keep::Shadow,
            );
        }
        None => rsh.fill(UNIT as i16),
    }
}

/// Which part a span's values are for: what a pixel keeps and the clamp.
#[derive(Clone, Copy)]
pub(crate) enum Keep {
    /// The sprite (clamped to `0..=SAMPLE_MAX`) where alpha > 0, else 0.
    Sprite,
    /// The shadow (clamped to `0..=SHADOW_MAX`) where 0 ≤ alpha < 256,
    /// else `UNIT`.
    Shadow,
}

impl Keep {
    /// The composite-ready value of a pixel of alpha `a` sampled `v`.
    #[inline(always)]
    pub(crate) fn select(self, a: i32, v: i32) -> i16 {
        match self {
            Keep::Sprite => {
                if a > 0 {
                    v.clamp(0, SAMPLE_MAX) as i16
                } else {
                    0
                }
            }
            Keep::Shadow => {
                if (0..ALPHA_ONE as i32).contains(&a) {
                    v.clamp(0, SHADOW_MAX) as i16
                } else {
                    UNIT as i16
                }
            }
        }
    }
}

/// One part's values of the pixels `alpha` (column taps from `cols`, a
/// pixel every [`COL_STRIDE`] words) into `out`: sampled at every pixel and
/// kept by [`Keep::select`]. Bilinear on x86 with SSE2 runs four pixels at
/// a time ([`super::bilinear`]), the same integers as
/// [`part_values_scalar`].
#[inline(always)]
fn part_values<const N: usize>(
    rows: &[&[i32]; N],
    cols: &[i32],
    wy: &[i32; N],
    alpha: &[i32],
    out: &mut [i16],
    keep: Keep,
) {
    #[cfg(all(
        any(target_arch = "x86", target_arch = "x86_64"),
        target_feature = "sse2"
    ))]
    if N == 2 {
        let rows2 = [rows[0], rows[1]];
        let wy2 = [wy[0], wy[1]];
        super::bilinear::part_values(&rows2, cols, &wy2, alpha, out, keep);
        return;
    }
    part_values_scalar::<N>(rows, cols, wy, alpha, out, keep);
}

/// The portable [`part_values`]: pixel by pixel.
#[inline(always)]
pub(crate) fn part_values_scalar<const N: usize>(
    rows: &[&[i32]; N],
    cols: &[i32],
    wy: &[i32; N],
    alpha: &[i32],
    out: &mut [i16],
    keep: Keep,
) {
    for ((o, &a), col) in out.iter_mut().zip(alpha).zip(cols.chunks_exact(COL_STRIDE)) {
        *o = keep.select(a, sample::<N>(rows, col, wy));
    }
}

/// Horizontal passes on the `N` rows at column taps `col` (`[first, w…]`),
/// then the vertical pass, rounded: the same integers as
/// [`RowCache::sample`]. Bound: `|h| < 2^16` after clamping and one pass;
/// `Σ|wy| ≤ 5120`.
#[inline(always)]
fn sample<const N: usize>(rows: &[&[i32]; N], col: &[i32], wy: &[i32; N]) -> i32 {
    let fe = col[0] as usize;
    let wx = &col[1..1 + N];
    let mut acc = 0i32;
    for j in 0..N {
        acc += apply_folded::<N>(rows[j], fe, wx) * wy[j];
    }
    (acc + (1 << (WEIGHT_BITS - 1))) >> WEIGHT_BITS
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

    fn row(&mut self, model: &VehicleView<'_>, part: Part, r: usize, w: &Prepared<'_>) -> &[i32] {
        let slot = r % CACHE_ROWS;
        let buf = &mut self.rows[slot * self.width..(slot + 1) * self.width];
        if self.tags[slot] != r as i64 {
            let n = buf.len().min(part.width);
            // lo, hi ∈ 0..=i16::MAX (SAMPLE_MAX, SHADOW_MAX).
            let range = (self.lo as i16, self.hi as i16);
            reconstruct_prepared(
                model,
                part.start + r * part.width,
                w,
                Some(range),
                &mut buf[..n],
            );
            self.tags[slot] = r as i64;
        }
        buf
    }

    /// Sample at column taps `tx`, row taps `ty` (clamped to the part).
    fn sample(
        &mut self,
        model: &VehicleView<'_>,
        part: Part,
        w: &Prepared<'_>,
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

/// Reconstructed common-size rows of one part, [`CACHE_ROWS`] slots: slot
/// `r mod CACHE_ROWS` holds row `r`'s columns `c0..c1` (one valid interval
/// per slot) when its tag is `r`. Only the columns under the rows' pixel
/// spans are reconstructed, so a far (small) instance costs about in
/// proportion to its window, not its common size; every value is the one a
/// whole-row reconstruction would give.
struct SpanCache<'s> {
    rows: &'s mut [i32],
    tags: [i64; CACHE_ROWS],
    valid: [(usize, usize); CACHE_ROWS],
    part: Part,
    lo: i32,
    hi: i32,
}

impl<'s> SpanCache<'s> {
    fn new(rows: &'s mut [i32], part: Part, lo: i32, hi: i32) -> Self {
        let n = CACHE_ROWS * part.width;
        SpanCache {
            rows: &mut rows[..n],
            tags: [-1; CACHE_ROWS],
            valid: [(0, 0); CACHE_ROWS],
            part,
            lo,
            hi,
        }
    }

    /// Make columns `c0..c1` of row `r` valid: nothing when they are,
    /// else the missing columns (and a gap of at most [`MERGE_GAP`] to the
    /// valid interval) reconstructed, or the slot started anew.
    fn ensure(
        &mut self,
        model: &VehicleView<'_>,
        w: &Prepared<'_>,
        r: usize,
        c0: usize,
        c1: usize,
    ) {
        let slot = r % CACHE_ROWS;
        let (v0, v1) = self.valid[slot];
        if self.tags[slot] != r as i64 || c1 + MERGE_GAP < v0 || c0 > v1 + MERGE_GAP {
            self.fill(model, w, r, c0, c1);
            self.tags[slot] = r as i64;
            self.valid[slot] = (c0, c1);
            return;
        }
        if c0 < v0 {
            self.fill(model, w, r, c0, v0);
        }
        if c1 > v1 {
            self.fill(model, w, r, v1, c1);
        }
        self.valid[slot] = (v0.min(c0), v1.max(c1));
    }

    /// Reconstruct columns `c0..c1` of row `r` into its slot, clamped.
    fn fill(&mut self, model: &VehicleView<'_>, w: &Prepared<'_>, r: usize, c0: usize, c1: usize) {
        let width = self.part.width;
        let slot = (r % CACHE_ROWS) * width;
        let buf = &mut self.rows[slot + c0..slot + c1];
        // lo, hi ∈ 0..=i16::MAX (SAMPLE_MAX, SHADOW_MAX).
        let range = (self.lo as i16, self.hi as i16);
        reconstruct_prepared(model, self.part.start + r * width + c0, w, Some(range), buf);
    }

    fn row(&self, r: usize) -> &[i32] {
        let width = self.part.width;
        let slot = (r % CACHE_ROWS) * width;
        &self.rows[slot..slot + width]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testpack::Lcg;

    /// The grouped scan finds the spans a plain scan from each end finds,
    /// for rows of every length up to 40 and every alpha class.
    #[test]
    fn span_equals_a_plain_scan() {
        let plain =
            |alpha: &[i32], keep: &dyn Fn(i32) -> bool| match alpha.iter().position(|&a| keep(a)) {
                Some(i0) => (
                    i0,
                    alpha
                        .iter()
                        .rposition(|&a| keep(a))
                        .map_or(i0 + 1, |i| i + 1),
                ),
                None => (0, 0),
            };
        let mut rng = Lcg(0x5ba9);
        for round in 0..20_000 {
            let n = round % 41;
            let mut alpha = [0i32; 40];
            // Mostly one class, so that hits are sparse, at the ends or absent.
            let common = [-1, 0, 256][round % 3];
            for a in alpha.iter_mut().take(n) {
                *a = match rng.next() % 10 {
                    0 => -1,
                    1 => 0,
                    2 => 256,
                    3 => (rng.next() % 256) as i32,
                    _ => common,
                };
            }
            let row = &alpha[..n];
            let sprite = |a: i32| a > 0;
            let shadow = |a: i32| (0..ALPHA_ONE as i32).contains(&a);
            assert_eq!(span(row, sprite), plain(row, &sprite), "{row:?}");
            assert_eq!(span(row, shadow), plain(row, &shadow), "{row:?}");
        }
    }
}
