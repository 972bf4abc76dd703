//! Validation of annotations: what can be checked without the video (names,
//! key counts, repeated frames, windows, masks) and what needs it (frames in
//! range, windows meeting the picture).

use super::*;

impl Annotations {
    /// The vehicle called `name`.
    pub fn vehicle(&self, name: &str) -> Option<&VehicleAnnotation> {
        self.vehicles.iter().find(|v| v.name == name)
    }

    /// Checks everything that does not need the video: names, key counts,
    /// repeated frames, windows, masks. [`load`] already does this.
    pub fn validate(&self) -> Result<(), AnnotationError> {
        self.validate_with(&SourceMap::default(), &[])
    }

    pub(super) fn validate_with(
        &self,
        map: &SourceMap,
        vertex_at: &[Vec<Vec<Location>>],
    ) -> Result<(), AnnotationError> {
        let mut seen: HashMap<&str, Option<usize>> = HashMap::new();
        limits::check(
            "annotated vehicles",
            self.vehicles.len() as u64,
            MAX_ANNOTATED_VEHICLES as u64,
            "MAX_ANNOTATED_VEHICLES",
        )
        .map_err(|limit| AnnotationError::TooLarge {
            at: map.vehicle(MAX_ANNOTATED_VEHICLES),
            limit,
        })?;
        for (vi, v) in self.vehicles.iter().enumerate() {
            let invalid = |at: Location, fault: Fault| AnnotationError::Invalid {
                at,
                vehicle: v.name.clone(),
                fault: Box::new(fault),
            };
            let v_at = map.vehicle(vi);
            if v.name.trim().is_empty() {
                return Err(invalid(v_at, Fault::EmptyName));
            }
            if let Some(c) = v.name.chars().find(|c| c.is_control()) {
                return Err(invalid(v_at, Fault::ControlInName { character: c }));
            }
            if v.name.len() > NAME_BYTES {
                return Err(invalid(
                    v_at,
                    Fault::NameTooLong {
                        bytes: v.name.len(),
                    },
                ));
            }
            if let Some(first) = seen.get(v.name.as_str()) {
                return Err(invalid(v_at, Fault::DuplicateName { first: *first }));
            }
            seen.insert(&v.name, v_at.line);
            if v.keys.len() < MIN_KEYS {
                return Err(invalid(
                    v_at,
                    Fault::TooFewKeys {
                        count: v.keys.len(),
                    },
                ));
            }
            let too_large = |at: Location, what, value: usize, limit: usize, name| {
                limits::check(what, value as u64, limit as u64, name)
                    .map_err(|limit| AnnotationError::TooLarge { at, limit })
            };
            too_large(
                v_at.clone(),
                "keys of one vehicle",
                v.keys.len(),
                MAX_KEYS,
                "MAX_KEYS",
            )?;
            let mut frames: std::collections::HashSet<u32> =
                std::collections::HashSet::with_capacity(v.keys.len());
            for (ki, k) in v.keys.iter().enumerate() {
                let k_at = map.key(vi, ki);
                let frame = k.frame;
                if !frames.insert(frame) {
                    return Err(invalid(k_at, Fault::DuplicateFrame { frame }));
                }
                let w = k.window;
                if w.iter().any(|c| !c.is_finite()) {
                    return Err(invalid(k_at, Fault::NotFinite { frame }));
                }
                if w[2] <= w[0] || w[3] <= w[1] {
                    return Err(invalid(k_at, Fault::EmptyWindow { frame, window: w }));
                }
                let huge = |c: f64| c.abs() > limits::MAX_COORDINATE;
                if let Some(&value) = w.iter().find(|&&c| huge(c)) {
                    return Err(invalid(k_at, Fault::CoordinateTooLarge { frame, value }));
                }
                let Some(mask) = &k.mask else { continue };
                too_large(
                    k_at.clone(),
                    "mask vertices",
                    mask.len(),
                    MAX_MASK_VERTICES,
                    "MAX_MASK_VERTICES",
                )?;
                if mask.len() < 3 {
                    return Err(invalid(
                        k_at,
                        Fault::MaskTooFewVertices {
                            frame,
                            count: mask.len(),
                        },
                    ));
                }
                for (pi, p) in mask.iter().enumerate() {
                    let p_at = vertex_at
                        .get(vi)
                        .and_then(|v| v.get(ki))
                        .and_then(|k| k.get(pi))
                        .cloned()
                        .unwrap_or_else(|| k_at.clone());
                    if !p[0].is_finite() || !p[1].is_finite() {
                        return Err(invalid(p_at, Fault::NotFinite { frame }));
                    }
                    if let Some(&value) = p.iter().find(|&&c| huge(c)) {
                        return Err(invalid(p_at, Fault::CoordinateTooLarge { frame, value }));
                    }
                    let dx = (w[0] - p[0]).max(p[0] - w[2]);
                    let dy = (w[1] - p[1]).max(p[1] - w[3]);
                    let distance = dx.max(dy);
                    if distance > MASK_TOLERANCE {
                        return Err(invalid(
                            p_at,
                            Fault::MaskOutsideWindow {
                                frame,
                                vertex: *p,
                                window: w,
                                distance,
                            },
                        ));
                    }
                }
            }
        }
        Ok(())
    }

    /// Checks the keys against a video of `frames` frames of
    /// `width` x `height`: no key frame past the end, no window entirely
    /// outside the frame (partly outside is fine, by at most the frame's own
    /// size: [`MAX_WINDOW_MARGIN`](crate::limits::MAX_WINDOW_MARGIN)).
    pub fn check_against_video(
        &self,
        frames: usize,
        width: usize,
        height: usize,
    ) -> Result<(), AnnotationError> {
        self.check_against_video_with(frames, width, height, &SourceMap::default())
    }

    /// [`Annotations::check_against_video`] naming file and line from `map`
    /// (as [`load_with_sources`] returns it).
    pub fn check_against_video_with(
        &self,
        frames: usize,
        width: usize,
        height: usize,
        map: &SourceMap,
    ) -> Result<(), AnnotationError> {
        for (vi, v) in self.vehicles.iter().enumerate() {
            for (ki, k) in v.keys.iter().enumerate() {
                let fault = if k.frame as usize >= frames {
                    Some(Fault::FramePastEnd {
                        frame: k.frame,
                        frames,
                    })
                } else {
                    let w = k.window;
                    let (fw, fh) = (width as f64, height as f64);
                    let outside = w[2] <= 0.0 || w[3] <= 0.0 || w[0] >= fw || w[1] >= fh;
                    let (mx, my) = (
                        limits::MAX_WINDOW_MARGIN * fw,
                        limits::MAX_WINDOW_MARGIN * fh,
                    );
                    let far = w[0] < -mx || w[1] < -my || w[2] > fw + mx || w[3] > fh + my;
                    if outside {
                        Some(Fault::WindowOutsideFrame {
                            frame: k.frame,
                            window: w,
                            width,
                            height,
                        })
                    } else {
                        far.then_some(Fault::WindowFarOutside {
                            frame: k.frame,
                            window: w,
                            width,
                            height,
                        })
                    }
                };
                if let Some(fault) = fault {
                    return Err(AnnotationError::Invalid {
                        at: map.key(vi, ki),
                        vehicle: v.name.clone(),
                        fault: Box::new(fault),
                    });
                }
            }
        }
        Ok(())
    }
}
