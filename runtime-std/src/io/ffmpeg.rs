//! Any other container (`.avi`, `.mp4`, ...) through an `ffmpeg` child
//! process that decodes to Y4M on its stdout, read by [`Y4mSource`].
//!
//! The command is `ffmpeg -v error -nostdin -i FILE -map 0:v:0 -fps_mode
//! passthrough -f yuv4mpegpipe -pix_fmt yuv420p -` (`gray` instead of
//! `yuv420p` when a grey stream is asked for). `-fps_mode passthrough`
//! (ffmpeg 5.1 or newer) delivers exactly the decoded frames: without it
//! ffmpeg re-times to the header rate and duplicates or drops frames (one
//! extra frame on `cdnet-highway.avi`), which would break "output frame `f`
//! is input frame `f`". A frame-rate override only changes the reported
//! rate. stderr is drained by
//! a thread keeping the last non-empty line for the error message. The child
//! is killed and reaped when the source is dropped.

use std::ffi::OsString;
use std::io::{self, BufRead, BufReader, ErrorKind, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdout, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;

use super::yuv4mpeg::Y4mSource;
use super::{Frame, FrameSource, OpenOptions, VideoError, VideoInfo};

/// Streams the frames ffmpeg decodes from a file.
pub struct FfmpegSource {
    path: PathBuf,
    inner: Option<Y4mSource<BufReader<ChildStdout>>>,
    child: Child,
    stderr: Option<JoinHandle<String>>,
    info: VideoInfo,
    reaped: bool,
}

fn last_line<R: Read>(r: R) -> String {
    let mut last = String::new();
    let mut reader = BufReader::new(r);
    let mut buf = Vec::new();
    loop {
        buf.clear();
        match reader.read_until(b'\n', &mut buf) {
            Ok(0) | Err(_) => break,
            Ok(_) => {
                let line = String::from_utf8_lossy(&buf);
                let line = line.trim();
                if !line.is_empty() {
                    last = line.to_string();
                }
            }
        }
    }
    last
}

impl FfmpegSource {
    /// Spawns ffmpeg on `path` and reads the Y4M stream header it produces.
    pub fn open(path: &Path, options: &OpenOptions) -> Result<FfmpegSource, VideoError> {
        // A name with a colon could be taken for a protocol ("rtsp:"); say "file:".
        let mut input = OsString::new();
        if path.to_string_lossy().contains(':') {
            input.push("file:");
        }
        input.push(path.as_os_str());
        let pix_fmt = if options.gray { "gray" } else { "yuv420p" };
        let mut child = Command::new(&options.ffmpeg)
            .args(["-v", "error", "-nostdin", "-i"])
            .arg(&input)
            .args([
                "-map",
                "0:v:0",
                "-fps_mode",
                "passthrough",
                "-f",
                "yuv4mpegpipe",
                "-pix_fmt",
                pix_fmt,
                "-",
            ])
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| match e.kind() {
                ErrorKind::NotFound => VideoError::FfmpegMissing {
                    path: path.to_path_buf(),
                },
                _ => VideoError::Io {
                    path: path.to_path_buf(),
                    cause: e,
                },
            })?;
        let stderr = child
            .stderr
            .take()
            .map(|s| std::thread::spawn(move || last_line(s)));
        let Some(stdout) = child.stdout.take() else {
            let _ = child.kill();
            let _ = child.wait();
            return Err(VideoError::Io {
                path: path.to_path_buf(),
                cause: io::Error::other("no stdout pipe"),
            });
        };
        let mut source = FfmpegSource {
            path: path.to_path_buf(),
            inner: None,
            child,
            stderr,
            info: VideoInfo {
                layout: super::Layout::Yuv420,
                width: 0,
                height: 0,
                fps: (0, 0),
                frames: None,
            },
            reaped: false,
        };
        match Y4mSource::new(BufReader::new(stdout), path, options.fps_override, None) {
            Ok(inner) => {
                source.info = inner.info();
                source.inner = Some(inner);
                Ok(source)
            }
            Err(e) => Err(source.fail(e)),
        }
    }

    /// Reaps the child (after its stdout is closed); returns its status.
    fn reap(&mut self) -> Option<ExitStatus> {
        self.inner = None;
        let status = self.child.wait().ok();
        self.reaped = true;
        status
    }

    fn stderr_line(&mut self) -> String {
        self.stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default()
    }

    /// Turns a read error into ffmpeg's own failure when ffmpeg failed.
    fn fail(&mut self, e: VideoError) -> VideoError {
        // Our own checks (size limit, format) fail while ffmpeg still runs:
        // stop it and report ours, not the broken pipe it would then die of.
        if !matches!(
            e,
            VideoError::Truncated { .. } | VideoError::Malformed { .. } | VideoError::Io { .. }
        ) {
            let _ = self.child.kill();
            self.reap();
            return e;
        }
        match self.reap() {
            Some(status) if !status.success() => {
                let stderr = self.stderr_line();
                ffmpeg_failure(&self.path, status, stderr)
            }
            _ => e,
        }
    }
}

/// What ffmpeg says when the machine, not the input, is at fault.
const RESOURCE_FAULTS: [&str; 5] = [
    "Cannot allocate memory",
    "Out of memory",
    "No space left on device",
    "Resource temporarily unavailable",
    "Too many open files",
];

/// ffmpeg's failure on `path`: bad input ([`VideoError::FfmpegFailed`],
/// exit status 2) unless it ran out of memory or another resource, or was
/// killed by a signal (the OOM killer's SIGKILL, an abort): then the
/// machine's fault ([`VideoError::FfmpegResources`], exit status 1).
pub(crate) fn ffmpeg_failure(path: &Path, status: ExitStatus, stderr: String) -> VideoError {
    use std::os::unix::process::ExitStatusExt;
    let resources = status.signal().is_some()
        || RESOURCE_FAULTS.iter().any(|f| {
            stderr
                .to_ascii_lowercase()
                .contains(&f.to_ascii_lowercase())
        });
    if resources {
        VideoError::FfmpegResources {
            path: path.to_path_buf(),
            status: status.to_string(),
            stderr,
        }
    } else {
        VideoError::FfmpegFailed {
            path: path.to_path_buf(),
            status: status.to_string(),
            stderr,
        }
    }
}

impl FrameSource for FfmpegSource {
    fn info(&self) -> VideoInfo {
        self.info
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        let mut frame = Frame::empty(&self.info);
        Ok(self.read_into(&mut frame)?.then_some(frame))
    }

    fn read_into(&mut self, dst: &mut Frame) -> Result<bool, VideoError> {
        let Some(inner) = self.inner.as_mut() else {
            return Ok(false);
        };
        match inner.read_into(dst) {
            Ok(true) => Ok(true),
            Ok(false) => match self.reap() {
                Some(status) if !status.success() => {
                    let stderr = self.stderr_line();
                    Err(ffmpeg_failure(&self.path, status, stderr))
                }
                _ => Ok(false),
            },
            Err(e) => Err(self.fail(e)),
        }
    }
}

impl Drop for FfmpegSource {
    fn drop(&mut self) {
        self.inner = None;
        if !self.reaped {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{open_with, Layout};

    const HIGHWAY: &str = "/work/shared/footage/cdnet-highway.avi";

    fn ffmpeg_available() -> bool {
        Command::new("ffmpeg")
            .arg("-version")
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok()
    }

    /// A stand-in for ffmpeg: a shell script that prints `msg` and ends
    /// with `end` (`exit 1`, `kill -9 $$`).
    fn fake_ffmpeg(dir: &Path, msg: &str, end: &str) -> PathBuf {
        use std::os::unix::fs::PermissionsExt;
        let p = dir.join(format!("ffmpeg-{}", end.len()));
        std::fs::write(&p, format!("#!/bin/sh\necho '{msg}' >&2\n{end}\n")).expect("w");
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).expect("chmod");
        p
    }

    #[test]
    fn out_of_memory_is_not_bad_input() {
        let d = tempfile::tempdir().expect("tempdir");
        let clip = d.path().join("clip.avi");
        std::fs::write(&clip, b"RIFF").expect("w");
        let cases = [
            ("[h264 @ 0x1] Cannot allocate memory", "exit 1", false),
            ("Error while decoding stream", "kill -9 $$", false),
            ("Invalid data found when processing input", "exit 1", true),
        ];
        for (msg, end, bad_input) in cases {
            let opts = OpenOptions {
                ffmpeg: fake_ffmpeg(d.path(), msg, end),
                ..OpenOptions::default()
            };
            let e = open_with(&clip, &opts).err().expect("fails");
            assert_eq!(e.is_bad_input(), bad_input, "{msg} / {end}: {e}");
            let line = e.to_string();
            assert!(line.contains("clip.avi"), "{line}");
        }
    }

    #[test]
    fn reads_cdnet_highway() {
        let path = Path::new(HIGHWAY);
        if !ffmpeg_available() || !path.exists() {
            println!("skipping reads_cdnet_highway: ffmpeg or {HIGHWAY} is missing");
            return;
        }
        let opts = OpenOptions {
            fps_override: Some((30, 1)),
            ..OpenOptions::default()
        };
        let mut src = open_with(path, &opts).expect("open");
        let info = src.info();
        assert_eq!(
            (info.layout, info.width, info.height, info.fps),
            (Layout::Yuv420, 320, 240, (30, 1))
        );
        for i in 0..3 {
            let f = src.next_frame().expect("frame").expect("has frames");
            assert_eq!(
                (f.width, f.height, f.planes[1].len()),
                (320, 240, 160 * 120),
                "frame {i}"
            );
        }
        // Dropped mid-stream: the child is killed and reaped.
        drop(src);

        let opts = OpenOptions {
            gray: true,
            ..OpenOptions::default()
        };
        let mut src = open_with(path, &opts).expect("open gray");
        assert_eq!(src.info().layout, Layout::Mono);
        let mut n = 0;
        while let Some(f) = src.next_frame().expect("frame") {
            assert_eq!(f.planes.len(), 1);
            n += 1;
        }
        // SOURCES.md: 1699 frames; the header rate is passed through unchanged.
        assert_eq!(n, 1699);
        assert_eq!(src.info().fps, (214748359, 3579125));
        assert_eq!(src.next_frame().expect("after end"), None);
    }

    #[test]
    fn missing_ffmpeg_is_reported() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("clip.avi");
        std::fs::write(&p, b"not a video").expect("write");
        let opts = OpenOptions {
            ffmpeg: PathBuf::from("ffmpeg-that-does-not-exist"),
            ..OpenOptions::default()
        };
        let e = open_with(&p, &opts).err().expect("must fail");
        assert!(matches!(e, VideoError::FfmpegMissing { .. }), "{e}");
        assert!(e.to_string().contains("clip.avi"), "{e}");
    }

    #[test]
    fn ffmpeg_failure_reports_its_last_line() {
        if !ffmpeg_available() {
            println!("skipping ffmpeg_failure_reports_its_last_line: ffmpeg is missing");
            return;
        }
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("junk.avi");
        std::fs::write(&p, b"this is not a video at all").expect("write");
        let e = open_with(&p, &OpenOptions::default())
            .err()
            .expect("must fail");
        match &e {
            VideoError::FfmpegFailed { status, stderr, .. } => {
                assert!(!status.is_empty() && !stderr.is_empty(), "{e}");
            }
            other => panic!("expected FfmpegFailed, got {other}"),
        }
        assert!(!e.to_string().contains('\n'), "one line: {e}");
    }

    #[test]
    fn missing_input_is_not_found() {
        let e = open_with(Path::new("/nonexistent/clip.mp4"), &OpenOptions::default())
            .err()
            .expect("fail");
        assert_eq!(e.to_string(), "/nonexistent/clip.mp4: not found");
    }
}
