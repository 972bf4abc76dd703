//! Rendering allocates nothing: a counting global allocator sees zero
//! allocations while many frames are rendered, whole and in bands; and the
//! runtime's render loop (base frames in, Y4M out, labels, still cache)
//! allocates the same whatever the number of frames.

use lanesprite::io::Layout;
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{
    band_bytes, render_band, render_frame, scratch_words, Band, RenderOptions,
};
use lanesprite_core::resample::Resample;
use lanesprite_testkit::toy::toy_scene;
use lanesprite_testkit::{pack_of, replay};
use std::alloc::{GlobalAlloc, Layout as AllocLayout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    // Only the counting thread's own allocations count: the test harness's
    // other threads (and the other test) may allocate at any time.
    static RENDERING: Cell<bool> = const { Cell::new(false) };
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

/// Allocations made on this thread while `f` runs.
fn count<T>(f: impl FnOnce() -> T) -> (T, usize) {
    ALLOCS.with(|a| a.set(0));
    RENDERING.with(|r| r.set(true));
    let v = f();
    RENDERING.with(|r| r.set(false));
    (v, ALLOCS.with(|a| a.get()))
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: AllocLayout) -> *mut u8 {
        if RENDERING.with(|r| r.get()) {
            ALLOCS.with(|a| a.set(a.get() + 1));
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

    let ((), allocs) = count(|| {
        for f in 0..200u64 {
            for resample in [Resample::Nearest, Resample::Bilinear, Resample::Bicubic] {
                let opts = RenderOptions {
                    resample,
                    levels: (f % 4) as usize,
                    ..Default::default()
                };
                drawn +=
                    render_frame(&pack, &inst, f, &opts, &mut frame, &mut scratch).unwrap_or(0);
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
    });
    assert_eq!(allocs, 0, "allocations while rendering");
    assert!(drawn > 500, "the loop drew vehicles ({drawn})");
}

/// Allocations of one `run_job` of `frames` frames of the toy pack's replay
/// onto base frames read from `base`, to a Y4M file, with labels and the
/// default still cache (half the vehicles standing still).
fn run_loop(dir: &std::path::Path, base: &std::path::Path, frames: u64) -> usize {
    use lanesprite::io as video;
    use lanesprite::runtime::{run_job, Job, LabelFile, Pace, DEFAULT_STILL_MIB};
    use lanesprite::scenario;
    use lanesprite_core::scenario::{Instance, TimeMap, SPEED_ONE};
    let model = toy_scene(Layout::Yuv420, 64, 48, 4, 3, 5);
    let bytes = pack_of(&model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    // The replay, with every other vehicle standing still at frame 10.
    let mut sc = scenario::Scenario::new(u64::from(pack.source_frames()).max(1), None, 0);
    for v in 0..pack.vehicle_count() as u16 {
        let path = pack.vehicle(v as usize).unwrap().path_times();
        let (t0, speed) = if v % 2 == 0 {
            (10 << 16, 0)
        } else {
            (0, SPEED_ONE)
        };
        let inst = Instance {
            model: v,
            lane: v,
            time: TimeMap::new(0, t0, speed, &[]).unwrap(),
            offset: (0, 0),
            placed: None,
        };
        let span = scenario::timeline::live_frames(0, t0, speed, &[], path);
        sc.push(inst, Default::default(), span);
    }
    sc.seal();
    let out = dir.join(format!("out-{frames}.y4m"));
    let info = video::open(base).unwrap().info();
    let sink = video::open_sink(out.to_str().unwrap(), &info).unwrap();
    let labels = LabelFile::create(&dir.join(format!("labels-{frames}.csv"))).unwrap();
    let src = video::open(base).unwrap();
    let job = Job {
        scenario: &sc,
        opts: RenderOptions {
            fill_background: false,
            ..Default::default()
        },
        band: 16,
        threads: 1,
        start: 0,
        count: Some(frames),
        looping: true,
        fps: (30, 1),
        pace: Pace::Free,
        trigger: None,
        base: Some((src, None)),
        report_timing: false,
        still_bytes: DEFAULT_STILL_MIB << 20,
    };
    let (summary, allocs) = count(|| run_job(&pack, job, sink, Some(labels), |_, _| {}).unwrap());
    assert_eq!(summary.frames, frames);
    allocs
}

#[test]
fn the_render_loop_allocates_nothing_per_frame() {
    let dir = tempfile::tempdir().unwrap();
    // A base clip of 200 frames to composite onto.
    let base = dir.path().join("base.y4m");
    let model = toy_scene(Layout::Yuv420, 64, 48, 4, 3, 5);
    let bytes = pack_of(&model, Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let info = lanesprite::io::VideoInfo {
        layout: Layout::Yuv420,
        width: pack.width(),
        height: pack.height(),
        fps: (30, 1),
        frames: None,
    };
    let mut sink = lanesprite::io::open_sink(base.to_str().unwrap(), &info).unwrap();
    let mut f =
        lanesprite::io::Frame::filled(Layout::Yuv420, pack.width(), pack.height(), [90, 128, 128]);
    for i in 0..200u8 {
        f.planes[0][0] = i;
        sink.write_frame(&f).unwrap();
    }
    sink.finish().unwrap();

    // Buffers grow to the most vehicles on screen at once (the replay's
    // busiest frames come early), then stay: 60 and 180 frames must cost
    // the same allocations.
    let short = run_loop(dir.path(), &base, 60);
    let long = run_loop(dir.path(), &base, 180);
    assert_eq!(
        short, long,
        "allocations grow with frames: {short} for 60 frames, {long} for 180"
    );
}
