//! The one error type of video input and output.
//!
//! Every message is one line that starts with the file (or `stdin`/`stdout`)
//! and says what is wrong with it, so the CLI can print it as is and exit 2.

use std::io;
use std::path::{Path, PathBuf};

/// Largest frame width or height any reader accepts, checked from the header
/// before a frame buffer is allocated.
pub const MAX_DIMENSION: usize = 8192;

/// Why reading or writing a video failed; `Display` is one line naming the file.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    /// The input path does not exist.
    #[error("{}: not found", .path.display())]
    NotFound {
        /// The missing path.
        path: PathBuf,
    },
    /// The folder an output file goes into does not exist.
    #[error("{}: output folder not found", .dir.display())]
    NoOutputFolder {
        /// The missing folder.
        dir: PathBuf,
    },
    /// An output that cannot be written as named (a folder where a file
    /// goes, an extension we do not write, no device named).
    #[error("{}: {what}", .path.display())]
    BadOutput {
        /// The output as named.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// An operating-system error while reading, writing, creating or renaming.
    #[error("{}: {}", .path.display(), .cause)]
    Io {
        /// The file being accessed.
        path: PathBuf,
        /// The underlying error (kept as a field, not a `source`, so the
        /// one-line message is not repeated in error chains).
        cause: io::Error,
    },
    /// A well-formed input in a format or variant we do not read (4:2:2,
    /// 10-bit, 16-bit PNG, ASCII PGM, ...).
    #[error("{}: unsupported format: {}", .path.display(), .what)]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is unsupported.
        what: String,
    },
    /// The input is not what its name says (bad header, corrupt data).
    #[error("{}: invalid: {}", .path.display(), .what)]
    Malformed {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The input ends inside a frame (frame index 0-based).
    #[error("{}: truncated at frame {frame} (need {need} bytes, have {have})", .path.display())]
    Truncated {
        /// The file.
        path: PathBuf,
        /// 0-based index of the incomplete frame.
        frame: usize,
        /// Bytes the frame's data needs.
        need: usize,
        /// Bytes of frame data present.
        have: usize,
    },
    /// A frame's size or layout differs from the first frame (or from the
    /// stream a sink was opened for).
    #[error("{}: {found} differs from {expected} of {reference}", .path.display())]
    SizeMismatch {
        /// The offending file (or the output).
        path: PathBuf,
        /// What this frame is, e.g. `320x200 Mono`.
        found: String,
        /// What was expected, e.g. `320x240 Mono`.
        expected: String,
        /// Where the expectation comes from (the first frame's file, or `the stream header`).
        reference: String,
    },
    /// A number is missing in a numbered frame sequence.
    #[error("{}: frame number {missing} is missing (sequence jumps from {} to {})", .dir.display(), .before.display(), .after.display())]
    MissingFrame {
        /// The folder.
        dir: PathBuf,
        /// The first missing number.
        missing: u64,
        /// The file before the gap.
        before: PathBuf,
        /// The file after the gap.
        after: PathBuf,
    },
    /// Two files of a numbered sequence carry the same number.
    #[error("{}: frame number {number} appears twice (also {})", .path.display(), .other.display())]
    DuplicateFrame {
        /// One of the files.
        path: PathBuf,
        /// The other file.
        other: PathBuf,
        /// The shared number.
        number: u64,
    },
    /// The input needs ffmpeg, which is not on PATH.
    #[error("{}: reading this format needs ffmpeg, which is not installed (run scripts/setup.sh)", .path.display())]
    FfmpegMissing {
        /// The input that needed ffmpeg.
        path: PathBuf,
    },
    /// ffmpeg exited unsuccessfully.
    #[error("{}: ffmpeg failed ({status}): {stderr}", .path.display())]
    FfmpegFailed {
        /// The input given to ffmpeg.
        path: PathBuf,
        /// The exit status, e.g. `exit status: 1`.
        status: String,
        /// ffmpeg's last non-empty stderr line.
        stderr: String,
    },
    /// ffmpeg failed for lack of memory or another resource, or was killed
    /// by a signal: the machine's fault, not the input's.
    #[error("{}: ffmpeg failed ({status}), not for the input's sake: {stderr}", .path.display())]
    FfmpegResources {
        /// The input given to ffmpeg.
        path: PathBuf,
        /// The exit status or signal.
        status: String,
        /// ffmpeg's last non-empty stderr line.
        stderr: String,
    },
    /// A frame buffer could not be allocated.
    #[error("{}: {what}", .path.display())]
    OutOfMemory {
        /// The input.
        path: PathBuf,
        /// What could not be had (`out of memory: ...`).
        what: String,
    },
    /// The frame size in a header exceeds [`MAX_DIMENSION`].
    #[error("{}: frame size {width}x{height} exceeds the limit of {max}x{max}", .path.display())]
    LimitsExceeded {
        /// The file.
        path: PathBuf,
        /// Width in the header.
        width: usize,
        /// Height in the header.
        height: usize,
        /// The limit per dimension.
        max: usize,
    },
    /// The reader of a stream output (a pipe on stdout) went away; the CLI
    /// exits cleanly on this.
    #[error("{}: reader closed the pipe", .path.display())]
    ReaderClosed {
        /// The output (`stdout`).
        path: PathBuf,
    },
}

impl VideoError {
    /// An [`VideoError::Io`] for `path`, or [`VideoError::NotFound`] when the
    /// error says the file does not exist.
    pub fn io(path: &Path, cause: io::Error) -> VideoError {
        if cause.kind() == io::ErrorKind::NotFound {
            VideoError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            VideoError::Io {
                path: path.to_path_buf(),
                cause,
            }
        }
    }

    /// A [`VideoError::Malformed`] for `path`.
    pub fn malformed(path: &Path, what: impl Into<String>) -> VideoError {
        VideoError::Malformed {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }

    /// A [`VideoError::Unsupported`] for `path`.
    pub fn unsupported(path: &Path, what: impl Into<String>) -> VideoError {
        VideoError::Unsupported {
            path: path.to_path_buf(),
            what: what.into(),
        }
    }

    /// Whether this error is a bad input (exit status 2) rather than an
    /// environment failure; `ReaderClosed` is neither and is handled apart.
    pub fn is_bad_input(&self) -> bool {
        !matches!(
            self,
            VideoError::Io { .. }
                | VideoError::FfmpegMissing { .. }
                | VideoError::FfmpegResources { .. }
                | VideoError::OutOfMemory { .. }
                | VideoError::ReaderClosed { .. }
        )
    }
}

/// Fails with [`VideoError::LimitsExceeded`] when `width` or `height` exceeds
/// [`MAX_DIMENSION`]; called on header values before any frame allocation.
pub(crate) fn check_limits(path: &Path, width: usize, height: usize) -> Result<(), VideoError> {
    if width > MAX_DIMENSION || height > MAX_DIMENSION {
        return Err(VideoError::LimitsExceeded {
            path: path.to_path_buf(),
            width,
            height,
            max: MAX_DIMENSION,
        });
    }
    if width == 0 || height == 0 {
        return Err(VideoError::malformed(
            path,
            format!("frame size {width}x{height} is empty"),
        ));
    }
    Ok(())
}
