//! The sample road's traffic after 10⁵ frames, as a state hash, and the
//! windows it is drawn at, as a hash: the same on every build (the no_std demo checks the same number in
//! scripts/nostd-check.sh). Regenerate with LANESPRITE_BLESS=1 when the
//! dynamics change on purpose.

use lanesprite_traffic::{sample, Traffic};

const FILE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../fixtures/traffic/sample.hash"
);

#[test]
fn sample_traffic_hash_matches_the_fixture() {
    let road = sample::road().unwrap();
    let mut t: Traffic<'_> = Traffic::new(&road, &sample::config(1)).unwrap();
    for _ in 0..100_000 {
        t.step();
    }
    // And where it is drawn (the no_std placement, the sample's look).
    let (n, drawn) = sample::drawn_hash(&t);
    assert!(n > 10, "{n} vehicles drawn");
    let got = format!("traffic {:016x}\ndrawn {n} {drawn:016x}\n", t.state_hash());
    if std::env::var_os("LANESPRITE_BLESS").is_some() {
        std::fs::write(FILE, &got).unwrap();
    }
    let want = std::fs::read_to_string(FILE).expect("fixtures/traffic/sample.hash");
    let want: String = want
        .lines()
        .filter(|l| !l.starts_with('#'))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(got, want);
}
