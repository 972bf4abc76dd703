//! Reading a scene pack file: refused from its size before it is read
//! ([`MAX_PACK_BYTES`](crate::limits::MAX_PACK_BYTES)), then validated whole
//! by the core's parser, so every later use of the bytes is infallible.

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
}

impl fmt::Display for PackFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let p = self.path.display();
        match &self.fault {
            PackFault::NotFound => write!(f, "{p}: not found"),
            PackFault::Io(e) => write!(f, "{p}: {e}"),
            PackFault::Bad(e) => write!(f, "{p}: bad scene pack: {e}"),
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
    let bytes = crate::limits::read_pack_file(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            err(PackFault::NotFound)
        } else {
            err(PackFault::Io(e))
        }
    })?;
    ScenePack::parse(&bytes).map_err(|e| err(PackFault::Bad(e)))?;
    Ok(bytes)
}
