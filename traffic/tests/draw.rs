//! The engine's placement in the picture (`draw::window`) on the sample
//! road: the body anchor on the footprint's image point nearest the camera,
//! the window at the road's scale there, and nothing drawn beyond the
//! observed scales' extension or the lane's drawn extent.

use lanesprite_traffic::draw::{across_scale, window, Look};
use lanesprite_traffic::view::place;
use lanesprite_traffic::{sample, Traffic};

#[test]
fn windows_follow_the_road_and_stop_where_they_stop_being_plausible() {
    let road = sample::road().unwrap();
    let mut t: Traffic<'_> = Traffic::new(&road, &sample::config(3)).unwrap();
    for _ in 0..3000 {
        t.step();
    }
    let h = *road.homography();
    let look = Look {
        anchor: [0.5, 1.0],
        seen: &sample::SEEN,
    };
    // Only the middle scale observed: drawn within 20/1.25 .. 20·1.25 px/m.
    let narrow = Look {
        anchor: [0.5, 1.0],
        seen: &sample::SEEN[1..2],
    };
    let (mut drawn, mut narrow_drawn, mut refused) = (0, 0, 0);
    for v in t.vehicles() {
        let pl = place(&t, v);
        let len = road.lanes()[v.lane as usize].length().m();
        let (f, r) = (h.to_image(pl.front).unwrap(), h.to_image(pl.rear).unwrap());
        let (near, near_road) = if f[1] >= r[1] {
            (f, pl.front)
        } else {
            (r, pl.rear)
        };
        let k = across_scale(&h, near_road).unwrap();
        match window(&h, &pl, &look, (0.0, len), 1.25) {
            Some(d) => {
                drawn += 1;
                // Bottom centre on the nearer bumper.
                assert!((d.x0 + 0.5 * d.w - near[0] as f64).abs() < 1e-3);
                assert!((d.y0 + d.h - near[1] as f64).abs() < 1e-3);
                // The nearest observed scale, scaled to the road's: 2.4 m
                // across at k px/m.
                assert!((d.w / k - 2.4).abs() < 1e-6, "{} px at {k} px/m", d.w);
                let want = sample::SEEN
                    .iter()
                    .min_by(|a, b| (a.scale - k).abs().total_cmp(&(b.scale - k).abs()))
                    .unwrap()
                    .frame;
                assert_eq!(d.frame, want);
            }
            None => assert!(!(6.0 / 1.25..=60.0 * 1.25).contains(&k), "{k} px/m refused"),
        }
        match window(&h, &pl, &narrow, (0.0, len), 1.25) {
            Some(_) => {
                narrow_drawn += 1;
                assert!((16.0..=25.0).contains(&k), "{k} px/m drawn");
            }
            None => refused += 1,
        }
        // Outside the drawn extent: never.
        let s = pl.s_m;
        assert!(window(&h, &pl, &look, (s + 0.1, len + 1.0), 1.25).is_none());
        assert!(window(&h, &pl, &look, (0.0, s - 0.1), 1.25).is_none());
    }
    eprintln!("{drawn} drawn, {narrow_drawn} with one observed scale, {refused} refused");
    assert!(drawn > 10 && narrow_drawn > 0 && refused > 0);
}
