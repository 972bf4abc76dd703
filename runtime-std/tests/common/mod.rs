//! Helpers of the CLI tests: the built binary, the toy pack, the examples.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `lanesprite` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_lanesprite"))
}

/// The repository's fixtures folder.
pub fn fixtures() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../fixtures")
}

/// The toy scene pack.
pub fn toy_pack() -> PathBuf {
    fixtures().join("toy/toy-yuv420.lspk")
}

/// An example scenario file.
pub fn example(name: &str) -> PathBuf {
    fixtures().join(format!("scenarios/{name}.toml"))
}

/// Runs `lanesprite render` on the toy pack with `args`.
pub fn render(args: &[&str]) -> Output {
    let mut c = bin();
    c.arg("render")
        .arg("--scene")
        .arg(toy_pack())
        .arg("--quiet");
    c.args(args);
    c.output().expect("run lanesprite")
}

/// Stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Whether a program runs (`prog -version`).
pub fn have(prog: &str) -> bool {
    Command::new(prog)
        .arg("-version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Frames in a Y4M file, read with the library's reader.
pub fn y4m_frames(p: &Path) -> usize {
    let mut src = lanesprite::io::open(p).expect("open y4m");
    let mut n = 0;
    while src.next_frame().expect("frame").is_some() {
        n += 1;
    }
    n
}

/// Asserts a failed run: status 2, one stderr line containing every `want`, no panic.
pub fn assert_bad(o: &Output, want: &[&str]) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(2), "status of: {e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e:?}");
    for w in want {
        assert!(e.contains(w), "{e:?} should contain {w:?}");
    }
    assert!(!e.contains("panic") && !e.contains("internal error"), "{e}");
}

/// Width, height and length of [`block_clip`].
pub const BLOCK_CLIP: (usize, usize, usize) = (48, 32, 24);

/// A grey mono Y4M clip with a bright 8×6 block moving right and down, 1 px
/// a frame (down every other frame), written to `dir/name`.
pub fn block_clip(dir: &Path, name: &str) -> PathBuf {
    let (w, h, frames) = BLOCK_CLIP;
    let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 Cmono\n").into_bytes();
    for f in 0..frames {
        y4m.extend_from_slice(b"FRAME\n");
        for y in 0..h {
            for x in 0..w {
                let inside = (4 + f..12 + f).contains(&x) && (4 + f / 2..10 + f / 2).contains(&y);
                y4m.push(if inside {
                    220
                } else {
                    60 + ((x * 7 + y * 3) % 11) as u8
                });
            }
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, y4m).unwrap();
    p
}
