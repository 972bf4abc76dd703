//! Drawing one plane of one instance inside a band: for each row of the
//! clipped window, reconstruct the few common-size rows the resampler needs
//! (cached), rasterise the polygon row to alpha, mark static pixels, sample
//! the sprite and shadow, composite.
//!
//! Two paths give the same integers:
//! - [`DrawPlane::fast`], for common sizes of at least the kernel's support:
//!   column taps computed once per plane and folded into range
//!   ([`Taps::folded`]), only the columns some pixel reads reconstructed
//!   ([`ColCache`]), rows composited in one branch-free loop from
//!   composite-ready values — which the still cache stores and serves;
//! - [`DrawPlane::generic`], the reference loop, for smaller common sizes
//!   (taps clamped per pixel, whole rows reconstructed: [`RowCache`]).

use super::occlusion::{mark_static, STATIC};
use crate::appearance::{reconstruct, reconstruct_row, Weights};
use crate::composite::{composite_row, paste, shade, SHADOW_MAX};
use crate::fixed::{ALPHA_ONE, SAMPLE_MAX, UNIT};
use crate::pack::{Part, ScenePack, VehicleModel};
use crate::raster::coverage_row;
use crate::resample::{apply, apply_folded, mapping, Resample, Taps, WEIGHT_BITS};
use crate::still::{SlotRow, SlotRows};

/// Rows of common-size reconstruction cached per part (the bicubic support).
pub(crate) const CACHE_ROWS: usize = 4;

/// Most taps of a kernel ([`Resample::Bicubic`]).
const MAX_TAPS: usize = 4;

/// Words per output column in the precomputed column taps: the first source
/// column and up to [`MAX_TAPS`] folded Q0.12 weights.
pub(crate) const COL_STRIDE: usize = 1 + MAX_TAPS;

/// Columns between two stretches to reconstruct that are reconstructed too
/// rather than starting a new stretch.
const MERGE_GAP: usize = 8;

/// Pixels per chunk of the uncached per-row composite (a stack buffer of
/// `3·SPAN` i16).
const SPAN: usize = 64;

/// `i32` words of scratch for a pack whose widest common width is `wmax`
/// and frame width `width`. Per part (sprite, shadow): [`CACHE_ROWS`]
/// cached common-size rows and as many words of per-column row tags; then
/// one alpha row and the precomputed column taps ([`COL_STRIDE`] words a
/// column) of the frame width: `16·W_max + 6·width`.
pub(crate) const fn scratch_words(wmax: usize, width: usize) -> usize {
    4 * CACHE_ROWS * wmax + (1 + COL_STRIDE) * width
}

/// The caller's scratch cut into its parts (see [`scratch_words`]).
pub(crate) struct Scratch<'s> {
    sprite_rows: &'s mut [i32],
    shadow_rows: &'s mut [i32],
    sprite_tags: &'s mut [i32],
    shadow_tags: &'s mut [i32],
    alpha: &'s mut [i32],
    cols: &'s mut [i32],
}

impl<'s> Scratch<'s> {
    /// Cut `scratch` (at least [`scratch_words`]`(wmax, width)` words).
    pub(crate) fn split(scratch: &'s mut [i32], wmax: usize, width: usize) -> Scratch<'s> {
        let part = CACHE_ROWS * wmax;
        let (sprite_rows, rest) = scratch.split_at_mut(part);
        let (shadow_rows, rest) = rest.split_at_mut(part);
        let (sprite_tags, rest) = rest.split_at_mut(part);
        let (shadow_tags, rest) = rest.split_at_mut(part);
        let (alpha, rest) = rest.split_at_mut(width);
        let cols = &mut rest[..COL_STRIDE * width];
        Scratch {
            sprite_rows,
            shadow_rows,
            sprite_tags,
            shadow_tags,
            alpha,
            cols,
        }
    }
}

/// One plane's geometry of an instance in a band: the clipped output
/// rectangle and the window it maps from, in the plane's pixels.
#[derive(Clone, Copy)]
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
    pub(crate) model: &'p VehicleModel<'a>,
    pub(crate) weights: &'p Weights,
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
}

impl DrawPlane<'_, '_> {
    /// Draw the plane into `band`, storing rows into (or serving them from)
    /// the instance's still-cache rows when given.
    pub(crate) fn draw(
        &self,
        resample: Resample,
        band: &mut [u8],
        scratch: &mut Scratch<'_>,
        still: Option<SlotRows<'_>>,
    ) {
        let (sprite, shadow) = (self.sprite, self.shadow);
        let sup = resample.support();
        if sprite.width >= sup && sprite.height >= sup {
            let sprite_cache = ColCache::new(
                scratch.sprite_rows,
                scratch.sprite_tags,
                sprite,
                0,
                SAMPLE_MAX,
            );
            let shadow_cache = shadow.map(|sp| {
                ColCache::new(scratch.shadow_rows, scratch.shadow_tags, sp, 0, SHADOW_MAX)
            });
            let (alpha, cols) = (&mut *scratch.alpha, &mut *scratch.cols);
            match resample {
                Resample::Nearest => self.fast::<1>(
                    resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still,
                ),
                Resample::Bilinear => self.fast::<2>(
                    resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still,
                ),
                Resample::Bicubic => self.fast::<4>(
                    resample,
                    band,
                    alpha,
                    cols,
                    sprite_cache,
                    shadow_cache,
                    still,
                ),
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
            self.generic(resample, band, scratch.alpha, sprite_cache, shadow_cache);
        }
    }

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
        mut still: Option<SlotRows<'_>>,
    ) {
        let c = self.region;
        let sprite = sprite_cache.part;
        let n = (c.cx1 - c.cx0) as usize;
        let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, sprite.width);
        let cols = &mut cols[..n * COL_STRIDE];
        for (i, col) in cols.chunks_exact_mut(COL_STRIDE).enumerate() {
            let (fe, w) = resample
                .taps(sx0 + i as i64 * sx_step)
                .folded::<N>(sprite.width);
            col[0] = fe as i32;
            col[1..1 + N].copy_from_slice(&w);
        }
        let cols = &*cols;
        let alpha = &mut alpha[..n];
        for y in c.cy0..c.cy1 {
            let row = self.plane + (y as usize - self.r0) * self.pw + c.cx0 as usize;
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
            let (sy, _) = mapping(y, c.wy0, c.wh, sprite.height);
            let (ry, wy) = resample.taps(sy).folded::<N>(sprite.height);
            coverage_row(self.poly, y, c.cx0, alpha);
            // Static pixels stay: marked, never sampled.
            mark_static(self.pack, self.s, y as usize, c.cx0 as usize, alpha);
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
            if let Some(mut r) = rec {
                // Store this row's values in the slot, then composite them.
                row_samples::<N>(alpha, cols, &sprite_rows, shadow_rows, &wy, r.values());
                composite_row(out, r.store());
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
                composite_row(out, rec);
            }
        }
    }

    /// The reference per-pixel loop, for common sizes smaller than the
    /// kernel's support.
    fn generic(
        &self,
        resample: Resample,
        band: &mut [u8],
        alpha: &mut [i32],
        mut sprite_cache: RowCache<'_>,
        mut shadow_cache: Option<RowCache<'_>>,
    ) {
        let c = self.region;
        let (model, weights) = (self.model, self.weights);
        let (sprite, shadow) = (self.sprite, self.shadow);
        let (sx0, sx_step) = mapping(c.cx0, c.wx0, c.ww, sprite.width);
        let n = (c.cx1 - c.cx0) as usize;
        let alpha = &mut alpha[..n];
        for y in c.cy0..c.cy1 {
            let (sy, _) = mapping(y, c.wy0, c.wh, sprite.height);
            let ty = resample.taps(sy);
            coverage_row(self.poly, y, c.cx0, alpha);
            mark_static(self.pack, self.s, y as usize, c.cx0 as usize, alpha);
            let row = self.plane + (y as usize - self.r0) * self.pw;
            for (i, &a) in alpha.iter().enumerate() {
                if a == STATIC || (a == 0 && shadow_cache.is_none()) {
                    continue;
                }
                let x = c.cx0 as usize + i;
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

    /// Sample at column taps `tx`, row taps `ty` (clamped to the part).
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
