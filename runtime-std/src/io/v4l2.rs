//! V4L2 output and capture (`v4l2:/dev/videoN`), behind the cargo feature
//! `v4l2` on Linux, through the pure-Rust `linuxvideo` crate.
//!
//! Output writes planar 4:2:0 (`YU12`, I420) frames with `write(2)`, which
//! v4l2loopback supports; capture reads `YU12` frames with `read(2)` from
//! devices that offer the read/write I/O method. Without the feature (or off
//! Linux) both give a one-line error saying how to get them. No `unsafe`.

use crate::io::{FrameSink, FrameSource, VideoError, VideoInfo};
use std::path::Path;

/// The prefix of a V4L2 device spec.
pub const PREFIX: &str = "v4l2:";

/// The device path of a `v4l2:/dev/videoN` spec, if it is one.
pub fn device_of(spec: &str) -> Option<&str> {
    spec.strip_prefix(PREFIX)
}

/// The device of a `v4l2:` spec, refusing one that names none (`v4l2:`
/// alone) with a message saying so.
pub fn named_device(spec: &str) -> Option<Result<&str, VideoError>> {
    let dev = device_of(spec)?;
    Some(if dev.trim().is_empty() {
        Err(VideoError::BadOutput {
            path: Path::new(spec).to_path_buf(),
            what: "names no device: write v4l2:/dev/videoN".into(),
        })
    } else {
        Ok(dev)
    })
}

/// Whether this build can talk to V4L2 devices.
pub const AVAILABLE: bool = cfg!(all(feature = "v4l2", target_os = "linux"));

#[cfg(not(all(feature = "v4l2", target_os = "linux")))]
fn missing(dev: &str) -> VideoError {
    VideoError::unsupported(
        Path::new(dev),
        "V4L2 needs lanesprite built with `--features v4l2` (Linux only)",
    )
}

/// Opens V4L2 output device `dev` (e.g. `/dev/video10`) for frames of `info`.
#[cfg(not(all(feature = "v4l2", target_os = "linux")))]
pub fn open_sink(dev: &str, _info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
    Err(missing(dev))
}

/// Opens V4L2 capture device `dev` expecting `width × height` frames.
#[cfg(not(all(feature = "v4l2", target_os = "linux")))]
pub fn open_source(
    dev: &str,
    _width: usize,
    _height: usize,
    _fps: (u32, u32),
) -> Result<Box<dyn FrameSource>, VideoError> {
    Err(missing(dev))
}

#[cfg(all(feature = "v4l2", target_os = "linux"))]
pub use imp::{open_sink, open_source};

#[cfg(all(feature = "v4l2", target_os = "linux"))]
mod imp {
    use super::*;
    use crate::io::{convert, Frame, Layout};
    use linuxvideo::format::{PixFormat, PixelFormat};
    use linuxvideo::{CapabilityFlags, Device, VideoCaptureDevice, VideoOutputDevice};
    use std::io::{Read, Write};
    use std::path::PathBuf;

    const YU12: PixelFormat = PixelFormat::from_fourcc(*b"YU12");

    fn io_err(dev: &str, e: std::io::Error) -> VideoError {
        VideoError::io(Path::new(dev), e)
    }

    /// Frames written to a V4L2 output device (v4l2loopback) as I420.
    pub struct V4l2Sink {
        path: PathBuf,
        out: VideoOutputDevice,
        width: usize,
        height: usize,
        buf: Vec<u8>,
    }

    /// Opens output device `dev` for frames of `info`, negotiating `YU12`
    /// at the frame size.
    pub fn open_sink(dev: &str, info: &VideoInfo) -> Result<Box<dyn FrameSink>, VideoError> {
        let device = Device::open(dev).map_err(|e| io_err(dev, e))?;
        let caps = device
            .capabilities()
            .map_err(|e| io_err(dev, e))?
            .device_capabilities();
        if !caps.contains(CapabilityFlags::VIDEO_OUTPUT) {
            return Err(VideoError::unsupported(
                Path::new(dev),
                "not a video output device (for v4l2loopback: modprobe v4l2loopback devices=1)",
            ));
        }
        let fmt = PixFormat::new(info.width as u32, info.height as u32, YU12);
        let out = device.video_output(fmt).map_err(|e| io_err(dev, e))?;
        let got = out.format();
        if got.pixel_format() != YU12
            || got.width() as usize != info.width
            || got.height() as usize != info.height
        {
            return Err(VideoError::unsupported(
                Path::new(dev),
                format!(
                    "the device chose {}x{} {:?} instead of {}x{} YU12",
                    got.width(),
                    got.height(),
                    got.pixel_format(),
                    info.width,
                    info.height
                ),
            ));
        }
        let size =
            (got.size_image() as usize).max(Layout::Yuv420.frame_bytes(info.width, info.height));
        Ok(Box::new(V4l2Sink {
            path: PathBuf::from(dev),
            out,
            width: info.width,
            height: info.height,
            buf: vec![0; size],
        }))
    }

    impl FrameSink for V4l2Sink {
        fn write_frame(&mut self, frame: &Frame) -> Result<(), VideoError> {
            if (frame.width, frame.height) != (self.width, self.height) {
                return Err(VideoError::SizeMismatch {
                    path: self.path.clone(),
                    found: format!("{}x{}", frame.width, frame.height),
                    expected: format!("{}x{}", self.width, self.height),
                    reference: "the device format".into(),
                });
            }
            let converted;
            let f = if frame.layout == Layout::Yuv420 {
                frame
            } else {
                converted = convert(frame, Layout::Yuv420);
                &converted
            };
            let mut off = 0;
            for p in &f.planes {
                self.buf[off..off + p.len()].copy_from_slice(p);
                off += p.len();
            }
            self.out
                .write_all(&self.buf)
                .map_err(|e| VideoError::io(&self.path, e))
        }

        fn finish(self: Box<Self>) -> Result<(), VideoError> {
            Ok(())
        }
    }

    /// Frames read from a V4L2 capture device as I420.
    pub struct V4l2Source {
        path: PathBuf,
        dev: VideoCaptureDevice,
        info: VideoInfo,
        buf: Vec<u8>,
    }

    /// Opens capture device `dev` for `width × height` `YU12` frames.
    pub fn open_source(
        dev: &str,
        width: usize,
        height: usize,
        fps: (u32, u32),
    ) -> Result<Box<dyn FrameSource>, VideoError> {
        let device = Device::open(dev).map_err(|e| io_err(dev, e))?;
        let caps = device
            .capabilities()
            .map_err(|e| io_err(dev, e))?
            .device_capabilities();
        if !caps.contains(CapabilityFlags::VIDEO_CAPTURE)
            || !caps.contains(CapabilityFlags::READWRITE)
        {
            return Err(VideoError::unsupported(
                Path::new(dev),
                "not a video capture device with read() I/O",
            ));
        }
        let fmt = PixFormat::new(width as u32, height as u32, YU12);
        let cap = device.video_capture(fmt).map_err(|e| io_err(dev, e))?;
        let got = cap.format();
        if got.pixel_format() != YU12
            || got.width() as usize != width
            || got.height() as usize != height
        {
            return Err(VideoError::unsupported(
                Path::new(dev),
                format!(
                    "the device delivers {}x{} {:?}, the scene needs {width}x{height} YU12",
                    got.width(),
                    got.height(),
                    got.pixel_format()
                ),
            ));
        }
        let size = (got.size_image() as usize).max(Layout::Yuv420.frame_bytes(width, height));
        Ok(Box::new(V4l2Source {
            path: PathBuf::from(dev),
            dev: cap,
            info: VideoInfo {
                layout: Layout::Yuv420,
                width,
                height,
                fps,
                frames: None,
            },
            buf: vec![0; size],
        }))
    }

    impl FrameSource for V4l2Source {
        fn info(&self) -> VideoInfo {
            self.info
        }

        fn next_frame(&mut self) -> Result<Option<Frame>, VideoError> {
            let mut frame = Frame::empty(&self.info);
            Ok(self.read_into(&mut frame)?.then_some(frame))
        }

        fn read_into(&mut self, dst: &mut Frame) -> Result<bool, VideoError> {
            let n = self
                .dev
                .read(&mut self.buf)
                .map_err(|e| VideoError::io(&self.path, e))?;
            if n == 0 {
                return Ok(false);
            }
            let (w, h) = (self.info.width, self.info.height);
            let need = Layout::Yuv420.frame_bytes(w, h);
            if n < need {
                return Err(VideoError::Truncated {
                    path: self.path.clone(),
                    frame: 0,
                    need,
                    have: n,
                });
            }
            dst.layout = Layout::Yuv420;
            dst.width = w;
            dst.height = h;
            dst.planes.resize_with(3, Vec::new);
            let mut off = 0;
            for (p, plane) in dst.planes.iter_mut().enumerate() {
                let (pw, ph) = Layout::Yuv420.plane_size(p, w, h);
                plane.clear();
                plane.extend_from_slice(&self.buf[off..off + pw * ph]);
                off += pw * ph;
            }
            Ok(true)
        }
    }
}
