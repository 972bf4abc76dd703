//! Band geometry: which rows of each plane a band of luma rows holds, and
//! where they sit in the band buffer.
//!
//! A band is luma rows `[y0, y1)`. Its buffer holds, plane after plane, each
//! plane's rows of the band, packed ([`band_bytes`] long). A subsampled row
//! `c` belongs to the band holding luma row `c << shift`, so the bands of a
//! frame partition every plane's rows and rendering in bands gives the same
//! bytes as rendering the frame whole.

use crate::frame::Layout;

/// A band of a frame: luma rows `[y0, y1)` and the buffer holding each
/// plane's rows of it, packed plane after plane ([`band_bytes`] long).
#[derive(Debug)]
pub struct Band<'a> {
    /// First luma row.
    pub y0: usize,
    /// End luma row (exclusive).
    pub y1: usize,
    /// The band's samples.
    pub data: &'a mut [u8],
}

/// Rows `[r0, r1)` of plane `p` that belong to the luma band `[y0, y1)`:
/// a subsampled row `c` belongs to the band holding luma row `c << shift`.
pub fn plane_rows(layout: Layout, p: usize, height: usize, y0: usize, y1: usize) -> (usize, usize) {
    let s = layout.shift(p);
    let ph = layout.plane_size(p, 1, height).1;
    let up = |y: usize| ((y + (1 << s) - 1) >> s).min(ph);
    (up(y0), up(y1))
}

/// Bytes of the band buffer for luma rows `[y0, y1)`: each plane's rows of
/// the band, packed, plane after plane.
pub fn band_bytes(layout: Layout, width: usize, height: usize, y0: usize, y1: usize) -> usize {
    band_planes(layout, width, height, y0, y1)
        .map(|bp| bp.len())
        .sum()
}

/// One plane's part of a band buffer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct BandPlane {
    /// Plane index.
    pub plane: usize,
    /// The plane's rows `[r0, r1)` in the band.
    pub rows: (usize, usize),
    /// Plane width in pixels (bytes per row).
    pub width: usize,
    /// Where the plane's first row of the band starts in the band buffer.
    pub offset: usize,
}

impl BandPlane {
    /// Bytes of the plane in the band.
    pub fn len(&self) -> usize {
        self.width * (self.rows.1 - self.rows.0)
    }

    /// Whether the band holds no row of the plane.
    pub fn is_empty(&self) -> bool {
        self.rows.0 == self.rows.1
    }

    /// The byte range of this plane's rows in the band buffer.
    pub fn span(&self) -> core::ops::Range<usize> {
        self.offset..self.offset + self.len()
    }

    /// The byte range of the same rows in a whole packed frame
    /// (`frame_offset`: where the plane starts in the frame).
    pub fn frame_span(&self, frame_offset: usize) -> core::ops::Range<usize> {
        let at = frame_offset + self.rows.0 * self.width;
        at..at + self.len()
    }
}

/// The planes of the band of luma rows `[y0, y1)` of a `width × height`
/// frame, in buffer order.
pub fn band_planes(
    layout: Layout,
    width: usize,
    height: usize,
    y0: usize,
    y1: usize,
) -> BandPlanes {
    BandPlanes {
        layout,
        width,
        height,
        y0,
        y1,
        next: 0,
        offset: 0,
    }
}

/// Iterator over the [`BandPlane`]s of a band ([`band_planes`]).
#[derive(Clone, Debug)]
pub struct BandPlanes {
    layout: Layout,
    width: usize,
    height: usize,
    y0: usize,
    y1: usize,
    next: usize,
    offset: usize,
}

impl Iterator for BandPlanes {
    type Item = BandPlane;

    fn next(&mut self) -> Option<BandPlane> {
        if self.next >= self.layout.planes() {
            return None;
        }
        let p = self.next;
        let bp = BandPlane {
            plane: p,
            rows: plane_rows(self.layout, p, self.height, self.y0, self.y1),
            width: self.layout.plane_size(p, self.width, self.height).0,
            offset: self.offset,
        };
        self.next += 1;
        self.offset += bp.len();
        Some(bp)
    }
}

/// Where each plane starts in a whole packed frame (planes packed without
/// padding, `Layout::frame_bytes` long in all).
pub fn plane_offsets(layout: Layout, width: usize, height: usize) -> [usize; 3] {
    let mut off = [0usize; 3];
    let mut at = 0;
    for (p, o) in off.iter_mut().enumerate().take(layout.planes()) {
        *o = at;
        let (w, h) = layout.plane_size(p, width, height);
        at += w * h;
    }
    off
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAYOUTS: [Layout; 3] = [Layout::Mono, Layout::Yuv420, Layout::Rgb];

    #[test]
    fn bands_partition_every_plane() {
        for layout in LAYOUTS {
            for (w, h) in [(1, 1), (5, 3), (8, 7), (13, 16)] {
                for rows in 1..=h + 1 {
                    let mut next = [0usize; 3];
                    let mut total = 0;
                    let mut y0 = 0;
                    while y0 < h {
                        let y1 = (y0 + rows).min(h);
                        let mut at = 0;
                        for bp in band_planes(layout, w, h, y0, y1) {
                            assert_eq!(bp.offset, at, "planes packed in order");
                            assert_eq!(bp.rows.0, next[bp.plane], "{layout:?} {w}x{h}");
                            next[bp.plane] = bp.rows.1;
                            at += bp.len();
                        }
                        assert_eq!(at, band_bytes(layout, w, h, y0, y1));
                        total += at;
                        y0 = y1;
                    }
                    for (p, &n) in next.iter().enumerate().take(layout.planes()) {
                        assert_eq!(n, layout.plane_size(p, w, h).1, "every row of plane {p}");
                    }
                    assert_eq!(total, layout.frame_bytes(w, h));
                }
            }
        }
    }

    #[test]
    fn the_first_band_is_the_largest() {
        for layout in LAYOUTS {
            let (w, h) = (9, 11);
            for rows in 1..=h {
                let first = band_bytes(layout, w, h, 0, rows);
                let mut y0 = 0;
                while y0 < h {
                    let y1 = (y0 + rows).min(h);
                    assert!(band_bytes(layout, w, h, y0, y1) <= first);
                    y0 = y1;
                }
            }
        }
    }

    #[test]
    fn frame_spans_follow_plane_offsets() {
        let (layout, w, h) = (Layout::Yuv420, 7, 5);
        let off = plane_offsets(layout, w, h);
        assert_eq!(off[0], 0);
        assert_eq!(off[1], w * h);
        assert_eq!(
            off[2],
            w * h + layout.plane_size(1, w, h).0 * layout.plane_size(1, w, h).1
        );
        let bp = band_planes(layout, w, h, 2, 5).nth(1).expect("plane 1");
        // Luma rows 2..5 hold chroma rows 1..3 (rows 2 and 4 are their
        // first luma rows).
        assert_eq!(bp.rows, (1, 3));
        assert_eq!(bp.frame_span(off[1]), off[1] + 4..off[1] + 4 * 3);
    }
}
