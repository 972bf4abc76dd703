//! A deterministic synthetic traffic scene with exact ground truth.
//!
//! The test bed for the analysis and the renderer: a pinhole camera on a
//! 14.5 m mast above a straight four-lane road, looking down it (a shift-lens
//! camera: the image plane is vertical and the principal point lies above
//! the frame, so the horizon is just out of view and vertical things stay
//! vertical). A sign gantry crosses the road; it is the static occluder and is
//! drawn on top of the vehicles in every frame (its beam and signs; the lower
//! parts of its posts are only ever passed in front of, so they are plain
//! background).
//!
//! Vehicles are planar billboards parallel to the image plane, standing on
//! the road in their lane and moving at constant 3-D speed along it. All of a
//! billboard is at one depth `Z(t) = Z0 + V·t`, so every window coordinate is
//! exactly rational in time with a shared denominator:
//! `x(t) = (p·t + q) / (1 + r·t)`, `r = V / Z0`, `t = frame − t_ref`. The
//! window is the billboard: the body and its cast shadow. Normalised
//! billboard coordinates `(u, v) ∈ [0, 1]²` (u right, v down) map linearly
//! onto the window; the body is a polygon in `(u, v)`, the shadow a
//! multiplicative map `s(u, v) ∈ [0.45, 1]`, exactly 1 inside the body.
//!
//! Frames are rendered by 4 × 4 supersampling in floating point: background,
//! then vehicles far to near (larger `Z` first): outside the body the frame is
//! multiplied by the shadow, inside the body colour replaces it; the samples
//! are averaged, rounded to 8 bits, and finally every occluder pixel is set
//! to the background's value. Output is RGB, full-range grey (Mono) or
//! BT.601 limited-range YUV 4:2:0 (chroma from 2 × 2 averages), all integer
//! with round to nearest.
//!
//! Appearance changes along the path so a PCA has something to model: a
//! brightness gain (brighter as the vehicle comes nearer the camera, darker
//! while it crosses the gantry's shadow on the road), distance haze, and a
//! specular band on the glass that sweeps across as the vehicle moves.
//!
//! Only IEEE basic arithmetic and `sqrt` are used, so the bytes are the same
//! on every platform.

mod output;
mod paint;
#[cfg(test)]
mod tests;
pub mod truth;

pub use output::{write_fixture, write_y4m};

use lanesprite::io::{Frame, Layout};
use paint::{Kind, Livery, Rgb};

/// Supersampling factor per axis for frames and appearances.
const SS: usize = 4;

/// Billboard margins around the body, metres: left, right (the shadow falls
/// to the right), above, below the road contact line (shadow towards the
/// camera).
const MARGIN: [f64; 4] = [0.12, 0.58, 0.06, 0.7];

/// What to generate.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthParams {
    /// Frame width in pixels.
    pub width: usize,
    /// Frame height in pixels.
    pub height: usize,
    /// Number of frames.
    pub frames: usize,
    /// Output layout of frames, background and appearances.
    pub layout: Layout,
    /// Seed for textures, colours and small timing variations.
    pub seed: u64,
}

impl Default for SynthParams {
    fn default() -> Self {
        SynthParams {
            width: 320,
            height: 240,
            frames: 150,
            layout: Layout::Yuv420,
            seed: 1,
        }
    }
}

/// The pinhole camera: focal length and principal point in pixels, height
/// above the road in metres, and the road direction `(sin, cos)` of its yaw.
#[derive(Clone, Copy, Debug)]
struct Camera {
    f: f64,
    cx: f64,
    cy: f64,
    hc: f64,
    sa: f64,
    ca: f64,
}

impl Camera {
    /// The camera for a `w × h` frame: the bottom row sees the road 16 m
    /// away, the top row 75 m.
    fn new(w: usize, h: usize) -> Camera {
        let (w, h) = (w.max(1) as f64, h.max(1) as f64);
        let f = 1.05 * w;
        let (z_near, z_far) = (16.0, 75.0);
        let hc = h / (f * (1.0 / z_near - 1.0 / z_far));
        let n = (0.05f64 * 0.05 + 1.0).sqrt();
        Camera {
            f,
            cx: 0.5 * w,
            cy: -f * hc / z_far,
            hc,
            sa: 0.05 / n,
            ca: 1.0 / n,
        }
    }

    /// Camera `(X, Z)` of road point lateral `l`, distance `d`.
    fn to_cam(self, l: f64, d: f64) -> (f64, f64) {
        (l * self.ca + d * self.sa, -l * self.sa + d * self.ca)
    }

    /// Road `(l, d)` of camera point `(X, Z)` on the road plane.
    fn to_road(self, x: f64, z: f64) -> (f64, f64) {
        (x * self.ca - z * self.sa, x * self.sa + z * self.ca)
    }
}

/// One vehicle with its exact trajectory and shape.
#[derive(Clone, Debug)]
pub struct SynthVehicle {
    /// Unique name, e.g. `"lorry-1"`.
    pub name: String,
    /// Kind: car, hatchback, suv, van, lorry, bus, motorbike.
    pub kind: &'static str,
    /// Frame time at which `t = 0` in `traj` and `depth`.
    pub t_ref: f64,
    /// `(p, q, r)` of x0, y0, x1, y1: `c(t) = (p·τ + q) / (1 + r·τ)`, `τ = t − t_ref`.
    pub traj: [[f64; 3]; 4],
    /// First and last (integer) frame whose window intersects the frame,
    /// over all time (may lie outside `0..frames`).
    pub path: (i64, i64),
    /// Body outline in normalised window coordinates `(u, v)`.
    pub polygon: Vec<[f64; 2]>,
    /// Depth `Z0` (metres) at `t_ref` and its rate `V` (metres per frame).
    pub depth: [f64; 2],
    /// Lane 0..4: 0, 1 approaching (left outer, inner), 2, 3 receding (right inner, outer).
    pub lane: usize,
    /// Approaching the camera (front visible) or receding (rear visible).
    pub approaching: bool,
    /// Speed along the road in metres per frame.
    pub speed: f64,
    /// Body width and height in metres.
    pub size: [f64; 2],
    kind_e: Kind,
    livery: Livery,
    /// Camera X of the body centre at `t_ref`, and its rate.
    x_ref: f64,
    vx: f64,
    /// Road distance at `t_ref` and its rate.
    d_ref: f64,
    vd: f64,
    /// Billboard extents relative to the body centre / road contact, metres:
    /// left, right, top, bottom (heights, up positive).
    ext: [f64; 4],
}

/// A generated scene: its background, occluder and vehicles, and the means
/// to render any frame and the truth about it.
#[derive(Clone, Debug)]
pub struct SynthScene {
    /// What was asked for.
    pub params: SynthParams,
    /// Frame rate as a ratio (30/1).
    pub fps: (u32, u32),
    /// The empty road, in the scene's layout.
    pub background: Frame,
    /// Occluder map at luma resolution, row-major; `true` = occluder pixel.
    pub occluder: Vec<bool>,
    /// The vehicles.
    pub vehicles: Vec<SynthVehicle>,
    cam: Camera,
    /// Background at supersample resolution (`SS·w × SS·h`).
    bg_ss: Vec<[f32; 3]>,
    /// Background, 8-bit RGB, per pixel.
    bg_rgb: Vec<[u8; 3]>,
}

/// One entry of the traffic schedule.
struct Plan {
    name: &'static str,
    kind: Kind,
    lane: usize,
    /// Metres per second.
    speed: f64,
    /// Frame at which the window first enters the picture (approximately).
    enter: f64,
}

const PLANS: [Plan; 8] = [
    Plan {
        name: "lorry-1",
        kind: Kind::Lorry,
        lane: 0,
        speed: 22.0,
        enter: -22.0,
    },
    Plan {
        name: "bus-1",
        kind: Kind::Bus,
        lane: 3,
        speed: 19.0,
        enter: 1.0,
    },
    Plan {
        name: "car-1",
        kind: Kind::Car,
        lane: 1,
        speed: 31.0,
        enter: 6.0,
    },
    Plan {
        name: "van-1",
        kind: Kind::Van,
        lane: 2,
        speed: 26.0,
        enter: 20.0,
    },
    Plan {
        name: "suv-1",
        kind: Kind::Suv,
        lane: 0,
        speed: 25.0,
        enter: 58.0,
    },
    Plan {
        name: "hatchback-1",
        kind: Kind::Hatchback,
        lane: 3,
        speed: 24.0,
        enter: 44.0,
    },
    Plan {
        name: "car-2",
        kind: Kind::Car,
        lane: 1,
        speed: 29.0,
        enter: 78.0,
    },
    Plan {
        name: "motorbike-1",
        kind: Kind::Motorbike,
        lane: 2,
        speed: 30.0,
        enter: 104.0,
    },
];

/// Paints to choose from.
const PAINTS: [Rgb; 10] = [
    [176.0, 28.0, 30.0],
    [30.0, 64.0, 150.0],
    [188.0, 190.0, 194.0],
    [232.0, 232.0, 228.0],
    [40.0, 40.0, 44.0],
    [32.0, 104.0, 60.0],
    [214.0, 170.0, 30.0],
    [110.0, 112.0, 118.0],
    [150.0, 70.0, 30.0],
    [90.0, 40.0, 120.0],
];

/// Point in polygon (even-odd rule).
fn inside(poly: &[[f64; 2]], u: f64, v: f64) -> bool {
    let mut c = false;
    let n = poly.len();
    for i in 0..n {
        let [ax, ay] = poly[i];
        let [bx, by] = poly[(i + n - 1) % n];
        if (ay > v) != (by > v) && u < ax + (bx - ax) * (v - ay) / (by - ay) {
            c = !c;
        }
    }
    c
}

/// Area of the part of `poly` inside the box `[x0, x1] × [y0, y1]`.
fn clipped_area(poly: &[[f64; 2]], x0: f64, x1: f64, y0: f64, y1: f64) -> f64 {
    let mut pts: Vec<[f64; 2]> = poly.to_vec();
    // (axis, bound, keep if coordinate >= bound when `lower`)
    for &(axis, bound, lower) in &[(0, x0, true), (0, x1, false), (1, y0, true), (1, y1, false)] {
        if pts.is_empty() {
            break;
        }
        let keep = |p: &[f64; 2]| {
            if lower {
                p[axis] >= bound
            } else {
                p[axis] <= bound
            }
        };
        let mut out = Vec::with_capacity(pts.len() + 4);
        for i in 0..pts.len() {
            let a = pts[i];
            let b = pts[(i + 1) % pts.len()];
            let (ka, kb) = (keep(&a), keep(&b));
            if ka {
                out.push(a);
            }
            if ka != kb {
                let t = (bound - a[axis]) / (b[axis] - a[axis]);
                out.push([a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]);
            }
        }
        pts = out;
    }
    let n = pts.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = pts[i];
        let q = pts[(i + 1) % n];
        a += p[0] * q[1] - q[0] * p[1];
    }
    (a * 0.5).abs()
}

/// 8-bit from a float sample, round to nearest, saturating.
fn to_u8(x: f64) -> u8 {
    x.clamp(0.0, 255.0).round() as u8
}

impl SynthScene {
    /// The camera: focal length, principal point `(cx, cy)` in pixels and
    /// height above the road in metres (the truth the road analysis is
    /// checked against).
    pub fn camera(&self) -> (f64, [f64; 2], f64) {
        (self.cam.f, [self.cam.cx, self.cam.cy], self.cam.hc)
    }

    /// Lane width and centre of lane `i` (0, 1 approaching; 2, 3 receding),
    /// metres lateral from the centre line (positive right).
    pub fn lane_geometry(i: usize) -> (f64, f64) {
        (paint::road::LANE, paint::road::lane_centre(i))
    }

    /// Generate the scene for `p` (deterministic in `p`).
    pub fn generate(p: &SynthParams) -> SynthScene {
        let cam = Camera::new(p.width, p.height);
        let salt = paint::hash3(p.seed as i64, 0x5eed, 0x1a2e_5b71_7e00_0001);
        let (w, h) = (p.width, p.height);
        let (sw, sh) = (w * SS, h * SS);
        let mut bg_ss = vec![[0f32; 3]; sw * sh];
        let mut occ_ss = vec![false; sw * sh];
        let mut bg_lin = vec![[0f64; 3]; w * h];
        for sy in 0..sh {
            let ys = (sy as f64 + 0.5) / SS as f64;
            let yn = (ys - cam.cy) / cam.f;
            for sx in 0..sw {
                let xs = (sx as f64 + 0.5) / SS as f64;
                let xn = (xs - cam.cx) / cam.f;
                // The gantry plane, D = GANTRY_D.
                let zg = paint::road::GANTRY_D / (xn * cam.sa + cam.ca);
                let (lg, _) = cam.to_road(xn * zg, zg);
                let hg = cam.hc - yn * zg;
                let (c, d) = match paint::gantry(lg, hg, salt) {
                    Some(c) => {
                        // The beam and signs are in front of every vehicle
                        // they overlap in the image (vehicles are lower than
                        // the beam, the camera higher). The posts' lower parts
                        // are only ever overlapped by nearer vehicles, which
                        // are in front of them: background, not occluder.
                        occ_ss[sy * sw + sx] = hg >= paint::road::BEAM.0 - 0.1;
                        (c, paint::road::GANTRY_D)
                    }
                    None => {
                        let z = cam.hc / yn;
                        let (l, d) = cam.to_road(xn * z, z);
                        (paint::ground(l, d, salt), d)
                    }
                };
                let hz = paint::haze(d);
                let rx = (xs / w as f64 - 0.5) * 2.0;
                let ry = (ys / h as f64 - 0.5) * 2.0;
                let light = (1.0 - 0.06 * (rx * rx + ry * ry)) * (1.0 + 0.05 * rx - 0.03 * ry);
                let px = &mut bg_ss[sy * sw + sx];
                for k in 0..3 {
                    let v = (c[k] * (1.0 - hz) + paint::HAZE[k] * hz) * light;
                    px[k] = v.clamp(0.0, 255.0) as f32;
                    bg_lin[(sy / SS) * w + sx / SS][k] += px[k] as f64;
                }
            }
        }
        let n = (SS * SS) as f64;
        let bg_rgb: Vec<[u8; 3]> = bg_lin
            .iter()
            .map(|c| [to_u8(c[0] / n), to_u8(c[1] / n), to_u8(c[2] / n)])
            .collect();
        let mut occluder = vec![false; w * h];
        for (i, &o) in occ_ss.iter().enumerate() {
            if o {
                occluder[(i / sw / SS) * w + (i % sw) / SS] = true;
            }
        }
        let background = output::to_frame(&bg_rgb, w, h, p.layout);
        let mut scene = SynthScene {
            params: p.clone(),
            fps: (30, 1),
            background,
            occluder,
            vehicles: Vec::new(),
            cam,
            bg_ss,
            bg_rgb,
        };
        for (i, plan) in PLANS.iter().enumerate() {
            let v = scene.make_vehicle(i, plan, salt);
            scene.vehicles.push(v);
        }
        scene
    }

    /// Build vehicle `i` from its plan, with seed-dependent variations.
    fn make_vehicle(&self, i: usize, plan: &Plan, salt: u64) -> SynthVehicle {
        let cam = self.cam;
        let hs = |k: i64| paint::unit(paint::hash3(i as i64, k, salt));
        let speed = plan.speed * (1.0 + 0.08 * (hs(1) - 0.5)) / self.fps.0 as f64;
        let enter = plan.enter + (4.0 * (hs(2) - 0.5)).round();
        let approaching = plan.lane < 2;
        let (bw, bh) = plan.kind.size();
        let ext = [
            -0.5 * bw - MARGIN[0],
            0.5 * bw + MARGIN[1],
            bh + MARGIN[2],
            -MARGIN[3],
        ];
        let l = paint::road::lane_centre(plan.lane);
        // Depth at which the window enters: at the top for approaching
        // traffic (bottom edge crosses row 0), at the bottom for receding.
        let z_enter = if approaching {
            cam.f * (cam.hc - ext[3]) / -cam.cy
        } else {
            cam.f * (cam.hc - ext[2]) / (self.params.height as f64 - cam.cy)
        };
        // Half a frame early, so no frame has the window exactly on the edge.
        let d_enter =
            (z_enter + l * cam.sa) / cam.ca - 0.5 * if approaching { -speed } else { speed };
        let vd = if approaching { -speed } else { speed };
        let mut paint_i = (paint::hash3(i as i64, 3, salt) % PAINTS.len() as u64) as usize;
        if plan.kind == Kind::Lorry || plan.kind == Kind::Bus {
            paint_i = [1, 0, 5, 6][paint_i % 4];
        }
        let accent_i =
            (paint_i + 1 + (paint::hash3(i as i64, 4, salt) % 8) as usize) % PAINTS.len();
        let livery = Livery {
            paint: PAINTS[paint_i],
            accent: PAINTS[accent_i],
            front: approaching,
            salt: paint::hash3(i as i64, 5, salt),
        };
        let polygon = plan
            .kind
            .outline()
            .iter()
            .map(|&(x, y)| {
                [
                    (x - 0.5 * bw - ext[0]) / (ext[1] - ext[0]),
                    (ext[2] - y) / (ext[2] - ext[3]),
                ]
            })
            .collect();
        let mut v = SynthVehicle {
            name: plan.name.to_string(),
            kind: plan.kind.name(),
            t_ref: 0.0,
            traj: [[0.0; 3]; 4],
            path: (0, 0),
            polygon,
            depth: [0.0, 0.0],
            lane: plan.lane,
            approaching,
            speed,
            size: [bw, bh],
            kind_e: plan.kind,
            livery,
            x_ref: 0.0,
            vx: 0.0,
            d_ref: 0.0,
            vd,
            ext,
        };
        let set_ref = |v: &mut SynthVehicle, t_ref: f64| {
            let d = d_enter + vd * (t_ref - enter);
            let (x, z) = cam.to_cam(l, d);
            v.t_ref = t_ref;
            v.d_ref = d;
            v.x_ref = x;
            v.vx = vd * cam.sa;
            v.depth = [z, vd * cam.ca];
            let [z0, vz] = v.depth;
            let xs = |a: f64| {
                [
                    (cam.cx * vz + cam.f * v.vx) / z0,
                    cam.cx + cam.f * (x + a) / z0,
                    vz / z0,
                ]
            };
            let ys = |hgt: f64| {
                [
                    cam.cy * vz / z0,
                    cam.cy + cam.f * (cam.hc - hgt) / z0,
                    vz / z0,
                ]
            };
            v.traj = [xs(ext[0]), ys(ext[2]), xs(ext[1]), ys(ext[3])];
        };
        set_ref(&mut v, enter);
        v.path = self.scan_path(&v);
        let mid = ((v.path.0 + v.path.1) / 2) as f64;
        set_ref(&mut v, mid);
        // Rescan with the final reference so `path` agrees with `window` exactly.
        v.path = self.scan_path(&v);
        v
    }

    /// First and last frame at which `v`'s window meets the picture.
    fn scan_path(&self, v: &SynthVehicle) -> (i64, i64) {
        let mut first = i64::MAX;
        let mut last = i64::MIN;
        let end = self.params.frames as i64 + 3000;
        for f in -3000..=end {
            let t = f as f64;
            if v.depth[0] + v.depth[1] * (t - v.t_ref) > 1.0
                && self.meets(&Self::win(&self.cam, v, t))
            {
                first = first.min(f);
                last = last.max(f);
            }
        }
        if first > last {
            (0, -1)
        } else {
            (first, last)
        }
    }

    /// Window of `v` at frame time `t` by projecting the billboard.
    fn win(cam: &Camera, v: &SynthVehicle, t: f64) -> [f64; 4] {
        let tau = t - v.t_ref;
        let z = v.depth[0] + v.depth[1] * tau;
        let x = v.x_ref + v.vx * tau;
        [
            cam.cx + cam.f * (x + v.ext[0]) / z,
            cam.cy + cam.f * (cam.hc - v.ext[2]) / z,
            cam.cx + cam.f * (x + v.ext[1]) / z,
            cam.cy + cam.f * (cam.hc - v.ext[3]) / z,
        ]
    }

    /// Whether a window intersects the picture.
    fn meets(&self, w: &[f64; 4]) -> bool {
        w[2] > 0.0
            && w[0] < self.params.width as f64
            && w[3] > 0.0
            && w[1] < self.params.height as f64
    }

    /// Exact window `[x0, y0, x1, y1]` (x1, y1 exclusive) of vehicle `v` at
    /// (fractional) frame time `t`.
    pub fn window(&self, v: usize, t: f64) -> [f64; 4] {
        Self::win(&self.cam, &self.vehicles[v], t)
    }

    /// Whether vehicle `v`'s window intersects frame `f`.
    pub fn visible(&self, v: usize, f: usize) -> bool {
        let t = f as i64;
        let p = self.vehicles[v].path;
        t >= p.0 && t <= p.1
    }

    /// Whether vehicle `v`'s window lies inside frame `f` and touches no occluder pixel.
    pub fn fully_visible(&self, v: usize, f: usize) -> bool {
        if !self.visible(v, f) {
            return false;
        }
        let w = self.window(v, f as f64);
        let (fw, fh) = (self.params.width as f64, self.params.height as f64);
        if w[0] < 0.0 || w[1] < 0.0 || w[2] > fw || w[3] > fh {
            return false;
        }
        let (i0, i1) = (
            w[0].floor() as usize,
            (w[2].ceil() as usize).min(self.params.width),
        );
        let (j0, j1) = (
            w[1].floor() as usize,
            (w[3].ceil() as usize).min(self.params.height),
        );
        (j0..j1).all(|j| (i0..i1).all(|i| !self.occluder[j * self.params.width + i]))
    }

    /// Whether vehicle `v`'s window touches an occluder pixel in frame `f`.
    pub fn occluded(&self, v: usize, f: usize) -> bool {
        if !self.visible(v, f) {
            return false;
        }
        let w = self.window(v, f as f64);
        let (fw, fh) = (self.params.width, self.params.height);
        let i0 = w[0].floor().max(0.0) as usize;
        let i1 = (w[2].ceil().max(0.0) as usize).min(fw);
        let j0 = w[1].floor().max(0.0) as usize;
        let j1 = (w[3].ceil().max(0.0) as usize).min(fh);
        (j0..j1).any(|j| (i0..i1).any(|i| self.occluder[j * fw + i]))
    }

    /// Vehicles visible in frame `f`, back to front (larger depth first).
    pub fn draw_order(&self, f: usize) -> Vec<usize> {
        let t = f as f64;
        let mut order: Vec<usize> = (0..self.vehicles.len())
            .filter(|&v| self.visible(v, f))
            .collect();
        let z = |v: usize| {
            let veh = &self.vehicles[v];
            veh.depth[0] + veh.depth[1] * (t - veh.t_ref)
        };
        order.sort_by(|&a, &b| z(b).total_cmp(&z(a)).then(a.cmp(&b)));
        order
    }

    /// Appearance state of `v` at time `t`: gain, highlight position, haze amount.
    fn look(&self, v: &SynthVehicle, t: f64) -> (f64, f64, f64) {
        let d = v.d_ref + v.vd * (t - v.t_ref);
        let near = ((75.0 - d) / 60.0).clamp(0.0, 1.0);
        let (s0, s1) = paint::road::SHADE;
        let r = |x: f64, a: f64, b: f64| {
            let x = ((x - a) / (b - a)).clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        let shade = r(d, s0 - 0.6, s0 + 0.6) * (1.0 - r(d, s1 - 0.6, s1 + 0.6));
        let gain = (0.9 + 0.14 * near) * (1.0 - 0.3 * shade);
        let span = (v.path.1 - v.path.0).max(1) as f64;
        let progress = ((t - v.path.0 as f64) / span).clamp(0.0, 1.0);
        (gain, -0.3 + 1.6 * progress, paint::haze(d))
    }

    /// Sample vehicle `v` at billboard point `(u, v)`: `Ok(colour)` inside
    /// the body, `Err(shadow factor)` outside.
    fn sample(&self, v: &SynthVehicle, look: (f64, f64, f64), u: f64, w: f64) -> Result<Rgb, f64> {
        let bx = v.ext[0] + u * (v.ext[1] - v.ext[0]) + 0.5 * v.size[0];
        let by = v.ext[2] - w * (v.ext[2] - v.ext[3]);
        if inside(&v.polygon, u, w) {
            let (gain, hl, hz) = look;
            let c = paint::body_colour(v.kind_e, &v.livery, bx, by, hl);
            let mut out = [0.0; 3];
            for k in 0..3 {
                out[k] = ((c[k] * gain) * (1.0 - hz) + paint::HAZE[k] * hz).clamp(0.0, 255.0);
            }
            Ok(out)
        } else {
            Err(paint::shadow(v.kind_e, bx, by))
        }
    }

    /// Frame `f` as 8-bit RGB pixels.
    pub(crate) fn render_rgb(&self, f: usize) -> Vec<[u8; 3]> {
        let (w, h) = (self.params.width, self.params.height);
        let (sw, sh) = (w * SS, h * SS);
        let mut ss = self.bg_ss.clone();
        let t = f as f64;
        for vi in self.draw_order(f) {
            let v = &self.vehicles[vi];
            let win = self.window(vi, t);
            let look = self.look(v, t);
            let range = |a: f64, b: f64, n: usize| {
                let lo = (a * SS as f64 - 0.5).ceil().clamp(0.0, n as f64) as usize;
                let hi = (b * SS as f64 - 0.5).ceil().clamp(0.0, n as f64) as usize;
                lo..hi
            };
            for sy in range(win[1], win[3], sh) {
                let ys = (sy as f64 + 0.5) / SS as f64;
                let vv = (ys - win[1]) / (win[3] - win[1]);
                for sx in range(win[0], win[2], sw) {
                    let xs = (sx as f64 + 0.5) / SS as f64;
                    let uu = (xs - win[0]) / (win[2] - win[0]);
                    let px = &mut ss[sy * sw + sx];
                    match self.sample(v, look, uu, vv) {
                        Ok(c) => *px = [c[0] as f32, c[1] as f32, c[2] as f32],
                        Err(s) => {
                            for c in px.iter_mut() {
                                *c = (*c as f64 * s) as f32;
                            }
                        }
                    }
                }
            }
        }
        let n = (SS * SS) as f64;
        let mut out = vec![[0u8; 3]; w * h];
        for (j, row) in out.chunks_mut(w.max(1)).enumerate() {
            for (i, o) in row.iter_mut().enumerate() {
                if self.occluder[j * w + i] {
                    *o = self.bg_rgb[j * w + i];
                    continue;
                }
                let mut acc = [0f64; 3];
                for a in 0..SS {
                    let base = (j * SS + a) * sw + i * SS;
                    for px in &ss[base..base + SS] {
                        for k in 0..3 {
                            acc[k] += px[k] as f64;
                        }
                    }
                }
                *o = [to_u8(acc[0] / n), to_u8(acc[1] / n), to_u8(acc[2] / n)];
            }
        }
        out
    }

    /// The input video frame `f`, in the scene's layout.
    pub fn frame(&self, f: usize) -> Frame {
        let (w, h) = (self.params.width, self.params.height);
        output::to_frame(&self.render_rgb(f), w, h, self.params.layout)
    }

    /// True appearance of vehicle `v` at frame time `t` on a `cw × ch` grid
    /// (4 × 4 supersampled): the sprite (mean body colour of each pixel's
    /// samples inside the body, black where none is) in the scene's layout,
    /// and the shadow map (mean of the shadow factor, 1 inside the body).
    pub fn appearance(&self, v: usize, t: f64, cw: usize, ch: usize) -> (Frame, Vec<f32>) {
        let veh = &self.vehicles[v];
        let look = self.look(veh, t);
        let mut rgb = vec![[0u8; 3]; cw * ch];
        let mut shadow = vec![1f32; cw * ch];
        let n = (SS * SS) as f64;
        for j in 0..ch {
            for i in 0..cw {
                let mut acc = [0f64; 3];
                let mut count = 0usize;
                let mut sh = 0f64;
                for a in 0..SS {
                    let vv = (j as f64 + (a as f64 + 0.5) / SS as f64) / ch as f64;
                    for b in 0..SS {
                        let uu = (i as f64 + (b as f64 + 0.5) / SS as f64) / cw as f64;
                        match self.sample(veh, look, uu, vv) {
                            Ok(c) => {
                                for k in 0..3 {
                                    acc[k] += c[k];
                                }
                                count += 1;
                                sh += 1.0;
                            }
                            Err(s) => sh += s,
                        }
                    }
                }
                if count > 0 {
                    let m = count as f64;
                    rgb[j * cw + i] = [to_u8(acc[0] / m), to_u8(acc[1] / m), to_u8(acc[2] / m)];
                }
                shadow[j * cw + i] = (sh / n) as f32;
            }
        }
        (output::to_frame(&rgb, cw, ch, self.params.layout), shadow)
    }

    /// Exact area coverage of vehicle `v`'s body on a `cw × ch` grid, in [0, 1].
    pub fn body_alpha(&self, v: usize, cw: usize, ch: usize) -> Vec<f32> {
        let poly = &self.vehicles[v].polygon;
        let mut out = vec![0f32; cw * ch];
        let (pw, ph) = (1.0 / cw as f64, 1.0 / ch as f64);
        for j in 0..ch {
            for i in 0..cw {
                let (x0, y0) = (i as f64 * pw, j as f64 * ph);
                let a = clipped_area(poly, x0, x0 + pw, y0, y0 + ph) / (pw * ph);
                out[j * cw + i] = a.clamp(0.0, 1.0) as f32;
            }
        }
        out
    }
}
