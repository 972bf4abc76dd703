//! The still cache: what a vehicle looks like on screen while its source time
//! does not change (a stopped vehicle, a queue), kept between frames so that
//! the next frames only composite it.
//!
//! Reconstruction, rasterisation and resampling depend only on the pack, the
//! model, its source time, its window, `K` and the kernel. When all of these
//! are the same as on an earlier frame, the per-pixel alpha, resampled sprite
//! and resampled shadow are the same integers, so compositing them from the
//! cache gives the same bytes as rendering afresh. Only the pixels under the
//! vehicle (background, vehicles behind it, a live camera frame) differ, and
//! those are read anew every frame.
//!
//! Memory is the caller's: an `i16` arena of [`StillCache::words`] words,
//! passed with the cache on each call and cut into equal slots. Slots are
//! found by key, so the instance list may change order from frame to frame.
//! A key gets a slot (the least recently used) when it is drawn in a second
//! output frame, so a moving vehicle costs a few key comparisons a frame,
//! never cache writes. An instance whose windows need more words than a
//! slot is rendered without the cache.
//!
//! # Slot layout
//!
//! A slot holds, plane after plane, the rows of the instance's whole-frame
//! clip in that plane ([`PlaneClip`]), `row_words(cols)` words a row:
//! `[stored, alpha × cols, sprite × cols, shadow × cols]` — the stored flag
//! (1 once the row's values are in), then the values
//! [`crate::composite`] composites a row from. A band uses the rows it
//! holds; a row once stored serves every later frame with the same key.

use crate::band::BandPlane;
use crate::composite::composite_row;
use crate::fixed::Time;
use crate::pack::ScenePack;
use crate::plan::{InstancePlan, PlaneClip, MAX_INSTANCES};
use crate::resample::Resample;
use crate::trajectory::Window;

/// Everything the cached pixels of one instance depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Key {
    pack: u32,
    model: u16,
    time: Time,
    window: Window,
    levels: usize,
    resample: Resample,
    /// Pyramid level drawn.
    level: usize,
}

impl Key {
    /// The key of planned instance `ip` of `pack` drawn with `levels`
    /// effective PCA levels (already capped at what the model stores),
    /// kernel `resample`, from pyramid level `level`.
    pub(crate) fn new(
        pack: &ScenePack<'_>,
        ip: &InstancePlan,
        levels: usize,
        resample: Resample,
        level: usize,
    ) -> Key {
        Key {
            pack: pack.checksum(),
            model: ip.model(),
            time: ip.placement().model_time,
            window: ip.window(),
            levels,
            resample,
            level,
        }
    }
}

/// Where one instance's rows sit in its slot (see the module docs).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SlotLayout {
    clips: [PlaneClip; 3],
    base: [usize; 3],
    planes: usize,
    words: usize,
}

impl SlotLayout {
    /// The layout for the whole-frame clips of an instance, one per plane.
    /// Sizes saturate: a slot that would overflow `usize` is never granted.
    pub(crate) fn of(clips: &[PlaneClip]) -> SlotLayout {
        let mut l = SlotLayout {
            clips: [PlaneClip::default(); 3],
            base: [0; 3],
            planes: clips.len().min(3),
            words: 0,
        };
        for (p, c) in clips.iter().enumerate().take(3) {
            l.clips[p] = *c;
            l.base[p] = l.words;
            l.words = l.words.saturating_add(plane_words(c));
        }
        l
    }

    /// Words the slot needs.
    pub(crate) fn words(&self) -> usize {
        self.words
    }
}

/// Words of one plane's rows in a slot (saturating).
fn plane_words(c: &PlaneClip) -> usize {
    c.rows().saturating_mul(row_words(c.cols()))
}

/// An instance's slot for one frame: its words and where its rows are.
pub(crate) struct Slot<'a> {
    data: &'a mut [i16],
    layout: SlotLayout,
    hits: &'a mut u64,
}

impl<'a> Slot<'a> {
    /// Composite every row of the band that belongs to the instance from
    /// the slot, when all of them are stored (then nothing else of it has to
    /// be computed: no weights, polygon or taps); `false`, touching nothing,
    /// when some row still has to be rendered. `planes` are the band's
    /// planes ([`crate::band::band_planes`]).
    pub(crate) fn composite_band(&mut self, planes: &[BandPlane], band: &mut [u8]) -> bool {
        composite_rows(&self.layout, self.data, planes, band, self.hits)
    }

    /// Plane `p`'s rows of the slot.
    pub(crate) fn plane(&mut self, p: usize) -> SlotRows<'_> {
        let c = self.layout.clips[p];
        let at = self.layout.base[p];
        SlotRows {
            data: &mut self.data[at..at + plane_words(&c)],
            y0: c.y0 as usize,
            row_words: row_words(c.cols()),
            hits: &mut *self.hits,
        }
    }
}

/// [`Slot::composite_band`] with the slot's parts as plain references (so
/// that the compiler knows the slot and the band do not overlap).
fn composite_rows(
    l: &SlotLayout,
    data: &[i16],
    planes: &[BandPlane],
    band: &mut [u8],
    hits: &mut u64,
) -> bool {
    let rows = |p: usize, bp: &BandPlane| l.clips[p].rows_in(bp.rows.0, bp.rows.1);
    for (p, bp) in planes.iter().enumerate().take(l.planes) {
        let (c, rw) = (l.clips[p], row_words(l.clips[p].cols()));
        let (lo, hi) = rows(p, bp);
        for y in lo..hi {
            if data[l.base[p] + (y - c.y0 as usize) * rw] != 1 {
                return false;
            }
        }
    }
    for (p, bp) in planes.iter().enumerate().take(l.planes) {
        let (c, rw) = (l.clips[p], row_words(l.clips[p].cols()));
        let n = c.cols();
        let (lo, hi) = rows(p, bp);
        for y in lo..hi {
            let at = l.base[p] + (y - c.y0 as usize) * rw;
            let row = bp.offset + (y - bp.rows.0) * bp.width + c.x0 as usize;
            composite_row(&mut band[row..row + n], &data[at + 1..at + rw]);
            *hits += 1;
        }
    }
    true
}

/// One plane's rows of a slot: row `y` at `(y − y0) · row_words`.
pub(crate) struct SlotRows<'s> {
    data: &'s mut [i16],
    y0: usize,
    row_words: usize,
    hits: &'s mut u64,
}

/// A row of a slot: stored (its values, counted as a hit) or to be filled.
pub(crate) enum SlotRow<'r> {
    /// The row's composite-ready values.
    Stored(&'r [i16]),
    /// Not stored yet: fill its values, then [`EmptyRow::store`].
    Empty(EmptyRow<'r>),
}

impl SlotRows<'_> {
    /// Plane row `y` (inside the clip).
    pub(crate) fn row(&mut self, y: usize) -> SlotRow<'_> {
        let at = (y - self.y0) * self.row_words;
        let r = &mut self.data[at..at + self.row_words];
        if r[0] == 1 {
            *self.hits += 1;
            SlotRow::Stored(&r[1..])
        } else {
            SlotRow::Empty(EmptyRow(r))
        }
    }
}

/// A slot row not stored yet.
pub(crate) struct EmptyRow<'r>(&'r mut [i16]);

impl<'r> EmptyRow<'r> {
    /// Where its values go: `[alpha × n, sprite × n, shadow × n]`.
    pub(crate) fn values(&mut self) -> &mut [i16] {
        &mut self.0[1..]
    }

    /// Mark the row stored; its values.
    pub(crate) fn store(self) -> &'r [i16] {
        self.0[0] = 1;
        &self.0[1..]
    }
}

/// A slot in use: whose pixels it holds and when it was last used.
#[derive(Clone, Copy, Debug)]
struct Entry {
    key: Option<Key>,
    used: u64,
}

/// Per-instance cache of composite-ready pixels (alpha, sprite, shadow) for
/// instances whose source time stands still. See the module docs.
#[derive(Debug)]
pub struct StillCache {
    slot_len: usize,
    slots: usize,
    table: [Entry; MAX_INSTANCES],
    /// Keys drawn uncached lately, with the output frame they were drawn in
    /// (a ring): a key seen again in a later frame gets a slot.
    seen: [Option<(Key, u64)>; MAX_INSTANCES],
    seen_next: usize,
    tick: u64,
    hits: u64,
}

/// `i16` words a slot needs per row of a plane's clipped window `cols`
/// pixels wide: a valid flag and three words per pixel.
pub const fn row_words(cols: usize) -> usize {
    // Saturating: a window wider than any slot just is not cached.
    cols.saturating_mul(3).saturating_add(1)
}

impl StillCache {
    /// A cache of `slots` (at most [`MAX_INSTANCES`]) slots of `slot_len`
    /// words each (see [`StillCache::slot_words_for`]).
    pub fn new(slot_len: usize, slots: usize) -> StillCache {
        let slots = slots.min(MAX_INSTANCES);
        StillCache {
            slot_len,
            slots,
            table: [Entry { key: None, used: 0 }; MAX_INSTANCES],
            seen: [None; MAX_INSTANCES],
            seen_next: 0,
            tick: 0,
            hits: 0,
        }
    }

    /// `i16` words of a slot big enough for a window of up to `w × h` luma
    /// pixels in every plane of `pack` (luma plus subsampled chroma).
    pub fn slot_words_for(pack: &ScenePack<'_>, w: usize, h: usize) -> usize {
        let layout = pack.layout();
        (0..layout.planes())
            .map(|p| {
                let (pw, ph) = layout.plane_size(p, w, h);
                // +1 column and row: a window's clip can straddle one more
                // pixel than its size.
                (ph + 1) * row_words(pw + 1)
            })
            .sum()
    }

    /// `i16` words of arena the cache uses: `slots · slot_len`.
    pub fn words(&self) -> usize {
        self.slots * self.slot_len
    }

    /// Rows composited from the cache so far (all planes, all slots).
    pub fn hits(&self) -> u64 {
        self.hits
    }

    /// Forget everything.
    pub fn clear(&mut self) {
        for s in self.table.iter_mut() {
            s.key = None;
        }
        self.seen = [None; MAX_INSTANCES];
    }

    /// The slot holding `key`'s rows (laid out as `layout`), if it has one
    /// or earns one now: a key drawn in an earlier frame than `frame` and
    /// again now takes the least recently used slot.
    /// Slots past the end of a short `data` are not used.
    pub(crate) fn slot<'a>(
        &'a mut self,
        data: &'a mut [i16],
        key: Key,
        frame: u64,
        layout: SlotLayout,
    ) -> Option<Slot<'a>> {
        let need = layout.words();
        if need > self.slot_len || need == 0 {
            return None;
        }
        let slots = self.slots.min(data.len() / self.slot_len);
        if slots == 0 {
            return None;
        }
        self.tick += 1;
        let table = &mut self.table[..slots];
        let i = match table.iter().position(|s| s.key == Some(key)) {
            Some(i) => i,
            None => {
                // A slot only for a key already drawn in another frame.
                match self.seen.iter().flatten().find(|(k, _)| *k == key) {
                    Some(&(_, f)) if f != frame => {}
                    Some(_) => return None,
                    None => {
                        self.seen[self.seen_next] = Some((key, frame));
                        self.seen_next = (self.seen_next + 1) % MAX_INSTANCES;
                        return None;
                    }
                }
                let i = table
                    .iter()
                    .enumerate()
                    .min_by_key(|(_, s)| s.used)
                    .map_or(0, |(i, _)| i);
                table[i].key = Some(key);
                // No row is valid yet.
                data[i * self.slot_len..i * self.slot_len + need].fill(0);
                i
            }
        };
        table[i].used = self.tick;
        let at = i * self.slot_len;
        Some(Slot {
            data: &mut data[at..at + need],
            layout,
            hits: &mut self.hits,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::band::{band_bytes, band_planes, plane_offsets, Band};
    use crate::frame::Layout;
    use crate::plan::FramePlan;
    use crate::render::{render_frame, render_plan, RenderOptions};
    use crate::scenario::Instance;
    use crate::testpack::{build, scene, standing};

    const FRAME: usize = 4096;

    /// Frame `f` of `inst` in bands of `rows` through `cache`, reassembled.
    fn cached(
        pack: &ScenePack<'_>,
        inst: &[Instance],
        f: u64,
        o: &RenderOptions,
        rows: usize,
        cache: &mut StillCache,
        arena: &mut [i16],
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
            let data = &mut buf[..band_bytes(layout, w, h, y0, y1)];
            let still = Some((&mut *cache, &mut *arena));
            render_plan(pack, &plan, o, Band { y0, y1, data }, &mut scratch, still)
                .expect("renders");
            for bp in band_planes(layout, w, h, y0, y1) {
                out[bp.frame_span(off[bp.plane])].copy_from_slice(&buf[bp.span()]);
            }
            y0 = y1;
        }
        out
    }

    fn uncached(pack: &ScenePack<'_>, inst: &[Instance], f: u64, o: &RenderOptions) -> [u8; FRAME] {
        let mut buf = [0u8; FRAME];
        let n = pack.layout().frame_bytes(pack.width(), pack.height());
        let mut scratch = [0i32; 1024];
        render_frame(pack, inst, f, o, &mut buf[..n], &mut scratch).expect("renders");
        buf
    }

    #[test]
    fn cached_frames_equal_uncached_ones() {
        let mut arena = [0i16; 16 * 1024];
        for layout in [Layout::Mono, Layout::Yuv420, Layout::Rgb] {
            let b = build(&scene(layout));
            let pack = b.pack();
            // Every vehicle standing still, one of them twice; vehicle 0 also
            // moving (never cached).
            let inst = [
                standing(0, 12),
                standing(1, 20),
                standing(2, 9),
                standing(1, 20),
                Instance::replay(0, 0, 0),
            ];
            for resample in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
                for rows in [30, 4] {
                    let o = RenderOptions {
                        resample,
                        levels: 2,
                        ..RenderOptions::default()
                    };
                    let slot = StillCache::slot_words_for(&pack, 16, 12);
                    let mut cache = StillCache::new(slot, 6);
                    assert!(cache.words() <= arena.len());
                    let mut hits = 0;
                    for f in 0..6 {
                        let got = cached(&pack, &inst, f, &o, rows, &mut cache, &mut arena);
                        assert!(
                            got == uncached(&pack, &inst, f, &o),
                            "{layout:?} {resample:?} frame {f}"
                        );
                        if f == 0 {
                            // Keys seen first get no slot.
                            assert_eq!(cache.hits(), 0);
                        }
                        assert!(f < 3 || cache.hits() > hits, "frame {f} is served");
                        hits = cache.hits();
                    }
                }
            }
        }
    }

    #[test]
    fn a_slot_too_small_or_another_setting_is_not_used() {
        let b = build(&scene(Layout::Yuv420));
        let pack = b.pack();
        let inst = [standing(0, 12), standing(1, 20)];
        let o = RenderOptions::default();
        let mut arena = [0i16; 16 * 1024];
        let mut tiny = StillCache::new(8, 4);
        for f in 0..4 {
            let got = cached(&pack, &inst, f, &o, 30, &mut tiny, &mut arena);
            assert!(got == uncached(&pack, &inst, f, &o));
        }
        assert_eq!(tiny.hits(), 0, "8-word slots hold no window");
        // Filled with K = 1, then rendered with K = 2 and another kernel:
        // other keys, so the same bytes as uncached.
        let slot = StillCache::slot_words_for(&pack, 16, 12);
        let mut cache = StillCache::new(slot, 4);
        let k1 = RenderOptions { levels: 1, ..o };
        for f in 0..3 {
            cached(&pack, &inst, f, &k1, 30, &mut cache, &mut arena);
        }
        let served = cache.hits();
        assert!(served > 0);
        let bilinear = RenderOptions {
            resample: Resample::Bilinear,
            ..o
        };
        for other in [o, bilinear] {
            let got = cached(&pack, &inst, 3, &other, 30, &mut cache, &mut arena);
            assert!(got == uncached(&pack, &inst, 3, &other));
        }
        assert_eq!(cache.hits(), served, "nothing served across settings");
        cache.clear();
        cached(&pack, &inst, 4, &k1, 30, &mut cache, &mut arena);
        assert_eq!(cache.hits(), served, "cleared: seen anew");
    }

    #[test]
    fn slot_layouts_tile_the_planes() {
        let clips = [
            PlaneClip {
                x0: 2,
                x1: 9,
                y0: 3,
                y1: 8,
            },
            PlaneClip {
                x0: 1,
                x1: 5,
                y0: 1,
                y1: 4,
            },
            PlaneClip::default(),
        ];
        let l = SlotLayout::of(&clips);
        assert_eq!(
            l.base,
            [0, 5 * row_words(7), 5 * row_words(7) + 3 * row_words(4)]
        );
        assert_eq!(l.words(), l.base[2]);
        let huge = PlaneClip {
            x0: 0,
            x1: u16::MAX,
            y0: 0,
            y1: u16::MAX,
        };
        assert!(
            SlotLayout::of(&[huge; 3]).words() >= 3 * (u16::MAX as usize) * (u16::MAX as usize)
        );
    }
}
