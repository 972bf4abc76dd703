//! Arbitrary text through the scenario compiler against the toy pack, then
//! a few frames of whatever compiles rendered by the core. Any error is
//! fine; a panic, an instance naming a vehicle the pack lacks, or a render
//! error is a finding.
#![no_main]

use lanesprite::scenario;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
use libfuzzer_sys::fuzz_target;

static PACK: &[u8] = include_bytes!("../../fixtures/toy/toy-yuv420.lspk");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let pack = ScenePack::parse(PACK).expect("the toy pack parses");
    let Ok(sc) = scenario::parse(text, &pack) else { return };
    let n = pack.vehicle_count() as u16;
    for i in &sc.instances {
        assert!(i.model < n && i.lane < n, "compiled instance names a missing vehicle");
    }
    let mut buf = vec![0u8; pack.layout().frame_bytes(pack.width(), pack.height())];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    // What the timeline gives a frame is what the runtime renders; the
    // compiler refused any scenario with more on their paths than drawn.
    let mut timeline = sc.timeline();
    for f in [0u64, 1, sc.frames / 2, sc.frames.saturating_sub(1), u32::MAX as u64] {
        let view = timeline.frame(f);
        for i in view.instances {
            assert!(i.model < n && i.lane < n, "instance names a missing vehicle");
        }
        render_frame(&pack, view.instances, f, &RenderOptions::default(), &mut buf, &mut scratch).expect("renders");
    }
});
