//! Where the analysis gets its keys: the seam between "which vehicles, at
//! which frames, in which windows and masks" and everything after it.
//!
//! Today the keys come from a file a person wrote ([`AnnotationFile`]); a
//! detector that finds and tracks vehicles itself implements the same
//! [`KeySource`] and the rest of the analysis does not change.

use crate::analysis::AnalyzeError;
use crate::annotation::{self, Annotations, SourceMap};
use crate::io::{Frame, OpenOptions, VideoInfo};
use std::path::{Path, PathBuf};

/// What a key source may look at: the video (to stream it again, as a
/// detector does) and what the first pass learnt about it.
pub struct VideoFacts<'a> {
    /// The input video.
    pub input: &'a Path,
    /// How to open it again (frame-rate override).
    pub open: &'a OpenOptions,
    /// Its geometry and rate.
    pub info: &'a VideoInfo,
    /// Frames it has.
    pub frames: usize,
    /// Its median background.
    pub background: &'a Frame,
}

/// A provider of the vehicles' key windows and masks.
pub trait KeySource {
    /// The file named in errors about the keys (a fit that fails, a vehicle
    /// with no usable frame).
    fn origin(&self) -> &Path;

    /// The keys for this video, checked against it (frames in range,
    /// windows meeting the picture).
    fn keys(&mut self, video: &VideoFacts<'_>) -> Result<Annotations, AnalyzeError>;
}

/// Keys from an annotation file (TOML, LabelMe JSON or a folder of them),
/// read and validated once when opened, before any pass over the video.
pub struct AnnotationFile {
    path: PathBuf,
    annotations: Annotations,
    sources: SourceMap,
}

impl AnnotationFile {
    /// Reads and validates `path` (everything that does not need the video).
    pub fn open(path: &Path) -> Result<AnnotationFile, AnalyzeError> {
        let (annotations, sources) =
            annotation::load_with_sources(path).map_err(AnalyzeError::Annotation)?;
        Ok(AnnotationFile {
            path: path.to_path_buf(),
            annotations,
            sources,
        })
    }

    /// The annotations as read.
    pub fn annotations(&self) -> &Annotations {
        &self.annotations
    }
}

impl KeySource for AnnotationFile {
    fn origin(&self) -> &Path {
        &self.path
    }

    fn keys(&mut self, video: &VideoFacts<'_>) -> Result<Annotations, AnalyzeError> {
        self.annotations
            .check_against_video_with(
                video.frames,
                video.info.width,
                video.info.height,
                &self.sources,
            )
            .map_err(AnalyzeError::Annotation)?;
        Ok(self.annotations.clone())
    }
}
