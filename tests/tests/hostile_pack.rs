//! A corrupt or hostile pack is an `Err`, never a panic: truncation at every
//! byte, every single flipped byte (with the checksum left stale and with it
//! recomputed, so the field checks are reached), absurd sizes and offsets.

use lanesprite::io::Layout;
use lanesprite::scene::writer::Precision;
use lanesprite_core::checksum::crc32;
use lanesprite_core::pack::layout::{header as hd, table as tb, vehicle as vh};
use lanesprite_core::pack::{PackError, ScenePack};
use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
use lanesprite_testkit::toy::toy_scene;
use lanesprite_testkit::{pack_of, replay};

/// A small toy pack with every optional section: an exposure track and one
/// vehicle's window corrections.
fn small_pack() -> Vec<u8> {
    let mut m = toy_scene(Layout::Yuv420, 16, 12, 2, 2, 3);
    m.source_frames = 12;
    m.exposure = (0..12).map(|f| 0.9 + 0.02 * f as f32).collect();
    let v = &mut m.vehicles[0];
    v.corrections = (0..v.coeffs.len())
        .map(|f| [0.5, -0.25, (f % 3) as f32, 1.0])
        .collect();
    pack_of(&m, Precision::I16)
}

fn reseal(bytes: &mut [u8]) {
    bytes[hd::CRC..hd::CRC + 4].fill(0);
    let c = crc32(bytes);
    bytes[hd::CRC..hd::CRC + 4].copy_from_slice(&c.to_le_bytes());
}

/// Parse, and render one frame of whatever parses.
fn exercise(bytes: &[u8]) -> Result<(), PackError> {
    let pack = ScenePack::parse(bytes)?;
    let inst = replay(&pack);
    let mut buf = vec![0u8; pack.layout().frame_bytes(pack.width(), pack.height())];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    for f in [0, 7, 30] {
        render_frame(
            &pack,
            &inst,
            f,
            &RenderOptions::default(),
            &mut buf,
            &mut scratch,
        )
        .expect("valid pack renders");
    }
    Ok(())
}

/// A negative exposure gain, an exposure offset without its flag, and an
/// unknown vehicle flag are refused, checksum or not.
#[test]
fn new_fields_are_checked() {
    let bytes = small_pack();
    let pack = ScenePack::parse(&bytes).unwrap();
    assert!(pack.exposure(0).is_some() && pack.vehicle(0).unwrap().has_corrections());
    let exp =
        u32::from_le_bytes(bytes[hd::EXPOSURE..hd::EXPOSURE + 4].try_into().unwrap()) as usize;
    let mut neg = bytes.clone();
    neg[exp + 3] = 0x80;
    reseal(&mut neg);
    assert!(matches!(
        ScenePack::parse(&neg),
        Err(PackError::Invalid {
            field: "exposure gain",
            value: 1
        })
    ));
    let mut unflagged = bytes.clone();
    unflagged[hd::FLAGS] &= !lanesprite_core::pack::FLAG_EXPOSURE;
    reseal(&mut unflagged);
    assert!(matches!(
        ScenePack::parse(&unflagged),
        Err(PackError::Invalid {
            field: "exposure offset",
            ..
        })
    ));
    let table = u32::from_le_bytes(bytes[hd::TABLE..hd::TABLE + 4].try_into().unwrap()) as usize;
    let rec = table + tb::RECORD;
    let rec = u32::from_le_bytes(bytes[rec..rec + 4].try_into().unwrap()) as usize;
    // A flag no version defines, and the pyramid flag in a version-3 pack.
    let mut unknown = bytes.clone();
    unknown[rec + vh::FLAGS] |= 16;
    reseal(&mut unknown);
    let mut early = bytes.clone();
    early[rec + vh::FLAGS] |= 8;
    early[hd::VERSION..hd::VERSION + 2].copy_from_slice(&3u16.to_le_bytes());
    reseal(&mut early);
    for flag in [unknown, early] {
        assert!(matches!(
            ScenePack::parse(&flag),
            Err(PackError::Invalid {
                field: "vehicle flags",
                ..
            })
        ));
    }
    // Corrections flagged off: the record is 8 bytes a track frame too long.
    let mut off = bytes.clone();
    off[rec + vh::FLAGS] &= !(lanesprite_core::pack::VFLAG_CORRECTIONS as u8);
    reseal(&mut off);
    assert!(matches!(
        ScenePack::parse(&off),
        Err(PackError::Truncated {
            section: "vehicle arrays",
            ..
        })
    ));
}

#[test]
fn the_small_pack_is_valid() {
    let bytes = small_pack();
    assert!(
        bytes.len() < 8192,
        "keep the exhaustive tests quick: {} bytes",
        bytes.len()
    );
    exercise(&bytes).unwrap();
}

#[test]
fn truncation_at_every_offset_is_an_error() {
    let bytes = small_pack();
    for n in 0..bytes.len() {
        assert!(
            ScenePack::parse(&bytes[..n]).is_err(),
            "truncated to {n} bytes parsed"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        ScenePack::parse(&longer),
        Err(PackError::Length { .. })
    ));
}

#[test]
fn every_flipped_byte_is_caught_by_the_checksum() {
    let bytes = small_pack();
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0x5A;
        assert!(ScenePack::parse(&b).is_err(), "flip at {i} parsed");
    }
}

#[test]
fn every_flipped_byte_with_a_valid_checksum_parses_or_errs_without_panic() {
    let bytes = small_pack();
    let (mut ok, mut err) = (0, 0);
    for i in 0..bytes.len() {
        for mask in [0x01u8, 0x80, 0xFF] {
            let mut b = bytes.clone();
            b[i] ^= mask;
            reseal(&mut b);
            match exercise(&b) {
                Ok(()) => ok += 1,
                Err(_) => err += 1,
            }
        }
    }
    println!("resealed flips: {ok} parsed and rendered, {err} rejected");
    assert!(err > 0 && ok > 0);
}

#[test]
fn absurd_fields_are_named() {
    let bytes = small_pack();
    let set = |off: usize, v: &[u8]| {
        let mut b = bytes.clone();
        b[off..off + v.len()].copy_from_slice(v);
        reseal(&mut b);
        ScenePack::parse(&b).unwrap_err()
    };
    assert_eq!(set(0, b"XXXX"), PackError::BadMagic);
    assert_eq!(set(4, &9u16.to_le_bytes()), PackError::Version(9));
    assert!(matches!(
        set(16, &60000u16.to_le_bytes()),
        PackError::TooLarge {
            what: "frame width",
            ..
        }
    ));
    assert!(matches!(
        set(16, &0u16.to_le_bytes()),
        PackError::Invalid {
            field: "frame width",
            ..
        }
    ));
    assert!(matches!(
        set(20, &[7]),
        PackError::Invalid {
            field: "layout",
            ..
        }
    ));
    assert!(matches!(
        set(36, &u32::MAX.to_le_bytes()),
        PackError::Truncated {
            section: "background",
            ..
        }
    ));
    assert!(matches!(
        set(44, &u32::MAX.to_le_bytes()),
        PackError::Truncated {
            section: "vehicle table",
            ..
        }
    ));
    assert!(matches!(
        set(22, &60000u16.to_le_bytes()),
        PackError::TooLarge {
            what: "vehicle count",
            ..
        }
    ));
    // The first vehicle record: absurd common size and component count.
    let table = u32::from_le_bytes(bytes[hd::TABLE..hd::TABLE + 4].try_into().unwrap()) as usize;
    let rec = table + tb::RECORD;
    let rec = u32::from_le_bytes(bytes[rec..rec + 4].try_into().unwrap()) as usize;
    assert!(matches!(
        set(rec + 24, &u16::MAX.to_le_bytes()),
        PackError::TooLarge {
            what: "common width",
            ..
        }
    ));
    assert!(matches!(
        set(rec + 30, &999u16.to_le_bytes()),
        PackError::TooLarge {
            what: "component count",
            ..
        }
    ));
    assert!(matches!(
        set(rec + 28, &2u16.to_le_bytes()),
        PackError::Invalid {
            field: "polygon vertex count",
            ..
        }
    ));
    assert!(matches!(
        set(rec + 108, &u32::MAX.to_le_bytes()),
        PackError::TooLarge {
            what: "track length",
            ..
        }
    ));
    // A trajectory whose pole sits on the path: r = -1/10 per frame, path 0..59.
    let r = (-(1i64 << 30) / 10) as i32;
    assert!(matches!(
        set(rec + 48, &r.to_le_bytes()),
        PackError::PoleInPath {
            vehicle: 0,
            coord: 0
        }
    ));
    // Every error has a one-line message.
    let e = set(0, b"XXXX").to_string();
    assert!(!e.is_empty() && !e.contains('\n'));
}

/// The work of compiling the stock normal.toml, and rendering its frames'
/// instances, on a pack of one lane whose path starts at frame `-lead`
/// (the vehicle drives right at one pixel a frame, so the lane's vehicles
/// grow with its path: the lane starts one path length early).
fn normal_toml_work(lead: i64) -> lanesprite::scenario::cost::Work {
    use lanesprite::scenario::{self, cost};
    let mut m = toy_scene(Layout::Yuv420, 64, 48, 1, 2, 5);
    for (i, v) in m.vehicles.iter_mut().enumerate() {
        let (x0, y0) = (10.0, 4.0 + 14.0 * i as f64);
        // Corner c at time t: (traj[c][1] + traj[c][0] t) / (1 + traj[c][2] t).
        v.traj = [
            [1.0, x0, 0.0],
            [0.0, y0, 0.0],
            [1.0, x0 + 10.0, 0.0],
            [0.0, y0 + 8.0, 0.0],
        ];
        v.path.0 = -lead;
    }
    let bytes = pack_of(&m, Precision::I16);
    let pack = ScenePack::parse(&bytes).expect("a pack with long paths is valid");
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fixtures/scenarios/normal.toml"),
    )
    .unwrap();
    let before = cost::so_far();
    let sc = scenario::parse(&text, &pack).expect("normal.toml compiles");
    // Frames through the timeline too: what a render walks.
    let mut timeline = sc.timeline();
    for f in 0..sc.frames {
        timeline.frame(f);
    }
    cost::so_far().since(before)
}

/// A pack whose paths start at frame −5000 made the stock normal.toml
/// compile for 12 s: the lane geometry (a window per path frame) was
/// recomputed for every generated vehicle, and a lane's vehicles grow with
/// its path, so the work was quadratic in path length. Counted, not timed:
/// doubling the paths at most doubles the work (below the lane geometry's
/// sampling cap, where quadratic work would show as four times).
#[test]
fn long_paths_compile_in_work_linear_in_their_length() {
    use lanesprite::scenario::lanes::VISIBLE_SAMPLES;
    let leads = [1000, 2000, 4000];
    assert!(leads.iter().all(|&l| l < VISIBLE_SAMPLES as i64));
    let works = leads.map(normal_toml_work);
    for pair in works.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        assert!(
            b.headways as f64 > 1.5 * a.headways as f64,
            "a lane's vehicles grow with its path: {a:?} -> {b:?}"
        );
        assert!(
            b.total() as f64 <= 2.2 * a.total() as f64,
            "paths twice as long cost {:.2}x the work ({a:?} -> {b:?}): not linear",
            b.total() as f64 / a.total() as f64
        );
    }
    // And the stock case itself.
    let w = normal_toml_work(5000);
    assert!(w.total() <= 2 * works[2].total(), "{w:?}");
}
