//! `unsafe` appears nowhere in the core (which forbids it) nor in the
//! runtime's sources. Allowed elsewhere, with SAFETY comments: the counting
//! allocator of `tests/tests/no_alloc.rs`, the bare-metal `nostd-demo/`, and
//! (when it lands) a V4L2 binding layer, to be listed in `ALLOWED`.

use std::path::{Path, PathBuf};

/// Files under the scanned trees where `unsafe` is allowed (none today).
const ALLOWED: &[&str] = &[];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Lines (1-based) with the word `unsafe` outside `//` comments.
fn unsafe_lines(text: &str) -> Vec<usize> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| {
            let code = l.split("//").next().unwrap_or("");
            code.match_indices("unsafe").any(|(i, _)| {
                let before = code[..i].chars().next_back();
                let after = code[i + 6..].chars().next();
                let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
                !word(before) && !word(after)
            })
        })
        .map(|(i, _)| i + 1)
        .collect()
}

#[test]
fn the_scanner_sees_unsafe() {
    assert_eq!(
        unsafe_lines("fn a() {}\nunsafe { x() }\n// unsafe\n#![forbid(unsafe_code)]\n"),
        [2]
    );
    assert_eq!(unsafe_lines("pub unsafe fn f();"), [1]);
}

#[test]
fn no_unsafe_in_core_or_runtime_sources() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut files = Vec::new();
    for dir in ["core/src", "runtime-std/src"] {
        rust_files(&root.join(dir), &mut files);
    }
    assert!(files.len() > 20, "scanned {} files", files.len());
    let mut found = Vec::new();
    for f in &files {
        let rel = f
            .strip_prefix(&root)
            .unwrap()
            .to_string_lossy()
            .replace('\\', "/");
        if ALLOWED.contains(&rel.as_str()) {
            continue;
        }
        for line in unsafe_lines(&std::fs::read_to_string(f).unwrap()) {
            found.push(format!("{rel}:{line}"));
        }
    }
    assert!(
        found.is_empty(),
        "unsafe outside the allowed files: {found:?}"
    );
    let lib = std::fs::read_to_string(root.join("core/src/lib.rs")).unwrap();
    assert!(
        lib.contains("#![forbid(unsafe_code)]"),
        "the core forbids unsafe"
    );
}
