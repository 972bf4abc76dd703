//! The per-frame renderer of the std runtime: per thread one band buffer,
//! one scratch slice and an optional still cache, and one output [`Frame`],
//! reused for every frame, so nothing is allocated per frame once they have
//! grown. With several threads, the extra ones are spawned once, with the
//! renderer, and fed a stripe of rows per frame through a mutex and two
//! condition variables (no allocation either).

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
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::{Arc, Condvar, Mutex, PoisonError, RwLock};
use std::thread::JoinHandle;

/// Default memory of the still cache, MiB.
pub const DEFAULT_STILL_MIB: usize = 64;

/// The reusable per-frame state: the calling thread's [`Worker`], the
/// other threads ([`Remote`]), the output frame and the frame plan.
pub struct Renderer<'p> {
    pack: ScenePack<'p>,
    opts: RenderOptions,
    band_rows: usize,
    /// What the calling thread renders stripe 0 with.
    worker: Worker,
    /// Threads 1.., spawned once; each renders one stripe per frame.
    remotes: Vec<Remote>,
    /// Per luma row, the estimated work of drawing it (for cutting the
    /// frame into stripes of equal work when there are several threads).
    row_cost: Vec<u64>,
    frame: Frame,
    /// This frame's plan: placement, weights and draw order of every
    /// instance on screen, computed once and read by every band and by the
    /// labels.
    plan: Box<FramePlan>,
    /// Where the threads read the plan: the renderer's plan is swapped in
    /// for the frame and back out after it (no copy).
    shared_plan: Arc<RwLock<Box<FramePlan>>>,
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

/// One of the renderer's other threads, as the renderer sees it.
struct Remote {
    shared: Arc<Shared>,
    handle: Option<JoinHandle<()>>,
}

/// The job box between the renderer and one thread.
struct Shared {
    slot: Mutex<Slot>,
    /// Renderer → thread: a job (or quit) was posted.
    go: Condvar,
    /// Thread → renderer: the job is done.
    ready: Condvar,
}

/// One thread's job and what it renders into.
struct Slot {
    /// Jobs posted and jobs done: a job is pending while they differ.
    posted: u64,
    done: u64,
    quit: bool,
    /// Luma rows `[y0, y1)` to render, brought to exposure `gain`.
    y0: usize,
    y1: usize,
    gain: Option<i32>,
    /// The thread's own frame: the stripe's base rows copied in before the
    /// job (when the background is not filled), its rows copied out after.
    frame: Frame,
    /// The last job's result; `failed` when the thread could not render
    /// (it panicked).
    result: Result<(), RuntimeError>,
    failed: bool,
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
        let worker = |still_bytes| Worker {
            band: vec![0; most],
            scratch: vec![0; scratch_words(&pack)],
            still: still_cache(&pack, still_bytes),
        };
        let shared_plan = Arc::new(RwLock::new(Box::<FramePlan>::default()));
        // The threads outlive this borrow of the pack: they share one copy.
        let bytes: Arc<[u8]> = if threads > 1 {
            Arc::from(pack.bytes())
        } else {
            Arc::from(&[][..])
        };
        let remotes = (1..threads)
            .map(|_| {
                let shared = Arc::new(Shared {
                    slot: Mutex::new(Slot {
                        posted: 0,
                        done: 0,
                        quit: false,
                        y0: 0,
                        y1: 0,
                        gain: None,
                        frame: Frame::filled(l, w, h, [0; 3]),
                        result: Ok(()),
                        failed: false,
                    }),
                    go: Condvar::new(),
                    ready: Condvar::new(),
                });
                let job = ThreadJob {
                    bytes: Arc::clone(&bytes),
                    plan: Arc::clone(&shared_plan),
                    shared: Arc::clone(&shared),
                    opts,
                    band_rows,
                    still_bytes: still_bytes / threads,
                    most,
                };
                let handle = std::thread::Builder::new()
                    .name("lanesprite-render".into())
                    .spawn(move || job.run())
                    .ok();
                if handle.is_none() {
                    // No thread: every job this remote gets fails.
                    lock(&shared.slot).failed = true;
                }
                Remote { shared, handle }
            })
            .collect();
        Renderer {
            pack,
            opts,
            band_rows,
            worker: worker(still_bytes / threads),
            remotes,
            row_cost: vec![0; h + 1],
            frame: Frame::filled(l, w, h, [0; 3]),
            plan: Box::default(),
            shared_plan,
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
        self.plan.set_detail(self.opts.detail());
        self.plan.update(&self.pack, instances, f)?;
        let gain = self
            .pack
            .exposure(f)
            .filter(|_| self.source_exposure)
            .map(i32::from);
        let n = 1 + self.remotes.len();
        let mut cuts = [h; MAX_THREADS + 1];
        cuts[0] = 0;
        if n == 1 {
            let (pack, plan, opts) = (&self.pack, &*self.plan, &self.opts);
            let stripe = split_frame(&mut self.frame, &cuts[..=1])
                .next()
                .expect("one stripe");
            return render_stripe(
                pack,
                plan,
                opts,
                self.band_rows,
                gain,
                stripe,
                &mut self.worker,
            );
        }
        stripe_cuts(
            &self.pack,
            &self.plan,
            self.opts.levels,
            &mut self.row_cost,
            &mut cuts[..=n],
        );
        // The threads read this frame's plan while it is swapped in.
        core::mem::swap(&mut self.plan, &mut *write(&self.shared_plan));
        for (i, remote) in self.remotes.iter().enumerate() {
            let (y0, y1) = (cuts[i + 1], cuts[i + 2]);
            let mut slot = lock(&remote.shared.slot);
            if !self.opts.fill_background {
                copy_stripe(&self.frame, &mut slot.frame, y0, y1);
            }
            (slot.y0, slot.y1, slot.gain) = (y0, y1, gain);
            slot.posted += 1;
            drop(slot);
            remote.shared.go.notify_one();
        }
        let mut result = {
            let plan = read(&self.shared_plan);
            let stripe = split_frame(&mut self.frame, &cuts[..=n])
                .next()
                .expect("one stripe");
            let (pack, opts) = (&self.pack, &self.opts);
            render_stripe(
                pack,
                &plan,
                opts,
                self.band_rows,
                gain,
                stripe,
                &mut self.worker,
            )
        };
        let mut failed = false;
        for remote in &self.remotes {
            let shared = &remote.shared;
            let mut slot = lock(&shared.slot);
            while slot.done != slot.posted && !slot.failed {
                slot = shared
                    .ready
                    .wait(slot)
                    .unwrap_or_else(PoisonError::into_inner);
            }
            failed |= slot.failed;
            let r = core::mem::replace(&mut slot.result, Ok(()));
            result = result.and(r);
            copy_stripe(&slot.frame, &mut self.frame, slot.y0, slot.y1);
        }
        core::mem::swap(&mut self.plan, &mut *write(&self.shared_plan));
        assert!(!failed, "a render thread failed");
        result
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

impl Drop for Renderer<'_> {
    /// Tells every thread to stop and waits for it.
    fn drop(&mut self) {
        for remote in &mut self.remotes {
            lock(&remote.shared.slot).quit = true;
            remote.shared.go.notify_one();
            if let Some(h) = remote.handle.take() {
                let _ = h.join();
            }
        }
    }
}

/// What one of the renderer's threads owns: the pack's bytes (parsed again
/// on the thread, the same pack), the shared plan and its job box.
struct ThreadJob {
    bytes: Arc<[u8]>,
    plan: Arc<RwLock<Box<FramePlan>>>,
    shared: Arc<Shared>,
    opts: RenderOptions,
    band_rows: usize,
    still_bytes: usize,
    most: usize,
}

impl ThreadJob {
    /// The thread's loop: wait for a job, render its stripe into the
    /// slot's frame, report, until told to quit. Its buffers are made once.
    fn run(self) {
        let pack = ScenePack::parse(&self.bytes).ok();
        let mut worker = pack.as_ref().map(|pack| Worker {
            band: vec![0; self.most],
            scratch: vec![0; scratch_words(pack)],
            still: still_cache(pack, self.still_bytes),
        });
        let shared = &*self.shared;
        let mut slot = lock(&shared.slot);
        loop {
            while slot.done == slot.posted && !slot.quit {
                slot = shared.go.wait(slot).unwrap_or_else(PoisonError::into_inner);
            }
            if slot.quit {
                return;
            }
            let (y0, y1, gain) = (slot.y0, slot.y1, slot.gain);
            let h = slot.frame.height;
            let done = match (&pack, &mut worker) {
                (Some(pack), Some(worker)) => {
                    let plan = read(&self.plan);
                    let frame = &mut slot.frame;
                    catch_unwind(AssertUnwindSafe(|| {
                        let stripe = split_frame(frame, &[0, y0, y1, h])
                            .nth(1)
                            .expect("the middle stripe");
                        render_stripe(
                            pack,
                            &plan,
                            &self.opts,
                            self.band_rows,
                            gain,
                            stripe,
                            worker,
                        )
                    }))
                    .ok()
                }
                _ => None,
            };
            match done {
                Some(r) => slot.result = r,
                None => slot.failed = true,
            }
            slot.done = slot.posted;
            shared.ready.notify_one();
        }
    }
}

/// The lock, also when a thread panicked holding it (the slot's data is
/// plain and every job overwrites it).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The plan, read.
fn read<T>(m: &RwLock<T>) -> std::sync::RwLockReadGuard<'_, T> {
    m.read().unwrap_or_else(PoisonError::into_inner)
}

/// The plan, written.
fn write<T>(m: &RwLock<T>) -> std::sync::RwLockWriteGuard<'_, T> {
    m.write().unwrap_or_else(PoisonError::into_inner)
}

/// Copies luma rows `[y0, y1)` of every plane from `from` to `to` (frames
/// of the same layout and size).
fn copy_stripe(from: &Frame, to: &mut Frame, y0: usize, y1: usize) {
    let (layout, width, height) = (from.layout, from.width, from.height);
    for (p, (src, dst)) in from.planes.iter().zip(to.planes.iter_mut()).enumerate() {
        let (r0, r1) = plane_rows(layout, p, height, y0, y1);
        let pw = layout.plane_size(p, width, height).0;
        dst[r0 * pw..r1 * pw].copy_from_slice(&src[r0 * pw..r1 * pw]);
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
