//! The per-frame renderer of the std runtime: per thread one band buffer,
//! one scratch slice and an optional still cache, and one output [`Frame`],
//! reused for every frame, so nothing is allocated per frame once they have
//! grown (on one thread; several threads are spawned per frame).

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

/// The reusable per-frame state: one [`Worker`] per thread, the output
/// frame and the frame plan.
pub struct Renderer<'p> {
    pack: ScenePack<'p>,
    opts: RenderOptions,
    band_rows: usize,
    /// One per thread; worker 0 runs on the calling thread.
    workers: Vec<Worker>,
    /// Per luma row, the estimated work of drawing it (for cutting the
    /// frame into stripes of equal work when there are several threads).
    row_cost: Vec<u64>,
    frame: Frame,
    /// This frame's plan: placement, weights and draw order of every
    /// instance on screen, computed once and read by every band and by the
    /// labels.
    plan: Box<FramePlan>,
    /// Draw frame `f` at the pack's exposure of input frame `f` (a replay).
    source_exposure: bool,
}

/// What one thread renders with: a band buffer, scratch and its own still
/// cache (the bytes do not depend on which cache serves a row).
struct Worker {
    band: Vec<u8>,
    scratch: Vec<i32>,
    /// The still cache and its arena (zeroed lazily by the OS: only slots
    /// in use take memory).
    still: Option<(Box<StillCache>, Vec<i16>)>,
}

/// One thread's rows `[y0, y1)` of the output frame: each plane's rows of
/// the stripe (empty past the layout's planes).
struct Stripe<'f> {
    y0: usize,
    y1: usize,
    planes: [&'f mut [u8]; 3],
}

impl<'p> Renderer<'p> {
    /// A renderer for `pack` in bands of `band_rows` rows on `threads`
    /// threads (at least 1), with up to `still_bytes` of still cache in all
    /// (0: none; split between the threads).
    pub fn new(
        pack: ScenePack<'p>,
        opts: RenderOptions,
        band_rows: usize,
        threads: usize,
        still_bytes: usize,
    ) -> Renderer<'p> {
        let (l, w, h) = (pack.layout(), pack.width(), pack.height());
        let band_rows = band_rows.clamp(1, h);
        let threads = threads.clamp(1, h.min(MAX_THREADS));
        // Bands start at any row inside a stripe.
        let most = (0..h)
            .map(|y0| band_bytes(l, w, h, y0, (y0 + band_rows).min(h)))
            .max()
            .unwrap_or(0);
        let workers = (0..threads)
            .map(|_| Worker {
                band: vec![0; most],
                scratch: vec![0; scratch_words(&pack)],
                still: still_cache(&pack, still_bytes / threads),
            })
            .collect();
        Renderer {
            pack,
            opts,
            band_rows,
            workers,
            row_cost: vec![0; h + 1],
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
    /// plans the frame once, then renders it band by band from the plan;
    /// with several threads, each renders one stripe of rows (cut so that
    /// the stripes hold about equal window area) in its own bands. The
    /// bytes are the same for any number of threads and any band size.
    pub fn render(&mut self, instances: &[Instance], f: u64) -> Result<(), RuntimeError> {
        let h = self.pack.height();
        self.plan.update(&self.pack, instances, f)?;
        let gain = self
            .pack
            .exposure(f)
            .filter(|_| self.source_exposure)
            .map(i32::from);
        let n = self.workers.len();
        let mut cuts = [h; MAX_THREADS + 1];
        cuts[0] = 0;
        if n > 1 {
            stripe_cuts(
                &self.pack,
                &self.plan,
                self.opts.levels,
                &mut self.row_cost,
                &mut cuts[..=n],
            );
        }
        let (pack, plan, opts, band_rows) = (&self.pack, &*self.plan, &self.opts, self.band_rows);
        let mut stripes = split_frame(&mut self.frame, &cuts[..=n]);
        if n == 1 {
            let stripe = stripes.next().expect("one stripe");
            return render_stripe(
                pack,
                plan,
                opts,
                band_rows,
                gain,
                stripe,
                &mut self.workers[0],
            );
        }
        std::thread::scope(|s| {
            let mut work = stripes.zip(self.workers.iter_mut());
            let (first, first_worker) = work.next().expect("one stripe");
            let others: Vec<_> = work
                .map(|(stripe, worker)| {
                    s.spawn(move || {
                        render_stripe(pack, plan, opts, band_rows, gain, stripe, worker)
                    })
                })
                .collect();
            let mut result = render_stripe(pack, plan, opts, band_rows, gain, first, first_worker);
            for t in others {
                let r = t.join().unwrap_or_else(|p| std::panic::resume_unwind(p));
                result = result.and(r);
            }
            result
        })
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

/// Most threads a renderer uses.
pub const MAX_THREADS: usize = 64;

/// Cuts luma rows `0..h` into `cuts.len() − 1` stripes of about equal
/// estimated work. Per row: a fixed part for the band copies (`width / 16`)
/// plus, for every planned window that covers it, its columns × (250 +
/// 0.875·(K + 1)·d), `d` = common-size elements per window pixel (at most
/// 4, what bilinear sampling reconstructs per pixel of a small window): the
/// per-pixel work (coverage, sampling, compositing, set-up) against the
/// reconstruction of what the pixel reads, weighted as fitted on the PAL
/// bench scene by callgrind (docs/performance.md). A difference array,
/// `wrapping` because an end row may be subtracted before its start is
/// added; every prefix sum is a true non-negative total. `cuts` gets the
/// stripe boundaries (first 0, last `h`), even rows (a 4:2:0 chroma row is
/// then in one stripe), non-decreasing. Only the split depends on it, never
/// the bytes.
fn stripe_cuts(
    pack: &ScenePack<'_>,
    plan: &FramePlan,
    levels: usize,
    row_cost: &mut [u64],
    cuts: &mut [usize],
) {
    let h = row_cost.len() - 1;
    row_cost.fill(0);
    for ip in plan.instances() {
        let c = ip.visible();
        if c.is_empty() {
            continue;
        }
        let Some(model) = pack.vehicle(ip.model() as usize) else {
            continue;
        };
        let (cw, ch) = model.common_size();
        let win = ip.window();
        let area = ((win.width() as i64 >> 16).max(1) * (win.height() as i64 >> 16).max(1)) as u64;
        // d in 1/16: at most 4.
        let d16 = (16 * (cw * ch) as u64 / area).min(64);
        let k = ip.weights(levels).as_slice().len() as u64;
        let per_col = (250 * 16 + 14 * (k + 1) * d16) / 16;
        let cost = c.cols() as u64 * per_col;
        row_cost[c.y0 as usize] = row_cost[c.y0 as usize].wrapping_add(cost);
        let end = &mut row_cost[c.y1 as usize];
        *end = end.wrapping_sub(cost);
    }
    let base = (pack.width() / 16).max(1) as u64;
    let mut run = 0u64;
    let mut total = 0u64;
    for v in row_cost.iter_mut() {
        run = run.wrapping_add(*v);
        *v = run + base;
        total += *v;
    }
    let n = cuts.len() - 1;
    let (mut k, mut acc) = (1, 0u64);
    for (y, &v) in row_cost[..h].iter().enumerate() {
        while k < n && acc * n as u64 >= total * k as u64 {
            cuts[k] = (y & !1).max(cuts[k - 1]);
            k += 1;
        }
        acc += v;
    }
    for c in &mut cuts[k..n] {
        *c = h & !1;
    }
    cuts[n] = h;
}

/// The frame's stripes between consecutive `cuts`.
fn split_frame<'f, 'c>(
    frame: &'f mut Frame,
    cuts: &'c [usize],
) -> impl Iterator<Item = Stripe<'f>> + use<'f, 'c> {
    let (layout, width, height) = (frame.layout, frame.width, frame.height);
    let mut rest: [&'f mut [u8]; 3] = [&mut [], &mut [], &mut []];
    for (r, plane) in rest.iter_mut().zip(frame.planes.iter_mut()) {
        *r = &mut plane[..];
    }
    cuts.windows(2).map(move |c| {
        let (y0, y1) = (c[0], c[1]);
        let mut planes: [&'f mut [u8]; 3] = [&mut [], &mut [], &mut []];
        for (p, (out, r)) in planes.iter_mut().zip(rest.iter_mut()).enumerate() {
            if p >= layout.planes() {
                break;
            }
            let (r0, r1) = plane_rows(layout, p, height, y0, y1);
            let pw = layout.plane_size(p, width, height).0;
            let (head, tail) = core::mem::take(r).split_at_mut((r1 - r0) * pw);
            (*out, *r) = (head, tail);
        }
        Stripe { y0, y1, planes }
    })
}

/// Renders `stripe` band by band with `worker`'s buffers, each band then
/// brought to the exposure `gain` (Q2.13) when given. Never inlined:
/// callgrind counts one thread's work inside it (docs/performance.md).
#[inline(never)]
fn render_stripe(
    pack: &ScenePack<'_>,
    plan: &FramePlan,
    opts: &RenderOptions,
    band_rows: usize,
    gain: Option<i32>,
    mut stripe: Stripe<'_>,
    worker: &mut Worker,
) -> Result<(), RuntimeError> {
    let (l, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut y0 = stripe.y0;
    while y0 < stripe.y1 {
        let y1 = (y0 + band_rows).min(stripe.y1);
        let n = band_bytes(l, w, h, y0, y1);
        let band = &mut worker.band[..n];
        if !opts.fill_background {
            copy_rows(pack, &mut stripe, y0, y1, band, false);
        }
        render_plan(
            pack,
            plan,
            opts,
            Band {
                y0,
                y1,
                data: &mut *band,
            },
            &mut worker.scratch,
            worker.still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
        )?;
        if let Some(g) = gain {
            let data = &mut *band;
            expose_band(pack, Band { y0, y1, data }, g);
        }
        copy_rows(pack, &mut stripe, y0, y1, band, true);
        y0 = y1;
    }
    Ok(())
}

/// Copies luma rows `[y0, y1)` of every plane between `stripe` and a packed
/// band: into the band, or back into the stripe when `back`.
fn copy_rows(
    pack: &ScenePack<'_>,
    stripe: &mut Stripe<'_>,
    y0: usize,
    y1: usize,
    band: &mut [u8],
    back: bool,
) {
    let (layout, width, height) = (pack.layout(), pack.width(), pack.height());
    let mut off = 0;
    for p in 0..layout.planes() {
        let base = plane_rows(layout, p, height, stripe.y0, stripe.y1).0;
        let (r0, r1) = plane_rows(layout, p, height, y0, y1);
        let pw = layout.plane_size(p, width, height).0;
        let n = pw * (r1 - r0);
        let rows = &mut stripe.planes[p][(r0 - base) * pw..(r1 - base) * pw];
        if back {
            rows.copy_from_slice(&band[off..off + n]);
        } else {
            band[off..off + n].copy_from_slice(rows);
        }
        off += n;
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
