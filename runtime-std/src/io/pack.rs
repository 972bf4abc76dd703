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
//!
//! On Linux a regular file of [`HUGE_PAGE_MIN`] bytes or more is read into
//! an anonymous mapping advised for transparent huge pages ([`PackBytes`]):
//! reconstruction reads its basis as many short row streams, and with
//! 4 KiB pages each new row segment is also a TLB miss (3–6 % of a 1080p
//! frame on the test host, docs/performance.md).

use lanesprite_core::pack::{PackError, ScenePack};
use std::fmt;
use std::ops::Deref;
use std::path::{Path, PathBuf};

/// Packs from this size on are read into huge-page-advised memory (Linux).
pub const HUGE_PAGE_MIN: u64 = 4 << 20;

/// A scene pack's bytes as read: on the heap, or (Linux, large packs) in
/// an anonymous mapping advised for huge pages. Derefs to the bytes.
pub struct PackBytes(Store);

enum Store {
    Heap(Vec<u8>),
    #[cfg(target_os = "linux")]
    Mapped(memmap2::Mmap),
}

impl Deref for PackBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        match &self.0 {
            Store::Heap(v) => v,
            #[cfg(target_os = "linux")]
            Store::Mapped(m) => m,
        }
    }
}

impl From<Vec<u8>> for PackBytes {
    fn from(v: Vec<u8>) -> Self {
        PackBytes(Store::Heap(v))
    }
}

impl fmt::Debug for PackBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let how = match &self.0 {
            Store::Heap(_) => "heap",
            #[cfg(target_os = "linux")]
            Store::Mapped(_) => "huge-page mapping",
        };
        write!(f, "PackBytes({} bytes, {how})", self.len())
    }
}

impl PackBytes {
    /// Whether the bytes are in the huge-page-advised mapping.
    pub fn is_mapped(&self) -> bool {
        !matches!(self.0, Store::Heap(_))
    }
}

/// Reads the regular file `path` (size limit checked first), into a
/// huge-page-advised mapping when it is large, else on the heap.
pub fn read_pack_bytes(path: &Path) -> std::io::Result<PackBytes> {
    #[cfg(target_os = "linux")]
    if let Some(b) = read_mapped(path)? {
        return Ok(b);
    }
    crate::limits::read_pack_file(path).map(PackBytes::from)
}

/// The mapped read; `None` where the heap read decides instead: a small
/// file, or one whose length changed while it was read (the heap read
/// refuses one grown over the limit and hands a shrunk one to the parser).
#[cfg(target_os = "linux")]
fn read_mapped(path: &Path) -> std::io::Result<Option<PackBytes>> {
    use crate::limits::MAX_PACK_BYTES;
    use std::io::Read;
    let mut file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    if !(HUGE_PAGE_MIN..=MAX_PACK_BYTES).contains(&len) {
        return Ok(None);
    }
    let mut map = memmap2::MmapMut::map_anon(len as usize)?;
    // Advice only: where the kernel has no transparent huge pages the
    // mapping keeps 4 KiB pages and the pack reads the same.
    let _ = map.advise(memmap2::Advice::HugePage);
    match file.read_exact(&mut map) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(None),
        Err(e) => return Err(e),
    }
    if file.read(&mut [0u8; 1])? != 0 {
        return Ok(None);
    }
    Ok(Some(PackBytes(Store::Mapped(map.make_read_only()?))))
}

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
pub fn read_pack(path: &Path) -> Result<PackBytes, PackFileError> {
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
        read_pack_bytes(path).map_err(io_err)?
    } else {
        read_declared(path).map_err(io_err)?.into()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A large file reads into the mapping (Linux), a small one onto the
    /// heap, both byte for byte; a large file that is not a pack is
    /// refused by the parser all the same.
    #[test]
    fn large_packs_are_mapped_and_read_the_same() {
        let dir = tempfile::tempdir().expect("tempdir");
        let big = dir.path().join("big.lspk");
        let n = HUGE_PAGE_MIN as usize + 12_345;
        let data: Vec<u8> = (0..n).map(|i| (i * 7 + i / 4099) as u8).collect();
        std::fs::write(&big, &data).expect("write");
        let b = read_pack_bytes(&big).expect("read");
        assert_eq!(b.is_mapped(), cfg!(target_os = "linux"));
        assert!(*b == data[..]);
        let small = dir.path().join("small.lspk");
        std::fs::write(&small, &data[..1000]).expect("write");
        let s = read_pack_bytes(&small).expect("read");
        assert!(!s.is_mapped() && *s == data[..1000]);
        match read_pack(&big) {
            Err(PackFileError {
                fault: PackFault::Bad(_),
                ..
            }) => {}
            other => panic!("{other:?}"),
        }
    }
}
