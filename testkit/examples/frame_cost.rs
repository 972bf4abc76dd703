//! Render `--frames N` frames of one benchmark setting and report the cost:
//! wall time per frame, an FNV-1a hash of the last frame (to check that an
//! optimisation kept the bytes), scratch and band memory. Run under
//! `valgrind --tool=callgrind --toggle-collect=*render_frames*` (see
//! `scripts/callgrind.sh`) for instructions per frame.
//!
//! ```text
//! cargo run --release -p lanesprite --example frame_cost -- \
//!     --scene pal --vehicles 50 --levels 20 --precision i16 \
//!     --resample bilinear --band 0 --frames 10
//! ```
//!
//! `--still 1` holds every instance still at its frame-0 place and renders
//! through a still cache (one slot each, sized for the largest window); two
//! warm-up frames outside the measured region fill it, so the figure is the
//! cached steady state.
//!
//! Each frame is planned once (`FramePlan`) and every band rendered from the
//! plan; `--plan 0` renders through `render_band_with` instead, which plans
//! again for every band (the API before frame plans).
//!
//! `--pack FILE` caches the benchmark pack, `--scenario FILE` writes the same
//! instances as a scenario file, `--windows FILE` writes the windows drawn at
//! output frame 0 as `x y w h` lines of luma pixels (used by
//! `scripts/peer-ffmpeg.sh` to size and place its sprites), `--motion FILE`
//! each such window at frames 0 and `BENCH_RUN − 1` (`x y w h x y w h`,
//! unclipped: the moving peer's sprites follow them).
#![allow(clippy::needless_range_loop)]

use lanesprite::fixed::{SourceTime, Q16};
use lanesprite::scene::writer::{pack_bytes_with, Precision};
use lanesprite_core::lod::Lod;
use lanesprite_core::pack::ScenePack;
use lanesprite_core::plan::FramePlan;
use lanesprite_core::render::{
    band_bytes, place, render_band_with, render_plan, scratch_words, Band, RenderOptions,
};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::{Instance, TimeMap};
use lanesprite_core::still::StillCache;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize, BENCH_RUN};
use std::time::Instant;

struct Args {
    scene: BenchSize,
    vehicles: usize,
    levels: usize,
    precision: Precision,
    resample: Resample,
    band: usize,
    frames: u64,
    still: bool,
    plan: bool,
    /// Hidden-surface removal (`RenderOptions::cull_hidden`).
    cull: bool,
    /// One model's instances drawn together (`RenderOptions::group_models`).
    group: bool,
    pack: Option<String>,
    dump: Option<String>,
    scenario: Option<String>,
    windows: Option<String>,
    motion: Option<String>,
    lod: Option<Lod>,
    pyramid: usize,
    /// Pyramid margin, Q4 (`ScenePack::with_pyramid_margin`).
    margin: Option<u16>,
}

fn parse() -> Result<Args, String> {
    let mut a = Args {
        scene: BenchSize::Pal,
        vehicles: 10,
        levels: 20,
        precision: Precision::I16,
        resample: Resample::Bilinear,
        band: 0,
        frames: 10,
        still: false,
        plan: true,
        cull: true,
        group: true,
        pack: None,
        dump: None,
        scenario: None,
        windows: None,
        motion: None,
        lod: None,
        pyramid: 0,
        margin: None,
    };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let v = it.next().ok_or(format!("{k} needs a value"))?;
        let num = |v: &str| v.parse::<usize>().map_err(|e| format!("{k} {v}: {e}"));
        match k.as_str() {
            "--scene" => a.scene = BenchSize::parse(&v).ok_or("--scene pal|qvga|1080p")?,
            "--vehicles" => a.vehicles = num(&v)?,
            "--levels" => a.levels = num(&v)?,
            "--lod" => {
                let t = v.parse::<f32>().map_err(|e| format!("{k} {v}: {e}"))?;
                a.lod = Some(Lod::new(t).ok_or("--lod: grey levels, finite and above 0")?);
            }
            "--precision" => {
                a.precision = match v.as_str() {
                    "i16" => Precision::I16,
                    "i8" => Precision::I8,
                    _ => return Err("--precision i16|i8".into()),
                }
            }
            "--resample" => {
                a.resample = match v.as_str() {
                    "nearest" => Resample::Nearest,
                    "bilinear" => Resample::Bilinear,
                    "bicubic" => Resample::Bicubic,
                    _ => return Err("--resample nearest|bilinear|bicubic".into()),
                }
            }
            "--band" => a.band = num(&v)?,
            "--frames" => a.frames = num(&v)? as u64,
            "--still" => a.still = num(&v)? != 0,
            "--plan" => a.plan = num(&v)? != 0,
            "--cull" => a.cull = num(&v)? != 0,
            "--group" => a.group = num(&v)? != 0,
            "--pack" => a.pack = Some(v),
            "--dump" => a.dump = Some(v),
            "--scenario" => a.scenario = Some(v),
            "--windows" => a.windows = Some(v),
            "--motion" => a.motion = Some(v),
            "--pyramid" => a.pyramid = num(&v)?,
            "--pyramid-margin-q4" => a.margin = Some(num(&v)?.min(u16::MAX as usize) as u16),
            _ => return Err(format!("unknown option {k}")),
        }
    }
    Ok(a)
}

/// The measured region (callgrind collects inside this function only).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn render_frames(
    pack: &ScenePack<'_>,
    inst: &[Instance],
    opts: &RenderOptions,
    band_rows: usize,
    frames: u64,
    frame: &mut [u8],
    band: &mut [u8],
    scratch: &mut [i32],
    still: Option<(&mut StillCache, &mut [i16])>,
    plan: Option<&mut FramePlan>,
) -> usize {
    frame_loop(
        pack, inst, opts, band_rows, frames, frame, band, scratch, still, plan,
    )
}

/// Frames `0..frames` (mod the run), whole or in bands.
#[allow(clippy::too_many_arguments)]
fn frame_loop(
    pack: &ScenePack<'_>,
    inst: &[Instance],
    opts: &RenderOptions,
    band_rows: usize,
    frames: u64,
    frame: &mut [u8],
    band: &mut [u8],
    scratch: &mut [i32],
    mut still: Option<(&mut StillCache, &mut [i16])>,
    mut plan: Option<&mut FramePlan>,
) -> usize {
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut drawn = 0;
    for f in 0..frames {
        let f = f % BENCH_RUN as u64;
        if let Some(plan) = plan.as_mut() {
            plan.set_detail(opts.detail());
            plan.update(pack, inst, f).expect("plan");
        }
        // One band: from the frame's plan, or planned by the call.
        let mut render = |band: Band<'_>, still: Option<(&mut StillCache, &mut [i16])>| match &plan
        {
            Some(plan) => render_plan(pack, plan, opts, band, scratch, still),
            None => render_band_with(pack, inst, f, opts, band, scratch, still),
        };
        if band_rows == 0 {
            let bb = band_bytes(layout, w, h, 0, h);
            drawn = render(
                Band {
                    y0: 0,
                    y1: h,
                    data: &mut frame[..bb],
                },
                still.as_mut().map(|(c, d)| (&mut **c, &mut **d)),
            )
            .expect("render");
        } else {
            // Bands rendered one after another; each is copied into the frame
            // (as a device would send it out) so the hash covers all of them.
            let mut planes_off = [0usize; 3];
            let mut acc = 0;
            for p in 0..layout.planes() {
                planes_off[p] = acc;
                let (pw, ph) = layout.plane_size(p, w, h);
                acc += pw * ph;
            }
            let mut y0 = 0;
            while y0 < h {
                let y1 = (y0 + band_rows).min(h);
                let n = band_bytes(layout, w, h, y0, y1);
                drawn = render(
                    Band {
                        y0,
                        y1,
                        data: &mut band[..n],
                    },
                    still.as_mut().map(|(c, d)| (&mut **c, &mut **d)),
                )
                .expect("render");
                let mut off = 0;
                for p in 0..layout.planes() {
                    let (r0, r1) = lanesprite_core::render::plane_rows(layout, p, h, y0, y1);
                    let pw = layout.plane_size(p, w, h).0;
                    let len = pw * (r1 - r0);
                    let dst = planes_off[p] + r0 * pw;
                    frame[dst..dst + len].copy_from_slice(&band[off..off + len]);
                    off += len;
                }
                y0 = y1;
            }
        }
    }
    drawn
}

/// Frames rendered before the measured region (not collected by callgrind):
/// with a still cache, frame 0 marks the keys seen and frame 1 fills slots.
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn warm_up(
    pack: &ScenePack<'_>,
    inst: &[Instance],
    opts: &RenderOptions,
    band_rows: usize,
    frame: &mut [u8],
    band: &mut [u8],
    scratch: &mut [i32],
    still: Option<(&mut StillCache, &mut [i16])>,
    plan: Option<&mut FramePlan>,
) {
    frame_loop(
        pack, inst, opts, band_rows, 2, frame, band, scratch, still, plan,
    );
}

fn fnv64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

fn main() {
    let a = match parse() {
        Ok(a) => a,
        Err(e) => {
            eprintln!("frame_cost: {e}");
            std::process::exit(2);
        }
    };
    let bytes = match &a.pack {
        // Read as `lanesprite render` reads it (huge-page-advised on Linux).
        Some(path) if std::path::Path::new(path).exists() => {
            lanesprite::io::read_pack_bytes(std::path::Path::new(path)).expect("read pack")
        }
        other => {
            let b =
                pack_bytes_with(&bench_model(a.scene), a.precision, a.pyramid).expect("bench pack");
            if let Some(path) = other {
                std::fs::write(path, &b).expect("write pack cache");
            }
            b.into()
        }
    };
    let pack = ScenePack::parse(&bytes).expect("parse");
    let pack = a.margin.map_or(pack, |m| pack.with_pyramid_margin(m));
    let mut inst = bench_instances(a.vehicles);
    let mut still = None;
    if a.still {
        for i in &mut inst {
            let t0 = i.time.source_time(0).expect("on screen at 0");
            i.time = TimeMap::new(0, t0, 0, &[]).expect("no events");
        }
        // Slots for the largest window on screen: every instance is cached.
        let (mut sw, mut sh) = (1, 1);
        for i in &inst {
            if let Some(p) = place(&pack, i, 0) {
                sw = sw.max((p.window.width() as usize >> 16) + 2);
                sh = sh.max((p.window.height() as usize >> 16) + 2);
            }
        }
        let slot = StillCache::slot_words_for(&pack, sw, sh);
        let c = Box::new(StillCache::new(slot, inst.len()));
        let words = c.words();
        still = Some((c, vec![0i16; words]));
    }
    if let Some(path) = &a.scenario {
        // The same instances as a scenario file, so `lanesprite render` can
        // be timed on exactly this load (scripts/peer-ffmpeg.sh). Times and
        // speeds are dyadic, printed exactly, and compile back to the same
        // Q16 values.
        let mut toml = format!(
            "frames = {}\nseed = 1\n",
            lanesprite_testkit::benchscene::BENCH_RUN
        );
        for i in &inst {
            let name = pack.vehicle(i.model as usize).expect("model").name();
            let lane = pack.vehicle(i.lane as usize).expect("lane").name();
            let t0 = SourceTime(i.time.source_time(0).expect("starts at 0")).frames();
            let speed = Q16(i.time.speed(0)).to_f64();
            toml.push_str(&format!(
                "[[instance]]\nmodel = \"{name}\"\nlane = \"{lane}\"\nstart = 0\nt0 = {t0:.17}\nspeed = {speed:.17}\n"
            ));
        }
        std::fs::write(path, toml).expect("write scenario");
    }
    if let Some(path) = &a.windows {
        // The window of every instance drawn at output frame 0, one
        // `x y w h` line each in luma pixels: left/top rounded down,
        // width/height rounded to nearest, then clipped to the frame;
        // windows that clip to nothing are left out.
        let (fw, fh) = (pack.width() as i64, pack.height() as i64);
        let mut out = String::new();
        for i in &inst {
            let Some(p) = place(&pack, i, 0) else {
                continue;
            };
            let win = p.window;
            let x0 = (win.x0 as i64) >> 16;
            let y0 = (win.y0 as i64) >> 16;
            let x1 = x0 + ((win.width() as i64 + 0x8000) >> 16);
            let y1 = y0 + ((win.height() as i64 + 0x8000) >> 16);
            let (x0, y0, x1, y1) = (x0.max(0), y0.max(0), x1.min(fw), y1.min(fh));
            if x1 > x0 && y1 > y0 {
                out.push_str(&format!("{x0} {y0} {} {}\n", x1 - x0, y1 - y0));
            }
        }
        std::fs::write(path, out).expect("write windows");
    }
    if let Some(path) = &a.motion {
        // For the moving peer: per instance drawn at output frame 0, its
        // window at frame 0 and at frame BENCH_RUN − 1, `x y w h` each in
        // luma pixels (left/top rounded down, sizes to nearest), unclipped.
        let last = BENCH_RUN as u64 - 1;
        let px = |w: &lanesprite_core::trajectory::Window| {
            let (x0, y0) = ((w.x0 as i64) >> 16, (w.y0 as i64) >> 16);
            let (ww, wh) = (
                (w.width() as i64 + 0x8000) >> 16,
                (w.height() as i64 + 0x8000) >> 16,
            );
            format!("{x0} {y0} {} {}", ww.max(1), wh.max(1))
        };
        let mut out = String::new();
        for i in &inst {
            let (Some(p0), Some(p1)) = (place(&pack, i, 0), place(&pack, i, last)) else {
                continue;
            };
            out.push_str(&format!("{} {}\n", px(&p0.window), px(&p1.window)));
        }
        std::fs::write(path, out).expect("write motion");
    }
    let opts = RenderOptions {
        levels: a.levels,
        resample: a.resample,
        fill_background: true,
        lod: a.lod,
        cull_hidden: a.cull,
        group_models: a.group,
    };
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let mut frame = vec![0u8; layout.frame_bytes(w, h)];
    let band_rows = a.band.min(h);
    let mut band = vec![
        0u8;
        if band_rows > 0 {
            band_bytes(layout, w, h, 0, band_rows)
        } else {
            0
        }
    ];
    let mut scratch = vec![0i32; scratch_words(&pack)];
    let mut plan = a.plan.then(|| Box::new(FramePlan::new()));
    if a.still {
        warm_up(
            &pack,
            &inst,
            &opts,
            band_rows,
            &mut frame,
            &mut band,
            &mut scratch,
            still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
            plan.as_deref_mut(),
        );
    }
    let t = Instant::now();
    let drawn = render_frames(
        &pack,
        &inst,
        &opts,
        band_rows,
        a.frames,
        &mut frame,
        &mut band,
        &mut scratch,
        still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
        plan.as_deref_mut(),
    );
    let dt = t.elapsed().as_secs_f64();
    if let Some(path) = &a.dump {
        // Luma of the last frame as a binary PGM, for a look.
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        pgm.extend_from_slice(&frame[..w * h]);
        std::fs::write(path, pgm).expect("write dump");
    }
    let hits = still.as_ref().map_or(0, |(c, _)| c.hits());
    // Outside the measured region: the appearance elements of the models
    // drawn (at their planned pyramid level), per frame, and how many
    // instances each level drew.
    let (mut model_elements, mut at_level) = (0usize, [0usize; 9]);
    let mut p = FramePlan::<1024>::new();
    for f in 0..a.frames {
        p.update(&pack, &inst, f).expect("plan");
        for ip in p.in_draw_order() {
            let l = ip.pyramid_level();
            let m = pack.vehicle_level(ip.model() as usize, l).expect("level");
            model_elements += m.elements();
            at_level[l.min(8)] += 1;
        }
    }
    let frames = a.frames.max(1) as usize;
    let used = at_level.iter().rposition(|&n| n > 0).map_or(1, |i| i + 1);
    if a.frames > 0 {
        eprintln!(
            "model_elements/frame {} instances_at_level {:?}",
            model_elements / frames,
            &at_level[..used]
        );
    }
    println!(
        "frames {} drawn {} ms/frame {:.3} fps {:.1} hash {:016x} scratch_bytes {} band_bytes {} pack_bytes {} still_rows {hits}",
        a.frames,
        drawn,
        1e3 * dt / a.frames.max(1) as f64,
        a.frames as f64 / dt,
        fnv64(&frame),
        4 * scratch.len(),
        band.len(),
        bytes.len()
    );
}
