//! `lanesprite render` end to end: real clients (ffprobe, ffmpeg) read what
//! it writes, pipes that close early, triggers, base clips, bands, and the
//! one-line exit-2 errors for bad inputs with no output left behind.

mod common;
use common::*;
use std::io::Read;
use std::process::{Command, Stdio};

#[test]
fn ffprobe_reads_size_rate_and_count_of_a_y4m_file() {
    if !have("ffprobe") {
        println!("skipped: ffprobe is not installed");
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("normal.y4m");
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let p = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=width,height,r_frame_rate,nb_read_frames",
        ])
        .args(["-of", "csv=p=0"])
        .arg(&out)
        .output()
        .expect("ffprobe");
    let s = String::from_utf8_lossy(&p.stdout);
    assert_eq!(s.trim(), "64,48,30/1,240", "ffprobe said {s:?}");
}

#[test]
fn stdout_piped_into_ffmpeg_counts_every_frame() {
    if !have("ffmpeg") {
        println!("skipped: ffmpeg is not installed");
        return;
    }
    let mut r = bin()
        .args([
            "render",
            "--quiet",
            "--scenario",
            "replay",
            "-o",
            "-",
            "--scene",
        ])
        .arg(toy_pack())
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn render");
    let ff = Command::new("ffmpeg")
        .args([
            "-hide_banner",
            "-nostats",
            "-f",
            "yuv4mpegpipe",
            "-i",
            "-",
            "-f",
            "null",
            "-",
        ])
        .stdin(r.stdout.take().expect("stdout"))
        .output()
        .expect("ffmpeg");
    assert!(r.wait().expect("wait").success());
    let e = String::from_utf8_lossy(&ff.stderr);
    assert!(ff.status.success(), "{e}");
    // ffmpeg's final progress line: "frame=   60 fps=..."
    let frames: Vec<u64> = e
        .split("frame=")
        .skip(1)
        .filter_map(|s| s.split_whitespace().next()?.parse().ok())
        .collect();
    assert_eq!(frames.last(), Some(&60), "ffmpeg said: {e}");
}

#[test]
fn a_reader_that_goes_away_ends_the_run_cleanly() {
    // Endless (--loop): only the closed pipe can end it.
    let mut c = bin()
        .args(["render", "--quiet", "--loop", "-o", "-", "--scenario"])
        .arg(example("normal"))
        .arg("--scene")
        .arg(toy_pack())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let mut out = c.stdout.take().expect("stdout");
    let mut buf = vec![0u8; 100_000];
    out.read_exact(&mut buf).expect("100000 bytes"); // like `head -c 100000`
    drop(out);
    let o = c.wait_with_output().expect("wait");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(e.contains("reader closed the pipe"), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(!e.contains("panic"), "{e}");

    // The same through a real shell pipe into head.
    let sh = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "'{}' render --quiet --loop --scenario replay --scene '{}' -o - | head -c 100000 > /dev/null; echo \"status=${{PIPESTATUS:-0}}\"",
            env!("CARGO_BIN_EXE_lanesprite"),
            toy_pack().display()
        ))
        .output()
        .expect("sh");
    let se = String::from_utf8_lossy(&sh.stderr);
    assert!(sh.status.success(), "{se}");
    assert!(
        !se.contains("panic") && !se.contains("internal error"),
        "{se}"
    );
}

#[test]
fn trigger_pacing_emits_one_frame_per_line() {
    let dir = tempfile::tempdir().expect("tempdir");
    let trig = dir.path().join("ticks");
    std::fs::write(&trig, "1\n2\n\nx\n5\n6\n7\n").expect("ticks");
    let out = dir.path().join("t.y4m");
    let o = render(&[
        "--scenario",
        example("jam").to_str().expect("utf8"),
        "--pace",
        "trigger",
        "--trigger",
        trig.to_str().expect("utf8"),
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(y4m_frames(&out), 7);
}

#[test]
fn realtime_pacing_runs_and_reports_timing() {
    // The schedule itself is tested with a fake clock (pacing.rs); here only
    // that the path runs and reports: no timing assertion on a shared machine.
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("r.y4m");
    let o = bin()
        .args([
            "render",
            "--scenario",
            "replay",
            "--pace",
            "realtime",
            "--report-timing",
        ])
        .args(["--frames", "6", "-o"])
        .arg(&out)
        .arg("--scene")
        .arg(toy_pack())
        .output()
        .expect("run");
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("timing: 6 frames") && e.contains("jitter p99"),
        "{e}"
    );
    assert!(e.contains("late") && e.contains("rendered 6 frames"), "{e}");
    assert_eq!(y4m_frames(&out), 6);
}

#[test]
fn bands_give_the_same_bytes_and_start_frames_select_the_range() {
    let dir = tempfile::tempdir().expect("tempdir");
    let whole = dir.path().join("w.y4m");
    let banded = dir.path().join("b.y4m");
    let sc = example("stopped");
    let sc = sc.to_str().expect("utf8");
    for (out, extra) in [(&whole, vec![]), (&banded, vec!["--band", "7"])] {
        let mut a = vec!["--scenario", sc, "--start", "50", "--frames", "20", "-o"];
        a.push(out.to_str().expect("utf8"));
        a.extend(extra);
        let o = render(&a);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    assert_eq!(y4m_frames(&whole), 20);
    assert_eq!(
        std::fs::read(&whole).expect("w"),
        std::fs::read(&banded).expect("b")
    );
}

#[test]
fn base_clip_is_composited_and_must_match_the_pack() {
    let dir = tempfile::tempdir().expect("tempdir");
    let base = dir.path().join("base.y4m");
    let o = render(&[
        "--scenario",
        "replay",
        "--frames",
        "30",
        "-o",
        base.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A 30-frame base under the 240-frame scenario is refused up front,
    // not silently cut short.
    let out = dir.path().join("out.y4m");
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "--base",
        base.to_str().expect("utf8"),
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert_bad(
        &o,
        &["base.y4m", "the base has 30 frames, the run needs 240"],
    );
    assert!(!out.exists());
    // As long as the base, it composites.
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "--base",
        base.to_str().expect("utf8"),
        "--frames",
        "30",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(y4m_frames(&out), 30);
    // --loop restarts the base.
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "--base",
        base.to_str().expect("utf8"),
        "--loop",
        "--frames",
        "75",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(y4m_frames(&out), 75);

    // A base of another size.
    use lanesprite::io::{Frame, FrameSink, Layout, VideoInfo, Y4mFileSink};
    let small = dir.path().join("small.y4m");
    let info = VideoInfo {
        layout: Layout::Yuv420,
        width: 32,
        height: 32,
        fps: (30, 1),
        frames: Some(1),
    };
    let mut s = Box::new(Y4mFileSink::create(&small, &info).expect("sink"));
    s.write_frame(&Frame::filled(Layout::Yuv420, 32, 32, [16, 128, 128]))
        .expect("w");
    s.finish().expect("finish");
    let bad = dir.path().join("bad.y4m");
    let o = render(&[
        "--scenario",
        "replay",
        "--base",
        small.to_str().expect("utf8"),
        "-o",
        bad.to_str().expect("utf8"),
    ]);
    assert_bad(&o, &["small.y4m", "32x32", "64x48", "must match"]);
    assert!(!bad.exists());
}

fn bad_scenario(name: &str, text: &str, want: &[&str]) {
    let dir = tempfile::tempdir().expect("tempdir");
    let sc = dir.path().join(name);
    std::fs::write(&sc, text).expect("write");
    let out = dir.path().join("out.y4m");
    let o = render(&[
        "--scenario",
        sc.to_str().expect("utf8"),
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert_bad(&o, want);
    assert!(!out.exists(), "no output after a failed run");
}

#[test]
fn bad_scenarios_exit_2_naming_file_and_line() {
    bad_scenario(
        "jam.toml",
        "frames = 10\n\n[[instance]]\nmodel = \"toy-0\"\n\n[[instance]]\nmodel = \"car-9\"\n",
        &["jam.toml:7:", "unknown model \"car-9\"", "toy-0, toy-1"],
    );
    bad_scenario(
        "lane.toml",
        "frames = 10\n[[instance]]\nmodel = \"toy-0\"\nlane = \"lane-x\"\n",
        &["lane.toml:4:", "unknown lane \"lane-x\""],
    );
    bad_scenario(
        "zero.toml",
        "seed = 1\nframes = 0\n",
        &["zero.toml:2:", "frames = 0"],
    );
    bad_scenario("neg.toml", "frames = -5\n", &["neg.toml:1:", "frames = -5"]);
    bad_scenario(
        "order.toml",
        "frames = 100\n[[instance]]\nmodel = \"toy-1\"\nevents = [\n  { at = 50, kind = \"stop\" },\n  { at = 20, kind = \"resume\" },\n]\n",
        &["order.toml:6:", "out of order"],
    );
    bad_scenario(
        "syntax.toml",
        "frames = 10\n[[instance]\nmodel = \"toy-0\"\n",
        &["syntax.toml:2:"],
    );
    bad_scenario(
        "kind.toml",
        "frames = 10\n[generate]\nkind = \"rush-hour\"\n",
        &["kind.toml:3:", "unknown kind \"rush-hour\""],
    );
    bad_scenario(
        "field.toml",
        "frames = 10\n[[instance]]\nmodel = \"toy-0\"\nsped = 2.0\n",
        &["field.toml:4:", "sped"],
    );
}

#[test]
fn corrupt_pack_exits_2_naming_the_pack() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut bytes = std::fs::read(toy_pack()).expect("pack");
    let n = bytes.len();
    bytes[n / 2] ^= 0x40;
    let pack = dir.path().join("broken.lspk");
    std::fs::write(&pack, &bytes).expect("write");
    let out = dir.path().join("out.y4m");
    let o = bin()
        .args(["render", "--scenario", "replay", "-o"])
        .arg(&out)
        .arg("--scene")
        .arg(&pack)
        .output()
        .expect("run");
    assert_bad(&o, &["broken.lspk", "checksum"]);
    assert!(!out.exists());
    let o = bin()
        .args(["render", "--scenario", "replay", "-o"])
        .arg(&out)
        .arg("--scene")
        .arg(dir.path().join("missing.lspk"))
        .output()
        .expect("run");
    assert_bad(&o, &["missing.lspk", "not found"]);
}

#[test]
fn a_run_failing_after_the_output_opened_leaves_no_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("out.y4m");
    let o = render(&[
        "--scenario",
        "replay",
        "-o",
        out.to_str().expect("utf8"),
        "--labels",
        dir.path().join("no/such/dir/l.csv").to_str().expect("utf8"),
    ]);
    assert!(!o.status.success());
    assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
    let left: Vec<_> = std::fs::read_dir(dir.path()).expect("ls").collect();
    assert!(left.is_empty(), "nothing left behind: {left:?}");
}

#[test]
fn v4l2_output_without_the_feature_or_device() {
    let dir = tempfile::tempdir().expect("tempdir");
    if !lanesprite::io::v4l2::AVAILABLE {
        let o = render(&["--scenario", "replay", "-o", "v4l2:/dev/video0"]);
        assert_bad(&o, &["/dev/video0", "--features v4l2"]);
        return;
    }
    let _ = dir;
    let dev = (0..64)
        .map(|n| format!("/dev/video{n}"))
        .find(|d| std::path::Path::new(d).exists());
    let Some(dev) = dev else {
        println!("skipped: no /dev/video* device (load v4l2loopback to run this test)");
        return;
    };
    let o = render(&[
        "--scenario",
        "replay",
        "--frames",
        "10",
        "-o",
        &format!("v4l2:{dev}"),
    ]);
    // A capture-only device is refused with one line; an output device takes the frames.
    if o.status.success() {
        println!("wrote 10 frames to {dev}");
    } else {
        assert_bad(&o, &[dev.as_str()]);
        println!("{dev} refused: {}", stderr(&o));
    }
}

#[test]
fn every_subcommand_has_help_with_examples() {
    for sub in ["render", "demo", "analyze", "inspect"] {
        let o = bin().args([sub, "--help"]).output().expect("help");
        let s = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{sub}");
        assert!(s.contains("Example"), "{sub} --help: {s}");
    }
    let o = bin().args(["render", "--bogus"]).output().expect("run");
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn long_scenarios_with_more_instances_than_the_core_draws_render() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sc = dir.path().join("long.toml");
    std::fs::write(
        &sc,
        "frames = 40000\nseed = 5\n[generate]\nkind = \"normal\"\nrate = 5.0\n",
    )
    .expect("w");
    let bytes = std::fs::read(toy_pack()).expect("pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let text = std::fs::read_to_string(&sc).expect("read");
    let n = lanesprite::scenario::parse(&text, &pack)
        .expect("parse")
        .len();
    assert!(n > lanesprite_core::render::MAX_INSTANCES, "{n} instances");
    let out = dir.path().join("long.y4m");
    let o = render(&[
        "--scenario",
        sc.to_str().expect("utf8"),
        "--start",
        "39990",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(y4m_frames(&out), 10);
}

#[test]
fn dev_null_is_an_output_and_its_labels_are_kept() {
    let dir = tempfile::tempdir().expect("tempdir");
    let csv = dir.path().join("labels.csv");
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "-o",
        "/dev/null",
        "--labels",
        csv.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "quiet and no fault");
    // A device is a stream: its labels are written as the frames go, and
    // they are the labels the same run into a file commits.
    let file_csv = dir.path().join("file.csv");
    let o = render(&[
        "--scenario",
        example("normal").to_str().expect("utf8"),
        "-o",
        dir.path().join("o.y4m").to_str().expect("utf8"),
        "--labels",
        file_csv.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let streamed = std::fs::read_to_string(&csv).expect("labels");
    let committed = std::fs::read_to_string(&file_csv).expect("labels");
    assert!(committed.lines().count() > 100, "{committed}");
    assert_eq!(streamed, committed);
}

/// An atomic output (labels beside a file, a pack) that is a named pipe is
/// written into, not replaced by a file renamed over it (as root, `--labels
/// /dev/full` beside a `.y4m` turned the device into a regular file), and
/// one that is a symlink replaces the file the link points to, keeping the
/// link.
#[test]
fn labels_into_a_pipe_or_through_a_link_keep_the_pipe_and_the_link() {
    use std::os::unix::fs::{FileTypeExt, OpenOptionsExt};
    let dir = tempfile::tempdir().expect("tempdir");
    let d = dir.path();
    let run = |labels: &std::path::Path| {
        let o = render(&[
            "--scenario",
            "replay",
            "--frames",
            "20",
            "-o",
            d.join("o.y4m").to_str().expect("utf8"),
            "--labels",
            labels.to_str().expect("utf8"),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    };
    let file = d.join("file.csv");
    run(&file);
    let want = std::fs::read(&file).expect("labels");
    assert!(want.len() > 100 && want.len() < 32 << 10, "{}", want.len());

    let fifo = d.join("pipe.csv");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .expect("mkfifo")
        .success());
    // Open non-blocking, the read end needs no writer yet; the labels (a few
    // KB) wait in the pipe's buffer until read.
    let mut reader = std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(0o4000) // O_NONBLOCK
        .open(&fifo)
        .expect("read end");
    run(&fifo);
    let mut got = Vec::new();
    let _ = reader.read_to_end(&mut got);
    assert_eq!(got, want, "the labels went through the pipe");
    let meta = std::fs::symlink_metadata(&fifo).expect("meta");
    assert!(meta.file_type().is_fifo(), "still a pipe");

    let real = d.join("real.csv");
    std::fs::write(&real, "old").expect("w");
    let link = d.join("link.csv");
    std::os::unix::fs::symlink("real.csv", &link).expect("link");
    run(&link);
    assert!(std::fs::symlink_metadata(&link)
        .expect("meta")
        .file_type()
        .is_symlink());
    assert_eq!(std::fs::read(&real).expect("real"), want);
    let mut names: Vec<_> = std::fs::read_dir(d)
        .expect("ls")
        .map(|e| e.expect("e").file_name().into_string().expect("utf8"))
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["file.csv", "link.csv", "o.y4m", "pipe.csv", "real.csv"]
    );
}

/// A run whose vehicles are never in the picture (an offset off screen, a
/// run that ends before the vehicle comes into view) renders background
/// only with empty labels: it says so on stderr (exit 0), and a run that
/// shows its vehicle does not.
#[test]
fn a_run_with_no_vehicle_in_the_picture_is_warned_about() {
    let dir = tempfile::tempdir().expect("tempdir");
    let warn = "no vehicle is in the picture in any of the";
    for (name, text, warned) in [
        (
            "offset.toml",
            "frames = 100\n[[instance]]\nmodel = \"toy-0\"\noffset = [500, 0]\n",
            true,
        ),
        // toy-0 comes into view at its path's frame 17.
        (
            "early.toml",
            "frames = 10\n[[instance]]\nmodel = \"toy-0\"\n",
            true,
        ),
        (
            "seen.toml",
            "frames = 40\n[[instance]]\nmodel = \"toy-0\"\n",
            false,
        ),
    ] {
        let sc = dir.path().join(name);
        std::fs::write(&sc, text).expect("w");
        let o = render(&[
            "--scenario",
            sc.to_str().expect("utf8"),
            "-o",
            dir.path().join("o.y4m").to_str().expect("utf8"),
        ]);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let err = stderr(&o);
        assert_eq!(err.contains(warn), warned, "{name}: {err}");
        if warned {
            assert_eq!(err.lines().count(), 1, "{name}: {err}");
            assert!(err.contains(name), "{name}: {err}");
        }
    }
}

/// On a pack with a road, generated traffic is the traffic engine's: a run
/// from `--start N` is the run from 0 with its first N frames left out (the
/// engine steps through them), and a start the engine cannot reach cheaply
/// is refused up front (the command-line table of the bad-input corpus has
/// that case); the same start is free without the engine.
#[test]
fn engine_traffic_from_a_start_frame_is_the_tail_of_the_whole_run() {
    let dir = tempfile::tempdir().expect("tempdir");
    let demo = fixtures().join("demo/demo.lspk");
    let sc = dir.path().join("long.toml");
    std::fs::write(
        &sc,
        "frames = 4000000000\nseed = 3\n[generate]\nkind = \"normal\"\nrate = 1.5\n",
    )
    .expect("w");
    let run = |start: u64, frames: u64, out: &std::path::Path| {
        let o = bin()
            .args(["render", "-q", "--scene"])
            .arg(&demo)
            .arg("--scenario")
            .arg(&sc)
            .args([
                "--start",
                &start.to_string(),
                "--frames",
                &frames.to_string(),
                "-o",
            ])
            .arg(out)
            .output()
            .expect("run");
        assert!(o.status.success(), "{}", stderr(&o));
        let mut src = lanesprite::io::open(out).expect("open y4m");
        let mut all = Vec::new();
        while let Some(f) = src.next_frame().expect("frame") {
            all.push(f.planes.concat());
        }
        all
    };
    let whole = run(0, 160, &dir.path().join("whole.y4m"));
    let tail = run(150, 10, &dir.path().join("tail.y4m"));
    assert_eq!((whole.len(), tail.len()), (160, 10));
    assert!(whole[150..] == tail[..], "frames 150..160 differ");
    assert!(whole[..10] != tail[..], "traffic moves");
    // Past the engine's bound: refused before any output.
    let out = dir.path().join("far.y4m");
    let far = (lanesprite::limits::MAX_ENGINE_START + 1).to_string();
    let o = bin()
        .args(["render", "-q", "--scene"])
        .arg(&demo)
        .arg("--scenario")
        .arg(&sc)
        .args(["--start", &far, "--frames", "1", "-o"])
        .arg(&out)
        .output()
        .expect("run");
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("MAX_ENGINE_START"), "{}", stderr(&o));
    assert!(!out.exists());
    // The toy pack has no road: any start is a jump.
    let o = render(&[
        "--scenario",
        example("stopped").to_str().expect("utf8"),
        "--loop",
        "--start",
        &far,
        "--frames",
        "1",
        "-o",
        out.to_str().expect("utf8"),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// `render --help` sends the user to docs/scenarios.md, and that file is in
/// the repository and documents what the help leaves out: the engine's
/// fields in km/h and metres, its events, and the label columns.
#[test]
fn render_help_points_at_the_scenario_docs_which_cover_the_new_fields() {
    let o = bin().args(["render", "--help"]).output().expect("help");
    let help = String::from_utf8_lossy(&o.stdout);
    assert!(help.contains("docs/scenarios.md"), "{help}");
    let docs = fixtures().join("../docs/scenarios.md");
    let text = std::fs::read_to_string(&docs).expect("docs/scenarios.md in the repository");
    for field in [
        "speed_kmh",
        "at_m",
        "lane-change",
        "wrong-way",
        "lane_width_m",
        lanesprite::runtime::labels::HEADER_ROAD,
    ] {
        assert!(
            text.contains(field),
            "docs/scenarios.md does not document {field}"
        );
    }
}

/// On a pack with a road the labels file written by `render --labels`
/// carries `lane,distance_m,speed_kmh` after the old columns, filled on
/// every row: the lane one of the pack's, and each vehicle's distance
/// advancing, frame to frame, by its labelled speed (within 5 %).
#[test]
fn labels_of_a_road_pack_carry_lane_distance_and_speed() {
    use lanesprite::runtime::labels::{Label, HEADER_ROAD};
    let dir = tempfile::tempdir().expect("tempdir");
    let demo = fixtures().join("demo/demo.lspk");
    let (out, csv) = (dir.path().join("n.y4m"), dir.path().join("n.csv"));
    let o = bin()
        .args(["render", "-q", "--scene"])
        .arg(&demo)
        .arg("--scenario")
        .arg(example("normal"))
        .arg("-o")
        .arg(&out)
        .arg("--labels")
        .arg(&csv)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&demo).expect("pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let lanes = pack.road().expect("the demo pack has a road").lane_count();
    let fps = pack.fps().0 as f64 / pack.fps().1 as f64;
    let text = std::fs::read_to_string(&csv).expect("labels");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER_ROAD));
    let rows: Vec<Label> = lines.map(|l| Label::parse(l).expect("row")).collect();
    assert!(rows.len() > 100, "{} rows", rows.len());
    let mut tracks: std::collections::HashMap<usize, Vec<(u64, f64, f64)>> =
        std::collections::HashMap::new();
    for r in &rows {
        let (lane, d, v) = r.road.flatten().expect("lane, distance and speed filled");
        assert!((lane as usize) < lanes, "lane {lane} of {lanes}");
        assert!(d.is_finite() && d >= 0.0 && v.is_finite() && v >= 0.0);
        tracks.entry(r.id).or_default().push((r.frame, d, v));
    }
    let mut checked = 0;
    for t in tracks.values() {
        for w in t.windows(2).filter(|w| w[1].0 == w[0].0 + 1) {
            let (d0, v0) = (w[0].1, w[0].2);
            let (d1, v1) = (w[1].1, w[1].2);
            // The step is the speed between the two frames: the mean of
            // the two rows' speeds (two decimals in the file).
            let step = (d1 - d0) * fps * 3.6;
            let mean = 0.5 * (v0 + v1);
            if mean > 20.0 {
                assert!(
                    (step / mean - 1.0).abs() < 0.05,
                    "advanced {step:.2} km/h for {mean:.2} labelled"
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 100, "{checked} steps checked");
}

/// `inspect` on a pack with a road draws its lanes: lanes.png, the
/// background with one coloured centre line per lane, and the listing
/// names as many lanes as the pack has.
#[test]
fn inspect_draws_the_lanes_of_a_road_pack() {
    let dir = tempfile::tempdir().expect("tempdir");
    let demo = fixtures().join("demo/demo.lspk");
    let o = bin()
        .args(["inspect", "-s"])
        .arg(&demo)
        .arg("-o")
        .arg(dir.path())
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&demo).expect("pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let n = pack.road().expect("a road").lane_count();
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains(&format!("lanes.png ({n} lanes")), "{said}");
    let bg = lanesprite::io::read_png(&dir.path().join("background.png")).expect("bg");
    let lanes = lanesprite::io::read_png(&dir.path().join("lanes.png")).expect("lanes");
    assert_eq!((bg.width, bg.height), (lanes.width, lanes.height));
    // A lane's centre line crosses most rows of the road: at least a
    // pixel per row per lane differs from the background.
    let (a, b) = (bg.planes.concat(), lanes.planes.concat());
    assert_eq!(a.len(), b.len(), "both RGB");
    // Samples that differ (a drawn pixel changes one to three of them).
    let differ = a.iter().zip(&b).filter(|(p, q)| p != q).count();
    assert!(
        differ > n * bg.height / 2,
        "{differ} pixels drawn for {n} lanes"
    );
    // No road, no lanes.png.
    let dir2 = tempfile::tempdir().expect("tempdir");
    let o = bin()
        .args(["inspect", "-s"])
        .arg(toy_pack())
        .arg("-o")
        .arg(dir2.path())
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!dir2.path().join("lanes.png").exists());
}

/// Labels are exactly what is drawn: rendering engine traffic on the demo
/// pack, every luma sample that differs from the pack's background lies
/// inside a label box of its frame (nothing drawn unlabelled), and every
/// label whose vehicle is at least a fifth visible has drawn samples in its
/// box (nothing labelled undrawn). Luma only: a 4:2:0 chroma sample spans
/// 2×2 pixels and so reaches a pixel past a box's edge.
#[test]
fn labels_are_exactly_what_is_drawn_on_a_road_pack() {
    use lanesprite::runtime::labels::Label;
    let dir = tempfile::tempdir().expect("tempdir");
    let demo = fixtures().join("demo/demo.lspk");
    let (out, csv) = (dir.path().join("s.y4m"), dir.path().join("s.csv"));
    let o = bin()
        .args(["render", "-q", "--scene"])
        .arg(&demo)
        .arg("--scenario")
        .arg(example("stopped"))
        .args(["--frames", "120", "-o"])
        .arg(&out)
        .arg("--labels")
        .arg(&csv)
        .output()
        .expect("run");
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&demo).expect("pack");
    let pack = lanesprite_core::pack::ScenePack::parse(&bytes).expect("pack");
    let (w, h) = (pack.width(), pack.height());
    let bg = pack.background(0);
    let text = std::fs::read_to_string(&csv).expect("labels");
    let rows: Vec<Label> = text
        .lines()
        .skip(1)
        .map(|l| Label::parse(l).expect("row"))
        .collect();
    let mut src = lanesprite::io::open(&out).expect("open y4m");
    let (mut frame, mut drawn, mut labelled) = (0u64, 0usize, 0usize);
    while let Some(f) = src.next_frame().expect("frame") {
        frame += 1;
        let y = &f.planes[0];
        let boxes: Vec<&Label> = rows.iter().filter(|r| r.frame == frame).collect();
        let inside = |x: usize, yy: usize| {
            boxes.iter().any(|b| {
                (x as f64 + 1.0) > b.x
                    && (x as f64) < b.x + b.w
                    && (yy as f64 + 1.0) > b.y
                    && (yy as f64) < b.y + b.h
            })
        };
        for yy in 0..h {
            for x in 0..w {
                let i = yy * w + x;
                if y[i].abs_diff(bg[i]) > 0 {
                    drawn += 1;
                    assert!(
                        inside(x, yy),
                        "frame {frame}: ({x}, {yy}) drawn ({} vs background {}) outside every label box",
                        y[i],
                        bg[i]
                    );
                }
            }
        }
        for b in boxes.iter().filter(|b| b.visibility >= 0.2) {
            let (x0, y0) = (b.x.floor() as usize, b.y.floor() as usize);
            let (x1, y1) = (
                ((b.x + b.w).ceil() as usize).min(w),
                ((b.y + b.h).ceil() as usize).min(h),
            );
            let any =
                (y0..y1).any(|yy| (x0..x1).any(|x| y[yy * w + x].abs_diff(bg[yy * w + x]) > 0));
            assert!(
                any,
                "frame {frame}: {} labelled at {:?} but not drawn",
                b.id,
                (b.x, b.y, b.w, b.h)
            );
            labelled += 1;
        }
    }
    assert_eq!(frame, 120);
    eprintln!(
        "{drawn} drawn luma samples, all inside label boxes; {labelled} visible labels, all drawn"
    );
    assert!(drawn > 10_000 && labelled > 100);
}

/// Arrivals the lanes could not take are reported with the run's summary:
/// the demo road at 0.8 arrivals a second per lane (above what a lane
/// carries at its speeds) and in a jam, not at 0.1.
#[test]
fn arrivals_refused_at_full_lane_entries_are_reported() {
    let dir = tempfile::tempdir().expect("tempdir");
    let normal = std::fs::read_to_string(example("normal")).expect("normal.toml");
    let low = dir.path().join("low.toml");
    let lowered: Vec<String> = normal
        .lines()
        .map(|l| {
            if l.starts_with("rate = ") {
                "rate = 0.1".to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    std::fs::write(&low, lowered.join("\n")).expect("w");
    assert!(
        normal.contains("\nrate = 0.8"),
        "normal.toml's rate changed"
    );
    for (sc, reported) in [
        (example("normal"), true),
        (example("jam"), true),
        (low, false),
    ] {
        let o = bin()
            .arg("render")
            .arg("--scene")
            .arg(fixtures().join("demo/demo.lspk"))
            .arg("--scenario")
            .arg(&sc)
            .args(["--frames", "400", "-o", "/dev/null"])
            .output()
            .expect("run");
        let err = stderr(&o);
        assert!(o.status.success(), "{}: {err}", sc.display());
        let line = err.lines().find(|l| l.starts_with("traffic: "));
        assert_eq!(line.is_some(), reported, "{}: {err}", sc.display());
        if let Some(l) = line {
            // "traffic: D of A arrivals (P %) ...", D > 0, D ≤ A.
            let n: Vec<u64> = l
                .split(|c: char| !c.is_ascii_digit())
                .filter_map(|t| t.parse().ok())
                .collect();
            assert!(n.len() >= 2 && n[0] > 0 && n[0] <= n[1], "{l}");
        }
    }
}
