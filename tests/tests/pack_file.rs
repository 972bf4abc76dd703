//! A pack file as `render` reads it: a large one goes into the
//! huge-page-advised mapping (Linux), byte for byte, and parses.

use lanesprite::io::{read_pack, HUGE_PAGE_MIN};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_testkit::benchscene::{bench_model, BenchSize};

#[test]
fn a_large_pack_is_mapped_byte_for_byte() {
    let bytes = pack_bytes(&bench_model(BenchSize::Pal), Precision::I16).expect("pack");
    assert!(bytes.len() as u64 >= HUGE_PAGE_MIN, "{} bytes", bytes.len());
    let dir = tempfile::tempdir().expect("tempdir");
    let p = dir.path().join("pal.lspk");
    std::fs::write(&p, &bytes).expect("write");
    let read = read_pack(&p).expect("valid pack");
    assert_eq!(read.is_mapped(), cfg!(target_os = "linux"));
    assert!(*read == bytes[..]);
    let pack = ScenePack::parse(&read).expect("parses");
    assert_eq!(
        pack.vehicle_count(),
        ScenePack::parse(&bytes).unwrap().vehicle_count()
    );
}
