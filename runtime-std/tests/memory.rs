//! Out of memory is a clean failure: an analysis under `ulimit -v` either
//! finishes or exits with status 1 and one line saying which buffer could
//! not be had — never an abort, never a pack or a temporary left behind.
//! A 720p clip (which needs under 80 MB), and a 4096x2304 one whose median,
//! occlusion statistics and crops each fail to fit somewhere between 100
//! and 300 MB.

mod common;
use common::*;
use std::path::Path;
use std::process::Command;

/// A `w`x`h` clip of `frames` frames (4:2:0, or mono when `mono`): a
/// bright 120x80 block moving 10 px right and 5 px down a frame over a
/// textured grey road.
fn clip(dir: &Path, w: usize, h: usize, frames: usize, mono: bool) -> std::path::PathBuf {
    let c = if mono { "mono" } else { "420jpeg" };
    let mut y4m = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C{c}\n").into_bytes();
    for f in 0..frames {
        y4m.extend_from_slice(b"FRAME\n");
        let (bx, by) = (100 + 10 * f, 100 + 5 * f);
        for y in 0..h {
            for x in 0..w {
                let inside = (bx..bx + 120).contains(&x) && (by..by + 80).contains(&y);
                y4m.push(if inside {
                    220
                } else {
                    60 + ((x * 7 + y * 3) % 11) as u8
                });
            }
        }
        if !mono {
            y4m.extend(std::iter::repeat_n(128u8, 2 * (w / 2) * (h / 2)));
        }
    }
    let p = dir.join(format!("{w}x{h}.y4m"));
    std::fs::write(&p, y4m).unwrap();
    p
}

/// Runs the analysis of `clip` (keys at `frames`) under each of `limits`
/// (KiB of address space); returns the exit statuses.
fn under_limits(d: &Path, clip: &Path, frames: [usize; 3], limits: &[u64]) -> Vec<Option<i32>> {
    let key = |f: usize| {
        let (x, y) = (100 + 10 * f, 100 + 5 * f);
        format!(
            "{{ frame = {f}, window = [{x}, {y}, {}, {}] }}",
            x + 120,
            y + 80
        )
    };
    let ann = d.join("keys.toml");
    std::fs::write(
        &ann,
        format!(
            "[[vehicle]]\nname = \"block\"\nkeys = [{}, {}, {}]\n",
            key(frames[0]),
            key(frames[1]),
            key(frames[2])
        ),
    )
    .unwrap();
    let pack = d.join("out.lspk");
    let mut outcomes = Vec::new();
    for &kib in limits {
        let (code, err) = limited(
            kib,
            &format!(
                "analyze -i {} -a {} -o {}",
                clip.display(),
                ann.display(),
                pack.display()
            ),
        );
        match code {
            Some(0) => assert!(pack.exists(), "{kib}: {err}"),
            Some(1) => {
                assert_eq!(err.trim_end().lines().count(), 1, "{kib}: {err}");
                assert!(err.contains("out of memory: "), "{kib}: {err}");
                assert!(!pack.exists(), "{kib}");
            }
            other => panic!("ulimit -v {kib}: status {other:?} (an abort?): {err}"),
        }
        let left: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".lanesprite-"))
            .collect();
        assert!(left.is_empty(), "{kib}: {left:?}");
        outcomes.push(code);
        let _ = std::fs::remove_file(&pack);
    }
    println!("{limits:?} KiB: {outcomes:?}");
    outcomes
}

#[test]
fn a_720p_analysis_under_ulimit_v_finishes_or_fails_cleanly() {
    let d = tempfile::tempdir().unwrap();
    let clip = clip(d.path(), 1280, 720, 40, false);
    let got = under_limits(
        d.path(),
        &clip,
        [5, 20, 35],
        &[80_000, 120_000, 200_000, 300_000],
    );
    // 300 MB is plenty for 40 frames of 720p.
    assert_eq!(got.last(), Some(&Some(0)), "{got:?}");
}

#[test]
fn a_4k_analysis_out_of_memory_fails_cleanly_at_every_step() {
    let d = tempfile::tempdir().unwrap();
    let clip = clip(d.path(), 4096, 2304, 8, true);
    // 210 MB aborted in the occlusion map's contrast frame and 280 MB in
    // the exposure meter's per-frame sample list, both infallible then.
    let limits = [
        100_000, 150_000, 200_000, 210_000, 230_000, 250_000, 260_000, 280_000, 300_000, 600_000,
    ];
    let got = under_limits(d.path(), &clip, [1, 4, 7], &limits);
    assert_eq!(
        got.first(),
        Some(&Some(1)),
        "100 MB cannot hold it: {got:?}"
    );
    assert_eq!(got.last(), Some(&Some(0)), "600 MB can: {got:?}");
}

/// Runs `lanesprite ARGS` under `ulimit -v kib`; (status, stderr).
///
/// `MALLOC_ARENA_MAX=1`: glibc gives a thread that allocates its own arena,
/// 64 MB of reserved address space, which `ulimit -v` counts as if used.
/// Whether the interrupt thread's arena is reserved before the main
/// thread's probe is a race, so without this the same limit passed on one
/// run and failed on the next (the 150 MB scenario case, CI of 0a2cb72).
fn limited(kib: u64, args: &str) -> (Option<i32>, String) {
    let o = Command::new("sh")
        .env("MALLOC_ARENA_MAX", "1")
        .arg("-c")
        .arg(format!("ulimit -v {kib} && exec \"$0\" {args}"))
        .arg(env!("CARGO_BIN_EXE_lanesprite"))
        .output()
        .unwrap();
    (o.status.code(), stderr(&o))
}

/// The TOML parser allocates infallibly and takes up to ~80 bytes per byte
/// of its input: a file within the size limits under a memory limit is a
/// clean exit 1 naming the file (an 8 MiB annotation file under 300 MB
/// aborted inside the parser, status 134), and the same file with the
/// memory is refused for what it holds (exit 2). At their limits (2 MiB
/// and 1 MiB) they need about 200 MB and 100 MB to parse.
#[test]
fn toml_files_at_their_size_limit_under_ulimit_v_fail_cleanly() {
    let d = tempfile::tempdir().unwrap();
    let clip = block_clip(d.path(), "clip.y4m");
    // Just under MAX_ANNOTATION_TOML_BYTES (2 MiB) of small keys.
    let ann = d.path().join("big.toml");
    let mut text = String::from("[[vehicle]]\nname = \"b\"\nkeys = [\n");
    let key =
        "  { frame = 2, window = [3, 3, 13, 11], mask = [[4, 4], [12, 4], [12, 10], [4, 10]] },\n";
    while text.len() + key.len() + 2 < 2 << 20 {
        text.push_str(key);
    }
    text.push_str("]\n");
    std::fs::write(&ann, &text).unwrap();
    let pack = d.path().join("o.lspk");
    let analyze = format!(
        "analyze -i {} -a {} -o {}",
        clip.display(),
        ann.display(),
        pack.display()
    );
    let (code, err) = limited(150_000, &analyze);
    assert_eq!(code, Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("big.toml: out of memory: "), "{err}");
    let (code, err) = limited(u32::MAX as u64, &analyze);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("(MAX_KEYS)"), "{err}");

    // Just under MAX_SCENARIO_BYTES (1 MiB) of instances.
    let sc = d.path().join("big-scenario.toml");
    let mut text = String::from("frames = 10\n");
    let inst = "[[instance]]\nmodel = \"toy-0\"\nevents = [{ at = 1, speed = 0.5 }]\n";
    while text.len() + inst.len() < 1 << 20 {
        text.push_str(inst);
    }
    std::fs::write(&sc, &text).unwrap();
    let out = d.path().join("o.y4m");
    let render = format!(
        "render --scene {} --scenario {} -o {}",
        toy_pack().display(),
        sc.display(),
        out.display()
    );
    let (code, err) = limited(80_000, &render);
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("big-scenario.toml: out of memory: "), "{err}");
    assert!(!out.exists());
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .filter(|n| n.contains(".lanesprite-"))
        .collect();
    assert!(names.is_empty(), "{names:?}");
}

/// The densest TOML there is, a flat array of one-digit numbers (two bytes
/// a value, 78 bytes of parser memory per byte: 163 MB peak resident for
/// 2 MiB), just under each size limit, is refused for what it holds within
/// the fuzzers' bound of 256 MB: under `ulimit -v` of 300 MB (annotations,
/// 2 MiB) and 150 MB (scenarios, 1 MiB) of address space.
#[test]
fn the_densest_toml_at_its_size_limit_parses_within_the_memory_bound() {
    let d = tempfile::tempdir().unwrap();
    let clip = block_clip(d.path(), "clip.y4m");
    let dense = |limit: u64| {
        let n = (limit as usize - 8) / 2;
        format!("x = [{}]\n", "0,".repeat(n))
    };
    let ann = d.path().join("dense.toml");
    let text = dense(lanesprite::limits::MAX_ANNOTATION_TOML_BYTES);
    assert!(text.len() as u64 <= lanesprite::limits::MAX_ANNOTATION_TOML_BYTES);
    std::fs::write(&ann, &text).unwrap();
    let pack = d.path().join("o.lspk");
    let (code, err) = limited(
        300_000,
        &format!(
            "analyze -i {} -a {} -o {}",
            clip.display(),
            ann.display(),
            pack.display()
        ),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("dense.toml:1: unknown field `x`"), "{err}");
    let sc = d.path().join("dense-scenario.toml");
    let text = dense(lanesprite::limits::MAX_SCENARIO_BYTES);
    assert!(text.len() as u64 <= lanesprite::limits::MAX_SCENARIO_BYTES);
    std::fs::write(&sc, &text).unwrap();
    let out = d.path().join("o.y4m");
    let (code, err) = limited(
        150_000,
        &format!(
            "render --scene {} --scenario {} -o {}",
            toy_pack().display(),
            sc.display(),
            out.display()
        ),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("dense-scenario.toml:1: unknown field `x`"),
        "{err}"
    );
    assert!(!out.exists() && !pack.exists());
}
