//! `lanesprite inspect`: the pictures a user checks an analysis by — the
//! background, the occlusion map, the paths, and per vehicle its mean
//! sprite, mask, shadow map and the reconstruction at increasing levels
//! (the paper's Figures 3, 8 and 9).

use crate::cli::error::CliError;
use crate::io::Named;
use crate::io::{convert, write_png, Frame, Layout};
use clap::Args;
use lanesprite_core::appearance::{reconstruct, Weights};
use lanesprite_core::fixed::{FRAME, SAMPLE_BITS, UNIT};
use lanesprite_core::pack::{ScenePack, VehicleView};
use std::path::PathBuf;

/// Arguments of `inspect`.
#[derive(Args, Debug)]
#[command(
    after_help = "Examples:\n  lanesprite inspect --scene scene.lspk --output inspect/\n  lanesprite inspect --keys keys.toml -i clip.avi          (check sheet into keys-check/)\n\nWith --scene: writes background.png, occlusion.png (when stored), paths.png, lanes.png (when\nthe pack has a road), and per vehicle NAME-sprite.png (mean | mask | shadow map) and\nNAME-levels.png (K = 0, 1, 2, 5, 10, 20, all). NAME keeps letters, digits, - and _ (others\nbecome _); names that clean up alike get -vI, I the vehicle index.\nWith --keys: per vehicle NAME-keys.png, every key's window (yellow) and mask (green) on its\nreal frame, enlarged."
)]
pub struct InspectArgs {
    /// Scene pack to inspect.
    #[arg(long, short, required_unless_present = "keys")]
    pub scene: Option<PathBuf>,
    /// Annotations (TOML or LabelMe) to draw on their frames: a check sheet per vehicle.
    #[arg(long, short, requires = "input")]
    pub keys: Option<PathBuf>,
    /// With --keys: draw these annotations too (magenta), where a vehicle of the same name has a key at the same frame.
    #[arg(long, hide = true, requires = "keys")]
    pub against: Option<PathBuf>,
    /// The video the keys annotate (with --keys).
    #[arg(long, short)]
    pub input: Option<PathBuf>,
    /// Folder for the pictures (created if missing; with --keys, default KEYS-check/).
    #[arg(long, short)]
    pub output: Option<PathBuf>,
    /// Also render these frames of the replay (every vehicle at its own
    /// times), e.g. `--replay 100,250`, as replay-NNNNNN.png.
    #[arg(long, value_delimiter = ',')]
    pub replay: Vec<u64>,
}

/// Refuses an output folder `dir` that is a file: bad usage (exit status
/// 2), found before any work.
pub fn not_a_file(dir: &std::path::Path) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::bad_input(
            dir,
            "exists and is not a folder (the output is a folder)",
        ));
    }
    Ok(())
}

/// Creates the output folder `dir` (and its parents) if missing, after
/// [`not_a_file`].
pub fn output_folder(dir: &std::path::Path) -> Result<(), CliError> {
    not_a_file(dir)?;
    std::fs::create_dir_all(dir).map_err(|e| CliError::failure(format!("{}: {e}", dir.display())))
}

/// Run `inspect`.
pub fn run(args: InspectArgs) -> Result<(), CliError> {
    if let (Some(keys), Some(input)) = (&args.keys, &args.input) {
        let ann = crate::annotation::load(keys)?;
        let dir = args.output.clone().unwrap_or_else(|| {
            let stem = keys
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            keys.with_file_name(format!("{stem}-check"))
        });
        not_a_file(&dir)?;
        let against = match &args.against {
            Some(p) => Some(crate::annotation::load(p)?),
            None => None,
        };
        let written = super::check_sheet::write_sheets(
            input,
            &Default::default(),
            &ann,
            against.as_ref(),
            &dir,
        )?;
        crate::say!("{}: check sheets in {}:", keys.display(), dir.display());
        for p in &written {
            crate::say!(
                "  {}",
                p.file_name()
                    .map(|n| n.to_string_lossy())
                    .unwrap_or_default()
            );
        }
        if args.scene.is_none() {
            return Ok(());
        }
    }
    let Some(scene) = &args.scene else {
        return Err(CliError::usage("inspect: give --scene or --keys"));
    };
    let Some(output) = &args.output else {
        return Err(CliError::usage("inspect --scene: give --output DIR"));
    };
    let (scene_name, output_name) = (scene.to_string_lossy(), output.to_string_lossy());
    crate::io::check_distinct(
        &[Named::new("--scene", &scene_name)],
        &[Named::new("--output", &output_name)],
    )?;
    not_a_file(output)?;
    let bytes = crate::io::read_pack(scene)?;
    let pack = ScenePack::parse(&bytes).map_err(|e| CliError::bad_input(scene, e))?;
    output_folder(output)?;
    let out = |name: &str| output.join(name);
    let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
    let bg = Frame {
        layout,
        width: w,
        height: h,
        planes: (0..layout.planes())
            .map(|p| pack.background(p).to_vec())
            .collect(),
    };
    let bg_rgb = convert(&bg, Layout::Rgb);
    write_png(&out("background.png"), &bg_rgb)?;
    let mut written = vec!["background.png".to_string()];
    if pack.has_occlusion() {
        let mut m = bg_rgb.clone();
        for y in 0..h {
            for x in 0..w {
                if pack.is_static(x, y) {
                    m.planes[0][y * w + x] = 255;
                    m.planes[1][y * w + x] /= 3;
                    m.planes[2][y * w + x] /= 3;
                }
            }
        }
        write_png(&out("occlusion.png"), &m)?;
        written.push("occlusion.png (static pixels in red)".into());
    }
    // Paths: windows every few frames drawn on the background.
    let mut paths = bg_rgb.clone();
    for v in 0..pack.vehicle_count() {
        let Some(m) = pack.vehicle(v) else { continue };
        let (p0, p1) = m.path();
        let step = ((p1 - p0) / 8).max(1);
        let color = palette(v);
        let mut f = p0;
        while f <= p1 {
            if let Some(win) = m.trajectory().window(f * FRAME) {
                rect(
                    &mut paths,
                    win.x0 >> 16,
                    win.y0 >> 16,
                    win.x1 >> 16,
                    win.y1 >> 16,
                    color,
                );
            }
            f += step;
        }
    }
    write_png(&out("paths.png"), &paths)?;
    written.push("paths.png".into());
    if let Some(road) = pack.road() {
        write_png(&out("lanes.png"), &lanes_picture(&pack, &road, &bg_rgb))?;
        written.push(format!(
            "lanes.png ({} lanes: centre lines, observed part bright, 10 m ticks)",
            road.lane_count()
        ));
    }

    let models: Vec<VehicleView<'_>> = (0..pack.vehicle_count())
        .filter_map(|v| pack.vehicle(v))
        .collect();
    let stems = file_stems(models.iter().map(|m| m.name()));
    for (m, name) in models.iter().zip(stems) {
        let (first, len) = m.track_range();
        let mid = (first + len as i64 / 2) * FRAME;
        let sheet = sprite_sheet(&pack, m, mid);
        write_png(&out(&format!("{name}-sprite.png")), &sheet)?;
        let levels = levels_strip(&pack, m, mid);
        write_png(&out(&format!("{name}-levels.png")), &levels)?;
        written.push(format!("{name}-sprite.png, {name}-levels.png"));
    }
    if !args.replay.is_empty() {
        use lanesprite_core::render::{render_frame, scratch_words, RenderOptions};
        use lanesprite_core::scenario::Instance;
        let inst: Vec<Instance> = (0..pack.vehicle_count() as u16)
            .map(|v| Instance::replay(v, 0, 0))
            .collect();
        let mut buf = vec![0u8; layout.frame_bytes(w, h)];
        let mut scratch = vec![0i32; scratch_words(&pack)];
        for &f in &args.replay {
            render_frame(
                &pack,
                &inst,
                f,
                &RenderOptions::default(),
                &mut buf,
                &mut scratch,
            )
            .map_err(|e| CliError::failure(format!("render: {e}")))?;
            let mut planes = Vec::new();
            let mut off = 0;
            for p in 0..layout.planes() {
                let (pw, ph) = layout.plane_size(p, w, h);
                planes.push(buf[off..off + pw * ph].to_vec());
                off += pw * ph;
            }
            let name = format!("replay-{f:06}.png");
            write_png(
                &out(&name),
                &convert(
                    &Frame {
                        layout,
                        width: w,
                        height: h,
                        planes,
                    },
                    Layout::Rgb,
                ),
            )?;
            written.push(name);
        }
    }
    crate::say!("{}: wrote into {}:", scene.display(), output.display());
    for wr in written {
        crate::say!("  {wr}");
    }
    Ok(())
}

/// File-name stems for `names`, one each: [`sanitize`]d, and where two
/// names clean up to the same stem (or to nothing) the later gets its index,
/// `NAME-vI`, so that no vehicle's picture overwrites another's.
pub fn file_stems<'a>(names: impl IntoIterator<Item = &'a str>) -> Vec<String> {
    let mut taken = std::collections::HashSet::new();
    let mut stems = Vec::new();
    for (i, name) in names.into_iter().enumerate() {
        let clean = sanitize(name);
        let mut stem = if clean.is_empty() {
            format!("vehicle-v{i}")
        } else {
            clean.clone()
        };
        let mut n = 0;
        while !taken.insert(stem.to_ascii_lowercase()) {
            // Case folded: two stems differing only in case are one file on
            // case-insensitive file systems.
            n += 1;
            stem = if n == 1 {
                format!("{clean}-v{i}")
            } else {
                format!("{clean}-v{i}-{n}")
            };
        }
        stems.push(stem);
    }
    stems
}

/// A name made safe for a file name.
pub fn sanitize(s: &str) -> String {
    s.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

fn palette(i: usize) -> [u8; 3] {
    const P: [[u8; 3]; 8] = [
        [255, 60, 60],
        [60, 220, 60],
        [80, 120, 255],
        [255, 220, 0],
        [255, 0, 255],
        [0, 230, 230],
        [255, 140, 0],
        [255, 255, 255],
    ];
    P[i % P.len()]
}

/// The road section on the background: each lane's centre line (dim where
/// no vehicle was observed, bright where one was), a tick every 10 m, and
/// an arrow head at the exit end (direction of travel).
fn lanes_picture(
    pack: &ScenePack<'_>,
    road: &lanesprite_core::road::RoadSection<'_>,
    bg: &Frame,
) -> Frame {
    let mut img = bg.clone();
    let Ok(h) = lanesprite_traffic::Homography::from_road_to_image(road.homography()) else {
        return img;
    };
    let (w, hh) = (pack.width() as i32, pack.height() as i32);
    let put = |img: &mut Frame, p: [f32; 2], c: [u8; 3]| {
        let (x, y) = (p[0].round() as i32, p[1].round() as i32);
        for (dx, dy) in [(0, 0), (1, 0), (0, 1)] {
            let (x, y) = (x + dx, y + dy);
            if x >= 0 && y >= 0 && x < w && y < hh {
                let i = (y * w + x) as usize;
                for q in 0..3 {
                    img.planes[q][i] = c[q];
                }
            }
        }
    };
    for i in 0..road.lane_count() {
        let Some(lane) = road.lane(i) else { continue };
        let c = palette(i);
        let dim = c.map(|v| v / 3 + 40);
        let (o0, o1) = lane.observed();
        let mut s0 = 0.0f32;
        for k in 0..lane.point_count() - 1 {
            let (a, b) = (lane.point(k), lane.point(k + 1));
            let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            let n = (len * 20.0).ceil() as usize;
            for j in 0..=n {
                let t = j as f32 / n.max(1) as f32;
                let s = s0 + t * len;
                let p = [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t];
                let Some(q) = h.to_image(p) else { continue };
                let tick = (s % 10.0) < 0.25;
                let col = if (o0..=o1).contains(&s) { c } else { dim };
                put(&mut img, q, if tick { [255, 255, 255] } else { col });
                if tick {
                    // A short cross tick, half a metre each side.
                    let d = [(b[1] - a[1]) / len * 0.5, -(b[0] - a[0]) / len * 0.5];
                    for u in [-1.0f32, -0.5, 0.5, 1.0] {
                        if let Some(r) = h.to_image([p[0] + d[0] * u, p[1] + d[1] * u]) {
                            put(&mut img, r, [255, 255, 255]);
                        }
                    }
                }
            }
            s0 += len;
        }
        // Arrow head at the exit.
        let (a, b) = (
            lane.point(lane.point_count() - 2),
            lane.point(lane.point_count() - 1),
        );
        let len = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        let (dx, dy) = ((b[0] - a[0]) / len, (b[1] - a[1]) / len);
        for k in 0..40 {
            let back = k as f32 * 0.1;
            for side in [-1.0f32, 1.0] {
                let p = [
                    b[0] - dx * back * 1.5 + side * dy * back * 0.4,
                    b[1] - dy * back * 1.5 - side * dx * back * 0.4,
                ];
                if let Some(q) = h.to_image(p) {
                    put(&mut img, q, c);
                }
            }
        }
    }
    img
}

fn rect(img: &mut Frame, x0: i32, y0: i32, x1: i32, y1: i32, c: [u8; 3]) {
    let (w, h) = (img.width as i32, img.height as i32);
    let mut put = |x: i32, y: i32| {
        if x >= 0 && y >= 0 && x < w && y < h {
            let i = (y * w + x) as usize;
            for p in 0..3 {
                img.planes[p][i] = c[p];
            }
        }
    };
    for x in x0..x1 {
        put(x, y0);
        put(x, y1 - 1);
    }
    for y in y0..y1 {
        put(x0, y);
        put(x1 - 1, y);
    }
}

/// The sprite planes of `m` at time `t` with `levels` levels, as an RGB frame
/// of the common size, plus the shadow (Q2.13) and polygon (Q2.13).
fn reconstructed(
    pack: &ScenePack<'_>,
    m: &VehicleView<'_>,
    t: i64,
    levels: usize,
) -> (Frame, Vec<i32>, Vec<i32>) {
    let layout = pack.layout();
    let (cw, ch) = m.common_size();
    let wts = Weights::at(m, t, levels);
    let mut planes = Vec::new();
    for p in 0..layout.planes() {
        let part = m.plane_part(p);
        let mut buf = vec![0i32; part.width * part.height];
        reconstruct(m, part.start, &wts, &mut buf);
        planes.push(
            buf.iter()
                .map(|&v| ((v + (1 << (SAMPLE_BITS - 1))) >> SAMPLE_BITS).clamp(0, 255) as u8)
                .collect(),
        );
    }
    let sprite = convert(
        &Frame {
            layout,
            width: cw,
            height: ch,
            planes,
        },
        Layout::Rgb,
    );
    let shadow = match m.shadow_part() {
        Some(part) => {
            let mut buf = vec![0i32; part.width * part.height];
            reconstruct(m, part.start, &wts, &mut buf);
            buf
        }
        None => vec![UNIT; cw * ch],
    };
    let mut poly = vec![0i32; 2 * m.vertices()];
    reconstruct(m, 0, &wts, &mut poly);
    (sprite, shadow, poly)
}

/// Mean sprite | mask | shadow map, side by side at the common size (×2).
fn sprite_sheet(pack: &ScenePack<'_>, m: &VehicleView<'_>, t: i64) -> Frame {
    let (cw, ch) = m.common_size();
    let (sprite, shadow, poly) = reconstructed(pack, m, t, usize::MAX);
    let grid: Vec<[f64; 2]> = poly
        .chunks_exact(2)
        .map(|q| {
            [
                q[0] as f64 / UNIT as f64 * cw as f64,
                q[1] as f64 / UNIT as f64 * ch as f64,
            ]
        })
        .collect();
    let mask = crate::analysis::mask::rasterize_soft(&grid, cw, ch);
    let mut sheet = Frame::filled(Layout::Rgb, 3 * cw + 8, ch, [40, 40, 40]);
    for y in 0..ch {
        for x in 0..cw {
            let i = y * cw + x;
            let a = mask[i];
            let s = (shadow[i] as f64 / UNIT as f64 * 200.0).clamp(0.0, 255.0) as u8;
            for p in 0..3 {
                sheet.planes[p][y * sheet.width + x] = sprite.planes[p][i];
                sheet.planes[p][y * sheet.width + cw + 4 + x] = (a * 255.0) as u8;
                sheet.planes[p][y * sheet.width + 2 * cw + 8 + x - 4] = s;
            }
        }
    }
    zoom(&sheet, 2)
}

/// The reconstruction at K = 0, 1, 2, 5, 10, 20 and all, left to right.
fn levels_strip(pack: &ScenePack<'_>, m: &VehicleView<'_>, t: i64) -> Frame {
    let (cw, ch) = m.common_size();
    let ks = [0, 1, 2, 5, 10, 20, usize::MAX];
    let mut strip = Frame::filled(Layout::Rgb, ks.len() * (cw + 4), ch, [40, 40, 40]);
    for (j, &k) in ks.iter().enumerate() {
        let (sprite, _, _) = reconstructed(pack, m, t, k);
        for y in 0..ch {
            for x in 0..cw {
                for p in 0..3 {
                    strip.planes[p][y * strip.width + j * (cw + 4) + x] =
                        sprite.planes[p][y * cw + x];
                }
            }
        }
    }
    zoom(&strip, 2)
}

fn zoom(f: &Frame, z: usize) -> Frame {
    let (w, h) = (f.width * z, f.height * z);
    let mut out = Frame::filled(Layout::Rgb, w, h, [0, 0, 0]);
    for y in 0..h {
        for x in 0..w {
            for p in 0..3 {
                out.planes[p][y * w + x] = f.planes[p][(y / z) * f.width + x / z];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::file_stems;

    #[test]
    fn names_that_clean_up_alike_get_distinct_stems() {
        let stems = file_stems(["car 1", "car_1", "Car_1", "", "van", "car?1"]);
        assert_eq!(
            stems,
            [
                "car_1",
                "car_1-v1",
                "Car_1-v2",
                "vehicle-v3",
                "van",
                "car_1-v5"
            ]
        );
    }

    #[test]
    fn an_index_suffix_that_is_itself_taken_is_skipped() {
        // "a-v1" is a real name; the second "a" must not take it.
        let stems = file_stems(["a-v1", "a", "a"]);
        assert_eq!(stems, ["a-v1", "a", "a-v2"]);
        let stems = file_stems(["a", "a-v1", "a"]);
        assert_eq!(stems, ["a", "a-v1", "a-v2"]);
        let stems = file_stems(["a", "a-v2", "a"]);
        assert_eq!(stems, ["a", "a-v2", "a-v2-2"]);
    }
}
