//! `lanesprite bench` leaves nothing behind. Its callgrind pack lives in a
//! private scratch folder in `$TMPDIR` (made exclusively, mode 0700,
//! registered with the temporaries): gone after a run, after a termination
//! signal, and, when a run was killed outright, after the next bench. Each
//! test gives the process a fresh `$TMPDIR` and looks at all of it.

mod common;
use common::*;
use std::os::unix::fs::PermissionsExt;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn annotations(dir: &Path) -> PathBuf {
    let key = |f: usize| {
        let (x, y) = (3 + f, 3 + f / 2);
        format!(
            "{{ frame = {f}, window = [{x}, {y}, {}, {}], mask = [[{}, {y1}], [{}, {y1}], [{}, {y7}], [{}, {y7}]] }}",
            x + 10,
            y + 8,
            x + 1,
            x + 9,
            x + 9,
            x + 1,
            y1 = y + 1,
            y7 = y + 7
        )
    };
    let p = dir.join("cars.toml");
    let keys = [key(2), key(10), key(18)].join(",\n  ");
    std::fs::write(
        &p,
        format!("[[vehicle]]\nname = \"block\"\nkeys = [\n  {keys},\n]\n"),
    )
    .unwrap();
    p
}

fn bench(work: &Path, tmp: &Path, extra: &[&str]) -> Command {
    let mut c = bin();
    c.arg("bench")
        .arg("-i")
        .arg(block_clip(work, "clip.y4m"))
        .arg("-a")
        .arg(annotations(work))
        .args(extra)
        .env("TMPDIR", tmp)
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    c
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Waits until `tmp` holds a scratch folder with the pack in it; its path.
fn scratch_appears(child: &mut Child, tmp: &Path) -> PathBuf {
    let t0 = Instant::now();
    loop {
        for n in entries(tmp) {
            let p = tmp.join(&n);
            if n.starts_with(".bench.lanesprite-") && p.join("scene.lspk").exists() {
                return p;
            }
        }
        assert!(child.try_wait().unwrap().is_none(), "bench ended early");
        assert!(t0.elapsed() < Duration::from_secs(120), "no scratch pack");
        std::thread::sleep(Duration::from_millis(10));
    }
}

fn kill(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([&format!("-{sig}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

fn wait(child: &mut Child) -> std::process::ExitStatus {
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        assert!(t0.elapsed() < Duration::from_secs(60), "did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_bench_writes_its_tables_and_nothing_else() {
    let (work, tmp) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (csv, svg) = (work.path().join("t.csv"), work.path().join("t.svg"));
    let o = bench(work.path(), tmp.path(), &[])
        .arg("--csv")
        .arg(&csv)
        .arg("--svg")
        .arg(&svg)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 37, "a header and 36 settings");
    assert!(std::fs::read_to_string(&svg).unwrap().starts_with("<svg"));
    assert_eq!(entries(tmp.path()), Vec::<String>::new());
    assert_eq!(
        entries(work.path()),
        vec!["cars.toml", "clip.y4m", "t.csv", "t.svg"]
    );
}

#[test]
fn a_bench_stopped_by_sigterm_removes_its_scratch_pack() {
    if !have("valgrind") {
        println!("skipped: valgrind is not installed");
        return;
    }
    let (work, tmp) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let csv = work.path().join("t.csv");
    let mut child = bench(work.path(), tmp.path(), &["--callgrind"])
        .arg("--csv")
        .arg(&csv)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let scratch = scratch_appears(&mut child, tmp.path());
    let mode = std::fs::metadata(&scratch).unwrap().permissions().mode();
    assert_eq!(mode & 0o777, 0o700, "private: {mode:o}");
    kill(&child, "TERM");
    let st = wait(&mut child);
    let err = {
        use std::io::Read;
        let mut s = String::new();
        child.stderr.take().unwrap().read_to_string(&mut s).unwrap();
        s
    };
    assert_eq!(st.signal(), Some(15), "ends by the signal: {st:?} {err}");
    assert!(err.contains("stopped by SIGTERM"), "{err}");
    assert_eq!(entries(tmp.path()), Vec::<String>::new(), "{err}");
    assert!(!csv.exists());
    assert_eq!(entries(work.path()), vec!["cars.toml", "clip.y4m"]);
}

#[test]
fn the_scratch_of_a_killed_bench_is_removed_by_the_next() {
    if !have("valgrind") {
        println!("skipped: valgrind is not installed");
        return;
    }
    let (work, tmp) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut first = bench(work.path(), tmp.path(), &["--callgrind"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let left = scratch_appears(&mut first, tmp.path());
    kill(&first, "KILL");
    wait(&mut first);
    assert!(left.join("scene.lspk").exists(), "SIGKILL leaves it");
    // Untouched for an hour, as a crashed run's would be.
    let old = std::time::SystemTime::now() - Duration::from_secs(3600);
    std::fs::File::open(&left)
        .unwrap()
        .set_modified(old)
        .unwrap();
    let mut second = bench(work.path(), tmp.path(), &["--callgrind"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let own = scratch_appears(&mut second, tmp.path());
    assert!(!left.exists(), "the stale scratch is swept");
    kill(&second, "TERM");
    wait(&mut second);
    assert!(!own.exists());
    assert_eq!(entries(tmp.path()), Vec::<String>::new());
}
