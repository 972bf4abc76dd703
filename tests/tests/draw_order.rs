//! The renderer's execution order (`FramePlan::in_exec_order`): every
//! instance once; back to front wherever two clips meet; one model's
//! instances together where they do not, so the frame is the same bytes
//! as drawn back to front (`RenderOptions::group_models`).

use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::{FramePlan, InstancePlan};
use lanesprite_core::render::RenderOptions;
use lanesprite_core::resample::Resample;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize};
use lanesprite_testkit::*;

fn meet(a: &InstancePlan, b: &InstancePlan) -> bool {
    (0..3).any(|p| {
        let (c, d) = (a.clip(p), b.clip(p));
        c.x0.max(d.x0) < c.x1.min(d.x1) && c.y0.max(d.y0) < c.y1.min(d.y1)
    })
}

fn switches<'a>(models: impl Iterator<Item = &'a InstancePlan>) -> usize {
    let m: Vec<u16> = models.map(|ip| ip.model()).collect();
    m.windows(2).filter(|w| w[0] != w[1]).count()
}

#[test]
fn execution_keeps_depth_where_clips_meet_and_groups_models() {
    for size in [BenchSize::Pal, BenchSize::Hd1080] {
        let bytes = pack_of(&bench_model(size), Precision::I8);
        let pack = ScenePack::parse(&bytes).unwrap();
        let inst = bench_instances(50);
        let (mut depth_sw, mut exec_sw) = (0, 0);
        for f in [0u64, 17, 40, 59] {
            let plan: FramePlan = FramePlan::of(&pack, &inst, f).unwrap();
            let depth: Vec<&InstancePlan> = plan.in_draw_order().collect();
            let exec: Vec<(usize, &InstancePlan)> = plan.in_exec_order().collect();
            assert_eq!(exec.len(), depth.len());
            let mut seen = vec![false; depth.len()];
            for &(d, ip) in &exec {
                assert!(!seen[d], "{size:?} frame {f}: {d} twice");
                seen[d] = true;
                assert!(std::ptr::eq(ip, depth[d]));
            }
            // Where two clips meet, the farther is drawn first.
            let mut when = vec![0; depth.len()];
            for (t, &(d, _)) in exec.iter().enumerate() {
                when[d] = t;
            }
            for a in 0..depth.len() {
                for b in a + 1..depth.len() {
                    if meet(depth[a], depth[b]) {
                        assert!(when[a] < when[b], "{size:?} frame {f}: {a} after {b}");
                    }
                }
            }
            depth_sw += switches(depth.iter().copied());
            exec_sw += switches(exec.iter().map(|&(_, ip)| ip));
        }
        println!("{size:?}: model switches back to front {depth_sw}, executed {exec_sw}");
        assert!(
            exec_sw < depth_sw,
            "{size:?}: {exec_sw} switches, {depth_sw} back to front"
        );
    }
}

#[test]
fn grouped_frames_are_the_back_to_front_bytes() {
    let bytes = pack_of(&bench_model(BenchSize::Pal), Precision::I16);
    let pack = ScenePack::parse(&bytes).unwrap();
    let inst = bench_instances(50);
    for (resample, band) in [(Resample::Bilinear, pack.height()), (Resample::Bicubic, 16)] {
        let on = RenderOptions {
            levels: 20,
            resample,
            ..Default::default()
        };
        let off = RenderOptions {
            group_models: false,
            ..on
        };
        for f in [0, 31, 59] {
            let a = render_core(&pack, &inst, f, &on, band);
            assert!(
                a == render_core(&pack, &inst, f, &off, band),
                "{resample:?} band {band} frame {f}"
            );
        }
    }
}
