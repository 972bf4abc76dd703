//! What things look like: hash noise, the road and verges, the gantry, and
//! every vehicle kind's outline, paint and shadow.
//!
//! Only IEEE basic operations (+, -, *, /, sqrt, floor) are used here, no
//! transcendental functions, so the pictures are the same bytes on every
//! platform.

/// Linear RGB-ish colour, components in [0, 255].
pub(crate) type Rgb = [f64; 3];

/// 64-bit integer hash (splitmix64 finaliser) of three words.
pub(crate) fn hash3(a: i64, b: i64, salt: u64) -> u64 {
    let mut z = salt
        .wrapping_add((a as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15))
        .wrapping_add((b as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash to a float in [0, 1).
pub(crate) fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Smooth cubic ramp 0 → 1 over [0, 1].
fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Ramp from 0 at `a` to 1 at `b`.
fn ramp(x: f64, a: f64, b: f64) -> f64 {
    smooth((x - a) / (b - a))
}

/// Compact smooth bump: `(1 - x²)²` for `|x| < 1`, else 0.
pub(crate) fn bump(x: f64) -> f64 {
    if x.abs() >= 1.0 {
        0.0
    } else {
        let s = 1.0 - x * x;
        s * s
    }
}

/// 2-D value noise in [0, 1) at lattice spacing 1.
fn vnoise(x: f64, y: f64, salt: u64) -> f64 {
    let (fx, fy) = (x.floor(), y.floor());
    let (ix, iy) = (fx as i64, fy as i64);
    let (tx, ty) = (smooth(x - fx), smooth(y - fy));
    let n = |a, b| unit(hash3(a, b, salt));
    let top = n(ix, iy) * (1.0 - tx) + n(ix + 1, iy) * tx;
    let bot = n(ix, iy + 1) * (1.0 - tx) + n(ix + 1, iy + 1) * tx;
    top * (1.0 - ty) + bot * ty
}

/// Three octaves of value noise, in [0, 1).
fn fbm(x: f64, y: f64, salt: u64) -> f64 {
    (vnoise(x, y, salt) * 4.0
        + vnoise(x * 2.03, y * 2.03, salt ^ 0x55) * 2.0
        + vnoise(x * 4.07, y * 4.07, salt ^ 0xAA))
        / 7.0
}

fn mix(a: Rgb, b: Rgb, t: f64) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * t,
        a[1] + (b[1] - a[1]) * t,
        a[2] + (b[2] - a[2]) * t,
    ]
}

fn scale(a: Rgb, k: f64) -> Rgb {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn add(a: Rgb, k: f64) -> Rgb {
    [a[0] + k, a[1] + k, a[2] + k]
}

/// Road layout in metres: lateral `L` (0 = centre line, positive = right as
/// the camera sees it), distance `D` along the road from the camera.
pub(crate) mod road {
    /// Lane width.
    pub const LANE: f64 = 3.6;
    /// Half the gap between the two directions (double centre line).
    pub const CENTRE: f64 = 0.3;
    /// Outer edge line position.
    pub const EDGE: f64 = CENTRE + 2.0 * LANE;
    /// Hard shoulder outer edge; grass beyond.
    pub const SHOULDER: f64 = EDGE + 1.1;
    /// Centre of lane `i`: 0, 1 approaching (left, outer then inner),
    /// 2, 3 receding (right, inner then outer).
    pub fn lane_centre(i: usize) -> f64 {
        match i {
            0 => -(CENTRE + 1.5 * LANE),
            1 => -(CENTRE + 0.5 * LANE),
            2 => CENTRE + 0.5 * LANE,
            _ => CENTRE + 1.5 * LANE,
        }
    }
    /// Gantry distance along the road.
    pub const GANTRY_D: f64 = 24.0;
    /// Gantry posts' lateral centres (±).
    pub const POST_L: f64 = SHOULDER + 1.0;
    /// Post half width.
    pub const POST_HW: f64 = 0.28;
    /// Beam underside and top heights.
    pub const BEAM: (f64, f64) = (5.6, 6.5);
    /// Sign panels' bottom and top heights.
    pub const SIGN: (f64, f64) = (5.75, 7.7);
    /// The gantry's shadow on the road: distance band.
    pub const SHADE: (f64, f64) = (GANTRY_D + 1.4, GANTRY_D + 4.8);
}

/// Road or verge colour at road point (`l`, `d`) metres.
pub(crate) fn ground(l: f64, d: f64, salt: u64) -> Rgb {
    use road::*;
    let al = l.abs();
    let grain = unit(hash3(
        (l * 40.0).floor() as i64,
        (d * 40.0).floor() as i64,
        salt ^ 7,
    )) - 0.5;
    let mut c;
    if al < SHOULDER + 0.05 {
        // Asphalt: mottled, with darker wheel tracks and repair patches.
        let n = fbm(l * 0.9, d * 0.35, salt ^ 1) - 0.5;
        let base = if al > EDGE { 104.0 } else { 94.0 };
        c = [base + 22.0 * n + 14.0 * grain; 3];
        c[2] += 4.0;
        if al < EDGE {
            let lane_pos = ((al - CENTRE) / LANE).fract() * LANE; // 0..LANE across the lane
            let track = bump((lane_pos - 0.85) / 0.45) + bump((lane_pos - 2.75) / 0.45);
            c = scale(c, 1.0 - 0.1 * track);
            let cell = hash3((l / 3.0).floor() as i64, (d / 9.0).floor() as i64, salt ^ 3);
            if unit(cell) < 0.15 {
                let px = ((l / 3.0).fract() + 1.0).fract();
                let py = ((d / 9.0).fract() + 1.0).fract();
                let edge = bump((px - 0.5) / 0.32) * bump((py - 0.4) / 0.3);
                c = scale(c, 1.0 - 0.1 * edge.sqrt());
            }
        }
        // Markings.
        let paint = |c: Rgb, wear: f64| mix(c, [226.0, 226.0, 218.0], 0.92 - 0.25 * wear);
        let wear = vnoise(l * 6.0, d * 2.0, salt ^ 9);
        let on_line = |centre: f64, half: f64| (al - centre).abs() < half;
        if on_line(CENTRE - 0.06, 0.07) || on_line(CENTRE - 0.3, 0.07) {
            // Double solid centre line (yellowish).
            c = mix(c, [214.0, 190.0, 90.0], 0.85 - 0.2 * wear);
        } else if on_line(CENTRE + LANE, 0.08) {
            let phase = ((d + 1.5) / 12.0).fract();
            if d > 0.0 && phase < 0.28 {
                c = paint(c, wear);
            }
        } else if on_line(EDGE, 0.1) {
            c = paint(c, wear);
        }
    } else {
        // Grass verge, mowing stripes, rough scrub further out.
        let n = fbm(l * 0.7, d * 0.25, salt ^ 11) - 0.5;
        let stripe = if ((d / 6.0).floor() as i64).rem_euclid(2) == 0 {
            1.0
        } else {
            0.93
        };
        c = [68.0 + 30.0 * n, 108.0 + 34.0 * n, 44.0 + 16.0 * n];
        c = scale(add(c, 16.0 * grain), stripe);
        let rough = ramp(al, SHOULDER + 3.0, SHOULDER + 6.0)
            * ramp(fbm(l * 0.3, d * 0.12, salt ^ 13), 0.45, 0.6);
        c = mix(c, [40.0 + 20.0 * n, 66.0 + 20.0 * n, 34.0], rough);
        // Kerb stone between shoulder and grass.
        if al < SHOULDER + 0.25 {
            c = mix(c, [150.0, 148.0, 140.0], 0.8);
        }
    }
    // The gantry's cast shadow across the road.
    let (s0, s1) = SHADE;
    let shade = ramp(d, s0 - 0.6, s0 + 0.6) * (1.0 - ramp(d, s1 - 0.6, s1 + 0.6));
    scale(c, 1.0 - 0.3 * shade)
}

/// Gantry colour at lateral `l`, height `h` on its plane, if it is there.
pub(crate) fn gantry(l: f64, h: f64, salt: u64) -> Option<Rgb> {
    use road::*;
    let al = l.abs();
    // Posts.
    if (al - POST_L).abs() < POST_HW && h < BEAM.1 + 0.1 && h >= 0.0 {
        let side = (al - POST_L) / POST_HW; // -1 inner .. 1 outer
        let k = 0.8 + 0.25 * (1.0 - side.abs()) - 0.12 * side;
        let plinth = if h < 0.6 { 1.15 } else { 1.0 };
        return Some(scale([128.0, 132.0, 136.0], k * plinth));
    }
    // Sign panels: backs (grey) over the approaching lanes, faces (blue with
    // white text-like bars and a lane arrow) over the receding ones.
    let panels: [(f64, f64, bool); 3] = [(-7.1, -1.0, false), (1.0, 4.3, true), (4.6, 7.6, true)];
    for &(a, b, face) in &panels {
        if l > a && l < b && h > SIGN.0 && h < SIGN.1 {
            let u = (l - a) / (b - a);
            let v = (SIGN.1 - h) / (SIGN.1 - SIGN.0);
            if !face {
                let rib = if (v * 6.0).fract() < 0.15 { 0.85 } else { 1.0 };
                return Some(scale([112.0, 114.0, 116.0], rib));
            }
            let border = !(0.03..=0.97).contains(&u) || !(0.05..=0.95).contains(&v);
            if border {
                return Some([235.0, 235.0, 235.0]);
            }
            let row = (v * 5.0).floor();
            let in_row = (v * 5.0).fract();
            let word = hash3((u * 9.0).floor() as i64, row as i64, salt ^ 21);
            let text = (1.0..=2.0).contains(&row)
                && in_row > 0.25
                && in_row < 0.8
                && u > 0.12
                && u < 0.88
                && unit(word) >= 0.2;
            let arrow = row >= 3.0
                && (u - 0.5).abs()
                    < 0.04
                        + 0.12
                            * (1.0 - (v - 0.6) / 0.35).clamp(0.0, 1.0)
                            * if v < 0.75 { 1.0 } else { 0.25 };
            return Some(if text || arrow {
                [230.0, 232.0, 236.0]
            } else {
                [22.0, 62.0, 150.0]
            });
        }
    }
    // Beam: a box girder with a darker underside and bolted splice plates.
    if al < POST_L + POST_HW && h > BEAM.0 && h < BEAM.1 {
        let v = (h - BEAM.0) / (BEAM.1 - BEAM.0);
        let k = if v < 0.18 { 0.72 } else { 0.95 + 0.08 * v };
        let splice = if ((l + 30.0) / 3.0).fract() < 0.06 {
            0.85
        } else {
            1.0
        };
        return Some(scale([138.0, 142.0, 148.0], k * splice));
    }
    None
}

/// Haze colour far away.
pub(crate) const HAZE: Rgb = [176.0, 182.0, 192.0];

/// Haze amount at road distance `d`.
pub(crate) fn haze(d: f64) -> f64 {
    (d / 420.0).clamp(0.0, 0.6)
}

/// A vehicle kind: size, outline and how it is painted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    Car,
    Hatchback,
    Suv,
    Van,
    Lorry,
    Bus,
    Motorbike,
}

impl Kind {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Car => "car",
            Kind::Hatchback => "hatchback",
            Kind::Suv => "suv",
            Kind::Van => "van",
            Kind::Lorry => "lorry",
            Kind::Bus => "bus",
            Kind::Motorbike => "motorbike",
        }
    }

    /// Body width and height in metres.
    pub fn size(self) -> (f64, f64) {
        match self {
            Kind::Car => (1.8, 1.42),
            Kind::Hatchback => (1.74, 1.5),
            Kind::Suv => (1.9, 1.74),
            Kind::Van => (2.0, 2.5),
            Kind::Lorry => (2.5, 3.9),
            Kind::Bus => (2.55, 3.2),
            Kind::Motorbike => (0.8, 1.48),
        }
    }

    /// Body outline in metres, x from the body's left, y up from the road,
    /// clockwise in image space starting bottom left.
    pub fn outline(self) -> &'static [(f64, f64)] {
        match self {
            Kind::Car => &[
                (0.08, 0.0),
                (0.0, 0.3),
                (0.03, 0.78),
                (0.3, 0.86),
                (0.46, 1.42),
                (1.34, 1.42),
                (1.5, 0.86),
                (1.77, 0.78),
                (1.8, 0.3),
                (1.72, 0.0),
            ],
            Kind::Hatchback => &[
                (0.08, 0.0),
                (0.0, 0.32),
                (0.04, 0.86),
                (0.24, 0.94),
                (0.36, 1.42),
                (0.52, 1.5),
                (1.22, 1.5),
                (1.38, 1.42),
                (1.5, 0.94),
                (1.7, 0.86),
                (1.74, 0.32),
                (1.66, 0.0),
            ],
            Kind::Suv => &[
                (0.08, 0.0),
                (0.0, 0.36),
                (0.02, 0.96),
                (0.2, 1.06),
                (0.3, 1.74),
                (1.6, 1.74),
                (1.7, 1.06),
                (1.88, 0.96),
                (1.9, 0.36),
                (1.82, 0.0),
            ],
            Kind::Van => &[
                (0.06, 0.0),
                (0.0, 0.2),
                (0.0, 2.3),
                (0.14, 2.5),
                (1.86, 2.5),
                (2.0, 2.3),
                (2.0, 0.2),
                (1.94, 0.0),
            ],
            Kind::Lorry => &[
                (0.1, 0.0),
                (0.06, 0.35),
                (0.06, 2.85),
                (0.0, 2.95),
                (0.0, 3.9),
                (2.5, 3.9),
                (2.5, 2.95),
                (2.44, 2.85),
                (2.44, 0.35),
                (2.4, 0.0),
            ],
            Kind::Bus => &[
                (0.06, 0.0),
                (0.0, 0.25),
                (0.0, 2.95),
                (0.22, 3.2),
                (2.33, 3.2),
                (2.55, 2.95),
                (2.55, 0.25),
                (2.49, 0.0),
            ],
            Kind::Motorbike => &[
                (0.32, 0.0),
                (0.3, 0.42),
                (0.08, 0.52),
                (0.04, 1.12),
                (0.25, 1.2),
                (0.3, 1.48),
                (0.5, 1.48),
                (0.55, 1.2),
                (0.76, 1.12),
                (0.72, 0.52),
                (0.5, 0.42),
                (0.48, 0.0),
            ],
        }
    }
}

/// Everything the paint of one vehicle needs besides the point.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Livery {
    /// Main paint.
    pub paint: Rgb,
    /// Accent (stripe, trailer box, rider's jacket).
    pub accent: Rgb,
    /// Seen from the front (approaching) or the rear (receding).
    pub front: bool,
    /// Plate characters salt.
    pub salt: u64,
}

fn in_rect(x: f64, y: f64, x0: f64, x1: f64, y0: f64, y1: f64) -> bool {
    x >= x0 && x < x1 && y >= y0 && y < y1
}

/// Symmetric rectangle pair (lights) at inset `a..b` from both sides.
fn pair(x: f64, y: f64, w: f64, a: f64, b: f64, y0: f64, y1: f64) -> bool {
    y >= y0 && y < y1 && ((x >= a && x < b) || (x >= w - b && x < w - a))
}

/// Glass trapezoid between heights `y0..y1`, inset `i0` at the bottom and
/// `i1` at the top; returns the normalised position across it if inside.
fn glass(x: f64, y: f64, w: f64, y0: f64, y1: f64, i0: f64, i1: f64) -> Option<(f64, f64)> {
    if y < y0 || y >= y1 {
        return None;
    }
    let t = (y - y0) / (y1 - y0);
    let inset = i0 + (i1 - i0) * t;
    if x < inset || x >= w - inset {
        return None;
    }
    Some(((x - inset) / (w - 2.0 * inset), t))
}

/// Number plate: light background with dark character blocks.
fn plate(x: f64, y: f64, r: [f64; 4], yellow: bool, salt: u64) -> Option<Rgb> {
    let [x0, x1, y0, y1] = r;
    if !in_rect(x, y, x0, x1, y0, y1) {
        return None;
    }
    let u = (x - x0) / (x1 - x0);
    let v = (y - y0) / (y1 - y0);
    let ch = (u * 8.0).floor() as i64;
    let dark = v > 0.2
        && v < 0.8
        && u > 0.06
        && u < 0.94
        && (u * 8.0).fract() > 0.18
        && unit(hash3(ch, 0, salt)) >= 0.25;
    Some(if dark {
        [30.0, 30.0, 34.0]
    } else if yellow {
        [232.0, 200.0, 40.0]
    } else {
        [236.0, 236.0, 230.0]
    })
}

/// Glass colour at normalised position (`gu`, `gv`) with a specular band
/// centred at `hl` (moves with time).
fn glass_colour(gu: f64, gv: f64, hl: f64, tint: f64) -> Rgb {
    let base = [34.0 + 14.0 * gv, 44.0 + 16.0 * gv, 56.0 + 18.0 * gv + tint];
    let band = bump((gu + 0.45 * gv - hl) / 0.16) * 150.0
        + bump((gu + 0.45 * gv - hl - 0.22) / 0.05) * 60.0;
    add(base, band)
}

/// Colour of kind `k` at body point (`x`, `y`) metres, before gain and haze;
/// `hl` is the highlight position (about -0.3 .. 1.3 over the path).
pub(crate) fn body_colour(k: Kind, lv: &Livery, x: f64, y: f64, hl: f64) -> Rgb {
    let (w, h) = k.size();
    let c = w / 2.0;
    let shade = 0.78 + 0.3 * y / h;
    let paint = scale(lv.paint, shade);
    let tyre = [22.0, 22.0, 24.0];
    let under = [38.0, 38.0, 40.0];
    let trim = [52.0, 52.0, 56.0];
    let head = [236.0, 236.0, 222.0];
    let tail = [196.0, 24.0, 22.0];
    let lower = |y0: f64| -> Option<Rgb> {
        if y < y0 {
            Some(if pair(x, y, w, 0.1, 0.38, 0.0, y0) {
                tyre
            } else {
                under
            })
        } else {
            None
        }
    };
    match k {
        Kind::Car | Kind::Hatchback | Kind::Suv => {
            let s = if k == Kind::Suv { 1.18 } else { 1.0 };
            if let Some(col) = lower(0.18) {
                return col;
            }
            let (gy0, gy1, gi0, gi1) = match (k, lv.front) {
                (Kind::Car, true) => (0.9, 1.36, 0.33, 0.52),
                (Kind::Car, false) => (0.94, 1.34, 0.36, 0.52),
                (Kind::Hatchback, true) => (0.98, 1.44, 0.29, 0.44),
                (Kind::Hatchback, false) => (0.98, 1.4, 0.3, 0.43),
                (_, true) => (1.1, 1.66, 0.25, 0.36),
                (_, false) => (1.12, 1.62, 0.27, 0.37),
            };
            if let Some((gu, gv)) = glass(x, y, w, gy0, gy1, gi0, gi1) {
                return glass_colour(gu, gv, hl, 0.0);
            }
            if k == Kind::Suv && y > h - 0.06 && x > 0.35 && x < w - 0.35 {
                return trim; // roof rails
            }
            if lv.front {
                if let Some(col) = plate(
                    x,
                    y,
                    [c - 0.26, c + 0.26, 0.2 * s, 0.32 * s],
                    false,
                    lv.salt,
                ) {
                    return col;
                }
                if in_rect(x, y, 0.0, w, 0.18, 0.34 * s) {
                    return trim;
                }
                if pair(x, y, w, 0.1, 0.48, 0.46 * s, 0.6 * s) {
                    let rim = if x < 0.16 || x > w - 0.16 { 0.85 } else { 1.0 };
                    return scale(head, rim);
                }
                if in_rect(x, y, c - 0.38 * s, c + 0.38 * s, 0.37 * s, 0.56 * s) {
                    let slat = ((y * 45.0).floor() as i64).rem_euclid(2) == 0;
                    return if slat {
                        [26.0, 26.0, 28.0]
                    } else {
                        [70.0, 70.0, 74.0]
                    };
                }
                if y > 0.62 * s && y < gy0 {
                    return scale(paint, 1.12); // bonnet catches the sky
                }
            } else {
                if let Some(col) =
                    plate(x, y, [c - 0.26, c + 0.26, 0.4 * s, 0.52 * s], true, lv.salt)
                {
                    return col;
                }
                if in_rect(x, y, 0.0, w, 0.18, 0.36 * s) {
                    return trim;
                }
                let (t0, t1) = if k == Kind::Hatchback {
                    (0.66, 0.92)
                } else {
                    (0.6 * s, 0.76 * s)
                };
                if pair(x, y, w, 0.04, 0.36, t0, t1) {
                    let inner = pair(x, y, w, 0.25, 0.36, t0, t1);
                    return if inner { [230.0, 150.0, 60.0] } else { tail };
                }
                if in_rect(x, y, c - 0.5, c + 0.5, gy0 - 0.04, gy0) {
                    return scale(paint, 0.7); // boot lid edge
                }
            }
            paint
        }
        Kind::Van => {
            if let Some(col) = lower(0.18) {
                return col;
            }
            if y > 1.0 && y < 1.22 {
                return lv.accent; // livery stripe
            }
            if lv.front {
                if let Some((gu, gv)) = glass(x, y, w, 1.34, 2.22, 0.12, 0.2) {
                    return glass_colour(gu, gv, hl, 6.0);
                }
                if let Some(col) = plate(x, y, [c - 0.26, c + 0.26, 0.22, 0.34], false, lv.salt) {
                    return col;
                }
                if in_rect(x, y, 0.0, w, 0.18, 0.36) {
                    return trim;
                }
                if pair(x, y, w, 0.08, 0.45, 0.55, 0.76) {
                    return head;
                }
                if in_rect(x, y, c - 0.45, c + 0.45, 0.45, 0.8) {
                    return [34.0, 34.0, 36.0];
                }
            } else {
                if let Some(col) = plate(x, y, [c - 0.26, c + 0.26, 0.38, 0.5], true, lv.salt) {
                    return col;
                }
                if in_rect(x, y, 0.0, w, 0.18, 0.34) {
                    return trim;
                }
                if pair(x, y, w, 0.02, 0.16, 0.4, 0.98) {
                    return tail;
                }
                if (x - c).abs() < 0.015 {
                    return [40.0, 40.0, 42.0]; // door seam
                }
                if let Some((gu, gv)) = glass(x, y, w, 1.5, 2.1, 0.18, 0.18) {
                    if (x - c).abs() > 0.09 {
                        return glass_colour(gu, gv, hl, 4.0);
                    }
                }
                if in_rect(x, y, c - 0.2, c - 0.08, 1.1, 1.2) {
                    return [190.0, 190.0, 196.0]; // handle
                }
            }
            paint
        }
        Kind::Lorry => {
            if let Some(col) = lower(0.2) {
                return col;
            }
            if y > 2.92 {
                // Box body above the cab: white with an accent band.
                let box_shade = 0.92 + 0.08 * (y - 2.92) / (h - 2.92);
                if y > 3.55 && y < 3.72 {
                    return lv.accent;
                }
                if y < 3.0 {
                    return [90.0, 90.0, 94.0]; // deflector edge
                }
                return scale([226.0, 226.0, 220.0], box_shade);
            }
            if let Some((gu, gv)) = glass(x, y, w, 1.78, 2.62, 0.2, 0.26) {
                if (x - c).abs() > 0.03 {
                    return glass_colour(gu, gv, hl, 8.0);
                }
                return trim;
            }
            if in_rect(x, y, 0.2, w - 0.2, 2.62, 2.8) {
                return scale(paint, 0.6); // sun visor
            }
            if let Some(col) = plate(x, y, [c - 0.26, c + 0.26, 0.3, 0.42], !lv.front, lv.salt) {
                return col;
            }
            if in_rect(x, y, 0.06, w - 0.06, 0.2, 0.55) {
                return [70.0, 72.0, 76.0];
            }
            if pair(x, y, w, 0.14, 0.5, 0.62, 0.8) {
                return if lv.front { head } else { tail };
            }
            if in_rect(x, y, c - 0.72, c + 0.72, 0.65, 1.55) {
                let slat = ((y * 14.0).floor() as i64).rem_euclid(2) == 0;
                return if slat {
                    [30.0, 30.0, 32.0]
                } else {
                    scale(paint, 0.75)
                };
            }
            if in_rect(x, y, c - 0.6, c + 0.6, 1.6, 1.72) {
                return [215.0, 215.0, 215.0]; // maker's badge bar
            }
            paint
        }
        Kind::Bus => {
            if let Some(col) = lower(0.16) {
                return col;
            }
            if lv.front {
                if in_rect(x, y, 0.3, w - 0.3, 2.78, 3.04) {
                    let led = ((x * 18.0).fract() < 0.6)
                        && unit(hash3((x * 18.0).floor() as i64, 1, lv.salt)) >= 0.33;
                    return if led && y > 2.84 && y < 2.98 {
                        [250.0, 160.0, 30.0]
                    } else {
                        [20.0, 20.0, 22.0]
                    };
                }
                if let Some((gu, gv)) = glass(x, y, w, 1.0, 2.72, 0.1, 0.12) {
                    return glass_colour(gu, gv, hl, 10.0);
                }
                if pair(x, y, w, 0.1, 0.42, 0.42, 0.6) {
                    return head;
                }
            } else {
                if let Some((gu, gv)) = glass(x, y, w, 2.0, 2.95, 0.22, 0.25) {
                    return glass_colour(gu, gv, hl, 10.0);
                }
                if in_rect(x, y, 0.3, w - 0.3, 1.0, 1.75) {
                    return lv.accent; // advert panel
                }
                if pair(x, y, w, 0.02, 0.2, 0.4, 1.1) {
                    return tail;
                }
                if in_rect(x, y, 0.4, w - 0.4, 0.62, 0.9) {
                    let slat = ((x * 20.0).floor() as i64).rem_euclid(2) == 0;
                    return if slat {
                        [40.0, 40.0, 42.0]
                    } else {
                        scale(paint, 0.8)
                    };
                }
            }
            if let Some(col) = plate(x, y, [c - 0.26, c + 0.26, 0.24, 0.36], !lv.front, lv.salt) {
                return col;
            }
            if in_rect(x, y, 0.0, w, 0.16, 0.38) {
                return trim;
            }
            paint
        }
        Kind::Motorbike => {
            if y > 1.2 {
                // Helmet, with a darker rim.
                let rim = if y < 1.26 {
                    0.6
                } else {
                    0.9 + 0.4 * (y - 1.26)
                };
                return scale(lv.paint, rim);
            }
            if y > 0.78 {
                // Rider's jacket, a reflective band across the back.
                if y > 0.94 && y < 1.0 {
                    return [210.0, 214.0, 200.0];
                }
                return scale(lv.accent, 0.8 + 0.3 * (y - 0.78));
            }
            if y < 0.42 {
                return tyre;
            }
            if let Some(col) = plate(x, y, [c - 0.12, c + 0.12, 0.44, 0.56], true, lv.salt) {
                return col;
            }
            if in_rect(x, y, c - 0.09, c + 0.09, 0.6, 0.68) {
                return tail;
            }
            if pair(x, y, w, 0.08, 0.22, 0.52, 0.78) {
                return [38.0, 38.0, 42.0]; // panniers
            }
            scale(lv.paint, 0.7)
        }
    }
}

/// Shadow factor at body point (`x`, `y`) metres, outside the body: a soft
/// blob on the road below and to the right of the body, in [0.45, 1].
pub(crate) fn shadow(k: Kind, x: f64, y: f64) -> f64 {
    let (w, _) = k.size();
    let cx = w * 0.5 + 0.22;
    let rx = w * 0.5 + 0.32;
    let dx = (x - cx) / rx;
    let dy = (y + 0.12) / 0.5;
    let blob = bump((dx * dx + dy * dy).sqrt());
    let contact = bump((x - w * 0.5) / (w * 0.55)) * bump(y / 0.18);
    (1.0 - 0.42 * blob - 0.15 * contact).clamp(0.45, 1.0)
}
