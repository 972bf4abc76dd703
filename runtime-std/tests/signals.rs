//! Termination signals through the CLI (see `lanesprite::interrupt`): a
//! file output stopped early leaves nothing, a stream or a folder keeps the
//! frames written with exactly their labels, a process blocked in a read is
//! still cleaned up after the grace period, stale temporaries of a killed
//! run are removed by the next one, and SIGXFSZ is an I/O error.
//!
//! Frames are paced by a trigger FIFO the test writes to, so how many are
//! rendered before a signal is decided by the test, not by timing.

mod common;
use common::*;
use std::io::{Read, Write};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The toy pack's frames on a Y4M stream: 64x48 4:2:0 and the FRAME line.
const FRAME_BYTES: usize = 6 + 64 * 48 * 3 / 2;

fn fifo(dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    let ok = Command::new("mkfifo").arg(&p).status().expect("mkfifo");
    assert!(ok.success());
    p
}

fn kill(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .expect("kill");
    assert!(ok.success());
}

/// `lanesprite render` of the toy pack's replay paced by `trigger`.
fn spawn_render(trigger: &Path, args: &[&str], stdout: Stdio) -> Child {
    bin()
        .args(["render", "--quiet", "--scene"])
        .arg(toy_pack())
        .args(["--scenario", "replay", "--pace", "trigger", "--trigger"])
        .arg(trigger)
        .args(args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn")
}

/// Waits for `child` (at most a minute: the grace period is 2 s).
fn finish(mut child: Child) -> (std::process::ExitStatus, String) {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().expect("wait") {
            let mut err = String::new();
            if let Some(mut e) = child.stderr.take() {
                e.read_to_string(&mut err).expect("stderr");
            }
            return (st, err);
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the process did not end"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .expect("ls")
        .map(|e| e.expect("e").file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn temporaries(dir: &Path) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| n.contains(".lanesprite-"))
        .collect()
}

/// The labels of an uninterrupted run of `frames` replay frames.
fn labels_of(dir: &Path, frames: u64) -> String {
    let csv = dir.join(format!("expected-{frames}.csv"));
    let o = render(&[
        "--scenario",
        "replay",
        "--frames",
        &frames.to_string(),
        "-o",
        dir.join("expected.y4m").to_str().expect("utf8"),
        "--labels",
        csv.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read_to_string(csv).expect("labels")
}

#[test]
fn a_stream_stopped_by_sigint_keeps_exactly_the_labels_of_the_frames_sent() {
    let d = tempfile::tempdir().expect("tempdir");
    let trig = fifo(d.path(), "tick");
    let labels = d.path().join("labels.csv");
    let mut child = spawn_render(
        &trig,
        &["-o", "-", "--labels", labels.to_str().expect("utf8")],
        Stdio::piped(),
    );
    let mut tick = std::fs::OpenOptions::new()
        .write(true)
        .open(&trig)
        .expect("open fifo");
    let mut out = child.stdout.take().expect("stdout");
    // The header, then five frames, each sent on its trigger line.
    let mut header = Vec::new();
    let mut b = [0u8];
    while b[0] != b'\n' {
        out.read_exact(&mut b).expect("header");
        header.push(b[0]);
    }
    let mut frame = vec![0u8; FRAME_BYTES];
    for _ in 0..5 {
        tick.write_all(b"\n").expect("tick");
        out.read_exact(&mut frame).expect("frame");
    }
    // Once it waits for the sixth trigger: SIGINT, then the trigger. (A
    // signal before it got there stops it after five: also correct, and
    // the labels would say so; the pause makes the count certain.)
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "INT");
    std::thread::sleep(Duration::from_millis(200));
    if let Err(e) = tick.write_all(b"\n") {
        let (st, err) = finish(child);
        panic!("tick: {e}; {st:?} {err}");
    }
    let mut rest = Vec::new();
    out.read_to_end(&mut rest).expect("rest");
    let (st, err) = finish(child);
    assert_eq!(st.signal(), Some(2), "ends by SIGINT: {err}");
    let sent = 5 + rest.len() / FRAME_BYTES;
    assert_eq!(rest.len() % FRAME_BYTES, 0, "whole frames only");
    assert_eq!(sent, 6, "the frame triggered after the signal, then stop");
    assert!(
        err.contains(&format!(
            "stopped by SIGINT after {sent} frames written to stdout"
        )),
        "{err}"
    );
    // The labels hold exactly the frames sent: those of an uninterrupted
    // run of as many frames.
    let got = std::fs::read_to_string(&labels).expect("labels");
    assert_eq!(got, labels_of(d.path(), sent as u64));
    assert!(temporaries(d.path()).is_empty());
}

#[test]
fn a_file_output_stopped_by_sigterm_leaves_nothing() {
    let d = tempfile::tempdir().expect("tempdir");
    let trig = fifo(d.path(), "tick");
    let (out, labels) = (d.path().join("out.y4m"), d.path().join("out.csv"));
    let child = spawn_render(
        &trig,
        &[
            "-o",
            out.to_str().expect("utf8"),
            "--labels",
            labels.to_str().expect("utf8"),
        ],
        Stdio::null(),
    );
    let mut tick = std::fs::OpenOptions::new()
        .write(true)
        .open(&trig)
        .expect("open fifo");
    tick.write_all(b"\n\n\n\n").expect("ticks");
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "TERM");
    std::thread::sleep(Duration::from_millis(200));
    tick.write_all(b"\n").expect("tick");
    let (st, err) = finish(child);
    assert_eq!(st.signal(), Some(15), "ends by SIGTERM: {err}");
    assert!(err.contains("stopped by SIGTERM after"), "{err}");
    assert!(
        err.contains("not written (a file output is complete or absent)"),
        "{err}"
    );
    assert_eq!(
        names(d.path()),
        vec!["tick"],
        "no output, no labels, no temporaries"
    );
}

#[test]
fn a_run_blocked_in_a_read_is_cleaned_up_after_the_grace_period() {
    let d = tempfile::tempdir().expect("tempdir");
    let trig = fifo(d.path(), "tick");
    let (out, labels) = (d.path().join("out.y4m"), d.path().join("out.csv"));
    let child = spawn_render(
        &trig,
        &[
            "-o",
            out.to_str().expect("utf8"),
            "--labels",
            labels.to_str().expect("utf8"),
        ],
        Stdio::null(),
    );
    let mut tick = std::fs::OpenOptions::new()
        .write(true)
        .open(&trig)
        .expect("open fifo");
    tick.write_all(b"\n\n\n").expect("ticks");
    std::thread::sleep(Duration::from_millis(300));
    // Two temporaries exist while it waits for the next trigger.
    assert_eq!(temporaries(d.path()).len(), 2, "{:?}", names(d.path()));
    kill(&child, "TERM");
    // No more triggers: it stays blocked; the signal thread cleans up.
    let (st, err) = finish(child);
    drop(tick);
    assert_eq!(st.signal(), Some(15), "{err}");
    assert!(err.contains("stopped by SIGTERM after"), "{err}");
    assert!(
        err.contains("frames written; 2 temporary files removed"),
        "{err}"
    );
    assert_eq!(names(d.path()), vec!["tick"]);
}

#[test]
fn a_folder_stopped_by_sighup_keeps_its_frames_and_their_labels() {
    let d = tempfile::tempdir().expect("tempdir");
    let trig = fifo(d.path(), "tick");
    let (frames, labels) = (d.path().join("frames"), d.path().join("labels.csv"));
    // A longer earlier run's frames are there: they must not survive.
    let o = render(&[
        "--scenario",
        "replay",
        "--frames",
        "12",
        "-o",
        frames.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(&frames).len(), 12);
    let child = spawn_render(
        &trig,
        &[
            "-o",
            frames.to_str().expect("utf8"),
            "--labels",
            labels.to_str().expect("utf8"),
        ],
        Stdio::null(),
    );
    let mut tick = std::fs::OpenOptions::new()
        .write(true)
        .open(&trig)
        .expect("open fifo");
    tick.write_all(b"\n\n\n\n").expect("ticks");
    std::thread::sleep(Duration::from_millis(300));
    kill(&child, "HUP");
    std::thread::sleep(Duration::from_millis(200));
    tick.write_all(b"\n").expect("tick");
    let (st, err) = finish(child);
    assert_eq!(st.signal(), Some(1), "ends by SIGHUP: {err}");
    let n: usize = err
        .split("after ")
        .nth(1)
        .and_then(|s| s.split(' ').next())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("frames written in {err:?}"));
    assert!(
        err.contains(&format!("after {n} frames written to")),
        "{err}"
    );
    let want: Vec<String> = (0..n).map(|i| format!("{i:06}.png")).collect();
    assert_eq!(names(&frames), want, "exactly this run's frames");
    let got = std::fs::read_to_string(&labels).expect("labels");
    assert_eq!(got, labels_of(d.path(), n as u64));
    assert!(temporaries(d.path()).is_empty() && temporaries(&frames).is_empty());
}

#[test]
fn an_analysis_stopped_by_sigterm_writes_nothing() {
    let d = tempfile::tempdir().expect("tempdir");
    let clip = block_clip(d.path(), "clip.y4m");
    let bytes = std::fs::read(&clip).expect("clip");
    let ann = d.path().join("cars.toml");
    let key = |f: usize| {
        let (x, y) = (3 + f, 3 + f / 2);
        format!(
            "{{ frame = {f}, window = [{x}, {y}, {}, {}] }}",
            x + 10,
            y + 8
        )
    };
    std::fs::write(
        &ann,
        format!(
            "[[vehicle]]\nname = \"block\"\nkeys = [{}, {}, {}]\n",
            key(2),
            key(10),
            key(18)
        ),
    )
    .expect("w");
    for (cooperative, name) in [(true, "a.y4m"), (false, "b.y4m")] {
        // The video arrives through a FIFO: the first pass waits on it.
        let video = fifo(d.path(), name);
        let pack = d.path().join("scene.lspk");
        let child = bin()
            .args(["analyze", "-i"])
            .arg(&video)
            .arg("-a")
            .arg(&ann)
            .arg("-o")
            .arg(&pack)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn");
        let mut w = std::fs::OpenOptions::new()
            .write(true)
            .open(&video)
            .expect("fifo");
        let header_and_two =
            bytes.iter().position(|&b| b == b'\n').unwrap() + 1 + 2 * (6 + 48 * 32);
        w.write_all(&bytes[..header_and_two]).expect("frames");
        std::thread::sleep(Duration::from_millis(300));
        kill(&child, "TERM");
        if cooperative {
            // The next frame lets the pass see the signal.
            std::thread::sleep(Duration::from_millis(200));
            let _ = w.write_all(&bytes[header_and_two..header_and_two + 6 + 48 * 32]);
        }
        let (st, err) = finish(child);
        drop(w);
        assert_eq!(st.signal(), Some(15), "{err}");
        if cooperative {
            assert!(err.contains("stopped by SIGTERM; nothing written"), "{err}");
        } else {
            assert!(
                err.contains("stopped by SIGTERM; 1 temporary file removed"),
                "{err}"
            );
        }
        assert!(!pack.exists());
        assert!(temporaries(d.path()).is_empty(), "{:?}", names(d.path()));
        std::fs::remove_file(&video).expect("rm fifo");
    }
}

#[test]
fn stale_temporaries_of_a_killed_run_are_removed_by_the_next() {
    let d = tempfile::tempdir().expect("tempdir");
    let dead = std::fs::read_to_string("/proc/sys/kernel/pid_max")
        .ok()
        .and_then(|s| s.trim().parse::<u32>().ok())
        .map_or(4_194_305, |m| m + 1);
    let stale = d.path().join(format!(".out.y4m.lanesprite-{dead}-0.tmp"));
    let f = std::fs::File::create(&stale).expect("stale");
    f.set_len(1 << 20).expect("len");
    f.set_modified(std::time::SystemTime::now() - Duration::from_secs(3600))
        .expect("mtime");
    drop(f);
    let out = d.path().join("other.y4m");
    let o = render(&[
        "--scenario",
        "replay",
        "--frames",
        "2",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(d.path()), vec!["other.y4m"]);
}

#[test]
fn a_file_over_ulimit_f_is_an_io_error_not_a_core_dump() {
    let d = tempfile::tempdir().expect("tempdir");
    let out = d.path().join("big.y4m");
    // 100 blocks of 512 bytes: the replay's 60 frames are about 277 kB.
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -f 100 && exec \"$0\" render --quiet --scene {} --scenario replay -o {}",
            toy_pack().display(),
            out.display()
        ))
        .arg(env!("CARGO_BIN_EXE_lanesprite"))
        .output()
        .expect("sh");
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("big.y4m") && err.contains("File too large"),
        "{err}"
    );
    assert!(names(d.path()).is_empty(), "{:?}", names(d.path()));
}
