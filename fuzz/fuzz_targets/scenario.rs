//! Arbitrary text through the scenario compiler against the toy pack, then
//! frames of whatever compiles through the runtime's own path: the
//! timeline, the renderer (one frame plan per frame, bands) and the
//! labeller reading that plan. Any error is fine; a panic, an instance
//! naming a vehicle the pack lacks, a render error, or a label outside the
//! frame is a finding. Run with `-timeout=1 -rss_limit_mb=256`
//! (scripts/fuzz.sh): an input that costs more than a second or 256 MB,
//! compile included, is a finding too (issue 13: a scenario's cost is
//! bounded before its first frame, and per frame whatever its length).
//!
//! The compile runs under the runtime's start-up budget divided by
//! [`FUZZ_BUDGET_DIVISOR`] (16): this build (AddressSanitizer and
//! coverage) runs about ten times slower and uses several times the memory
//! of a release build, and at the runtime's own budget a legitimate scenario near the limit
//! (1.8 M generated vehicles, or a 10^6-frame jam) takes 4 s and 440 MB
//! here against 0.4 s and 21 MB in release. The mechanism checked is the
//! same: the cost is known from the scenario and refused before any work.
#![no_main]

use lanesprite::runtime::engine::Renderer;
use lanesprite::runtime::labels::{Described, Labeller};
use lanesprite::scenario;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::RenderOptions;
use libfuzzer_sys::fuzz_target;

static PACK: &[u8] = include_bytes!("../../fixtures/toy/toy-yuv420.lspk");

/// The start-up budget the compile runs under (see the module doc).
const FUZZ_BUDGET_DIVISOR: u32 = 16;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let pack = ScenePack::parse(PACK).expect("the toy pack parses");
    let budget = scenario::Budget::default().divided_by(FUZZ_BUDGET_DIVISOR);
    let Ok(sc) = scenario::parse_within(text, &pack, budget) else { return };
    let n = pack.vehicle_count() as u16;
    for i in &sc.instances {
        assert!(i.model < n && i.lane < n, "compiled instance names a missing vehicle");
    }
    let mut r = Renderer::new(pack, RenderOptions::default(), 7, 1, 1 << 20);
    let mut lab = Labeller::new(&pack, usize::MAX);
    let mut rows = Vec::new();
    // What the timeline gives a frame is what the runtime renders; the
    // compiler refused any scenario with more on their paths than drawn.
    let mut timeline = sc.timeline();
    let last = sc.frames.saturating_sub(1);
    for f in [0u64, 1, 2, sc.frames / 2, last.saturating_sub(1), last, u32::MAX as u64] {
        let view = timeline.frame(f);
        for i in view.instances {
            assert!(i.model < n && i.lane < n, "instance names a missing vehicle");
        }
        r.render(view.instances, f).expect("renders");
        rows.clear();
        let what = Described {
            instances: view.instances,
            ids: view.ids,
            queued: view.queued,
            engine_ids_from: sc.len(),
            road: None,
        };
        lab.frame(&pack, r.plan(), what, f + 1, &mut rows);
        for l in &rows {
            assert!(l.id >= 1 && l.id <= sc.len(), "label id {} of {}", l.id, sc.len());
            assert!(l.x >= 0.0 && l.y >= 0.0 && l.w > 0.0 && l.h > 0.0, "{l:?}");
            assert!(l.x + l.w <= pack.width() as f64 + 1e-9, "{l:?}");
            assert!(l.y + l.h <= pack.height() as f64 + 1e-9, "{l:?}");
            assert!((0.0..=1.0).contains(&l.visibility), "{l:?}");
        }
    }
});
