//! Every file of `tests/bad-input/` through the CLI, as its README table
//! says: exit status 2, exactly one line on stderr, starting `lanesprite:`,
//! naming the file and containing the expected fragment, and nothing left
//! behind under the output name (nor a temporary file beside it). Then the
//! limits that need files too large to commit, made here as sparse files.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;

fn corpus() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/bad-input")
}

fn good_clip(dir: &Path) -> PathBuf {
    common::block_clip(dir, "good.y4m")
}

fn key(frame: usize) -> String {
    let (x, y) = (3 + frame, 3 + frame / 2);
    format!(
        "{{ frame = {frame}, window = [{x}, {y}, {}, {}], mask = [[{}, {}], [{}, {}], [{}, {}], [{}, {}]] }}",
        x + 10,
        y + 8,
        x + 1,
        y + 1,
        x + 9,
        y + 1,
        x + 9,
        y + 7,
        x + 1,
        y + 7
    )
}

fn good_annotations(dir: &Path) -> PathBuf {
    let p = dir.join("good.toml");
    let keys = [key(2), key(10), key(18)].join(",\n  ");
    std::fs::write(
        &p,
        format!("[[vehicle]]\nname = \"block\"\nkeys = [\n  {keys},\n]\n"),
    )
    .unwrap();
    p
}

fn lanesprite(args: &[&Path]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_lanesprite"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// How a bad file is fed to the CLI.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Role {
    /// `inspect --scene FILE`.
    Pack,
    /// `analyze -i FILE -a GOOD`.
    Video,
    /// `analyze -i GOOD -a FILE`.
    Annotations,
    /// `render --scene TOY --scenario FILE -o OUT.y4m`.
    Scenario,
}

/// Runs `file` in `role` in a fresh folder; asserts the bad-input contract.
fn expect_bad(file: &Path, role: Role, fragment: &str) {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join(match role {
        Role::Pack => "inspect",
        Role::Scenario => "out.y4m",
        _ => "scene.lspk",
    });
    let (code, err) = match role {
        Role::Pack => lanesprite(&[
            Path::new("inspect"),
            Path::new("--scene"),
            file,
            Path::new("-o"),
            &out,
        ]),
        Role::Video => {
            let ann = good_annotations(d.path());
            lanesprite(&[
                Path::new("analyze"),
                Path::new("-i"),
                file,
                Path::new("-a"),
                &ann,
                Path::new("-o"),
                &out,
            ])
        }
        Role::Scenario => lanesprite(&[
            Path::new("render"),
            Path::new("--scene"),
            &common::toy_pack(),
            Path::new("--scenario"),
            file,
            Path::new("-o"),
            &out,
        ]),
        Role::Annotations => {
            let video = good_clip(d.path());
            lanesprite(&[
                Path::new("analyze"),
                Path::new("-i"),
                &video,
                Path::new("-a"),
                file,
                Path::new("-o"),
                &out,
            ])
        }
    };
    let name = file.file_name().unwrap().to_string_lossy();
    let what = format!("{} ({role:?})", file.display());
    assert_eq!(code, 2, "{what}: exit status; stderr: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "{what}: one stderr line: {err}");
    let line = lines[0];
    assert!(line.starts_with("lanesprite:"), "{what}: {line}");
    assert_terminal_safe(&what, line);
    assert!(
        line.contains(name.as_ref()),
        "{what}: names the file: {line}"
    );
    assert!(
        line.contains(fragment),
        "{what}: {line:?} should contain {fragment:?}"
    );
    assert!(!out.exists(), "{what}: nothing left under the output name");
    let left: Vec<String> = std::fs::read_dir(d.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "{what}: temporary files left: {left:?}");
}

/// The README's table: `| \`path\` | role | \`fragment\` |`.
fn table() -> Vec<(String, Role, String)> {
    let text = std::fs::read_to_string(corpus().join("README.md")).unwrap();
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| l.starts_with("| `")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        let tick = |s: &str| s.trim_matches('`').to_string();
        let role = match cells[2] {
            "pack" => Role::Pack,
            "video" => Role::Video,
            "annotations" => Role::Annotations,
            "scenario" => Role::Scenario,
            other => panic!("unknown role {other:?} in {line}"),
        };
        rows.push((tick(cells[1]), role, tick(cells[3])));
    }
    rows
}

/// A message line is short and holds no control character (no escape
/// sequence reaches the terminal, no echoed megabyte).
fn assert_terminal_safe(what: &str, line: &str) {
    assert!(line.chars().count() < 1000, "{what}: {} chars", line.len());
    assert!(
        !line.chars().any(char::is_control),
        "{what}: control character in {line:?}"
    );
}

/// The command-line table: `| case | \`command\` | status | \`fragment\` |`.
fn commands() -> Vec<(String, String, i32, String)> {
    let text = std::fs::read_to_string(corpus().join("README.md")).unwrap();
    let section = text
        .split("## Command lines")
        .nth(1)
        .expect("a Command lines section");
    let mut rows = Vec::new();
    for line in section.lines().filter(|l| l.starts_with("| ")) {
        let cells: Vec<&str> = line.split(" | ").map(str::trim).collect();
        if cells.len() != 4 || !cells[1].starts_with('`') {
            continue;
        }
        let tick = |s: &str| s.trim_end_matches('|').trim().trim_matches('`').to_string();
        let status = cells[2]
            .parse()
            .unwrap_or_else(|_| panic!("status in {line}"));
        rows.push((
            cells[0].trim_start_matches("| ").to_string(),
            tick(cells[1]),
            status,
            tick(cells[3]),
        ));
    }
    rows
}

/// The folder `$T` of the command-line table (see the corpus README).
fn command_folder(d: &Path) {
    let toy = d.join("toy.lspk");
    std::fs::copy(common::toy_pack(), &toy).unwrap();
    good_clip(d);
    std::fs::rename(d.join("good.y4m"), d.join("clip.y4m")).unwrap();
    std::fs::rename(good_annotations(d), d.join("cars.toml")).unwrap();
    std::fs::write(
        d.join("short.toml"),
        "frames = 10\n[[instance]]\nmodel = \"toy-0\"\n",
    )
    .unwrap();
    std::fs::write(
        d.join("short40.toml"),
        "frames = 40\n[[instance]]\nmodel = \"toy-0\"\n",
    )
    .unwrap();
    let (code, err) = lanesprite(&[
        Path::new("render"),
        Path::new("-q"),
        Path::new("--scene"),
        &toy,
        Path::new("--scenario"),
        Path::new("replay"),
        Path::new("--frames"),
        Path::new("30"),
        Path::new("-o"),
        &d.join("base.y4m"),
    ]);
    assert_eq!(code, 0, "{err}");
    std::fs::write(
        d.join("long.toml"),
        "frames = 4000000000\nseed = 1\n[generate]\nkind = \"normal\"\n",
    )
    .unwrap();
    std::os::unix::fs::symlink(d.join("cars.toml"), d.join("link.toml")).unwrap();
    std::fs::hard_link(&toy, d.join("hard.lspk")).unwrap();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::copy(&toy, d.join("sub/paths.png")).unwrap();
    std::fs::create_dir(d.join("dir.y4m")).unwrap();
    std::fs::write(
        d.join("long-name.toml"),
        format!(
            "frames = 10\n[[instance]]\nmodel = \"{}\"\n",
            "x".repeat(1000 << 10)
        ),
    )
    .unwrap();
}

/// Every file under `d` (symlinks not followed) with its bytes.
fn snapshot(d: &Path) -> std::collections::BTreeMap<PathBuf, Vec<u8>> {
    let mut all = std::collections::BTreeMap::new();
    let mut todo = vec![d.to_path_buf()];
    while let Some(dir) = todo.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let e = e.unwrap();
            let t = e.file_type().unwrap();
            if t.is_dir() {
                todo.push(e.path());
                all.insert(e.path(), b"<folder>".to_vec());
            } else if t.is_symlink() {
                all.insert(e.path(), b"<symlink>".to_vec());
            } else {
                all.insert(e.path(), std::fs::read(e.path()).unwrap());
            }
        }
    }
    all
}

#[test]
fn every_command_line_case_is_refused_and_changes_nothing() {
    let rows = commands();
    assert!(rows.len() >= 30, "{} command rows", rows.len());
    for (case, command, status, fragment) in &rows {
        let d = tempfile::tempdir().unwrap();
        // A copy of the folder per case (links made anew).
        command_folder(d.path());
        let t = d.path().to_str().unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let fill = |s: &str| {
            s.replace("$T", t)
                .replace("$C", corpus().to_str().unwrap())
                .replace("$R", root.to_str().unwrap())
        };
        let args: Vec<String> = fill(command).split_whitespace().map(String::from).collect();
        let before = snapshot(d.path());
        let out = Command::new(env!("CARGO_BIN_EXE_lanesprite"))
            .args(&args)
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        let what = format!("{case} ({command})");
        assert_eq!(
            out.status.code(),
            Some(*status),
            "{what}: status; stderr: {err}"
        );
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        assert_eq!(lines.len(), 1, "{what}: one stderr line: {err}");
        let line = lines[0];
        assert!(line.starts_with("lanesprite:"), "{what}: {line}");
        assert_terminal_safe(&what, line);
        let want = fill(fragment);
        assert!(
            line.contains(&want),
            "{what}: {line:?} should contain {want:?}"
        );
        assert!(
            !line.contains("panic") && !line.contains("internal error"),
            "{what}: {line}"
        );
        assert_eq!(
            snapshot(d.path()).keys().collect::<Vec<_>>(),
            before.keys().collect::<Vec<_>>(),
            "{what}: files added or removed"
        );
        assert!(snapshot(d.path()) == before, "{what}: a file changed");
    }
}

#[test]
fn every_corpus_file_is_refused_as_the_table_says() {
    let rows = table();
    assert!(rows.len() >= 30, "{} rows", rows.len());
    for (file, role, fragment) in &rows {
        expect_bad(&corpus().join(file), *role, fragment);
    }
}

#[test]
fn the_good_counterparts_are_good() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("scene.lspk");
    let (code, err) = lanesprite(&[
        Path::new("analyze"),
        Path::new("-i"),
        &good_clip(d.path()),
        Path::new("-a"),
        &good_annotations(d.path()),
        Path::new("-o"),
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.exists());
}

#[test]
fn the_table_lists_every_corpus_file() {
    let listed: Vec<String> = table().into_iter().map(|r| r.0).collect();
    for sub in ["packs", "annotations", "video", "scenarios"] {
        for e in std::fs::read_dir(corpus().join(sub)).unwrap() {
            let name = format!("{sub}/{}", e.unwrap().file_name().to_string_lossy());
            assert!(listed.contains(&name), "{name} is not in README.md");
        }
    }
}

#[test]
fn a_pack_over_the_size_limit_is_refused_before_it_is_read() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.lspk");
    // Sparse: the size is declared, no gigabyte is written or read.
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(lanesprite::limits::MAX_PACK_BYTES + 1).unwrap();
    expect_bad(&p, Role::Pack, "MAX_PACK_BYTES");
}

#[test]
fn an_annotation_file_over_the_size_limit_is_refused() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("huge.toml");
    let f = std::fs::File::create(&p).unwrap();
    f.set_len(lanesprite::limits::MAX_ANNOTATION_TOML_BYTES + 1)
        .unwrap();
    expect_bad(&p, Role::Annotations, "MAX_ANNOTATION_TOML_BYTES");
}

/// A LabelMe folder is held whole while imported: its JSON files' sizes
/// are summed before any is read (129 sparse files at the per-file limit).
#[test]
fn a_labelme_folder_over_its_total_size_is_refused_before_reading() {
    use lanesprite::limits::{MAX_ANNOTATION_BYTES, MAX_LABELME_FOLDER_BYTES};
    let d = tempfile::tempdir().unwrap();
    let dir = d.path().join("labelme");
    std::fs::create_dir(&dir).unwrap();
    let n = MAX_LABELME_FOLDER_BYTES / MAX_ANNOTATION_BYTES + 1;
    for i in 0..n {
        let f = std::fs::File::create(dir.join(format!("frame_{i:06}.json"))).unwrap();
        f.set_len(MAX_ANNOTATION_BYTES).unwrap();
    }
    expect_bad(&dir, Role::Annotations, "(MAX_LABELME_FOLDER_BYTES)");
}

#[test]
fn annotation_counts_over_their_limits_are_refused() {
    use lanesprite::limits::{MAX_ANNOTATED_VEHICLES, MAX_KEYS, MAX_MASK_VERTICES};
    let d = tempfile::tempdir().unwrap();
    // One vehicle with a key more than the limit.
    let keys: Vec<String> = (0..=MAX_KEYS).map(key).collect();
    let p = d.path().join("many-keys.toml");
    std::fs::write(
        &p,
        format!(
            "[[vehicle]]\nname = \"a\"\nkeys = [\n{}\n]\n",
            keys.join(",\n")
        ),
    )
    .unwrap();
    expect_bad(&p, Role::Annotations, "MAX_KEYS");
    // A vehicle more than the limit.
    let one = format!("keys = [{}, {}, {}]\n", key(2), key(10), key(18));
    let text: String = (0..=MAX_ANNOTATED_VEHICLES)
        .map(|i| format!("[[vehicle]]\nname = \"v{i}\"\n{one}"))
        .collect();
    let p = d.path().join("many-vehicles.toml");
    std::fs::write(&p, text).unwrap();
    expect_bad(&p, Role::Annotations, "MAX_ANNOTATED_VEHICLES");
    // A mask of 100 000 vertices, far over the limit: refused at once (its
    // vertices' lines are looked up in log time, not by rescanning the
    // file per vertex, which took seconds).
    let n = 100_000.max(MAX_MASK_VERTICES + 1);
    let mask: Vec<String> = (0..n)
        .map(|i| {
            let a = i as f64 / n as f64 * std::f64::consts::TAU;
            format!("[{:.3}, {:.3}]", 10.0 + 4.0 * a.cos(), 8.0 + 3.0 * a.sin())
        })
        .collect();
    let p = d.path().join("many-vertices.toml");
    std::fs::write(
        &p,
        format!(
            "[[vehicle]]\nname = \"a\"\nkeys = [\n{{ frame = 2, window = [5, 4, 15, 12], mask = [{}] }},\n{},\n{}\n]\n",
            mask.join(", "),
            key(10),
            key(18)
        ),
    )
    .unwrap();
    expect_bad(&p, Role::Annotations, "MAX_MASK_VERTICES");
}

#[test]
fn a_video_declaring_too_many_frames_is_refused_before_the_first_pass() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("long.y4m");
    let header = b"YUV4MPEG2 W1 H1 F25:1 Cmono\n";
    std::fs::write(&p, header).unwrap();
    // 1×1 mono: 7 bytes a frame ("FRAME\n" + 1); sparse beyond the header.
    let frames = lanesprite::limits::MAX_VIDEO_FRAMES as u64 + 1;
    let f = std::fs::OpenOptions::new().write(true).open(&p).unwrap();
    f.set_len(header.len() as u64 + 7 * frames).unwrap();
    expect_bad(&p, Role::Video, "MAX_VIDEO_FRAMES");
}
