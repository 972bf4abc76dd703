//! Limits on what the runtime accepts, checked from declared sizes (file
//! length, header fields, element counts) before anything of that size is
//! allocated or read. Each refusal names the limit.
//!
//! | input | limit | where |
//! |---|---|---|
//! | scene pack file | [`MAX_PACK_BYTES`] (1 GiB), from `stat` before reading | [`read_file_limited`] |
//! | pack frame size, vehicles, components, vertices, track | `lanesprite_core::pack::MAX_*` | `ScenePack::parse` |
//! | video frame width/height | [`crate::io::MAX_DIMENSION`] (8192), from the header | video readers |
//! | video frames | [`MAX_VIDEO_FRAMES`] (2^24, the pack's frame-number range) | `pipeline::analyze` |
//! | annotation file | [`MAX_ANNOTATION_BYTES`] (8 MiB) per file, from `stat` | `annotation::load` |
//! | annotated vehicles | [`MAX_ANNOTATED_VEHICLES`] (the pack's vehicle limit) | `annotation::load` |
//! | keys per vehicle | [`MAX_KEYS`] | `annotation::load` |
//! | mask vertices per key | [`MAX_MASK_VERTICES`] | `annotation::load` |
//! | LabelMe files in a folder | [`MAX_LABELME_FILES`] | `annotation::load` |

use std::fmt;
use std::io::{self, Read};
use std::path::Path;

/// Largest scene pack file read (the format's own limit is 4 GiB).
pub const MAX_PACK_BYTES: u64 = 1 << 30;
/// Largest annotation file (TOML or one LabelMe JSON).
pub const MAX_ANNOTATION_BYTES: u64 = 8 << 20;
/// Most vehicles in one annotation set: what a pack can hold.
pub const MAX_ANNOTATED_VEHICLES: usize = lanesprite_core::pack::MAX_VEHICLES;
/// Most key windows of one vehicle.
pub const MAX_KEYS: usize = 10_000;
/// Most vertices of one key's mask polygon.
pub const MAX_MASK_VERTICES: usize = 1024;
/// Most LabelMe JSON files in one annotation folder.
pub const MAX_LABELME_FILES: usize = 100_000;
/// Most frames of an analysed video: frame numbers must stay inside the
/// pack's range (`lanesprite_core::pack::MAX_FRAME_NUMBER`).
pub const MAX_VIDEO_FRAMES: usize = lanesprite_core::pack::MAX_FRAME_NUMBER as usize;

/// A declared size over a limit.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TooLarge {
    /// What was counted ("file size", "vehicles", ...).
    pub what: &'static str,
    /// Its declared value.
    pub value: u64,
    /// The limit.
    pub limit: u64,
    /// The limit's name, e.g. `MAX_PACK_BYTES`.
    pub name: &'static str,
}

impl fmt::Display for TooLarge {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {} exceeds the limit of {} ({})",
            self.what, self.value, self.limit, self.name
        )
    }
}

impl std::error::Error for TooLarge {}

/// `Err` when `value > limit`.
pub fn check(
    what: &'static str,
    value: u64,
    limit: u64,
    name: &'static str,
) -> Result<(), TooLarge> {
    if value > limit {
        Err(TooLarge {
            what,
            value,
            limit,
            name,
        })
    } else {
        Ok(())
    }
}

/// Reads a whole file of at most `limit` bytes. The size is taken from
/// `stat` first, so an oversized file is refused before a byte is read; a
/// file that grows while being read is cut off at `limit + 1` bytes and
/// refused too. The error's kind is `InvalidData` carrying a [`TooLarge`].
pub fn read_file_limited(path: &Path, limit: u64, name: &'static str) -> io::Result<Vec<u8>> {
    let too_large = |value| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            TooLarge {
                what: "file size",
                value,
                limit,
                name,
            },
        )
    };
    let file = std::fs::File::open(path)?;
    let len = file.metadata()?.len();
    if len > limit {
        return Err(too_large(len));
    }
    let mut bytes = Vec::with_capacity(len as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// Reads a scene pack file, refusing one over [`MAX_PACK_BYTES`] before
/// reading it.
pub fn read_pack_file(path: &Path) -> io::Result<Vec<u8>> {
    read_file_limited(path, MAX_PACK_BYTES, "MAX_PACK_BYTES")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oversized_files_are_refused_from_their_size() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("big.bin");
        // A sparse file: the size is declared, nothing is written.
        let f = std::fs::File::create(&p).unwrap();
        f.set_len(MAX_PACK_BYTES + 1).unwrap();
        let e = read_pack_file(&p).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        let msg = e.to_string();
        assert!(msg.contains("MAX_PACK_BYTES"), "{msg}");
        assert!(msg.contains(&(MAX_PACK_BYTES + 1).to_string()), "{msg}");
        std::fs::write(&p, b"12345").unwrap();
        assert_eq!(read_file_limited(&p, 5, "X").unwrap(), b"12345");
        let e = read_file_limited(&p, 4, "FOUR").unwrap_err();
        assert!(e.to_string().contains("FOUR"), "{e}");
    }
}
