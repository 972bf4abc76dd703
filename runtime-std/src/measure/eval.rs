//! Accuracy of a replay against the real frames: luma PSNR and SSIM inside
//! each vehicle's window, per vehicle and per rendering setting, with the
//! background alone as the floor a replay must beat.

use crate::io::{self as video, OpenOptions, VideoError};
use lanesprite_core::exposure::expose_band;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{render_frame, scratch_words, Band, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::Instance;
use std::path::Path;

/// One rendering setting to score.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Setting {
    /// PCA levels (`usize::MAX` = all).
    pub levels: usize,
    /// Resampler.
    pub resample: Resample,
    /// Level of detail (`None`: off, every instance at `levels`).
    pub lod: Option<lanesprite_core::lod::Lod>,
    /// Pyramid margin in 1/16 (`render --pyramid-margin`; `None`: the
    /// renderer's default).
    pub margin_q4: Option<u16>,
}

/// Accumulated error of one vehicle under one setting.
#[derive(Clone, Copy, Debug, Default)]
pub struct Score {
    /// Frames scored.
    pub frames: usize,
    /// Samples scored.
    pub samples: usize,
    /// Sum of squared errors.
    pub sse: f64,
    /// Sum of per-frame SSIM.
    pub ssim: f64,
}

impl Score {
    /// Pooled PSNR in dB.
    pub fn psnr(&self) -> f64 {
        if self.samples == 0 {
            return f64::NAN;
        }
        let mse = self.sse / self.samples as f64;
        if mse == 0.0 {
            f64::INFINITY
        } else {
            10.0 * (255.0f64 * 255.0 / mse).log10()
        }
    }
    /// Mean SSIM over the frames.
    pub fn ssim(&self) -> f64 {
        if self.frames == 0 {
            f64::NAN
        } else {
            self.ssim / self.frames as f64
        }
    }
    /// Add another score.
    pub fn add(&mut self, o: &Score) {
        self.frames += o.frames;
        self.samples += o.samples;
        self.sse += o.sse;
        self.ssim += o.ssim;
    }
}

/// Scores: `[setting][vehicle]`, plus the background-only floor per vehicle.
#[derive(Clone, Debug)]
pub struct Evaluation {
    /// Per setting, per vehicle.
    pub scores: Vec<Vec<Score>>,
    /// Background alone, per vehicle.
    pub background: Vec<Score>,
}

/// Score the replay of `pack` against `input` for each setting, vehicle `v`
/// over the frames `frames[v]` (its window on those frames, luma).
pub fn evaluate(
    pack_bytes: &[u8],
    input: &Path,
    fps: Option<(u32, u32)>,
    frames: &[Vec<i64>],
    settings: &[Setting],
) -> Result<Evaluation, VideoError> {
    let mut run = Replay::open(pack_bytes, input, fps)?;
    let (pack, w) = (run.pack, run.pack.width());
    let at_margin = |q: Option<u16>| q.map_or(pack, |q| pack.with_pyramid_margin(q));
    let inst = replay_instances(&pack);
    let n = inst.len();
    let mut scores = vec![vec![Score::default(); n]; settings.len()];
    let mut background = vec![Score::default(); n];
    let bg = pack.background(0);
    let mut f = 0i64;
    while let Some(frame) = run.src.next_frame()? {
        let wanted = wanted_at(frames, n, f);
        if !wanted.is_empty() {
            let real = &frame.planes[0];
            for &v in &wanted {
                if let Some(b) = window_box(&pack, &inst[v], f as u64) {
                    background[v].add(&score_box(bg, real, w, b));
                }
            }
            for (s, set) in settings.iter().enumerate() {
                let opts = RenderOptions {
                    levels: set.levels,
                    resample: set.resample,
                    fill_background: true,
                    lod: set.lod,
                    ..RenderOptions::default()
                };
                run.pack = at_margin(set.margin_q4);
                let Some(replay) = run.draw(&inst, f as u64, &opts) else {
                    continue;
                };
                for &v in &wanted {
                    if let Some(b) = window_box(&pack, &inst[v], f as u64) {
                        scores[s][v].add(&score_box(replay, real, w, b));
                    }
                }
            }
        }
        f += 1;
    }
    Ok(Evaluation { scores, background })
}

/// One replay instance per vehicle of `pack`, in vehicle order: the
/// built-in replay (each on its own trajectory, output frame `f` = input
/// frame `f`).
pub(crate) fn replay_instances(pack: &ScenePack<'_>) -> Vec<Instance> {
    (0..pack.vehicle_count() as u16)
        .map(|v| Instance::replay(v, 0, 0))
        .collect()
}

/// A pack and the input clip its replay is measured against, with the
/// buffers to draw it: what the measuring passes (scores, seams) share.
pub(crate) struct Replay<'a> {
    /// The parsed pack.
    pub pack: ScenePack<'a>,
    /// The input clip, read at `fps` when given.
    pub src: Box<dyn video::FrameSource>,
    buf: Vec<u8>,
    scratch: Vec<i32>,
}

impl<'a> Replay<'a> {
    /// Parses `pack_bytes` (a fault is reported against `input`) and opens
    /// `input`.
    pub fn open(
        pack_bytes: &'a [u8],
        input: &Path,
        fps: Option<(u32, u32)>,
    ) -> Result<Replay<'a>, VideoError> {
        let pack = ScenePack::parse(pack_bytes)
            .map_err(|e| VideoError::malformed(input, format!("pack: {e}")))?;
        let src = video::open_with(
            input,
            &OpenOptions {
                fps_override: fps,
                ..OpenOptions::default()
            },
        )?;
        Ok(Replay {
            src,
            buf: vec![0u8; pack.layout().frame_bytes(pack.width(), pack.height())],
            scratch: vec![0i32; scratch_words(&pack)],
            pack,
        })
    }

    /// Frame `f` of `inst` with `opts`, at the camera's exposure of input
    /// frame `f` (right for the replay): its luma plane, or `None` when it
    /// cannot be rendered.
    pub fn draw(&mut self, inst: &[Instance], f: u64, opts: &RenderOptions) -> Option<&[u8]> {
        let (pack, w, h) = (&self.pack, self.pack.width(), self.pack.height());
        render_frame(pack, inst, f, opts, &mut self.buf, &mut self.scratch).ok()?;
        if let Some(g) = pack.exposure(f) {
            let data = &mut self.buf[..];
            expose_band(pack, Band { y0: 0, y1: h, data }, i32::from(g));
        }
        Some(&self.buf[..w * h])
    }
}

/// The vehicles whose frame list (sorted) holds input frame `f`.
pub(crate) fn wanted_at(frames: &[Vec<i64>], n: usize, f: i64) -> Vec<usize> {
    (0..n)
        .filter(|&v| frames.get(v).is_some_and(|l| l.binary_search(&f).is_ok()))
        .collect()
}

/// The whole-pixel box `[x0, y0, x1, y1)` of an instance's window, clipped.
fn window_box(pack: &ScenePack<'_>, inst: &Instance, f: u64) -> Option<[usize; 4]> {
    let pl = lanesprite_core::render::place(pack, inst, f)?;
    let (w, h) = (pack.width() as i64, pack.height() as i64);
    let x0 = ((pl.window.x0 as i64) >> 16).clamp(0, w);
    let y0 = ((pl.window.y0 as i64) >> 16).clamp(0, h);
    let x1 = ((pl.window.x1 as i64 + 0xFFFF) >> 16).clamp(0, w);
    let y1 = ((pl.window.y1 as i64 + 0xFFFF) >> 16).clamp(0, h);
    (x1 > x0 && y1 > y0).then_some([x0 as usize, y0 as usize, x1 as usize, y1 as usize])
}

/// SSE and SSIM of `a` against `b` (planes `w` wide) inside box `bx`
/// (`[x0, y0, x1, y1)` pixels).
pub fn score_box(a: &[u8], b: &[u8], w: usize, bx: [usize; 4]) -> Score {
    let (bw, bh) = (bx[2] - bx[0], bx[3] - bx[1]);
    let mut sse = 0.0;
    let mut ca = Vec::with_capacity(bw * bh);
    let mut cb = Vec::with_capacity(bw * bh);
    for y in bx[1]..bx[3] {
        for x in bx[0]..bx[2] {
            let (p, q) = (a[y * w + x] as f64, b[y * w + x] as f64);
            sse += (p - q) * (p - q);
            ca.push(p);
            cb.push(q);
        }
    }
    Score {
        frames: 1,
        samples: bw * bh,
        sse,
        ssim: ssim(&ca, &cb, bw, bh),
    }
}

/// Mean SSIM over 7×7 windows (uniform weights, stride 1; the whole box
/// when it is smaller), the usual constants for 8-bit data.
pub fn ssim(a: &[f64], b: &[f64], w: usize, h: usize) -> f64 {
    const C1: f64 = (0.01 * 255.0) * (0.01 * 255.0);
    const C2: f64 = (0.03 * 255.0) * (0.03 * 255.0);
    let r = 7.min(w).min(h);
    let mut total = 0.0;
    let mut n = 0usize;
    for y in 0..=h - r {
        for x in 0..=w - r {
            let (mut sa, mut sb, mut saa, mut sbb, mut sab) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for j in 0..r {
                for i in 0..r {
                    let (p, q) = (a[(y + j) * w + x + i], b[(y + j) * w + x + i]);
                    sa += p;
                    sb += q;
                    saa += p * p;
                    sbb += q * q;
                    sab += p * q;
                }
            }
            let m = (r * r) as f64;
            let (ma, mb) = (sa / m, sb / m);
            let va = saa / m - ma * ma;
            let vb = sbb / m - mb * mb;
            let cov = sab / m - ma * mb;
            total += ((2.0 * ma * mb + C1) * (2.0 * cov + C2))
                / ((ma * ma + mb * mb + C1) * (va + vb + C2));
            n += 1;
        }
    }
    total / n.max(1) as f64
}

/// Per vehicle of an analysis, its usable frames (inside the picture, clear
/// of occluders) between its first and last key in `annotations`: what the
/// accuracy figures of METHOD.md are measured over.
pub fn between_keys(
    annotations: &crate::annotation::Annotations,
    analysis: &crate::analysis::Analysis,
) -> Vec<Vec<i64>> {
    analysis
        .vehicles
        .iter()
        .map(|r| {
            let keys = annotations
                .vehicle(&r.name)
                .map(|v| v.keys.as_slice())
                .unwrap_or(&[]);
            let (k0, k1) = (
                keys.first().map_or(0, |k| k.frame as i64),
                keys.last().map_or(0, |k| k.frame as i64),
            );
            r.usable
                .iter()
                .copied()
                .filter(|f| *f >= k0 && *f <= k1)
                .collect()
        })
        .collect()
}
