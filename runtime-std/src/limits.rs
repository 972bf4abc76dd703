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
//! | annotation file | [`MAX_ANNOTATION_TOML_BYTES`] (2 MiB) a TOML file, [`MAX_ANNOTATION_BYTES`] (8 MiB) a LabelMe JSON file, from `stat` | `annotation::load` |
//! | annotated vehicles | [`MAX_ANNOTATED_VEHICLES`] (the pack's vehicle limit) | `annotation::load` |
//! | keys per vehicle | [`MAX_KEYS`] | `annotation::load` |
//! | mask vertices per key | [`MAX_MASK_VERTICES`] | `annotation::load` |
//! | LabelMe files in a folder | [`MAX_LABELME_FILES`], [`MAX_LABELME_FOLDER_BYTES`] (1 GiB) in all, from `stat` | `annotation::load` |
//! | key windows | at most the frame's own width/height beyond its edges ([`MAX_WINDOW_MARGIN`]), \|coordinate\| ≤ [`MAX_COORDINATE`] | `annotation::load`, `check_against_video` |
//! | vehicle names | 1 to 24 bytes, no control character | `annotation::load` |
//! | scenario file | [`MAX_SCENARIO_BYTES`] (1 MiB), from `stat` (and a cut-off read, for `/dev/zero`) | `scenario::load` |
//! | scenario length | [`MAX_SCENARIO_FRAMES`] | `scenario::parse` |
//! | `--start` on a scenario the traffic engine drives | [`MAX_ENGINE_START`] frames (the engine steps through every earlier frame) | `cli::render` |
//! | the traffic engine's warm-up before frame 0 | `scenario::traffic::MAX_WARM_UP` steps | `scenario::traffic` |
//! | vehicles on screen at once | `lanesprite_core::render::MAX_INSTANCES` (256), from the scenario before rendering | `scenario::parse` |
//! | frame rates (packs, scenarios, videos, `--fps`) | [`MIN_FPS`] to [`MAX_FPS`] | [`check_fps`] |
//! | one trigger line | [`MAX_TRIGGER_LINE`] bytes | `runtime::pacing::Trigger` |
//! | output size of a file or folder render | the target file system's free space, from the scenario's length before the first frame | `cli::render` |

use std::fmt;
use std::io::{self, Read};
use std::path::Path;

/// Largest scene pack file read (the format's own limit is 4 GiB).
pub const MAX_PACK_BYTES: u64 = 1 << 30;
/// Largest LabelMe JSON annotation file (LabelMe embeds the frame's image,
/// base64, unless saved without it).
pub const MAX_ANNOTATION_BYTES: u64 = 8 << 20;
/// Largest TOML annotation file: the TOML parser takes up to ~80 bytes per
/// byte (`memory::TOML_PARSE_BYTES_PER_BYTE`), so 2 MiB parse within
/// 192 MiB and 0.3 s. The largest real ones are 5 KB (fixtures/annotations)
/// and `lanesprite annotate`'s proposals for the footage clips (docs/performance.md,
/// issue 13); 2 MiB holds about 12 000 keys with 12-vertex masks.
pub const MAX_ANNOTATION_TOML_BYTES: u64 = 2 << 20;
/// Most vehicles in one annotation set: what a pack can hold.
pub const MAX_ANNOTATED_VEHICLES: usize = lanesprite_core::pack::MAX_VEHICLES;
/// Most key windows of one vehicle.
pub const MAX_KEYS: usize = 10_000;
/// Most vertices of one key's mask polygon.
pub const MAX_MASK_VERTICES: usize = 1024;
/// Most bytes of LabelMe JSON in one annotation folder, summed from `stat`
/// before any is read (they are held together while imported): 128 files
/// at the per-file limit.
pub const MAX_LABELME_FOLDER_BYTES: u64 = 1 << 30;
/// Most LabelMe JSON files in one annotation folder.
pub const MAX_LABELME_FILES: usize = 100_000;
/// Most frames of an analysed video: frame numbers must stay inside the
/// pack's range (`lanesprite_core::pack::MAX_FRAME_NUMBER`).
pub const MAX_VIDEO_FRAMES: usize = lanesprite_core::pack::MAX_FRAME_NUMBER as usize;

/// Largest scenario file read: 1 MiB holds about 15 000 instances with an
/// event each (the fixtures' scenarios are under 1 KB); the TOML parser
/// takes it within 96 MiB and 0.2 s.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;
/// Longest scenario (output frames): four billion frames, over four years at
/// 30 fps; longer runs use `--loop`. Generated traffic is produced frame by
/// frame, but the generators fix vehicle ids by counting each lane's
/// vehicles once before the first frame, so the vehicles they bring are
/// bounded too (`scenario::generate::MAX_GENERATED_VEHICLES`).
pub const MAX_SCENARIO_FRAMES: u64 = u32::MAX as u64;
/// Furthest `--start` (first frame rendered) of a scenario the traffic
/// engine drives: the engine has no shortcut to a later frame, so it steps
/// through every frame before the first one drawn, about 10 µs a step on
/// the demo pack and up to 75 µs on a road full of queues (a few seconds at
/// most, before the first frame). Instances and packs without a road jump
/// to any frame at no cost.
pub const MAX_ENGINE_START: u64 = 100_000;
/// Longest line of a trigger input (one frame per line).
pub const MAX_TRIGGER_LINE: usize = 4096;
/// How far beyond the frame's edges a key window may reach, as a multiple of
/// the frame's own width (x) and height (y): vehicles enter and leave at
/// the edges, but a window kilometres outside is a typo that would cost
/// gigabytes of crops.
pub const MAX_WINDOW_MARGIN: f64 = 1.0;
/// Largest absolute key window or mask coordinate, pixels, checked before
/// the video is known (three times the largest frame).
pub const MAX_COORDINATE: f64 = 3.0 * crate::io::MAX_DIMENSION as f64;
/// Slowest frame rate accepted anywhere, `(num, den)`: one frame an hour
/// (real-time pacing then sleeps an hour a frame, not 136 years).
pub const MIN_FPS: (u32, u32) = (1, 3600);
/// Fastest frame rate accepted anywhere, frames per second.
pub const MAX_FPS: u32 = 1000;

/// A frame rate outside [`MIN_FPS`]..=[`MAX_FPS`] (or with a zero term).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FpsOutOfRange {
    /// The rate as given, `(num, den)`.
    pub fps: (u32, u32),
}

impl fmt::Display for FpsOutOfRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "frame rate {}/{} is outside {}/{} to {MAX_FPS} frames per second",
            self.fps.0, self.fps.1, MIN_FPS.0, MIN_FPS.1
        )
    }
}

impl std::error::Error for FpsOutOfRange {}

/// `Err` unless `fps = (num, den)` lies within [`MIN_FPS`]..=[`MAX_FPS`].
pub fn check_fps(fps: (u32, u32)) -> Result<(), FpsOutOfRange> {
    let (n, d) = (u64::from(fps.0), u64::from(fps.1));
    let ok = n > 0
        && d > 0
        && n * u64::from(MIN_FPS.1) >= d * u64::from(MIN_FPS.0)
        && n <= d * u64::from(MAX_FPS);
    if ok {
        Ok(())
    } else {
        Err(FpsOutOfRange { fps })
    }
}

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
    fn frame_rates_out_of_range_are_refused() {
        for ok in [(25, 1), (30000, 1001), (1, 3600), (1000, 1), (2000, 2)] {
            assert!(check_fps(ok).is_ok(), "{ok:?}");
        }
        for bad in [
            (1, u32::MAX),
            (0, 1),
            (1, 0),
            (1001, 1),
            (1, 3601),
            (u32::MAX, 1),
        ] {
            let e = check_fps(bad).unwrap_err();
            assert!(e.to_string().contains("outside 1/3600 to 1000"), "{e}");
        }
    }

    #[test]
    fn an_endless_file_is_cut_off_at_the_limit() {
        // /dev/zero declares no size; the read stops one byte past the limit.
        let e = read_file_limited(Path::new("/dev/zero"), 1000, "TINY").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::InvalidData);
        assert!(
            e.to_string()
                .contains("1001 exceeds the limit of 1000 (TINY)"),
            "{e}"
        );
    }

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
