//! PNG frames through the `png` crate: reading one frame, writing one
//! atomically.
//!
//! Reading: palette and sub-8-bit greys are expanded to 8 bits; grey (and
//! grey+alpha) becomes Mono, RGB/RGBA/palette becomes Rgb; alpha is dropped,
//! not composited. 16-bit PNGs are unsupported. The size is checked against
//! the limit from the IHDR chunk before the image buffer is allocated.
//!
//! Writing: Mono → 8-bit grey PNG, Rgb → 8-bit RGB PNG, Yuv420 → converted
//! with [`super::yuv420_to_rgb`] (BT.601 limited range) to RGB PNG.

use std::fs::File;
use std::io::{self, BufReader};
use std::path::Path;

use super::atomic::atomic_write;
use super::color::yuv420_to_rgb;
use super::error::check_limits;
use super::{check_frame, Frame, Layout, VideoError};

fn decode_error(path: &Path, e: png::DecodingError) -> VideoError {
    match e {
        png::DecodingError::IoError(e) if e.kind() == io::ErrorKind::UnexpectedEof => {
            VideoError::malformed(path, "PNG data ends early")
        }
        png::DecodingError::IoError(e) => VideoError::io(path, e),
        other => VideoError::malformed(path, format!("bad PNG: {other}")),
    }
}

/// Reads the first image of the PNG file at `path` as a Mono or Rgb frame.
pub fn read_png(path: &Path) -> Result<Frame, VideoError> {
    let file = File::open(path).map_err(|e| VideoError::io(path, e))?;
    let mut decoder = png::Decoder::new(BufReader::new(file));
    decoder.set_transformations(png::Transformations::EXPAND);
    let header = decoder
        .read_header_info()
        .map_err(|e| decode_error(path, e))?;
    let (width, height) = (header.width as usize, header.height as usize);
    check_limits(path, width, height)?;
    if header.bit_depth == png::BitDepth::Sixteen {
        return Err(VideoError::unsupported(
            path,
            "16-bit PNG; only 8-bit is read",
        ));
    }
    let mut reader = decoder.read_info().map_err(|e| decode_error(path, e))?;
    let size = reader
        .output_buffer_size()
        .ok_or_else(|| VideoError::malformed(path, "PNG image too large for memory"))?;
    let mut buf = vec![0u8; size];
    let out = reader
        .next_frame(&mut buf)
        .map_err(|e| decode_error(path, e))?;
    let (channels, layout) = match out.color_type {
        png::ColorType::Grayscale => (1, Layout::Mono),
        png::ColorType::GrayscaleAlpha => (2, Layout::Mono),
        png::ColorType::Rgb => (3, Layout::Rgb),
        png::ColorType::Rgba => (4, Layout::Rgb),
        png::ColorType::Indexed => {
            return Err(VideoError::malformed(path, "palette not expanded"));
        }
    };
    if out.bit_depth != png::BitDepth::Eight || out.line_size < width * channels {
        return Err(VideoError::unsupported(
            path,
            format!("PNG bit depth {:?}", out.bit_depth),
        ));
    }
    let mut planes = vec![Vec::with_capacity(width * height); layout.planes()];
    for row in buf.chunks(out.line_size).take(height) {
        for px in row[..width * channels].chunks_exact(channels) {
            for (p, plane) in planes.iter_mut().enumerate() {
                plane.push(px[p]);
            }
        }
    }
    let frame = Frame {
        layout,
        width,
        height,
        planes,
    };
    check_frame(path, &frame)?;
    Ok(frame)
}

/// Encodes interleaved 8-bit samples as a PNG into `w`.
fn encode(
    w: &mut dyn io::Write,
    width: usize,
    height: usize,
    color: png::ColorType,
    data: &[u8],
) -> io::Result<()> {
    let too_big = || io::Error::other("image too large for PNG");
    let mut enc = png::Encoder::new(
        w,
        u32::try_from(width).map_err(|_| too_big())?,
        u32::try_from(height).map_err(|_| too_big())?,
    );
    enc.set_color(color);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut writer = enc.write_header()?;
    writer.write_image_data(data)?;
    writer.finish()?;
    Ok(())
}

/// Encodes a `width × height` 8-bit grey picture as a PNG into `w`.
pub fn encode_gray_png(
    w: &mut dyn io::Write,
    width: usize,
    height: usize,
    data: &[u8],
) -> io::Result<()> {
    if data.len() != width * height || width == 0 || height == 0 {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "{} grey samples do not make a {width}x{height} picture",
                data.len()
            ),
        ));
    }
    encode(w, width, height, png::ColorType::Grayscale, data)
}

/// Writes a `width × height` 8-bit grey picture to `path` atomically (for
/// inspection pictures: masks, occlusion maps, shadow maps).
pub fn write_gray_png(
    path: &Path,
    width: usize,
    height: usize,
    data: &[u8],
) -> Result<(), VideoError> {
    if data.len() != width * height || width == 0 || height == 0 {
        return Err(VideoError::malformed(
            path,
            format!(
                "{} grey samples do not make a {width}x{height} picture",
                data.len()
            ),
        ));
    }
    atomic_write(path, |w| {
        encode(w, width, height, png::ColorType::Grayscale, data)
    })
}

/// Writes `frame` to `path` as a PNG atomically: Mono as grey, Rgb as RGB,
/// Yuv420 converted to RGB (BT.601 limited range).
pub fn write_png(path: &Path, frame: &Frame) -> Result<(), VideoError> {
    check_frame(path, frame)?;
    atomic_write(path, |w| encode_frame(w, frame))
}

/// Encodes `frame` as a PNG into `w` (as [`write_png`] does; `frame` has
/// been checked).
pub(crate) fn encode_frame(w: &mut dyn io::Write, frame: &Frame) -> io::Result<()> {
    match frame.layout {
        Layout::Mono => encode(
            w,
            frame.width,
            frame.height,
            png::ColorType::Grayscale,
            &frame.planes[0],
        ),
        Layout::Rgb | Layout::Yuv420 => {
            let converted;
            let rgb = if frame.layout == Layout::Rgb {
                frame
            } else {
                converted = yuv420_to_rgb(frame);
                &converted
            };
            let mut data = Vec::with_capacity(3 * rgb.width * rgb.height);
            for i in 0..rgb.width * rgb.height {
                data.extend_from_slice(&[rgb.planes[0][i], rgb.planes[1][i], rgb.planes[2][i]]);
            }
            encode(w, rgb.width, rgb.height, png::ColorType::Rgb, &data)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_round_trip_mono_rgb_and_palette() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("m.png");
        let mut mono = Frame::filled(Layout::Mono, 3, 2, [0; 3]);
        mono.planes[0] = vec![0, 50, 100, 150, 200, 250];
        write_png(&p, &mono).expect("write");
        assert_eq!(read_png(&p).expect("read"), mono);

        let mut rgb = Frame::filled(Layout::Rgb, 2, 2, [0; 3]);
        rgb.planes = vec![vec![1, 2, 3, 4], vec![5, 6, 7, 8], vec![9, 10, 11, 12]];
        write_png(&p, &rgb).expect("write");
        assert_eq!(read_png(&p).expect("read"), rgb);

        // A palette PNG with alpha, written by hand through the crate.
        let file = File::create(&p).expect("create");
        let mut enc = png::Encoder::new(file, 2, 1);
        enc.set_color(png::ColorType::Indexed);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_palette(vec![10, 20, 30, 40, 50, 60]);
        enc.set_trns(vec![255, 0]);
        let mut w = enc.write_header().expect("header");
        w.write_image_data(&[1, 0]).expect("data");
        w.finish().expect("finish");
        let f = read_png(&p).expect("read palette");
        assert_eq!(f.layout, Layout::Rgb);
        assert_eq!(f.planes, vec![vec![40, 10], vec![50, 20], vec![60, 30]]);
    }

    #[test]
    fn yuv_frame_is_written_as_rgb() {
        let dir = tempfile::tempdir().expect("tempdir");
        let p = dir.path().join("y.png");
        let f = Frame::filled(Layout::Yuv420, 3, 3, [235, 128, 128]);
        write_png(&p, &f).expect("write");
        let back = read_png(&p).expect("read");
        assert_eq!(back, Frame::filled(Layout::Rgb, 3, 3, [255, 255, 255]));
        assert!(write_gray_png(&p, 2, 2, &[1, 2, 3]).is_err());
    }
}
