//! Why an analysis failed: one enum whose every variant names its file.

use crate::annotation::AnnotationError;
use crate::io::VideoError;
use std::fmt;
use std::path::PathBuf;

/// Why an analysis failed. Every variant names its file.
#[derive(Debug)]
pub enum AnalyzeError {
    /// The video could not be read.
    Video(VideoError),
    /// The annotations are broken or do not fit the video.
    Annotation(AnnotationError),
    /// A vehicle's trajectory could not be fitted.
    Fit {
        /// Annotation file.
        file: PathBuf,
        /// Vehicle.
        vehicle: String,
        /// What went wrong.
        fault: String,
    },
    /// A vehicle has no frame to build a model from.
    NoUsableFrames {
        /// Annotation file.
        file: PathBuf,
        /// Vehicle.
        vehicle: String,
    },
    /// The hand-edited occlusion map is unreadable or of the wrong size.
    OcclusionMap {
        /// The map file.
        file: PathBuf,
        /// What went wrong.
        fault: String,
    },
    /// The video is empty.
    EmptyVideo(PathBuf),
    /// The key source found no vehicle to model (a detector, on this video).
    NoKeys {
        /// The video (or the key source's file).
        file: PathBuf,
        /// Why, on one line.
        why: String,
    },
    /// A termination signal stopped the analysis (nothing was written).
    Interrupted,
    /// A buffer the analysis needs could not be allocated (a memory limit,
    /// `ulimit -v`): a clean failure, exit status 1.
    OutOfMemory {
        /// What the buffer is for.
        what: &'static str,
        /// Bytes asked for.
        bytes: usize,
    },
}

impl fmt::Display for AnalyzeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AnalyzeError::Video(e) => write!(f, "{e}"),
            AnalyzeError::Annotation(e) => write!(f, "{e}"),
            AnalyzeError::Fit { file, vehicle, fault } => {
                write!(f, "{}: vehicle \"{vehicle}\": trajectory fit failed: {fault}", file.display())
            }
            AnalyzeError::NoUsableFrames { file, vehicle } => write!(
                f,
                "{}: vehicle \"{vehicle}\": no frame where its window is inside the picture and clear of occluders",
                file.display()
            ),
            AnalyzeError::OcclusionMap { file, fault } => write!(f, "{}: {fault}", file.display()),
            AnalyzeError::EmptyVideo(p) => write!(f, "{}: the video has no frames", p.display()),
            AnalyzeError::NoKeys { file, why } => write!(f, "{}: {why}", file.display()),
            AnalyzeError::Interrupted => write!(f, "stopped by a signal; nothing written"),
            AnalyzeError::OutOfMemory { what, bytes } => write!(
                f,
                "out of memory: {} MB for {what} could not be allocated",
                bytes.div_ceil(1 << 20)
            ),
        }
    }
}

impl std::error::Error for AnalyzeError {}

impl AnalyzeError {
    /// Whether it is the input's fault (exit status 2).
    pub fn is_bad_input(&self) -> bool {
        match self {
            AnalyzeError::Video(e) => e.is_bad_input(),
            AnalyzeError::Annotation(AnnotationError::OutOfMemory { .. }) => false,
            AnalyzeError::Interrupted | AnalyzeError::OutOfMemory { .. } => false,
            _ => true,
        }
    }
}

impl From<crate::memory::OutOfMemory> for AnalyzeError {
    fn from(e: crate::memory::OutOfMemory) -> Self {
        AnalyzeError::OutOfMemory {
            what: e.what,
            bytes: e.bytes,
        }
    }
}

impl From<VideoError> for AnalyzeError {
    fn from(e: VideoError) -> Self {
        AnalyzeError::Video(e)
    }
}
