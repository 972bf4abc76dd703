//! `lanesprite analyze` and `inspect` through the binary: a tiny clip made
//! here, good and bad annotations, broken videos. Bad input exits 2 with one
//! line naming the file, and leaves no pack behind.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

const W: usize = common::BLOCK_CLIP.0;
const H: usize = common::BLOCK_CLIP.1;
const FRAMES: usize = common::BLOCK_CLIP.2;

fn clip(dir: &Path) -> PathBuf {
    common::block_clip(dir, "clip.y4m")
}

fn key(frame: usize) -> String {
    let (x, y) = (3.0 + frame as f64, 3.0 + (frame / 2) as f64);
    format!(
        "{{ frame = {frame}, window = [{x}, {y}, {}, {}], mask = [[{}, {}], [{}, {}], [{}, {}], [{}, {}]] }}",
        x + 10.0,
        y + 8.0,
        x + 1.0,
        y + 1.0,
        x + 9.0,
        y + 1.0,
        x + 9.0,
        y + 7.0,
        x + 1.0,
        y + 7.0
    )
}

fn annotations(dir: &Path, keys: &[String]) -> PathBuf {
    let p = dir.join("cars.toml");
    std::fs::write(
        &p,
        format!(
            "[[vehicle]]\nname = \"block\"\nkeys = [\n  {},\n]\n",
            keys.join(",\n  ")
        ),
    )
    .unwrap();
    p
}

fn lanesprite(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lanesprite"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn analyze(video: &Path, ann: &Path, out: &Path) -> (i32, String, String) {
    lanesprite(&[
        "analyze",
        "-i",
        video.to_str().unwrap(),
        "-a",
        ann.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ])
}

/// Exit 2, a single stderr line naming `file` and containing `fault`, no pack.
fn assert_bad(r: (i32, String, String), file: &str, fault: &str, out: &Path) {
    let (code, _, err) = r;
    assert_eq!(code, 2, "stderr: {err}");
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("lanesprite:"))
        .collect();
    assert_eq!(lines.len(), 1, "one error line: {err}");
    assert!(
        lines[0].contains(file) && lines[0].contains(fault),
        "{:?} should name {file} and {fault}",
        lines[0]
    );
    assert!(!err.contains("panicked"), "{err}");
    assert!(!out.exists(), "no pack left behind");
}

#[test]
fn analyze_then_inspect_a_tiny_clip() {
    let d = tempfile::tempdir().unwrap();
    let video = clip(d.path());
    let ann = annotations(d.path(), &[key(2), key(10), key(18)]);
    let out = d.path().join("scene.lspk");
    let (code, stdout, err) = analyze(&video, &ann, &out);
    assert_eq!(code, 0, "{err}");
    assert!(
        stdout.contains("block"),
        "summary lists the vehicle: {stdout}"
    );
    let bytes = std::fs::read(&out).unwrap();
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).unwrap();
    assert_eq!(
        (pack.width(), pack.height(), pack.vehicle_count()),
        (W, H, 1)
    );
    assert_eq!(pack.source_frames() as usize, FRAMES);
    let insp = d.path().join("inspect");
    let (code, _, err) = lanesprite(&[
        "inspect",
        "-s",
        out.to_str().unwrap(),
        "-o",
        insp.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    for f in [
        "background.png",
        "paths.png",
        "block-sprite.png",
        "block-levels.png",
    ] {
        assert!(insp.join(f).exists(), "{f}");
    }
}

#[test]
fn key_frames_past_the_end() {
    let d = tempfile::tempdir().unwrap();
    let ann = annotations(d.path(), &[key(2), key(10), key(40)]);
    let out = d.path().join("scene.lspk");
    assert_bad(
        analyze(&clip(d.path()), &ann, &out),
        "cars.toml",
        "40",
        &out,
    );
}

#[test]
fn window_outside_the_frame() {
    let d = tempfile::tempdir().unwrap();
    let far = "{ frame = 5, window = [200, 200, 220, 220] }".to_string();
    let ann = annotations(d.path(), &[key(2), far, key(18)]);
    let out = d.path().join("scene.lspk");
    assert_bad(
        analyze(&clip(d.path()), &ann, &out),
        "cars.toml",
        "outside",
        &out,
    );
}

#[test]
fn fewer_than_three_keys() {
    let d = tempfile::tempdir().unwrap();
    let ann = annotations(d.path(), &[key(2), key(10)]);
    let out = d.path().join("scene.lspk");
    assert_bad(
        analyze(&clip(d.path()), &ann, &out),
        "cars.toml:",
        "2 keys",
        &out,
    );
}

#[test]
fn unreadable_and_truncated_videos() {
    let d = tempfile::tempdir().unwrap();
    let ann = annotations(d.path(), &[key(2), key(10), key(18)]);
    let out = d.path().join("scene.lspk");
    let junk = d.path().join("junk.y4m");
    std::fs::write(&junk, b"this is not a video").unwrap();
    assert_bad(analyze(&junk, &ann, &out), "junk.y4m", "", &out);
    let video = clip(d.path());
    let bytes = std::fs::read(&video).unwrap();
    let cut = d.path().join("cut.y4m");
    std::fs::write(&cut, &bytes[..bytes.len() - 100]).unwrap();
    assert_bad(analyze(&cut, &ann, &out), "cut.y4m", "truncated", &out);
    let missing = d.path().join("missing.y4m");
    assert_bad(analyze(&missing, &ann, &out), "missing.y4m", "", &out);
}

#[test]
fn a_failed_run_keeps_the_previous_pack() {
    let d = tempfile::tempdir().unwrap();
    let video = clip(d.path());
    let out = d.path().join("scene.lspk");
    let good = annotations(d.path(), &[key(2), key(10), key(18)]);
    assert_eq!(analyze(&video, &good, &out).0, 0);
    let before = std::fs::read(&out).unwrap();
    let bad = annotations(d.path(), &[key(2), key(10)]);
    assert_eq!(analyze(&video, &bad, &out).0, 2);
    assert_eq!(
        std::fs::read(&out).unwrap(),
        before,
        "the old pack is untouched"
    );
    let leftovers: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert!(
        leftovers
            .iter()
            .all(|n| !n.to_string_lossy().contains(".tmp")),
        "{leftovers:?}"
    );
}

#[test]
fn corrupt_pack_for_inspect() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("bad.lspk");
    std::fs::write(&p, b"LSPK\x01\x00garbage").unwrap();
    let (code, _, err) = lanesprite(&[
        "inspect",
        "-s",
        p.to_str().unwrap(),
        "-o",
        d.path().join("o").to_str().unwrap(),
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("bad.lspk") && err.lines().count() == 1,
        "{err}"
    );
}

#[test]
fn a_closed_stdout_is_not_a_crash() {
    let d = tempfile::tempdir().unwrap();
    let video = clip(d.path());
    let ann = annotations(d.path(), &[key(2), key(10), key(18)]);
    let out = d.path().join("scene.lspk");
    let mut child = Command::new(env!("CARGO_BIN_EXE_lanesprite"))
        .args([
            "analyze",
            "-i",
            video.to_str().unwrap(),
            "-a",
            ann.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take()); // the reader goes away before the summary
    let res = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&res.stderr);
    assert_eq!(res.status.code(), Some(0), "{err}");
    assert!(
        !err.contains("internal error") && !err.contains("panicked"),
        "{err}"
    );
    assert!(out.exists(), "the pack is written all the same");
}
