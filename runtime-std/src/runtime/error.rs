//! What can go wrong while a scenario streams out: one enum, each variant
//! with the file or device it concerns, and whether it is the input's fault.

use crate::io::VideoError;
use lanesprite_core::render::RenderError;
use std::fmt;
use std::path::PathBuf;

/// A failed run of the streaming engine.
#[derive(Debug)]
#[non_exhaustive]
pub enum RuntimeError {
    /// Reading base frames or writing the output or labels failed.
    Video(VideoError),
    /// The core refused to render a frame.
    Render(RenderError),
    /// The trigger input could not be read.
    Trigger {
        /// The trigger file or FIFO.
        path: PathBuf,
        /// What went wrong.
        source: std::io::Error,
    },
    /// A base clip whose frames do not match the pack.
    BaseMismatch {
        /// The base (`stdin` for `-`).
        spec: String,
        /// What differs.
        fault: String,
    },
}

impl RuntimeError {
    /// Whether it is the input's fault (exit status 2) rather than the
    /// system's (1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            RuntimeError::Video(e) => e.is_bad_input(),
            RuntimeError::Render(_) => false,
            // A trigger line over the limit is the input's fault.
            RuntimeError::Trigger { source, .. } => {
                source.kind() == std::io::ErrorKind::InvalidData
            }
            RuntimeError::BaseMismatch { .. } => true,
        }
    }
}

impl fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RuntimeError::Video(e) => write!(f, "{e}"),
            RuntimeError::Render(e) => write!(f, "render: {e}"),
            RuntimeError::Trigger { path, source } => {
                write!(f, "{}: trigger: {source}", path.display())
            }
            RuntimeError::BaseMismatch { spec, fault } => write!(f, "{spec}: {fault}"),
        }
    }
}

impl std::error::Error for RuntimeError {}

impl From<VideoError> for RuntimeError {
    fn from(e: VideoError) -> Self {
        RuntimeError::Video(e)
    }
}

impl From<RenderError> for RuntimeError {
    fn from(e: RenderError) -> Self {
        RuntimeError::Render(e)
    }
}
