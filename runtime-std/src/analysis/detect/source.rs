//! The detector as the analysis' [`KeySource`]: `lanesprite analyze`
//! without `--annotations` models the vehicles the detector proposes.

use super::{detect, DetectError, DetectOptions, Detection};
use crate::analysis::{AnalyzeError, KeySource, Progress, VideoFacts};
use crate::annotation::Annotations;
use std::path::{Path, PathBuf};

/// Keys proposed by the detector from the video itself.
pub struct DetectedKeys {
    options: DetectOptions,
    origin: PathBuf,
    progress: Box<dyn Progress>,
    /// What the detector found, once [`KeySource::keys`] has run.
    pub detection: Option<Detection>,
}

impl DetectedKeys {
    /// A detector with `options`; errors about its keys name `origin` (the
    /// video, or the file the keys are saved to); `progress` shows its
    /// passes.
    pub fn new(options: DetectOptions, origin: &Path, progress: Box<dyn Progress>) -> DetectedKeys {
        DetectedKeys {
            options,
            origin: origin.to_path_buf(),
            progress,
            detection: None,
        }
    }
}

impl From<DetectError> for AnalyzeError {
    fn from(e: DetectError) -> Self {
        match e {
            DetectError::Video(v) => AnalyzeError::Video(v),
            DetectError::EmptyVideo(p) => AnalyzeError::EmptyVideo(p),
            DetectError::OutOfMemory(m) => AnalyzeError::from(m),
        }
    }
}

impl KeySource for DetectedKeys {
    fn origin(&self) -> &Path {
        &self.origin
    }

    fn keys(&mut self, video: &VideoFacts<'_>) -> Result<Annotations, AnalyzeError> {
        let mut options = self.options.clone();
        options.fps = video.open.fps_override.or(options.fps);
        let d = detect(video.input, &options, self.progress.as_mut())?;
        let ann = d.annotations.clone();
        let rejected = d.rejected.len();
        self.detection = Some(d);
        if ann.vehicles.is_empty() {
            return Err(AnalyzeError::NoKeys {
                file: video.input.to_path_buf(),
                why: format!(
                    "no vehicle worth modelling was found ({rejected} tracks rejected; see `lanesprite annotate` for why)"
                ),
            });
        }
        ann.check_against_video(video.frames, video.info.width, video.info.height)
            .map_err(AnalyzeError::Annotation)?;
        Ok(ann)
    }
}
