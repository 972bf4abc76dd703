//! Reading a scene pack file: refused from its size before it is read
//! ([`MAX_PACK_BYTES`](crate::limits::MAX_PACK_BYTES)), then validated whole
//! by the core's parser, so every later use of the bytes is infallible, and
//! its frame rate checked against the range every part of the runtime
//! accepts ([`crate::limits::check_fps`]).
//!
//! A regular file's size comes from `stat`. A pipe or device (`/dev/stdin`,
//! `/dev/zero`) has none: its header is read first and only the length it
//! declares is read after it, so an endless stream costs 64 bytes, not a
//! gigabyte.

use lanesprite_core::pack::{PackError, ScenePack};
use std::fmt;
use std::path::{Path, PathBuf};

/// A pack file that cannot be used, and why.
#[derive(Debug)]
pub struct PackFileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong with it.
    pub fault: PackFault,
}

/// What is wrong with a pack file.
#[derive(Debug)]
#[non_exhaustive]
pub enum PackFault {
    /// There is no such file.
    NotFound,
    /// It could not be read, or is over the size limit.
    Io(std::io::Error),
    /// Its bytes are not a valid pack.
    Bad(PackError),
    /// Its frame rate is outside the range the runtime accepts.
    Fps(crate::limits::FpsOutOfRange),
}

impl fmt::Display for PackFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path.display();
        match &self.fault {
            PackFault::NotFound => write!(f, "{p}: not found"),
            PackFault::Io(e) => write!(f, "{p}: {e}"),
            PackFault::Bad(e) => write!(f, "{p}: bad scene pack: {e}"),
            PackFault::Fps(e) => write!(f, "{p}: bad scene pack: {e}"),
        }
    }
}

impl std::error::Error for PackFileError {}

/// Reads and validates the scene pack at `path`.
pub fn read_pack(path: &Path) -> Result<Vec<u8>, PackFileError> {
    let err = |fault| PackFileError {
        path: path.to_path_buf(),
        fault,
    };
    let io_err = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::NotFound {
            err(PackFault::NotFound)
        } else {
            err(PackFault::Io(e))
        }
    };
    let regular = std::fs::metadata(path).map_err(io_err)?.is_file();
    let bytes = if regular {
        crate::limits::read_pack_file(path).map_err(io_err)?
    } else {
        read_declared(path).map_err(io_err)?
    };
    let pack = ScenePack::parse(&bytes).map_err(|e| err(PackFault::Bad(e)))?;
    crate::limits::check_fps(pack.fps()).map_err(|e| err(PackFault::Fps(e)))?;
    Ok(bytes)
}

/// Reads a pack from a stream without a size: the 64-byte header, then the
/// rest of the length it declares (at most
/// [`MAX_PACK_BYTES`](crate::limits::MAX_PACK_BYTES)) and one byte more,
/// so the parser still sees a stream that runs on past it.
fn read_declared(path: &Path) -> std::io::Result<Vec<u8>> {
    use crate::limits::{TooLarge, MAX_PACK_BYTES};
    use lanesprite_core::pack::HEADER_BYTES;
    use std::io::Read;
    let mut file = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(HEADER_BYTES);
    (&mut file)
        .take(HEADER_BYTES as u64)
        .read_to_end(&mut bytes)?;
    if bytes.len() < HEADER_BYTES {
        return Ok(bytes);
    }
    let declared = u64::from(u32::from_le_bytes([
        bytes[8], bytes[9], bytes[10], bytes[11],
    ]));
    if declared > MAX_PACK_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            TooLarge {
                what: "declared pack size",
                value: declared,
                limit: MAX_PACK_BYTES,
                name: "MAX_PACK_BYTES",
            },
        ));
    }
    let rest = declared.saturating_sub(HEADER_BYTES as u64) + 1;
    file.take(rest).read_to_end(&mut bytes)?;
    Ok(bytes)
}
