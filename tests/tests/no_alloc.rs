//! Rendering allocates nothing: a counting global allocator sees zero
//! allocations while many frames are rendered, whole and in bands.

use lanesprite::pack_writer::Precision;
use lanesprite::toy::toy_scene;
use lanesprite::video::Layout;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{
    band_bytes, render_band, render_frame, scratch_words, Band, RenderOptions,
};
use lanesprite_core::resample::Resample;
use lanesprite_tests::{pack_of, replay};
use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

struct Counting;
static COUNTING: AtomicBool = AtomicBool::new(false);
thread_local! {
    // Only the rendering thread's allocations count: the test harness's
    // other threads may allocate at any time.
    static RENDERING: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) && RENDERING.with(|r| r.get()) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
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

#[test]
fn rendering_allocates_nothing() {
    let model = toy_scene(Layout::Yuv420, 64, 48, 4, 3, 5);
    let bytes = pack_of(&model, Precision::I16);
    let inst = replay(&ScenePack::parse(&bytes).unwrap());
    let pack = ScenePack::parse(&bytes).unwrap();
    let (w, h) = (pack.width(), pack.height());
    let mut frame = vec![0u8; pack.layout().frame_bytes(w, h)];
    let mut band = vec![0u8; band_bytes(pack.layout(), w, h, 0, 8)];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    let mut drawn = 0;

    RENDERING.with(|r| r.set(true));
    COUNTING.store(true, Ordering::SeqCst);
    for f in 0..200u64 {
        for resample in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
            let opts = RenderOptions {
                resample,
                levels: (f % 4) as usize,
                ..Default::default()
            };
            drawn += render_frame(&pack, &inst, f, &opts, &mut frame, &mut scratch).unwrap_or(0);
            drawn += render_band(
                &pack,
                &inst,
                f,
                &opts,
                Band {
                    y0: 16,
                    y1: 24,
                    data: &mut band,
                },
                &mut scratch,
            )
            .unwrap_or(0);
        }
    }
    COUNTING.store(false, Ordering::SeqCst);
    RENDERING.with(|r| r.set(false));
    assert_eq!(
        ALLOCS.load(Ordering::SeqCst),
        0,
        "allocations while rendering"
    );
    assert!(drawn > 500, "the loop drew vehicles ({drawn})");
}
