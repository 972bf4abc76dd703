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
use std::io::BufReader;
use std::path::{Path, PathBuf};

use super::pgm::read_pgm;
use super::pngio::{read_png, write_png};
use super::{Frame, FrameSink, FrameSource, VideoError, VideoInfo};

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

/// Writes frames as `000000.png`, `000001.png`, ... into a folder, each
/// file atomically (temporary file + rename).
pub struct PngFolderSink {
    dir: PathBuf,
    width: usize,
    height: usize,
    index: usize,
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
        Ok(PngFolderSink {
            dir: dir.to_path_buf(),
            width: info.width,
            height: info.height,
            index: 0,
        })
    }
}

impl FrameSink for PngFolderSink {
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
        let path = self.dir.join(format!("{:06}.png", self.index));
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(VideoError::SizeMismatch {
                path,
                found: describe(frame),
                expected: format!("{}x{}", self.width, self.height),
                reference: "the output's video info".into(),
            });
        }
        write_png(&path, frame)?;
        self.index += 1;
        Ok(())
    }

    fn finish(self: Box<Self>) -> Result<(), VideoError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{open, Layout};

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
}
