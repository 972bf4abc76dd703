//! The labeller on the toy scene: boxes inside the frame, visibility in
//! [0, 1] and partly hidden behind the gantry, rows that read back.

use lanesprite::io::Layout;
use lanesprite::runtime::labels::{Described, Event, Label, Labeller};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_testkit::toy::toy_scene;

#[test]
fn replay_labels_have_boxes_inside_and_sane_visibility() {
    let bytes =
        pack_bytes(&toy_scene(Layout::Yuv420, 64, 48, 4, 3, 7), Precision::I16).expect("pack");
    let pack = ScenePack::parse(&bytes).expect("parse");
    let sc = lanesprite::scenario::replay(&pack);
    let mut lab = Labeller::new(&pack, usize::MAX);
    let mut out = Vec::new();
    let mut timeline = sc.timeline();
    let mut plan = FramePlan::<256>::new();
    for f in 0..sc.frames {
        let view = timeline.frame(f);
        plan.update(&pack, view.instances, f).expect("plan");
        let what = Described {
            instances: view.instances,
            ids: view.ids,
            queued: view.queued,
            engine_ids_from: sc.len(),
            road: None,
        };
        lab.frame(&pack, &plan, what, f + 1, &mut out);
    }
    assert!(!out.is_empty());
    for l in &out {
        assert!(l.x >= 0.0 && l.y >= 0.0 && l.x + l.w <= 64.0 + 1e-9 && l.y + l.h <= 48.0 + 1e-9);
        assert!((0.0..=1.0).contains(&l.visibility), "{l:?}");
        assert_eq!(l.event, Event::Moving);
        let mut s = Vec::new();
        l.write(&mut s).expect("write");
        let back = Label::parse(std::str::from_utf8(&s).expect("utf8")).expect("parse");
        assert_eq!(back.id, l.id);
    }
    // The gantry hides some vehicles partly at some frame.
    assert!(out.iter().any(|l| l.visibility < 0.9));
    assert!(out.iter().any(|l| l.visibility > 0.9));
}
