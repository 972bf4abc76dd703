//! The pack's road section: written by the scene writer, read back by the
//! core exactly; absent, a pack keeps its lowest version and its bytes; corrupt, the
//! reader says what is wrong.

use lanesprite::io::Layout;
use lanesprite::scene::road::{LaneModel, RoadModel};
use lanesprite::scene::writer::Precision;
use lanesprite_core::pack::layout::header as hd;
use lanesprite_core::pack::{PackError, ScenePack};
use lanesprite_testkit::{pack_of, toy::toy_scene};

fn road() -> RoadModel {
    RoadModel {
        lane_width_m: 3.5,
        declared: false,
        homography: [[60.0, 19.2, 640.0], [0.0, 4.5, 700.0], [0.0, 0.03, 1.0]],
        focal_px: 1280.0,
        lanes: vec![
            LaneModel {
                direction: 0,
                points: vec![[-1.75, 0.0], [-1.75, 120.0]],
                observed: (10.0, 90.0),
                members: vec![0, 1],
            },
            LaneModel {
                direction: 1,
                points: vec![[1.75, 120.0], [1.5, 60.0], [1.75, 0.0]],
                observed: (0.0, 120.0),
                members: vec![2],
            },
        ],
    }
}

#[test]
fn a_road_round_trips_through_the_pack() {
    // One component: its basis reads the same in version 5's pair order and
    // the older component-major one, so the pack keeps the lowest version.
    let mut m = toy_scene(Layout::Yuv420, 64, 48, 3, 1, 1);
    let plain = pack_of(&m, Precision::I16);
    assert_eq!(
        u16::from_le_bytes([plain[4], plain[5]]),
        1,
        "no road: version 1"
    );
    assert!(ScenePack::parse(&plain).unwrap().road().is_none());
    m.road = Some(road());
    let bytes = pack_of(&m, Precision::I16);
    assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 2);
    let pack = ScenePack::parse(&bytes).unwrap();
    let r = pack.road().expect("road section");
    assert_eq!(r.lane_count(), 2);
    assert_eq!(r.lane_width(), (3.5, false));
    assert_eq!(r.focal_px(), 1280.0);
    assert_eq!(r.homography()[0], [60.0, 19.2, 640.0]);
    let l1 = r.lane(1).unwrap();
    assert_eq!(l1.direction(), 1);
    assert_eq!(l1.point_count(), 3);
    assert_eq!(l1.point(1), [1.5, 60.0]);
    assert_eq!(l1.observed(), (0.0, 120.0));
    assert_eq!((l1.member_count(), l1.member(0)), (1, 2));
    assert!(r.lane(2).is_none());
    // The rest of the pack reads the same with or without the road.
    let p0 = ScenePack::parse(&plain).unwrap();
    assert_eq!(p0.vehicle_count(), pack.vehicle_count());
}

#[test]
fn a_corrupt_road_section_is_refused_with_its_field() {
    let mut m = toy_scene(Layout::Yuv420, 64, 48, 3, 2, 1);
    let mut bad = road();
    bad.lanes[0].members = vec![7];
    m.road = Some(bad);
    assert!(
        lanesprite::scene::writer::pack_bytes(&m, Precision::I16).is_err(),
        "the writer refuses members that are not vehicles"
    );
    m.road = Some(road());
    let bytes = pack_of(&m, Precision::I16);
    let off = u32::from_le_bytes(bytes[hd::ROAD..hd::ROAD + 4].try_into().unwrap()) as usize;
    // Lane count 0, then a non-finite lane width; the CRC is fixed up so
    // the road check itself must catch them.
    for (at, value, field) in [
        (off, [0u8, 0], "road lane count"),
        (off + 6, [0xc0, 0x7f], "road lane width"),
    ] {
        let mut b = bytes.clone();
        b[at..at + 2].copy_from_slice(&value);
        fix_crc(&mut b);
        match ScenePack::parse(&b) {
            Err(PackError::Invalid { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: {other:?}"),
        }
    }
    // A road flag on a version 1 pack.
    let mut b = bytes.clone();
    b[hd::VERSION] = 1;
    fix_crc(&mut b);
    assert!(matches!(
        ScenePack::parse(&b),
        Err(PackError::Invalid {
            field: "pack flags",
            ..
        })
    ));
}

fn fix_crc(b: &mut [u8]) {
    let mut crc = lanesprite_core::checksum::Crc32::new();
    crc.update(&b[..12]);
    crc.update(&[0; 4]);
    crc.update(&b[16..]);
    let sum = crc.finish();
    b[12..16].copy_from_slice(&sum.to_le_bytes());
}
