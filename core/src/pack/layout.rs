//! The scene pack's byte layout (version 4) as named constants: where each
//! field sits, in bytes. The reader ([`super::ScenePack::parse`]), the
//! writer (runtime-std `pack_writer`), the fuzzer and the tests use these
//! names instead of raw offsets.
//!
//! - [`header`]: offsets from the start of the pack.
//! - [`table`]: one vehicle-table entry, from the entry's start.
//! - [`vehicle`]: a vehicle record's fixed header, from the record's start;
//!   its arrays follow at [`vehicle::ARRAYS`].
//! - [`rational`]: one trajectory coordinate inside [`vehicle::TRAJECTORY`].
//!
//! Every constant is also listed in [`ALL`] as `(group, name, value)`. The
//! Python side reads them from `scripts/pack_layout.py`, which
//! `core/tests/layout_mirror.rs` generates from [`ALL`] and checks
//! (`LANESPRITE_BLESS=1` rewrites it).

/// Defines each group as a module of `usize` constants and lists them all in
/// [`ALL`], so that the table cannot miss a constant.
macro_rules! groups {
    ($(
        $(#[$gdoc:meta])*
        $group:ident {
            $( $(#[$doc:meta])* $name:ident = $value:expr; )*
        }
    )*) => {
        $(
            $(#[$gdoc])*
            pub mod $group {
                $( $(#[$doc])* pub const $name: usize = $value; )*
            }
        )*
        /// Every layout constant as `(group, name, value)`, in layout order.
        pub const ALL: &[(&str, &str, usize)] = &[
            $( $( (stringify!($group), stringify!($name), $group::$name), )* )*
        ];
    };
}

groups! {
    /// The pack header: offsets from the start of the pack. Integers are
    /// little-endian.
    header {
        /// `[u8; 4]` magic `b"LSPK"`.
        MAGIC = 0;
        /// `u16` format version.
        VERSION = 4;
        /// `u16` bytes of the header ([`BYTES`]).
        HEADER_BYTES = 6;
        /// `u32` bytes of the whole pack.
        TOTAL_BYTES = 8;
        /// `u32` CRC-32 of the whole pack with these 4 bytes read as 0.
        CRC = 12;
        /// `u16` frame width.
        WIDTH = 16;
        /// `u16` frame height.
        HEIGHT = 18;
        /// `u8` pixel layout code.
        LAYOUT = 20;
        /// `u8` flags (bit 0 occlusion map, bit 1 road section, bit 2
        /// exposure track present).
        FLAGS = 21;
        /// `u16` vehicle count.
        VEHICLES = 22;
        /// `u32` frame rate numerator.
        FPS_NUM = 24;
        /// `u32` frame rate denominator.
        FPS_DEN = 28;
        /// `u32` frames in the analysed input.
        SOURCE_FRAMES = 32;
        /// `u32` offset of the background frame.
        BACKGROUND = 36;
        /// `u32` offset of the occlusion map (0 when absent).
        OCCLUSION = 40;
        /// `u32` offset of the vehicle table.
        TABLE = 44;
        /// `u32` offset of the road section (version ≥ 2 with flag bit 1; else 0).
        ROAD = 48;
        /// `u32` bytes of the road section (0 when absent).
        ROAD_BYTES = 52;
        /// `u32` offset of the exposure track (version 3 with flag bit 2;
        /// else 0): `source_frames × i16` gains, Q2.13.
        EXPOSURE = 56;
        /// Reserved bytes, zero.
        RESERVED = 60;
        /// Bytes of the reserved field.
        RESERVED_BYTES = 4;
        /// Bytes of the header.
        BYTES = 64;
    }

    /// One vehicle-table entry: offsets from the entry's start; entry `v` is
    /// at `table + v · BYTES`.
    table {
        /// `u32` offset of the vehicle record from the start of the pack.
        RECORD = 0;
        /// `u32` bytes of the record.
        RECORD_BYTES = 4;
        /// Bytes of one entry.
        BYTES = 8;
    }

    /// A vehicle record's fixed header: offsets from the record's start.
    vehicle {
        /// `[u8; NAME_BYTES]` name, UTF-8, NUL-padded.
        NAME = 0;
        /// Bytes of the name field.
        NAME_BYTES = 24;
        /// `u16` common sprite width `W`.
        COMMON_WIDTH = 24;
        /// `u16` common sprite height `H`.
        COMMON_HEIGHT = 26;
        /// `u16` polygon vertex count.
        VERTICES = 28;
        /// `u16` stored PCA components `K`.
        COMPONENTS = 30;
        /// `u16` flags (bit 0 shadow part, bit 1 `i8` basis, bit 2 window
        /// corrections after the coefficient track, version 3; bit 3 mip
        /// pyramid after them, version 4).
        FLAGS = 32;
        /// `u16` pyramid levels above level 0 (version 4 with flag bit 3,
        /// `1..=8`; else 0, reserved before version 4).
        PYRAMID_LEVELS = 34;
        /// `i32` input frame at trajectory time 0.
        T_REF = 36;
        /// Four trajectory coordinates (x0, y0, x1, y1), each laid out as
        /// [`super::rational`].
        TRAJECTORY = 40;
        /// `i32` first input frame of the drawable path.
        PATH_START = 88;
        /// `i32` last input frame of the drawable path.
        PATH_END = 92;
        /// `i32` first observed frame.
        OBSERVED_START = 96;
        /// `i32` last observed frame.
        OBSERVED_END = 100;
        /// `i32` first frame of the coefficient track.
        TRACK_START = 104;
        /// `u32` coefficient track length in frames.
        TRACK_LEN = 108;
        /// Reserved bytes, zero.
        RESERVED = 112;
        /// Bytes of the reserved field.
        RESERVED_BYTES = 16;
        /// Where the arrays start (mean, basis, scales, eigenvalues, track):
        /// the bytes of the fixed header.
        ARRAYS = 128;
    }

    /// One trajectory coordinate: offsets from its start; coordinate `c` is
    /// at `vehicle::TRAJECTORY + c · BYTES`.
    rational {
        /// `i32` slope `p`, Q15.16 px per frame.
        P = 0;
        /// `i32` value `q` at `t = 0`, Q15.16 px.
        Q = 4;
        /// `i32` perspective term `r`, Q1.30 per frame.
        R = 8;
        /// Bytes of one coordinate.
        BYTES = 12;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Fixed-size fields of one group, `(offset, bytes)`, in layout order.
    fn fields(group: &str) -> &'static [(usize, usize)] {
        match group {
            "header" => &[
                (header::MAGIC, 4),
                (header::VERSION, 2),
                (header::HEADER_BYTES, 2),
                (header::TOTAL_BYTES, 4),
                (header::CRC, 4),
                (header::WIDTH, 2),
                (header::HEIGHT, 2),
                (header::LAYOUT, 1),
                (header::FLAGS, 1),
                (header::VEHICLES, 2),
                (header::FPS_NUM, 4),
                (header::FPS_DEN, 4),
                (header::SOURCE_FRAMES, 4),
                (header::BACKGROUND, 4),
                (header::OCCLUSION, 4),
                (header::TABLE, 4),
                (header::ROAD, 4),
                (header::ROAD_BYTES, 4),
                (header::EXPOSURE, 4),
                (header::RESERVED, header::RESERVED_BYTES),
            ],
            "table" => &[(table::RECORD, 4), (table::RECORD_BYTES, 4)],
            "vehicle" => &[
                (vehicle::NAME, vehicle::NAME_BYTES),
                (vehicle::COMMON_WIDTH, 2),
                (vehicle::COMMON_HEIGHT, 2),
                (vehicle::VERTICES, 2),
                (vehicle::COMPONENTS, 2),
                (vehicle::FLAGS, 2),
                (vehicle::PYRAMID_LEVELS, 2),
                (vehicle::T_REF, 4),
                (vehicle::TRAJECTORY, 4 * rational::BYTES),
                (vehicle::PATH_START, 4),
                (vehicle::PATH_END, 4),
                (vehicle::OBSERVED_START, 4),
                (vehicle::OBSERVED_END, 4),
                (vehicle::TRACK_START, 4),
                (vehicle::TRACK_LEN, 4),
                (vehicle::RESERVED, vehicle::RESERVED_BYTES),
            ],
            "rational" => &[(rational::P, 4), (rational::Q, 4), (rational::R, 4)],
            _ => &[],
        }
    }

    #[test]
    fn fields_tile_each_group_without_gaps_or_overlaps() {
        for (group, end) in [
            ("header", header::BYTES),
            ("table", table::BYTES),
            ("vehicle", vehicle::ARRAYS),
            ("rational", rational::BYTES),
        ] {
            let mut at = 0;
            for &(off, len) in fields(group) {
                assert_eq!(off, at, "{group}: field at {off}, expected {at}");
                // Multi-byte integers are aligned to their size.
                if len <= 4 {
                    assert_eq!(off % len, 0, "{group}: field at {off} misaligned");
                }
                at += len;
            }
            assert_eq!(at, end, "{group} ends at {at}, its size is {end}");
        }
    }

    #[test]
    fn the_table_lists_every_group_and_unique_names() {
        for (i, a) in ALL.iter().enumerate() {
            for b in &ALL[i + 1..] {
                assert!(a.0 != b.0 || a.1 != b.1, "{a:?} twice");
            }
        }
        for g in ["header", "table", "vehicle", "rational"] {
            assert!(ALL.iter().any(|e| e.0 == g), "{g}");
        }
    }
}
