//! A small reader for binary PGM (`P5`, 8-bit) frames.
//!
//! Hand-written because the format is a few tokens and no PGM crate is in the
//! dependency set. Header: `P5`, width, height, maxval as ASCII decimals
//! separated by whitespace, `#` comments to end of line allowed between them,
//! then exactly one whitespace byte and `width × height` samples. A maxval
//! below 255 is rescaled to 0..=255 (rounding to nearest); maxval above 255
//! (16-bit samples) and the ASCII `P2` form are unsupported.

use std::io::{BufRead, ErrorKind};
use std::path::Path;

use super::error::check_limits;
use super::{Frame, Layout, VideoError};

/// Longest decimal token we accept in a header (more cannot be a valid size).
const MAX_DIGITS: usize = 10;

fn byte<R: BufRead>(r: &mut R, path: &Path) -> Result<Option<u8>, VideoError> {
    let mut b = [0u8; 1];
    loop {
        return match r.read(&mut b) {
            Ok(0) => Ok(None),
            Ok(_) => Ok(Some(b[0])),
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(e) => Err(VideoError::io(path, e)),
        };
    }
}

/// Reads one header number, skipping whitespace and comments before it; the
/// byte after it must be whitespace and is consumed.
fn number<R: BufRead>(r: &mut R, path: &Path, what: &str) -> Result<u64, VideoError> {
    let eof = || VideoError::malformed(path, format!("PGM header ends before the {what}"));
    let mut c = byte(r, path)?.ok_or_else(eof)?;
    loop {
        if c == b'#' {
            while c != b'\n' && c != b'\r' {
                c = byte(r, path)?.ok_or_else(eof)?;
            }
        } else if !c.is_ascii_whitespace() {
            break;
        }
        c = byte(r, path)?.ok_or_else(eof)?;
    }
    let mut digits = 0;
    let mut value: u64 = 0;
    while c.is_ascii_digit() {
        digits += 1;
        if digits > MAX_DIGITS {
            return Err(VideoError::malformed(
                path,
                format!("PGM {what} has too many digits"),
            ));
        }
        value = value * 10 + u64::from(c - b'0');
        c = byte(r, path)?.ok_or_else(eof)?;
    }
    if digits == 0 || !c.is_ascii_whitespace() {
        return Err(VideoError::malformed(
            path,
            format!("bad PGM {what} (byte {:?})", char::from(c)),
        ));
    }
    Ok(value)
}

/// Reads one binary PGM image from `r` as a Mono frame; `path` names it and
/// `frame` (its index in a sequence) is reported if the data is cut short.
pub fn read_pgm<R: BufRead>(r: &mut R, path: &Path, frame: usize) -> Result<Frame, VideoError> {
    let mut magic = [0u8; 2];
    r.read_exact(&mut magic).map_err(|e| match e.kind() {
        ErrorKind::UnexpectedEof => VideoError::malformed(path, "too short for a PGM file"),
        _ => VideoError::io(path, e),
    })?;
    match &magic {
        b"P5" => {}
        b"P2" => {
            return Err(VideoError::unsupported(
                path,
                "ASCII PGM (P2); only binary P5 is read",
            ))
        }
        b"P3" | b"P6" => {
            return Err(VideoError::unsupported(
                path,
                "PPM colour image; only P5 PGM is read",
            ))
        }
        _ => {
            return Err(VideoError::malformed(
                path,
                "not a PGM file (no P5 signature)",
            ))
        }
    }
    let width = number(r, path, "width")?;
    let height = number(r, path, "height")?;
    let maxval = number(r, path, "maxval")?;
    let (width, height) = (
        usize::try_from(width).unwrap_or(usize::MAX),
        usize::try_from(height).unwrap_or(usize::MAX),
    );
    check_limits(path, width, height)?;
    match maxval {
        1..=255 => {}
        256..=65535 => {
            return Err(VideoError::unsupported(
                path,
                format!("16-bit PGM (maxval {maxval}); only 8-bit is read"),
            ))
        }
        _ => {
            return Err(VideoError::malformed(
                path,
                format!("PGM maxval {maxval} out of range"),
            ))
        }
    }
    let need = width * height;
    let mut data = vec![0u8; need];
    let mut have = 0;
    while have < need {
        match r.read(&mut data[have..]) {
            Ok(0) => {
                return Err(VideoError::Truncated {
                    path: path.to_path_buf(),
                    frame,
                    need,
                    have,
                })
            }
            Ok(n) => have += n,
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(VideoError::io(path, e)),
        }
    }
    if maxval < 255 {
        let m = maxval as u32;
        for v in &mut data {
            let s = u32::from(*v);
            if s > m {
                return Err(VideoError::malformed(
                    path,
                    format!("PGM sample {s} above maxval {m}"),
                ));
            }
            *v = ((s * 255 + m / 2) / m) as u8;
        }
    }
    Ok(Frame {
        layout: Layout::Mono,
        width,
        height,
        planes: vec![data],
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn parse(bytes: &[u8]) -> Result<Frame, VideoError> {
        read_pgm(&mut Cursor::new(bytes), Path::new("x.pgm"), 3)
    }

    #[test]
    fn parses_with_comments() {
        let mut b = b"P5\n# made by hand\n3 # width\n2\n255\n".to_vec();
        b.extend_from_slice(&[1, 2, 3, 4, 5, 6]);
        let f = parse(&b).expect("parse");
        assert_eq!((f.width, f.height, f.layout), (3, 2, Layout::Mono));
        assert_eq!(f.planes, vec![vec![1, 2, 3, 4, 5, 6]]);
    }

    #[test]
    fn rescales_small_maxval() {
        let f = parse(b"P5 2 1 15\n\x00\x0f").expect("parse");
        assert_eq!(f.planes[0], vec![0, 255]);
        assert!(matches!(
            parse(b"P5 1 1 15\n\x10"),
            Err(VideoError::Malformed { .. })
        ));
    }

    #[test]
    fn rejects_bad_inputs() {
        let e = parse(b"P5 4 4 255\n\x01\x02").expect_err("short");
        assert!(
            matches!(
                e,
                VideoError::Truncated {
                    frame: 3,
                    need: 16,
                    have: 2,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(
            e.to_string(),
            "x.pgm: truncated at frame 3 (need 16 bytes, have 2)"
        );
        assert!(matches!(
            parse(b"P2 1 1 255\n1"),
            Err(VideoError::Unsupported { .. })
        ));
        assert!(matches!(
            parse(b"P5 1 1 65535\n\0\0"),
            Err(VideoError::Unsupported { .. })
        ));
        assert!(matches!(
            parse(b"P5 9000 10 255\n"),
            Err(VideoError::LimitsExceeded { width: 9000, .. })
        ));
        assert!(matches!(
            parse(b"P5 99999999999 1 255\n"),
            Err(VideoError::Malformed { .. })
        ));
        assert!(matches!(
            parse(b"P5 1x 1 255\n"),
            Err(VideoError::Malformed { .. })
        ));
        assert!(matches!(
            parse(b"P5 1 1"),
            Err(VideoError::Malformed { .. })
        ));
        assert!(matches!(
            parse(b"GIF89a"),
            Err(VideoError::Malformed { .. })
        ));
    }
}
