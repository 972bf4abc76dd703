//! `--threads N` allocates nothing per frame: the renderer's extra threads
//! are spawned once, with it, and fed a stripe per frame without
//! allocating. A counting global allocator sees every thread's allocations
//! (this binary holds this one test, so no other test allocates meanwhile).

use lanesprite::runtime::Renderer;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize};
use lanesprite_testkit::*;
use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        if COUNTING.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: AllocLayout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(p, l) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Allocations on any thread while `f` runs.
fn count<T>(f: impl FnOnce() -> T) -> (T, usize) {
    ALLOCS.store(0, Ordering::SeqCst);
    COUNTING.store(true, Ordering::SeqCst);
    let v = f();
    COUNTING.store(false, Ordering::SeqCst);
    (v, ALLOCS.load(Ordering::SeqCst))
}

#[test]
fn threads_allocate_nothing_after_the_first_frame() {
    let bytes = pack_of(&bench_model(BenchSize::Qvga), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = bench_instances(10);
    let opts = RenderOptions {
        levels: 5,
        resample: Resample::Bilinear,
        ..Default::default()
    };
    // The counter sees other threads' allocations (spawning one allocates).
    let (_, spawned) = count(|| std::thread::spawn(|| vec![1u8; 64].len()).join());
    assert!(spawned > 0, "the counter misses other threads");
    for (threads, band, still) in [(2, 240, 0), (3, 16, 4 << 20), (4, 7, 0)] {
        let mut r = Renderer::new(pack, opts, band, threads, still);
        let mut one = Renderer::new(pack, opts, band, 1, still);
        // The first frames may grow what they need (the still cache fills).
        let ((), first) = count(|| {
            for f in 0..2 {
                r.render(&inst, f).unwrap();
            }
        });
        let ((), allocs) = count(|| {
            for f in 2..40 {
                r.render(&inst, f).unwrap();
            }
        });
        assert_eq!(
            allocs, 0,
            "{threads} threads, band {band}: {allocs} allocations in 38 frames (first two: {first})"
        );
        // And it rendered: the bytes of one thread.
        one.render(&inst, 39).unwrap();
        assert!(r.frame() == one.frame(), "{threads} threads differ");
    }
}
