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

use crate::fixed::Time;
use crate::pack::ScenePack;
use crate::render::MAX_INSTANCES;
use crate::resample::Resample;
use crate::trajectory::Window;

/// Everything the cached pixels of one instance depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Key {
    pub(crate) pack: u32,
    pub(crate) model: u16,
    pub(crate) time: Time,
    pub(crate) window: Window,
    pub(crate) levels: usize,
    pub(crate) resample: Resample,
}

/// A slot in use: whose pixels it holds and when it was last used.
#[derive(Clone, Copy, Debug)]
struct Slot {
    key: Option<Key>,
    used: u64,
}

/// Per-instance cache of composite-ready pixels (alpha, sprite, shadow) for
/// instances whose source time stands still. See the module docs.
#[derive(Debug)]
pub struct StillCache {
    slot_len: usize,
    slots: usize,
    table: [Slot; MAX_INSTANCES],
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
            table: [Slot { key: None, used: 0 }; MAX_INSTANCES],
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

    /// The slot holding `key`'s rows (`need` words), if it has one or earns
    /// one now: a key drawn in an earlier frame `frame` and again now takes
    /// the least recently used slot. Returns the slot's words and the hit
    /// counter.
    /// Slots past the end of a short `data` are not used.
    pub(crate) fn slot<'d>(
        &mut self,
        data: &'d mut [i16],
        key: Key,
        frame: u64,
        need: usize,
    ) -> Option<(&'d mut [i16], &mut u64)> {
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
        Some((&mut data[at..at + need], &mut self.hits))
    }
}
