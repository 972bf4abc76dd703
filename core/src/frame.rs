//! Frame geometry: pixel layouts and the sizes of their planes.
//!
//! A frame is one to three 8-bit planes, each packed row after row with no
//! padding (the stride is the plane's width). The core never owns pixel
//! memory: the caller lends a buffer holding a whole frame, or a band of
//! rows of one, with the planes one after another (see [`crate::band`]).

/// How a frame's pixels are split into planes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Layout {
    /// One luma plane (grey).
    Mono,
    /// Luma plus two chroma planes (Cb, Cr) at half width and half height,
    /// rounded up (`(w + 1) / 2`).
    Yuv420,
    /// Three full-resolution planes: red, green, blue.
    Rgb,
}

impl Layout {
    /// The code of this layout in a scene pack header.
    pub const fn code(self) -> u8 {
        match self {
            Layout::Mono => 0,
            Layout::Yuv420 => 1,
            Layout::Rgb => 2,
        }
    }

    /// The layout with pack code `code`, if there is one.
    pub const fn from_code(code: u8) -> Option<Layout> {
        match code {
            0 => Some(Layout::Mono),
            1 => Some(Layout::Yuv420),
            2 => Some(Layout::Rgb),
            _ => None,
        }
    }

    /// Number of planes.
    pub const fn planes(self) -> usize {
        match self {
            Layout::Mono => 1,
            Layout::Yuv420 | Layout::Rgb => 3,
        }
    }

    /// log2 of the subsampling of plane `plane` in each direction (0 or 1).
    pub const fn shift(self, plane: usize) -> u32 {
        match self {
            Layout::Yuv420 if plane > 0 => 1,
            _ => 0,
        }
    }

    /// Size `(width, height)` of plane `plane` of a `width × height` frame.
    pub const fn plane_size(self, plane: usize, width: usize, height: usize) -> (usize, usize) {
        let s = self.shift(plane);
        ((width + (1 << s) - 1) >> s, (height + (1 << s) - 1) >> s)
    }

    /// Bytes of one whole `width × height` frame, planes packed without padding.
    pub const fn frame_bytes(self, width: usize, height: usize) -> usize {
        let mut total = 0;
        let mut p = 0;
        while p < self.planes() {
            let (w, h) = self.plane_size(p, width, height);
            total += w * h;
            p += 1;
        }
        total
    }

    /// Whether the shadow map multiplies plane `plane` (luma in YUV, every
    /// channel in RGB and grey).
    pub const fn shadowed(self, plane: usize) -> bool {
        match self {
            Layout::Yuv420 => plane == 0,
            Layout::Mono | Layout::Rgb => true,
        }
    }
}
