//! Folders of numbered frames: a source reading PNG/PGM files in number
//! order, one at a time, and a sink writing numbered PNGs.
//!
//! A frame file is any `.png` or `.pgm` (case-insensitive) whose stem
//! contains a number; the last run of digits in the stem is its number
//! (`frame_0001.png` → 1, `000.pgm` → 0, `cam2_17.png` → 17). Other files are
//! ignored. Numbers must run on without gaps from the smallest one; every
//! frame must have the first frame's size and layout. A folder has no frame
//! rate: 25 fps (ffmpeg's default for image sequences) unless overridden.

use std::fs::{self, File};
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

use super::atomic::TempDir;
use super::pgm::read_pgm;
use super::pngio::{encode_frame, read_png};
use super::{check_frame, Frame, FrameSink, FrameSource, VideoError, VideoInfo};

/// Frame rate of a folder when the caller gives none.
const FOLDER_FPS: (u32, u32) = (25, 1);

/// The number in a frame file name, if it is a PNG/PGM frame.
fn frame_number(path: &Path) -> Option<u64> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    if ext != "png" && ext != "pgm" {
        return None;
    }
    let stem = path.file_stem()?.to_str()?;
    let end = stem.rfind(|c: char| c.is_ascii_digit())? + 1;
    let start = stem[..end]
        .rfind(|c: char| !c.is_ascii_digit())
        .map_or(0, |i| i + 1);
    stem[start..end].parse().ok()
}

fn read_frame_file(path: &Path, index: usize) -> Result<Frame, VideoError> {
    let is_pgm = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("pgm"));
    if is_pgm {
        let file = File::open(path).map_err(|e| VideoError::io(path, e))?;
        read_pgm(&mut BufReader::new(file), path, index)
    } else {
        read_png(path)
    }
}

fn describe(f: &Frame) -> String {
    format!("{}x{} {:?}", f.width, f.height, f.layout)
}

/// Streams the numbered PNG/PGM frames of a folder in number order, reading
/// one file per frame.
pub struct FolderSource {
    files: Vec<PathBuf>,
    next: usize,
    first: Option<Frame>,
    info: VideoInfo,
}

impl FolderSource {
    /// Lists and checks the sequence in `dir` and reads its first frame.
    pub fn open(dir: &Path, fps_override: Option<(u32, u32)>) -> Result<FolderSource, VideoError> {
        let mut numbered = Vec::new();
        for entry in fs::read_dir(dir).map_err(|e| VideoError::io(dir, e))? {
            let path = entry.map_err(|e| VideoError::io(dir, e))?.path();
            if let Some(n) = frame_number(&path) {
                if path.is_file() {
                    numbered.push((n, path));
                }
            }
        }
        numbered.sort();
        if numbered.is_empty() {
            return Err(VideoError::malformed(
                dir,
                "folder holds no numbered .png or .pgm frames",
            ));
        }
        for pair in numbered.windows(2) {
            let ((a, pa), (b, pb)) = (&pair[0], &pair[1]);
            if a == b {
                return Err(VideoError::DuplicateFrame {
                    path: pb.clone(),
                    other: pa.clone(),
                    number: *a,
                });
            }
            if *b != a + 1 {
                return Err(VideoError::MissingFrame {
                    dir: dir.to_path_buf(),
                    missing: a + 1,
                    before: pa.clone(),
                    after: pb.clone(),
                });
            }
        }
        let files: Vec<PathBuf> = numbered.into_iter().map(|(_, p)| p).collect();
        let first = read_frame_file(&files[0], 0)?;
        let info = VideoInfo {
            layout: first.layout,
            width: first.width,
            height: first.height,
            fps: fps_override.unwrap_or(FOLDER_FPS),
            frames: Some(files.len()),
        };
        Ok(FolderSource {
            files,
            next: 1,
            first: Some(first),
            info,
        })
    }
}

impl FrameSource for FolderSource {
    fn info(&self) -> VideoInfo {
        self.info
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        if let Some(f) = self.first.take() {
            return Ok(Some(f));
        }
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        let frame = read_frame_file(path, self.next)?;
        let i = &self.info;
        if (frame.width, frame.height, frame.layout) != (i.width, i.height, i.layout) {
            return Err(VideoError::SizeMismatch {
                path: path.clone(),
                found: describe(&frame),
                expected: format!("{}x{} {:?}", i.width, i.height, i.layout),
                reference: self.files[0].display().to_string(),
            });
        }
        self.next += 1;
        Ok(Some(frame))
    }
}

/// The number of a frame file of our own naming (`{:06}.png`, as
/// [`PngFolderSink`] writes them), if `name` is one.
fn our_frame_number(name: &str) -> Option<u64> {
    let stem = name.strip_suffix(".png")?;
    let n: u64 = stem.parse().ok()?;
    (stem.bytes().all(|b| b.is_ascii_digit()) && format!("{n:06}") == stem).then_some(n)
}

/// Writes frames as `000000.png`, `000001.png`, ... into a folder.
///
/// The frames of a run go into a private temporary folder inside it
/// (`.NAME.lanesprite-PID-N.tmp/`, each file fsynced), and
/// [`FrameSink::finish`] moves them into place and then removes the
/// numbered frames of our naming that an earlier, longer run left (those
/// numbered from this run's count on): the folder then holds exactly this
/// run's frames, and other files in it are left alone. A run that fails (a
/// full disk, a bad frame) drops the temporary folder: the folder is left
/// as it was, with no partial sequence. A run stopped by a signal finishes,
/// keeping the frames written (see [`crate::interrupt`]). Frames appear in
/// the folder at the end of the run, not one by one.
pub struct PngFolderSink {
    dir: PathBuf,
    width: usize,
    height: usize,
    index: usize,
    temp: TempDir,
}

impl PngFolderSink {
    /// Creates `dir` (and parents) if missing; frames must be `info`'s size.
    pub fn create(dir: &Path, info: &VideoInfo) -> Result<PngFolderSink, VideoError> {
        if dir.exists() && !dir.is_dir() {
            return Err(VideoError::malformed(
                dir,
                "output exists and is not a folder",
            ));
        }
        fs::create_dir_all(dir).map_err(|e| VideoError::io(dir, e))?;
        let temp = TempDir::create_in(dir)?;
        Ok(PngFolderSink {
            dir: dir.to_path_buf(),
            width: info.width,
            height: info.height,
            index: 0,
            temp,
        })
    }
}

impl FrameSink for PngFolderSink {
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
        let name = format!("{:06}.png", self.index);
        let path = self.dir.join(&name);
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(VideoError::SizeMismatch {
                path,
                found: describe(frame),
                expected: format!("{}x{}", self.width, self.height),
                reference: "the output's video info".into(),
            });
        }
        check_frame(&path, frame)?;
        let temp = self.temp.path().join(&name);
        let result = (|| {
            let file = fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&temp)?;
            let mut w = BufWriter::new(file);
            encode_frame(&mut w, frame)?;
            let file = w.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()
        })();
        result.map_err(|e| VideoError::io(&path, e))?;
        self.index += 1;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<(), VideoError> {
        let PngFolderSink {
            dir, index, temp, ..
        } = *self;
        temp.while_kept(|t| {
            for i in 0..index {
                let name = format!("{i:06}.png");
                fs::rename(t.join(&name), dir.join(&name))
                    .map_err(|e| VideoError::io(&dir.join(&name), e))?;
            }
            // What an earlier, longer run left.
            for e in fs::read_dir(&dir).map_err(|e| VideoError::io(&dir, e))? {
                let e = e.map_err(|e| VideoError::io(&dir, e))?;
                let name = e.file_name();
                let stale = name
                    .to_str()
                    .and_then(our_frame_number)
                    .is_some_and(|n| n >= index as u64);
                if stale {
                    fs::remove_file(e.path()).map_err(|err| VideoError::io(&e.path(), err))?;
                }
            }
            Ok(())
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{open, write_png, Layout};

    fn mono(w: usize, h: usize, v: u8) -> Frame {
        Frame::filled(Layout::Mono, w, h, [v, 0, 0])
    }

    #[test]
    fn numbers_from_names() {
        assert_eq!(frame_number(Path::new("frame_0001.png")), Some(1));
        assert_eq!(frame_number(Path::new("000.pgm")), Some(0));
        assert_eq!(frame_number(Path::new("cam2_17.PNG")), Some(17));
        assert_eq!(frame_number(Path::new("12.txt")), None);
        assert_eq!(frame_number(Path::new("cover.png")), None);
    }

    #[test]
    fn reads_sorted_by_number_and_mixed_png_pgm() {
        let dir = tempfile::tempdir().expect("tempdir");
        // 9 < 10 numerically, not as strings.
        write_png(&dir.path().join("f9.png"), &mono(4, 2, 9)).expect("w");
        write_png(&dir.path().join("f10.png"), &mono(4, 2, 10)).expect("w");
        let mut pgm = b"P5 4 2 255\n".to_vec();
        pgm.extend_from_slice(&[11; 8]);
        fs::write(dir.path().join("f11.pgm"), pgm).expect("w");
        fs::write(dir.path().join("notes.txt"), "x").expect("w");
        let mut src = open(dir.path()).expect("open");
        let info = src.info();
        assert_eq!(
            (info.width, info.height, info.layout, info.frames),
            (4, 2, Layout::Mono, Some(3))
        );
        let mut seen = Vec::new();
        while let Some(f) = src.next_frame().expect("frame") {
            seen.push(f.planes[0][0]);
        }
        assert_eq!(seen, vec![9, 10, 11]);
    }

    #[test]
    fn gap_is_an_error_naming_the_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        for n in [1, 2, 4] {
            write_png(
                &dir.path().join(format!("frame_{n:04}.png")),
                &mono(2, 2, 0),
            )
            .expect("w");
        }
        let err = open(dir.path()).err().expect("gap must fail");
        assert!(
            matches!(err, VideoError::MissingFrame { missing: 3, .. }),
            "{err}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("frame_0002.png") && msg.contains("frame_0004.png"),
            "{msg}"
        );
    }

    #[test]
    fn duplicate_number_is_an_error() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_png(&dir.path().join("a1.png"), &mono(2, 2, 0)).expect("w");
        write_png(&dir.path().join("b01.png"), &mono(2, 2, 0)).expect("w");
        let err = open(dir.path()).err().expect("duplicate must fail");
        assert!(
            matches!(err, VideoError::DuplicateFrame { number: 1, .. }),
            "{err}"
        );
    }

    #[test]
    fn size_mismatch_names_the_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        write_png(&dir.path().join("000.png"), &mono(4, 4, 0)).expect("w");
        write_png(&dir.path().join("001.png"), &mono(4, 4, 0)).expect("w");
        write_png(&dir.path().join("002.png"), &mono(4, 3, 0)).expect("w");
        let mut src = open(dir.path()).expect("open");
        assert!(src.next_frame().expect("0").is_some());
        assert!(src.next_frame().expect("1").is_some());
        let err = src.next_frame().expect_err("mismatch");
        assert!(matches!(err, VideoError::SizeMismatch { .. }), "{err}");
        let msg = err.to_string();
        assert!(
            msg.contains("002.png") && msg.contains("4x3") && msg.contains("000.png"),
            "{msg}"
        );
    }

    #[test]
    fn png_folder_sink_round_trip() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("out/frames");
        let info = VideoInfo {
            layout: Layout::Mono,
            width: 3,
            height: 2,
            fps: (30, 1),
            frames: None,
        };
        let mut sink = crate::io::open_sink(out.to_str().expect("utf8"), &info).expect("sink");
        for v in 0..3 {
            sink.write_frame(&mono(3, 2, v * 40)).expect("write");
        }
        assert!(sink.write_frame(&mono(2, 2, 0)).is_err());
        sink.finish().expect("finish");
        let names: Vec<String> = {
            let mut v: Vec<_> = fs::read_dir(&out)
                .expect("ls")
                .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
                .collect();
            v.sort();
            v
        };
        assert_eq!(names, vec!["000000.png", "000001.png", "000002.png"]);
        let mut src = open(&out).expect("reopen");
        let mut vals = Vec::new();
        while let Some(f) = src.next_frame().expect("frame") {
            vals.push(f.planes[0][0]);
        }
        assert_eq!(vals, vec![0, 40, 80]);
    }

    fn listing(dir: &Path) -> Vec<String> {
        let mut v: Vec<_> = fs::read_dir(dir)
            .expect("ls")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_shorter_rerun_leaves_exactly_its_frames_and_other_files() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("frames");
        let info = VideoInfo {
            layout: Layout::Mono,
            width: 3,
            height: 2,
            fps: (30, 1),
            frames: None,
        };
        let run = |n: u8| {
            let mut sink = PngFolderSink::create(&out, &info).expect("sink");
            for v in 0..n {
                sink.write_frame(&mono(3, 2, v)).expect("write");
            }
            Box::new(sink).finish().expect("finish");
        };
        run(5);
        fs::write(out.join("notes.txt"), "mine").expect("w");
        fs::write(out.join("0000007.png"), "not our naming").expect("w");
        run(2);
        assert_eq!(
            listing(&out),
            vec!["000000.png", "0000007.png", "000001.png", "notes.txt"]
        );
        assert_eq!(our_frame_number("000123.png"), Some(123));
        assert_eq!(our_frame_number("1234567.png"), Some(1234567));
        assert_eq!(our_frame_number("0000007.png"), None);
        assert_eq!(our_frame_number("12.png"), None);
    }

    #[test]
    fn a_failed_run_leaves_the_folder_as_it_was() {
        let dir = tempfile::tempdir().expect("tempdir");
        let out = dir.path().join("frames");
        let info = VideoInfo {
            layout: Layout::Mono,
            width: 3,
            height: 2,
            fps: (30, 1),
            frames: None,
        };
        let mut sink = PngFolderSink::create(&out, &info).expect("sink");
        sink.write_frame(&mono(3, 2, 1)).expect("write");
        sink.write_frame(&mono(3, 2, 2)).expect("write");
        // A frame of the wrong size fails the run; the sink is dropped.
        assert!(sink.write_frame(&mono(2, 2, 0)).is_err());
        drop(sink);
        assert!(listing(&out).is_empty(), "{:?}", listing(&out));
    }
}
