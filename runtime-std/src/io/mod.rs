//! Owned video frames on the std side, shared by input, analysis and output,
//! and the streaming video input/output layer.
//!
//! Input ([`open`]): a `.y4m` file or `-` (Y4M on stdin), a folder of
//! numbered PNG/PGM frames, or anything else through an `ffmpeg` child
//! process. Output ([`open_sink`]): `-` (Y4M on stdout), a `.y4m` file
//! (written atomically), or a folder of numbered PNGs. Sources hold one
//! frame at a time. Every failure is a [`VideoError`] whose message is one
//! line naming the file.

use std::fs::File;
use std::io::{self, BufReader};
use std::os::fd::AsFd;
use std::path::{Path, PathBuf};

pub use lanesprite_core::frame::Layout;

mod atomic;
mod color;
mod error;
mod ffmpeg;
mod folder;
mod grab;
pub mod identity;
mod pack;
mod pgm;
mod pngio;
pub mod v4l2;
mod yuv4mpeg;

pub use atomic::{atomic_write, remove_all, sweep_stale, Outputs, Scratch};
pub(crate) use atomic::{parent_dir, TempFile};
pub use color::{convert, rgb_to_yuv420, yuv420_to_rgb};
pub use error::{VideoError, MAX_DIMENSION};
pub use ffmpeg::FfmpegSource;
pub use folder::{FolderSource, PngFolderSink};
pub use grab::grab_frames;
pub use identity::{check_distinct, AliasError, Named};
pub use pack::{read_pack, read_pack_bytes, PackBytes, PackFault, PackFileError, HUGE_PAGE_MIN};
pub use pgm::read_pgm;
pub use pngio::{encode_gray_png, read_png, write_gray_png, write_png};
pub use yuv4mpeg::{Y4mFileSink, Y4mSource, Y4mStreamSink};

/// One decoded frame: `layout.planes()` planes of 8-bit samples, each packed
/// row after row without padding, at the sizes `Layout::plane_size` gives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Plane layout.
    pub layout: Layout,
    /// Luma (or full-resolution) width in pixels.
    pub width: usize,
    /// Luma (or full-resolution) height in pixels.
    pub height: usize,
    /// The planes, `planes[p].len() == w_p * h_p`.
    pub planes: Vec<Vec<u8>>,
}

impl Frame {
    /// A frame of `info`'s layout and size with no samples yet: the target
    /// of a first [`FrameSource::read_into`].
    pub fn empty(info: &VideoInfo) -> Frame {
        Frame {
            layout: info.layout,
            width: info.width,
            height: info.height,
            planes: Vec::new(),
        }
    }

    /// A frame with every sample of plane `p` set to `fill[p]`.
    pub fn filled(layout: Layout, width: usize, height: usize, fill: [u8; 3]) -> Frame {
        let planes = (0..layout.planes())
            .map(|p| {
                let (w, h) = layout.plane_size(p, width, height);
                vec![fill[p]; w * h]
            })
            .collect();
        Frame {
            layout,
            width,
            height,
            planes,
        }
    }

    /// Size `(width, height)` of plane `p`.
    pub fn plane_size(&self, p: usize) -> (usize, usize) {
        self.layout.plane_size(p, self.width, self.height)
    }
}

/// What a source delivers: layout, size, frame rate and (when known) length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VideoInfo {
    /// Plane layout of every frame.
    pub layout: Layout,
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels.
    pub height: usize,
    /// Frame rate as `(numerator, denominator)` frames per second.
    pub fps: (u32, u32),
    /// Number of frames, when known without reading them all.
    pub frames: Option<usize>,
}

/// A stream of frames read one at a time (never a whole video in memory).
pub trait FrameSource: Send {
    /// Layout, size, rate and length of the stream.
    fn info(&self) -> VideoInfo;
    /// The next frame, `Ok(None)` at the clean end of the stream.
    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError>;

    /// The next frame into `dst`, reusing its planes (sources that can do so
    /// allocate nothing once `dst` has the stream's size); `Ok(false)` at the
    /// clean end of the stream.
    fn read_into(&mut self, dst: &mut Frame) -> Result<bool, VideoError> {
        match self.next_frame()? {
            Some(f) => {
                *dst = f;
                Ok(true)
            }
            None => Ok(false),
        }
    }
}

/// A destination for frames; the output is complete only after `finish`.
pub trait FrameSink: Send {
    /// Appends one frame (converted to the output's layout if needed).
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError>;
    /// Completes the output (renames a temporary file into place, flushes).
    fn finish(self: Box<Self>) -> Result<(), VideoError>;
    /// Whether a run stopped early (by a termination signal) finishes this
    /// output with the frames written so far (a stream, a folder), or drops
    /// it, leaving nothing (a file: complete or absent).
    fn keeps_partial(&self) -> bool {
        true
    }
}

/// Options of [`open_with`].
#[derive(Clone, Debug)]
pub struct OpenOptions {
    /// Replace the frame rate the input declares (e.g. `cdnet-highway.avi`,
    /// whose header says about 60 fps for 30 fps footage).
    pub fps_override: Option<(u32, u32)>,
    /// Ask ffmpeg for grey (`-pix_fmt gray`, Mono frames) instead of 4:2:0;
    /// only affects ffmpeg inputs.
    pub gray: bool,
    /// The ffmpeg program to run (looked up on PATH).
    pub ffmpeg: PathBuf,
}

impl Default for OpenOptions {
    fn default() -> OpenOptions {
        OpenOptions {
            fps_override: None,
            gray: false,
            ffmpeg: PathBuf::from("ffmpeg"),
        }
    }
}

/// The name stdin and stdout go by in error messages.
const STDIN: &str = "stdin";
const STDOUT: &str = "stdout";

fn is_y4m_name(s: &Path) -> bool {
    s.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("y4m"))
}

/// Opens `path` as a frame source with default options (see [`open_with`]).
pub fn open(path: &Path) -> Result<Box<dyn FrameSource>, VideoError> {
    open_with(path, &OpenOptions::default())
}

/// Opens `path` as a frame source: `-` is Y4M on stdin, a folder is a
/// numbered PNG/PGM sequence, `*.y4m` is a Y4M file, anything else is
/// decoded by ffmpeg.
pub fn open_with(path: &Path, options: &OpenOptions) -> Result<Box<dyn FrameSource>, VideoError> {
    let fps = options.fps_override;
    if path.as_os_str() == "-" {
        let reader = BufReader::with_capacity(1 << 16, io::stdin());
        return Ok(Box::new(Y4mSource::new(
            reader,
            Path::new(STDIN),
            fps,
            None,
        )?));
    }
    let meta = std::fs::metadata(path).map_err(|e| VideoError::io(path, e))?;
    if meta.is_dir() {
        return Ok(Box::new(FolderSource::open(path, fps)?));
    }
    if is_y4m_name(path) {
        let file = File::open(path).map_err(|e| VideoError::io(path, e))?;
        let len = meta.is_file().then_some(meta.len());
        let reader = BufReader::with_capacity(1 << 16, file);
        return Ok(Box::new(Y4mSource::new(reader, path, fps, len)?));
    }
    Ok(Box::new(FfmpegSource::open(path, options)?))
}

/// Opens a frame source named on the command line: `v4l2:/dev/videoN` (a
/// capture device asked for `expect`'s width, height and rate), else as
/// [`open`] does.
pub fn open_spec(
    spec: &str,
    expect: (usize, usize, (u32, u32)),
) -> Result<Box<dyn FrameSource>, VideoError> {
    match v4l2::named_device(spec) {
        Some(dev) => v4l2::open_source(dev?, expect.0, expect.1, expect.2),
        None => open(Path::new(spec)),
    }
}

/// Extensions of video containers and pictures we do not write: an output
/// named so is refused with the list of outputs there are, instead of
/// becoming a folder of PNGs named `out.mp4`.
const NOT_WRITTEN: [&str; 22] = [
    "mp4", "m4v", "mov", "avi", "mkv", "webm", "ts", "mts", "m2ts", "mpg", "mpeg", "flv", "wmv",
    "ogv", "gif", "h264", "h265", "hevc", "png", "jpg", "jpeg", "yuv",
];

/// What the outputs of `render` are, for messages.
pub const OUTPUTS: &str = "outputs are a .y4m file, `-` (Y4M on stdout: pipe it to ffmpeg \
                           for other formats), a folder of numbered PNGs, a device such as \
                           /dev/null, or v4l2:/dev/videoN";

/// A video output as named on the command line, classified before anything
/// is opened or rendered.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// `-`: Y4M on stdout, flushed per frame.
    Stdout,
    /// An existing character device or FIFO (`/dev/null`, a named pipe): Y4M
    /// written into it as a stream.
    Device(PathBuf),
    /// `v4l2:/dev/videoN`.
    V4l2(String),
    /// A `.y4m` file, written atomically.
    Y4m(PathBuf),
    /// A folder of numbered PNGs (created if missing).
    Folder(PathBuf),
}

impl Output {
    /// Classifies `spec`: refuses a `.y4m` name that is a folder, a folder
    /// name that is a file, `v4l2:` naming no device, and container or
    /// picture extensions we do not write.
    pub fn parse(spec: &str) -> Result<Output, VideoError> {
        use std::os::unix::fs::FileTypeExt;
        if spec == "-" {
            return Ok(Output::Stdout);
        }
        if let Some(dev) = v4l2::named_device(spec) {
            return Ok(Output::V4l2(dev?.to_string()));
        }
        let path = Path::new(spec);
        let bad = |what: String| VideoError::BadOutput {
            path: path.to_path_buf(),
            what,
        };
        let meta = std::fs::metadata(path).ok();
        if let Some(t) = meta.as_ref().map(|m| m.file_type()) {
            if t.is_char_device() || t.is_fifo() {
                return Ok(Output::Device(path.to_path_buf()));
            }
        }
        let is_dir = meta.as_ref().is_some_and(|m| m.is_dir());
        if is_y4m_name(path) {
            if is_dir {
                return Err(bad("is a folder; a .y4m output is a file".into()));
            }
            return Ok(Output::Y4m(path.to_path_buf()));
        }
        if let Some(ext) = path.extension().and_then(|e| e.to_str()) {
            let ext = ext.to_ascii_lowercase();
            if !is_dir && NOT_WRITTEN.contains(&ext.as_str()) {
                return Err(bad(format!("cannot write .{ext}: {OUTPUTS}")));
            }
        }
        if meta.is_some() && !is_dir {
            return Err(bad(format!(
                "exists and is not a folder (a folder output holds numbered PNGs; {OUTPUTS})"
            )));
        }
        // A new name with a file's extension (`out.csv`, `clip.yuv4`) would
        // silently become a folder of PNGs: only a name without one, or one
        // ending in `/`, makes a new folder.
        if let (None, Some(ext)) = (&meta, path.extension().and_then(|e| e.to_str())) {
            if !spec.ends_with('/') {
                return Err(bad(format!(
                    "has the extension .{ext} and does not exist: a new folder of PNGs is \
                     named without one (or ends in /); {OUTPUTS}"
                )));
            }
        }
        Ok(Output::Folder(path.to_path_buf()))
    }

    /// Whether what is written stays written if the run stops early: a
    /// stream has been sent, a folder keeps the frames written; a `.y4m`
    /// file is complete or absent.
    pub fn keeps_partial(&self) -> bool {
        !matches!(self, Output::Y4m(_))
    }

    /// Whether frames go out as they are written (stdout, a device, V4L2):
    /// labels are then flushed to their file frame by frame too.
    pub fn is_stream(&self) -> bool {
        matches!(self, Output::Stdout | Output::Device(_) | Output::V4l2(_))
    }

    /// The file system folder the output is written into, for its free
    /// space (`None` for streams).
    pub fn folder(&self) -> Option<PathBuf> {
        match self {
            Output::Y4m(p) => Some(atomic::parent_dir(p)),
            Output::Folder(p) => Some(
                p.ancestors()
                    .find(|a| !a.as_os_str().is_empty() && a.exists())
                    .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
            ),
            _ => None,
        }
    }

    /// Bytes `frames` frames of `info` take at least in this output (exact
    /// for Y4M; for PNGs the smallest a PNG can be); `None` for streams.
    pub fn least_bytes(&self, info: &VideoInfo, frames: u64) -> Option<u128> {
        let frame = info.layout.frame_bytes(info.width, info.height) as u128;
        match self {
            Output::Y4m(_) => Some(100 + u128::from(frames) * (6 + frame)),
            // Signature, IHDR, one IDAT, IEND, and the deflate stream's
            // best case (about 1032:1).
            Output::Folder(_) => Some(u128::from(frames) * (57 + frame / 1032)),
            _ => None,
        }
    }
}

/// Free bytes for an unprivileged writer on the file system holding `dir`.
pub fn free_bytes(dir: &Path) -> Option<u128> {
    let s = rustix::fs::statvfs(dir).ok()?;
    Some(u128::from(s.f_bavail) * u128::from(s.f_frsize))
}

/// Opens an output for frames described by `info`: `-` streams Y4M to
/// stdout, `v4l2:/dev/videoN` a V4L2 output device, `*.y4m` writes a Y4M
/// file atomically, an existing device or FIFO gets a Y4M stream, anything
/// else is a folder (created if missing) of numbered PNGs ([`Output`]).
pub fn open_sink(spec: &str, info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
    open_output(&Output::parse(spec)?, info)
}

/// Opens the classified output `out` for frames described by `info`.
pub fn open_output(out: &Output, info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
    Ok(match out {
        Output::Stdout => stdout_sink(info)?,
        Output::Device(p) => {
            let f = std::fs::OpenOptions::new()
                .write(true)
                .open(p)
                .map_err(|e| VideoError::io(p, e))?;
            Box::new(Y4mStreamSink::new(
                io::BufWriter::with_capacity(1 << 16, f),
                p,
                info,
            )?)
        }
        Output::V4l2(dev) => v4l2::open_sink(dev, info)?,
        Output::Y4m(p) => Box::new(Y4mFileSink::create(p, info)?),
        Output::Folder(p) => Box::new(PngFolderSink::create(p, info)?),
    })
}

/// Y4M on stdout. Std's stdout is line-buffered: it scans every frame for
/// newlines (about a byte an instruction). A duplicate of its descriptor as
/// a plain file, buffered only for the small headers, writes the planes
/// straight through; the same file description, so the same stream.
fn stdout_sink(info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
    let name = Path::new(STDOUT);
    Ok(match io::stdout().as_fd().try_clone_to_owned() {
        Ok(fd) => Box::new(Y4mStreamSink::new(
            io::BufWriter::with_capacity(1 << 16, std::fs::File::from(fd)),
            name,
            info,
        )?),
        Err(_) => Box::new(Y4mStreamSink::new(io::stdout(), name, info)?),
    })
}

/// Checks that `frame`'s planes have the sizes its layout and size imply,
/// so conversions and encoders never index out of bounds.
pub(crate) fn check_frame(path: &Path, frame: &Frame) -> Result<(), VideoError> {
    let ok = frame.planes.len() == frame.layout.planes()
        && frame.planes.iter().enumerate().all(|(p, plane)| {
            let (w, h) = frame.plane_size(p);
            plane.len() == w * h
        });
    if ok {
        Ok(())
    } else {
        Err(VideoError::malformed(
            path,
            format!(
                "a {}x{} {:?} frame has planes of the wrong size",
                frame.width, frame.height, frame.layout
            ),
        ))
    }
}
