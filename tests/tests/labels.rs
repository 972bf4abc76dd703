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

/// Under level of detail a label measures the polygon that was drawn: with
/// a threshold above anything a component adds (10³⁰ grey levels), the mean
/// polygon (as levels 0); with one below it (10⁻³⁰), all levels.
#[test]
fn labels_under_level_of_detail_describe_the_drawn_polygon() {
    use lanesprite_core::lod::Lod;
    let bytes =
        pack_bytes(&toy_scene(Layout::Yuv420, 64, 48, 4, 3, 7), Precision::I16).expect("pack");
    let pack = ScenePack::parse(&bytes).expect("parse");
    let sc = lanesprite::scenario::replay(&pack);
    let rows = |lab: &mut Labeller| {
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
        let mut text = Vec::new();
        for l in &out {
            l.write(&mut text).expect("write");
        }
        String::from_utf8(text).expect("utf8")
    };
    let mean = rows(&mut Labeller::new(&pack, 0));
    let full = rows(&mut Labeller::new(&pack, usize::MAX));
    assert_ne!(mean, full, "the toy's polygons do not depend on the levels");
    let high = Lod::new(1e30).unwrap();
    let low = Lod::new(1e-30).unwrap();
    let lod_high = rows(&mut Labeller::new(&pack, usize::MAX).with_lod(Some(high)));
    let lod_low = rows(&mut Labeller::new(&pack, usize::MAX).with_lod(Some(low)));
    assert_eq!(lod_high, mean, "everything dropped: the mean polygon");
    assert_eq!(lod_low, full, "nothing dropped: every level");
}
