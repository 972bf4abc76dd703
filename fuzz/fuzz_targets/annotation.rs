//! Arbitrary text through the annotation reader: TOML, or one to three
//! LabelMe JSON documents (split at NUL bytes). Any result but a panic is
//! fine; whatever loads must satisfy the reader's own promises.
//!
//! Input: `[mode, text...]`: mode bit 0 selects LabelMe, bit 1 whether the
//! JSON file names carry the frame number (else it comes from imagePath).
#![no_main]

use lanesprite::annotation::{from_labelme_strs, from_toml_str, Annotations, MIN_KEYS};
use libfuzzer_sys::fuzz_target;
use std::path::{Path, PathBuf};

fn check(a: &Annotations) {
    assert!(!a.vehicles.is_empty());
    for v in &a.vehicles {
        assert!(v.keys.len() >= MIN_KEYS);
        assert!(v.keys.windows(2).all(|k| k[0].frame < k[1].frame), "sorted, distinct");
        for k in &v.keys {
            let w = k.window;
            assert!(w.iter().all(|c| c.is_finite()) && w[2] > w[0] && w[3] > w[1]);
        }
    }
    // What loaded writes back out and loads again to the same thing.
    let again = from_toml_str(&a.to_toml_string(), Path::new("again.toml")).expect("round trip");
    assert_eq!(again.vehicles.len(), a.vehicles.len());
}

fuzz_target!(|data: &[u8]| {
    let Some((&mode, rest)) = data.split_first() else {
        return;
    };
    if mode & 1 == 0 {
        let Ok(text) = std::str::from_utf8(rest) else {
            return;
        };
        if let Ok(a) = from_toml_str(text, Path::new("fuzz.toml")) {
            check(&a);
        }
    } else {
        let docs: Vec<(PathBuf, String)> = rest
            .split(|&b| b == 0)
            .take(3)
            .enumerate()
            .map(|(i, d)| {
                let name = if mode & 2 != 0 {
                    format!("frame_{i:04}.json")
                } else {
                    format!("labels-{}.json", ["a", "b", "c"][i])
                };
                (PathBuf::from(name), String::from_utf8_lossy(d).into_owned())
            })
            .collect();
        if let Ok(a) = from_labelme_strs(&docs) {
            check(&a);
        }
    }
});
