//! A few chosen frames of a video, decoded in one pass (for check sheets
//! and review images).

use super::{open_with, Frame, OpenOptions, VideoError};
use std::path::Path;

/// Decodes `input` once and calls `each(frame_number, frame)` for every
/// frame number in `wanted` (any order, repeats ignored) that the video
/// has; returns the numbers it did not have. Stops reading after the last
/// wanted frame.
pub fn grab_frames<E>(
    input: &Path,
    options: &OpenOptions,
    wanted: &[u32],
    mut each: impl FnMut(u32, &Frame) -> Result<(), E>,
) -> Result<Result<Vec<u32>, E>, VideoError> {
    let mut want: Vec<u32> = wanted.to_vec();
    want.sort_unstable();
    want.dedup();
    let Some(&last) = want.last() else {
        return Ok(Ok(Vec::new()));
    };
    let mut src = open_with(input, options)?;
    let mut frame = Frame::empty(&src.info());
    let mut f = 0u32;
    let mut next = 0usize;
    while f <= last && src.read_into(&mut frame)? {
        if want.get(next) == Some(&f) {
            if let Err(e) = each(f, &frame) {
                return Ok(Err(e));
            }
            next += 1;
        }
        f += 1;
    }
    Ok(Ok(want[next..].to_vec()))
}
