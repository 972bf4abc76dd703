//! The per-frame renderer of the std runtime: one band buffer, one scratch
//! slice, an optional still cache and one output [`Frame`], reused for every
//! frame, so nothing is allocated per frame once they have grown.

use crate::io::Frame;
use crate::runtime::RuntimeError;
use lanesprite_core::exposure::expose_band;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_core::render::{
    band_bytes, plane_rows, render_plan, scratch_words, Band, RenderOptions, MAX_INSTANCES,
};
use lanesprite_core::scenario::Instance;
use lanesprite_core::still::StillCache;

/// Default memory of the still cache, MiB.
pub const DEFAULT_STILL_MIB: usize = 64;

/// The reusable per-frame state: band buffer, scratch, still cache and
/// output frame.
pub struct Renderer<'p> {
    pack: ScenePack<'p>,
    opts: RenderOptions,
    band_rows: usize,
    band: Vec<u8>,
    scratch: Vec<i32>,
    /// The still cache and its arena (zeroed lazily by the OS: only slots
    /// in use take memory).
    still: Option<(Box<StillCache>, Vec<i16>)>,
    frame: Frame,
    /// This frame's plan: placement, weights and draw order of every
    /// instance on screen, computed once and read by every band and by the
    /// labels.
    plan: Box<FramePlan>,
    /// Draw frame `f` at the pack's exposure of input frame `f` (a replay).
    source_exposure: bool,
}

impl<'p> Renderer<'p> {
    /// A renderer for `pack` in bands of `band_rows` rows, with up to
    /// `still_bytes` of still cache (0: none).
    pub fn new(
        pack: ScenePack<'p>,
        opts: RenderOptions,
        band_rows: usize,
        still_bytes: usize,
    ) -> Renderer<'p> {
        let (l, w, h) = (pack.layout(), pack.width(), pack.height());
        let band_rows = band_rows.clamp(1, h);
        let most = (0..h)
            .step_by(band_rows)
            .map(|y0| band_bytes(l, w, h, y0, (y0 + band_rows).min(h)))
            .max()
            .unwrap_or(0);
        Renderer {
            pack,
            opts,
            band_rows,
            band: vec![0; most],
            scratch: vec![0; scratch_words(&pack)],
            still: still_cache(&pack, still_bytes),
            frame: Frame::filled(l, w, h, [0; 3]),
            plan: Box::default(),
            source_exposure: false,
        }
    }

    /// Draw scenario frame `f` at the camera's exposure of input frame `f`
    /// (the pack's exposure track; nothing when it has none): right for a
    /// replay, whose frame `f` is input frame `f`.
    pub fn at_source_exposure(mut self, on: bool) -> Renderer<'p> {
        self.source_exposure = on;
        self
    }

    /// The frame buffer: load a base frame into it before [`Renderer::render`]
    /// when not filling the background.
    pub fn frame_mut(&mut self) -> &mut Frame {
        &mut self.frame
    }

    /// Renders scenario frame `f` of `instances` into the frame buffer:
    /// plans the frame once, then renders it band by band from the plan.
    pub fn render(&mut self, instances: &[Instance], f: u64) -> Result<(), RuntimeError> {
        let (l, w, h) = (self.pack.layout(), self.pack.width(), self.pack.height());
        self.plan.update(&self.pack, instances, f)?;
        let gain = self
            .pack
            .exposure(f)
            .filter(|_| self.source_exposure)
            .map(i32::from);
        let mut y0 = 0;
        while y0 < h {
            let y1 = (y0 + self.band_rows).min(h);
            let n = band_bytes(l, w, h, y0, y1);
            let band = &mut self.band[..n];
            if !self.opts.fill_background {
                rows_to_band(&self.frame, y0, y1, band);
            }
            render_plan(
                &self.pack,
                &self.plan,
                &self.opts,
                Band {
                    y0,
                    y1,
                    data: &mut *band,
                },
                &mut self.scratch,
                self.still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
            )?;
            if let Some(g) = gain {
                let data = &mut *band;
                expose_band(&self.pack, Band { y0, y1, data }, g);
            }
            band_to_rows(&mut self.frame, y0, y1, band);
            y0 = y1;
        }
        Ok(())
    }

    /// The last rendered frame.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The last rendered frame's plan (what the labels describe).
    pub fn plan(&self) -> &FramePlan {
        &self.plan
    }
}

/// A still cache of at most `bytes` for `pack`: slots for windows up to 1.5×
/// the largest common size, as many as fit (at most the core's limit).
fn still_cache(pack: &ScenePack<'_>, bytes: usize) -> Option<(Box<StillCache>, Vec<i16>)> {
    let (mut w, mut h) = (1, 1);
    for v in 0..pack.vehicle_count() {
        if let Some(m) = pack.vehicle(v) {
            let (cw, ch) = m.common_size();
            w = w.max(cw);
            h = h.max(ch);
        }
    }
    let slot = StillCache::slot_words_for(pack, w * 3 / 2, h * 3 / 2);
    let slots = (bytes / 2 / slot).min(MAX_INSTANCES);
    if slots == 0 {
        return None;
    }
    let cache = Box::new(StillCache::new(slot, slots));
    let words = cache.words();
    Some((cache, vec![0; words]))
}

/// Copies luma rows `[y0, y1)` of every plane of `frame` into a packed band.
fn rows_to_band(frame: &Frame, y0: usize, y1: usize, band: &mut [u8]) {
    let mut off = 0;
    for (p, plane) in frame.planes.iter().enumerate() {
        let (r0, r1) = plane_rows(frame.layout, p, frame.height, y0, y1);
        let pw = frame.plane_size(p).0;
        let n = pw * (r1 - r0);
        band[off..off + n].copy_from_slice(&plane[r0 * pw..r1 * pw]);
        off += n;
    }
}

/// Copies a packed band back into luma rows `[y0, y1)` of `frame`.
fn band_to_rows(frame: &mut Frame, y0: usize, y1: usize, band: &[u8]) {
    let (layout, height) = (frame.layout, frame.height);
    let mut off = 0;
    for p in 0..frame.planes.len() {
        let (r0, r1) = plane_rows(layout, p, height, y0, y1);
        let pw = frame.plane_size(p).0;
        let n = pw * (r1 - r0);
        frame.planes[p][r0 * pw..r1 * pw].copy_from_slice(&band[off..off + n]);
        off += n;
    }
}
