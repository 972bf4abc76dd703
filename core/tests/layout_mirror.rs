//! The Python mirror of the pack layout, `scripts/pack_layout.py`, is
//! generated from `lanesprite_core::pack::layout::ALL`; this test fails when
//! it differs (a layout constant changed without the mirror). Regenerate
//! with `LANESPRITE_BLESS=1 cargo test -p lanesprite-core --test
//! layout_mirror`. `tests/bad-input/make.py` reads its offsets from there.

use lanesprite_core::pack::layout::ALL;
use std::path::Path;

/// The mirror's text: one `GROUP_NAME = value` line per constant.
fn mirror() -> String {
    let mut s = String::from(
        "# Generated from core/src/pack/layout.rs (lanesprite_core::pack::layout::ALL)\n\
         # by core/tests/layout_mirror.rs, which checks it; do not edit. Regenerate:\n\
         #   LANESPRITE_BLESS=1 cargo test -p lanesprite-core --test layout_mirror\n\
         \"\"\"Byte offsets and sizes of the scene pack format, version 1: GROUP_NAME\n\
         here is lanesprite_core::pack::layout::group::NAME (header offsets from the\n\
         start of the pack, table and vehicle offsets from their entry or record,\n\
         rational offsets from one trajectory coordinate).\"\"\"\n\n",
    );
    for (group, name, value) in ALL {
        s.push_str(&format!("{}_{} = {}\n", group.to_uppercase(), name, value));
    }
    s
}

#[test]
fn the_python_mirror_has_the_cores_values() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scripts/pack_layout.py");
    let want = mirror();
    if std::env::var_os("LANESPRITE_BLESS").is_some() {
        std::fs::write(&path, &want).expect("write the mirror");
    }
    let got = std::fs::read_to_string(&path).expect("scripts/pack_layout.py");
    assert!(
        got == want,
        "scripts/pack_layout.py differs from lanesprite_core::pack::layout; \
         regenerate it with LANESPRITE_BLESS=1 cargo test -p lanesprite-core --test layout_mirror"
    );
}

#[test]
fn the_bad_input_generator_names_its_offsets() {
    // make.py patches packs through the mirror's names, not raw numbers.
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/bad-input/make.py");
    let text = std::fs::read_to_string(&path).expect("make.py");
    assert!(
        text.contains("import pack_layout as L"),
        "make.py imports the mirror"
    );
    for line in text.lines().filter(|l| l.contains("patched(")) {
        if line.trim_start().starts_with("def ") {
            continue;
        }
        assert!(line.contains("L."), "a raw offset in make.py: {line}");
    }
}
