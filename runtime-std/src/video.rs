//! Owned video frames on the std side, shared by input, analysis and output.

pub use lanesprite_core::frame::Layout;

/// One decoded frame: `layout.planes()` planes of 8-bit samples, each packed
/// row after row without padding, at the sizes `Layout::plane_size` gives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Frame {
    /// Plane layout.
    pub layout: Layout,
    /// Luma (or full-resolution) width in pixels.
    pub width: usize,
    /// Luma (or full-resolution) height in pixels.
    pub height: usize,
    /// The planes, `planes[p].len() == w_p * h_p`.
    pub planes: Vec<Vec<u8>>,
}

impl Frame {
    /// A frame with every sample of plane `p` set to `fill[p]`.
    pub fn filled(layout: Layout, width: usize, height: usize, fill: [u8; 3]) -> Frame {
        let planes = (0..layout.planes())
            .map(|p| {
                let (w, h) = layout.plane_size(p, width, height);
                vec![fill[p]; w * h]
            })
            .collect();
        Frame { layout, width, height, planes }
    }

    /// Size `(width, height)` of plane `p`.
    pub fn plane_size(&self, p: usize) -> (usize, usize) {
        self.layout.plane_size(p, self.width, self.height)
    }
}
