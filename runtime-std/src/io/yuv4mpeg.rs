//! Y4M (YUV4MPEG2) reading and writing on top of the `y4m` crate.
//!
//! Reading accepts 8-bit `Cmono`, 4:2:0 (`C420`, `C420jpeg`, `C420paldv`,
//! `C420mpeg2`, and no `C` tag, which means 4:2:0) and 4:4:4 (`C444`).
//! 4:4:4 is delivered as `Yuv420`: each 2×2 chroma block is averaged,
//! rounding to nearest (see [`super::color`]). The chroma siting variants of
//! 4:2:0 are all read as the same planes (siting is not modelled).
//!
//! Two things the crate cannot do, done here around it:
//! - It allocates its frame buffer from the header before we could check the
//!   frame size, and only limits total bytes. So the header line is read and
//!   checked here first (size limit, colour space named in the error), then
//!   handed back to the crate in front of the rest of the stream.
//! - It reports a clean end and a frame cut short alike as `Error::EOF`. A
//!   byte-counting reader underneath tells them apart, so a truncated last
//!   frame is a [`VideoError::Truncated`], never silently dropped.
//!
//! Writing produces `Cmono` for Mono streams and `C420jpeg` (what ffmpeg
//! writes for `yuv420p`) otherwise; Rgb frames are converted to 4:2:0 with
//! [`super::rgb_to_yuv420`] (BT.601 limited range).

use std::fs::File;
use std::io::{self, BufRead, BufWriter, Chain, Cursor, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};

use super::atomic::TempFile;
use super::color::{convert, subsample_2x2_into};
use super::error::{check_limits, MAX_DIMENSION};
use super::{check_frame, Frame, FrameSink, FrameSource, Layout, VideoError, VideoInfo};

/// The longest stream header we accept (the crate's own limit).
const MAX_HEADER: usize = 1024;

/// Frame rate when the header has none or a zero one (ffmpeg's default too).
const DEFAULT_FPS: (u32, u32) = (25, 1);

/// How the samples of the stream map to our planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Chroma {
    Mono,
    C420,
    C444,
}

/// Byte counts shared between the counting reader and the source.
#[derive(Debug, Default)]
struct Counts {
    /// Bytes read so far.
    total: u64,
    /// `total` when the last complete frame (or the header) ended.
    boundary: u64,
    /// Absolute position just after the first newline read since `boundary`:
    /// the end of the `FRAME` line (the crate reads header lines byte by byte).
    header_end: Option<u64>,
}

fn lock(m: &Mutex<Counts>) -> MutexGuard<'_, Counts> {
    m.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A reader that counts bytes and notes where the current frame header ends.
struct Counting<R> {
    inner: R,
    counts: Arc<Mutex<Counts>>,
}

impl<R: Read> Read for Counting<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let mut c = lock(&self.counts);
        if c.header_end.is_none() {
            if let Some(p) = buf[..n].iter().position(|&b| b == b'\n') {
                c.header_end = Some(c.total + p as u64 + 1);
            }
        }
        c.total += n as u64;
        Ok(n)
    }
}

type Inner<R> = Counting<Chain<Cursor<Vec<u8>>, R>>;

/// Streams frames from a Y4M byte stream (file, stdin, or ffmpeg's stdout),
/// holding one frame at a time.
pub struct Y4mSource<R: BufRead + Send> {
    path: PathBuf,
    decoder: y4m::Decoder<Inner<R>>,
    counts: Arc<Mutex<Counts>>,
    info: VideoInfo,
    chroma: Chroma,
    frame_bytes: usize,
    index: usize,
    done: bool,
}

/// The parsed, checked stream header line.
struct Header {
    width: usize,
    height: usize,
    chroma: Chroma,
    fps: Option<(u32, u32)>,
}

fn parse_num<T: std::str::FromStr>(path: &Path, tag: &str, v: &[u8]) -> Result<T, VideoError> {
    std::str::from_utf8(v)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| {
            VideoError::malformed(
                path,
                format!(
                    "bad {tag} value {:?} in the Y4M header",
                    String::from_utf8_lossy(v)
                ),
            )
        })
}

fn parse_header(path: &Path, line: &[u8]) -> Result<Header, VideoError> {
    let Some(params) = line.strip_prefix(b"YUV4MPEG2 ") else {
        return Err(VideoError::malformed(
            path,
            "not a Y4M stream (no YUV4MPEG2 signature)",
        ));
    };
    let (mut width, mut height, mut chroma, mut fps) = (None, None, Chroma::C420, None);
    for tok in params.split(|&b| b == b' ').filter(|t| !t.is_empty()) {
        let (tag, v) = (tok[0], &tok[1..]);
        match tag {
            b'W' => width = Some(parse_num::<usize>(path, "W", v)?),
            b'H' => height = Some(parse_num::<usize>(path, "H", v)?),
            b'F' => {
                let s = String::from_utf8_lossy(v);
                let (n, d) = s.split_once(':').ok_or_else(|| {
                    VideoError::malformed(path, format!("bad F value {s:?} in the Y4M header"))
                })?;
                let n = parse_num::<u32>(path, "F", n.as_bytes())?;
                let d = parse_num::<u32>(path, "F", d.as_bytes())?;
                fps = (n != 0 && d != 0).then_some((n, d));
            }
            b'C' => {
                chroma = match v {
                    b"mono" => Chroma::Mono,
                    b"420" | b"420jpeg" | b"420paldv" | b"420mpeg2" => Chroma::C420,
                    b"444" => Chroma::C444,
                    other => {
                        let name = String::from_utf8_lossy(other);
                        let what = if name.starts_with("422") {
                            format!("4:2:2 chroma (C{name})")
                        } else if name.starts_with("411") {
                            format!("4:1:1 chroma (C{name})")
                        } else if name.contains("p9")
                            || name.contains("p1")
                            || name.ends_with("12")
                            || name.ends_with("16")
                        {
                            format!("more than 8 bits per sample (C{name})")
                        } else {
                            format!("colour space C{name}")
                        };
                        return Err(VideoError::unsupported(
                            path,
                            format!("{what}; Y4M input must be 8-bit mono, 4:2:0 or 4:4:4"),
                        ));
                    }
                }
            }
            _ => {}
        }
    }
    let (Some(width), Some(height)) = (width, height) else {
        return Err(VideoError::malformed(path, "Y4M header lacks W or H"));
    };
    check_limits(path, width, height)?;
    Ok(Header {
        width,
        height,
        chroma,
        fps,
    })
}

impl<R: BufRead + Send> Y4mSource<R> {
    /// Opens a Y4M stream read from `reader`; `path` names it in errors,
    /// `fps_override` replaces the header's rate, `file_len` (when it is a
    /// regular file) lets `info().frames` be filled in.
    pub fn new(
        mut reader: R,
        path: &Path,
        fps_override: Option<(u32, u32)>,
        file_len: Option<u64>,
    ) -> Result<Y4mSource<R>, VideoError> {
        let mut line = Vec::new();
        (&mut reader)
            .take(MAX_HEADER as u64)
            .read_until(b'\n', &mut line)
            .map_err(|e| VideoError::io(path, e))?;
        if line.is_empty() {
            return Err(VideoError::malformed(path, "empty input, not a Y4M stream"));
        }
        let sig = b"YUV4MPEG2 ";
        if line[..line.len().min(sig.len())] != sig[..line.len().min(sig.len())] {
            // Say what it is not before complaining about where it ends.
            return Err(VideoError::malformed(
                path,
                "not a Y4M stream (no YUV4MPEG2 signature)",
            ));
        }
        if line.last() != Some(&b'\n') {
            if line.len() >= MAX_HEADER {
                return Err(VideoError::malformed(
                    path,
                    format!("Y4M header longer than {MAX_HEADER} bytes"),
                ));
            }
            return Err(VideoError::malformed(
                path,
                "input ends inside the Y4M header",
            ));
        }
        let header = parse_header(path, &line[..line.len() - 1])?;
        let header_len = line.len() as u64;
        let counts = Arc::new(Mutex::new(Counts::default()));
        let counting = Counting {
            inner: Cursor::new(line).chain(reader),
            counts: Arc::clone(&counts),
        };
        // The header is checked above, so the crate's byte limit only backs it up.
        let limits = y4m::Limits {
            bytes: 3 * MAX_DIMENSION * MAX_DIMENSION,
        };
        let decoder = y4m::Decoder::new_with_limits(counting, limits)
            .map_err(|e| VideoError::malformed(path, format!("bad Y4M header: {e}")))?;
        {
            let mut c = lock(&counts);
            c.boundary = c.total;
            c.header_end = None;
        }
        let (w, h) = (header.width, header.height);
        let frame_bytes = match header.chroma {
            Chroma::Mono => w * h,
            Chroma::C420 => Layout::Yuv420.frame_bytes(w, h),
            Chroma::C444 => 3 * w * h,
        };
        let layout = if header.chroma == Chroma::Mono {
            Layout::Mono
        } else {
            Layout::Yuv420
        };
        let frames = file_len.and_then(|len| {
            let body = len.checked_sub(header_len)?;
            let per = frame_bytes as u64 + 6; // "FRAME\n" + data
            (body % per == 0).then_some((body / per) as usize)
        });
        let fps = fps_override.or(header.fps).unwrap_or(DEFAULT_FPS);
        Ok(Y4mSource {
            path: path.to_path_buf(),
            decoder,
            counts,
            info: VideoInfo {
                layout,
                width: w,
                height: h,
                fps,
                frames,
            },
            chroma: header.chroma,
            frame_bytes,
            index: 0,
            done: false,
        })
    }

    /// The name used in errors.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Number of complete frames read so far.
    pub fn frames_read(&self) -> usize {
        self.index
    }
}

impl<R: BufRead + Send> FrameSource for Y4mSource<R> {
    fn info(&self) -> VideoInfo {
        self.info
    }

    fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
        let mut frame = Frame::empty(&self.info);
        Ok(self.read_into(&mut frame)?.then_some(frame))
    }

    fn read_into(&mut self, dst: &mut Frame) -> Result<bool, VideoError> {
        if self.done {
            return Ok(false);
        }
        let (w, h) = (self.info.width, self.info.height);
        let result = match self.decoder.read_frame() {
            Ok(f) => {
                let n = if matches!(self.chroma, Chroma::Mono) {
                    1
                } else {
                    3
                };
                dst.layout = self.info.layout;
                dst.width = w;
                dst.height = h;
                dst.planes.resize_with(n, Vec::new);
                // Into the caller's buffers, grown fallibly: a frame that
                // cannot be had is an error, not an abort.
                let path = &self.path;
                let copy = |d: &mut Vec<u8>, s: &[u8]| {
                    d.clear();
                    crate::memory::reserve(d, s.len(), "a video frame").map_err(|e| {
                        VideoError::OutOfMemory {
                            path: path.clone(),
                            what: e.to_string(),
                        }
                    })?;
                    d.extend_from_slice(s);
                    Ok::<(), VideoError>(())
                };
                copy(&mut dst.planes[0], f.get_y_plane())?;
                match self.chroma {
                    Chroma::Mono => {}
                    Chroma::C420 => {
                        copy(&mut dst.planes[1], f.get_u_plane())?;
                        copy(&mut dst.planes[2], f.get_v_plane())?;
                    }
                    Chroma::C444 => {
                        subsample_2x2_into(f.get_u_plane(), w, h, &mut dst.planes[1]);
                        subsample_2x2_into(f.get_v_plane(), w, h, &mut dst.planes[2]);
                    }
                }
                Ok(())
            }
            Err(e) => Err(e),
        };
        match result {
            Ok(()) => {
                self.index += 1;
                let mut c = lock(&self.counts);
                c.boundary = c.total;
                c.header_end = None;
                Ok(true)
            }
            Err(y4m::Error::EOF) => {
                self.done = true;
                let c = lock(&self.counts);
                if c.total == c.boundary {
                    return Ok(false);
                }
                let have = c.header_end.map_or(0, |e| c.total.saturating_sub(e)) as usize;
                Err(VideoError::Truncated {
                    path: self.path.clone(),
                    frame: self.index,
                    need: self.frame_bytes,
                    have,
                })
            }
            Err(y4m::Error::IoError(e)) => {
                self.done = true;
                Err(VideoError::io(&self.path, e))
            }
            Err(e) => {
                self.done = true;
                Err(VideoError::malformed(
                    &self.path,
                    format!("frame {}: {e}", self.index),
                ))
            }
        }
    }
}

/// A `Write` shared between the crate's encoder (which owns its writer and
/// never gives it back) and the sink (which must flush and finish it).
struct Shared<W>(Arc<Mutex<W>>);

impl<W> Shared<W> {
    fn lock(&self) -> io::Result<MutexGuard<'_, W>> {
        self.0
            .lock()
            .map_err(|_| io::Error::other("output writer poisoned"))
    }
}

impl<W: Write> Write for Shared<W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.lock()?.write(buf)
    }
    fn write_all(&mut self, buf: &[u8]) -> io::Result<()> {
        self.lock()?.write_all(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.lock()?.flush()
    }
}

/// Maps a write error: a closed pipe becomes [`VideoError::ReaderClosed`].
fn write_error(path: &Path, e: io::Error) -> VideoError {
    if e.kind() == io::ErrorKind::BrokenPipe {
        VideoError::ReaderClosed {
            path: path.to_path_buf(),
        }
    } else {
        VideoError::io(path, e)
    }
}

fn encode_error(path: &Path, e: y4m::Error) -> VideoError {
    match e {
        y4m::Error::IoError(e) => write_error(path, e),
        other => VideoError::malformed(path, format!("cannot encode Y4M: {other}")),
    }
}

/// The encoding half shared by the file and the stream sink.
struct Y4mWriter<W: Write> {
    path: PathBuf,
    encoder: y4m::Encoder<Shared<W>>,
    out: Shared<W>,
    layout: Layout,
    width: usize,
    height: usize,
    index: usize,
}

impl<W: Write> Y4mWriter<W> {
    fn new(writer: W, path: &Path, info: &VideoInfo) -> Result<Y4mWriter<W>, VideoError> {
        let layout = if info.layout == Layout::Mono {
            Layout::Mono
        } else {
            Layout::Yuv420
        };
        let colorspace = if layout == Layout::Mono {
            y4m::Colorspace::Cmono
        } else {
            y4m::Colorspace::C420jpeg
        };
        let (num, den) = info.fps;
        if num == 0 || den == 0 {
            return Err(VideoError::malformed(
                path,
                format!("frame rate {num}:{den} is not valid"),
            ));
        }
        let out = Arc::new(Mutex::new(writer));
        let encoder = y4m::encode(
            info.width,
            info.height,
            y4m::Ratio::new(num as usize, den as usize),
        )
        .with_colorspace(colorspace)
        .write_header(Shared(Arc::clone(&out)))
        .map_err(|e| encode_error(path, e))?;
        Ok(Y4mWriter {
            path: path.to_path_buf(),
            encoder,
            out: Shared(out),
            layout,
            width: info.width,
            height: info.height,
            index: 0,
        })
    }

    fn write(&mut self, frame: &Frame) -> Result<(), VideoError> {
        check_frame(&self.path, frame)?;
        if (frame.width, frame.height) != (self.width, self.height) {
            return Err(VideoError::SizeMismatch {
                path: self.path.clone(),
                found: format!("frame {} of {}x{}", self.index, frame.width, frame.height),
                expected: format!("{}x{}", self.width, self.height),
                reference: "the stream header".into(),
            });
        }
        let converted;
        let f = if frame.layout == self.layout {
            frame
        } else {
            converted = convert(frame, self.layout);
            &converted
        };
        let empty: &[u8] = &[];
        let planes = match self.layout {
            Layout::Mono => [&f.planes[0][..], empty, empty],
            _ => [&f.planes[0][..], &f.planes[1][..], &f.planes[2][..]],
        };
        self.encoder
            .write_frame(&y4m::Frame::new(planes, None))
            .map_err(|e| encode_error(&self.path, e))?;
        self.index += 1;
        Ok(())
    }

    fn flush(&mut self) -> Result<(), VideoError> {
        self.out.flush().map_err(|e| write_error(&self.path, e))
    }
}

/// Writes a Y4M file atomically: frames go to a temporary file beside the
/// target, renamed to it in `finish`; dropped unfinished, or on any write
/// error, nothing is left under the target's name.
///
/// `W` is what the temporary file is written through: a 64 KiB
/// `BufWriter` unless [`Y4mFileSink::create_with`] says otherwise (tests
/// inject failing writers there: a full disk mid-stream).
pub struct Y4mFileSink<W: Write + Send = BufWriter<File>> {
    writer: Option<Y4mWriter<W>>,
    temp: TempFile,
}

impl Y4mFileSink {
    /// Starts `path` (a temporary file until [`FrameSink::finish`]) for frames
    /// described by `info`.
    pub fn create(path: &Path, info: &VideoInfo) -> Result<Y4mFileSink, VideoError> {
        Y4mFileSink::create_with(path, info, |f| BufWriter::with_capacity(1 << 16, f))
    }
}

impl<W: Write + Send> Y4mFileSink<W> {
    /// Like [`Y4mFileSink::create`], writing the temporary file through
    /// `wrap(file)`.
    pub fn create_with(
        path: &Path,
        info: &VideoInfo,
        wrap: impl FnOnce(File) -> W,
    ) -> Result<Y4mFileSink<W>, VideoError> {
        let temp = TempFile::create(path)?;
        let file = temp.try_clone().map_err(|e| VideoError::io(path, e))?;
        let writer = Y4mWriter::new(wrap(file), path, info)?;
        Ok(Y4mFileSink {
            writer: Some(writer),
            temp,
        })
    }
}

impl<W: Write + Send> FrameSink for Y4mFileSink<W> {
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
        match self.writer.as_mut() {
            Some(w) => w.write(frame),
            None => Err(VideoError::malformed(
                self.temp.target(),
                "write after finish",
            )),
        }
    }

    fn finish(mut self: Box<Self>) -> Result<(), VideoError> {
        if let Some(mut w) = self.writer.take() {
            w.flush()?;
        }
        let Y4mFileSink { temp, .. } = *self;
        temp.commit()
    }

    fn keeps_partial(&self) -> bool {
        false
    }
}

/// Streams Y4M to a byte sink (stdout, a pipe), flushing after every frame;
/// a closed reader is reported as [`VideoError::ReaderClosed`].
pub struct Y4mStreamSink<W: Write + Send> {
    writer: Y4mWriter<W>,
}

impl<W: Write + Send> Y4mStreamSink<W> {
    /// Writes the stream header for `info` to `writer` (named `name` in errors).
    pub fn new(writer: W, name: &Path, info: &VideoInfo) -> Result<Y4mStreamSink<W>, VideoError> {
        let mut writer = Y4mWriter::new(writer, name, info)?;
        writer.flush()?;
        Ok(Y4mStreamSink { writer })
    }
}

impl<W: Write + Send> FrameSink for Y4mStreamSink<W> {
    fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
        self.writer.write(frame)?;
        self.writer.flush()
    }

    fn finish(mut self: Box<Self>) -> Result<(), VideoError> {
        self.writer.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::{open, open_sink};
    use std::process::{Command, Stdio};

    fn pattern(layout: Layout, w: usize, h: usize, seed: u8) -> Frame {
        let mut f = Frame::filled(layout, w, h, [0; 3]);
        for (p, plane) in f.planes.iter_mut().enumerate() {
            for (i, v) in plane.iter_mut().enumerate() {
                *v = (i as u8)
                    .wrapping_mul(7)
                    .wrapping_add(seed)
                    .wrapping_add(p as u8 * 50);
            }
        }
        f
    }

    fn info(layout: Layout, w: usize, h: usize) -> VideoInfo {
        VideoInfo {
            layout,
            width: w,
            height: h,
            fps: (30, 1),
            frames: None,
        }
    }

    fn encode_mem(frames: &[Frame], info: &VideoInfo) -> Vec<u8> {
        let buf = Arc::new(Mutex::new(Vec::new()));
        {
            let mut w =
                Y4mWriter::new(Shared(Arc::clone(&buf)), Path::new("mem"), info).expect("header");
            for f in frames {
                w.write(f).expect("frame");
            }
        }
        let v = buf.lock().expect("lock").clone();
        v
    }

    fn read_all(src: &mut dyn FrameSource) -> Vec<Frame> {
        let mut v = Vec::new();
        while let Some(f) = src.next_frame().expect("frame") {
            v.push(f);
        }
        v
    }

    fn mem_source(bytes: Vec<u8>) -> Result<Y4mSource<Cursor<Vec<u8>>>, VideoError> {
        Y4mSource::new(Cursor::new(bytes), Path::new("clip.y4m"), None, None)
    }

    #[test]
    fn round_trip_in_memory_mono_and_420_odd_sizes() {
        for (layout, w, h) in [
            (Layout::Mono, 5, 3),
            (Layout::Yuv420, 5, 3),
            (Layout::Yuv420, 8, 6),
        ] {
            let frames: Vec<Frame> = (0..3).map(|i| pattern(layout, w, h, i)).collect();
            let bytes = encode_mem(&frames, &info(layout, w, h));
            let mut src = mem_source(bytes).expect("open");
            assert_eq!(src.info().layout, layout);
            assert_eq!(src.info().fps, (30, 1));
            assert_eq!(read_all(&mut src), frames);
            assert_eq!(src.next_frame().expect("after end"), None);
        }
    }

    #[test]
    fn round_trip_through_file() {
        let dir = tempfile::tempdir().expect("tempdir");
        for layout in [Layout::Mono, Layout::Yuv420] {
            let p = dir.path().join(format!("{layout:?}.y4m"));
            let frames: Vec<Frame> = (0..4).map(|i| pattern(layout, 6, 4, i)).collect();
            let mut sink = open_sink(p.to_str().expect("utf8"), &info(layout, 6, 4)).expect("sink");
            for f in &frames {
                sink.write_frame(f).expect("write");
            }
            sink.finish().expect("finish");
            let mut src = open(&p).expect("open");
            assert_eq!(src.info().frames, Some(4));
            assert_eq!(read_all(src.as_mut()), frames);
        }
    }

    #[test]
    fn c444_is_averaged_to_420() {
        let (w, h) = (3, 2);
        let mut bytes = format!("YUV4MPEG2 W{w} H{h} F25:1 Ip A1:1 C444\nFRAME\n").into_bytes();
        bytes.extend_from_slice(&[10, 20, 30, 40, 50, 60]); // Y
        bytes.extend_from_slice(&[1, 2, 100, 3, 5, 200]); // U: blocks (1,2,3,5) and (100,200)
        bytes.extend_from_slice(&[0, 0, 0, 0, 1, 1]); // V: blocks (0,0,0,1) and (0,1)
        let expected = vec![vec![10, 20, 30, 40, 50, 60], vec![3, 150], vec![0, 1]];
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("c444.y4m");
        std::fs::write(&p, &bytes).expect("write");
        let mut from_file = open(&p).expect("open file");
        assert_eq!(from_file.info().frames, Some(1));
        let mut src = mem_source(bytes).expect("open");
        assert_eq!(src.info().layout, Layout::Yuv420);
        assert_eq!(src.info().fps, (25, 1));
        let f = src.next_frame().expect("frame").expect("one frame");
        assert_eq!(f.planes, expected);
        assert_eq!(src.next_frame().expect("end"), None);
        assert_eq!(read_all(from_file.as_mut()), vec![f.clone()]);
        // Written back it is plain 4:2:0.
        let out = dir.path().join("back.y4m");
        let mut sink = open_sink(out.to_str().expect("utf8"), &from_file.info()).expect("sink");
        sink.write_frame(&f).expect("write");
        sink.finish().expect("finish");
        let written = std::fs::read(&out).expect("read");
        assert!(written.starts_with(b"YUV4MPEG2 W3 H2 F25:1 C420jpeg\nFRAME\n"));
        assert_eq!(read_all(open(&out).expect("reopen").as_mut()), vec![f]);
    }

    #[test]
    fn c420_variants_and_no_c_tag() {
        for tag in ["C420", "C420jpeg", "C420paldv", "C420mpeg2", ""] {
            let mut bytes = format!("YUV4MPEG2 W2 H2 F30000:1001 {tag}\nFRAME\n").into_bytes();
            bytes.extend_from_slice(&[1, 2, 3, 4, 5, 6]);
            let mut src = mem_source(bytes).expect(tag);
            assert_eq!(src.info().fps, (30000, 1001));
            let f = src.next_frame().expect("frame").expect("one");
            assert_eq!(f.planes, vec![vec![1, 2, 3, 4], vec![5], vec![6]]);
        }
    }

    #[test]
    fn truncated_last_frame_is_an_error_with_its_index() {
        let frames: Vec<Frame> = (0..3).map(|i| pattern(Layout::Yuv420, 8, 6, i)).collect();
        let mut bytes = encode_mem(&frames, &info(Layout::Yuv420, 8, 6));
        let per = 6 + 72;
        bytes.truncate(bytes.len() - per + 6 + 40); // frame 2 has 40 of its 72 bytes
        let mut src = mem_source(bytes.clone()).expect("open");
        assert!(src.next_frame().expect("0").is_some());
        assert!(src.next_frame().expect("1").is_some());
        let e = src.next_frame().expect_err("truncated");
        assert_eq!(
            e.to_string(),
            "clip.y4m: truncated at frame 2 (need 72 bytes, have 40)"
        );
        // Cut inside the FRAME line itself.
        bytes.truncate(bytes.len() - 40 - 3);
        let mut src = mem_source(bytes).expect("open");
        src.next_frame().expect("0");
        src.next_frame().expect("1");
        assert!(matches!(
            src.next_frame(),
            Err(VideoError::Truncated {
                frame: 2,
                have: 0,
                ..
            })
        ));
    }

    #[test]
    fn header_errors() {
        let err = |s: &str| mem_source(s.as_bytes().to_vec()).err().expect(s);
        assert!(matches!(
            err("YUV4MPEG2 W4 H4 C422\n"),
            VideoError::Unsupported { .. }
        ));
        let e = err("YUV4MPEG2 W4 H4 C420p10\n");
        assert!(e.to_string().contains("more than 8 bits"), "{e}");
        assert!(matches!(
            err("YUV4MPEG2 W4 H4 Cmono12\n"),
            VideoError::Unsupported { .. }
        ));
        let e = err("YUV4MPEG2 W9000 H4 C420\n");
        assert_eq!(
            e.to_string(),
            "clip.y4m: frame size 9000x4 exceeds the limit of 8192x8192"
        );
        assert!(matches!(
            err("YUV4MPEG2 W100000000000 H100000000 C444\n"),
            VideoError::LimitsExceeded { .. }
        ));
        assert!(matches!(err(""), VideoError::Malformed { .. }));
        assert!(matches!(err("RIFF...."), VideoError::Malformed { .. }));
        assert!(matches!(
            err("YUV4MPEG2 W4 H4"),
            VideoError::Malformed { .. }
        ));
        assert!(matches!(
            err("YUV4MPEG2 H4\n"),
            VideoError::Malformed { .. }
        ));
    }

    #[test]
    fn fps_override_wins() {
        let bytes = encode_mem(&[], &info(Layout::Mono, 2, 2));
        let src =
            Y4mSource::new(Cursor::new(bytes), Path::new("x"), Some((30, 1)), None).expect("open");
        assert_eq!(src.info().fps, (30, 1));
    }

    #[test]
    fn rgb_frames_are_written_as_420() {
        let f = pattern(Layout::Rgb, 4, 4, 3);
        let bytes = encode_mem(std::slice::from_ref(&f), &info(Layout::Rgb, 4, 4));
        let mut src = mem_source(bytes).expect("open");
        assert_eq!(src.info().layout, Layout::Yuv420);
        assert_eq!(
            src.next_frame().expect("f"),
            Some(crate::io::rgb_to_yuv420(&f))
        );
    }

    #[test]
    fn file_sink_dropped_unfinished_leaves_nothing() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("out.y4m");
        {
            let mut sink =
                open_sink(p.to_str().expect("utf8"), &info(Layout::Mono, 4, 4)).expect("sink");
            sink.write_frame(&pattern(Layout::Mono, 4, 4, 0))
                .expect("write");
            assert!(!p.exists(), "final name appears only on finish");
            assert_eq!(
                std::fs::read_dir(dir.path()).expect("ls").count(),
                1,
                "one temp file"
            );
            // Dropped here without finish.
        }
        assert_eq!(std::fs::read_dir(dir.path()).expect("ls").count(), 0);
        // A wrong-size frame is refused.
        let mut sink =
            open_sink(p.to_str().expect("utf8"), &info(Layout::Mono, 4, 4)).expect("sink");
        let e = sink
            .write_frame(&pattern(Layout::Mono, 4, 2, 0))
            .expect_err("size");
        assert!(matches!(e, VideoError::SizeMismatch { .. }), "{e}");
    }

    #[test]
    fn broken_pipe_is_reader_closed() {
        // A real pipe whose reading end is closed: a child that exits at once.
        let mut child = match Command::new("true").stdin(Stdio::piped()).spawn() {
            Ok(c) => c,
            Err(e) => {
                println!("skipping broken_pipe_is_reader_closed: cannot run `true`: {e}");
                return;
            }
        };
        let stdin = child.stdin.take().expect("piped stdin");
        child.wait().expect("wait");
        let name = Path::new("stdout");
        let frame = pattern(Layout::Mono, 64, 64, 0);
        let result = Y4mStreamSink::new(stdin, name, &info(Layout::Mono, 64, 64))
            .and_then(|mut s| s.write_frame(&frame));
        let e = result.expect_err("reader is gone");
        assert!(matches!(e, VideoError::ReaderClosed { .. }), "{e}");
        assert_eq!(e.to_string(), "stdout: reader closed the pipe");
    }
}
