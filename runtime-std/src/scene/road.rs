//! The road the analysis found: lanes grouped from the fitted paths, with
//! their direction of travel, and the ground-plane homography. Written to
//! the pack's road section (`lanesprite_core::road` documents the bytes).

/// Lanes and the ground plane of one camera.
#[derive(Clone, Debug, PartialEq)]
pub struct RoadModel {
    /// Lane width in metres that fixes the scale.
    pub lane_width_m: f64,
    /// Whether the annotations declared it (else it is the assumed default).
    pub declared: bool,
    /// Road metres → luma pixels, rows first.
    pub homography: [[f64; 3]; 3],
    /// The focal length the homography assumes, pixels.
    pub focal_px: f64,
    /// The lanes (at most `lanesprite_core::road::MAX_ROAD_LANES`).
    pub lanes: Vec<LaneModel>,
}

/// One lane.
#[derive(Clone, Debug, PartialEq)]
pub struct LaneModel {
    /// Direction-of-travel label (0 or 1: away from or towards the camera).
    pub direction: u8,
    /// Centre line in road metres, entry first (2 to 32 points).
    pub points: Vec<[f64; 2]>,
    /// Lane metres from the entry where its vehicles were observed.
    pub observed: (f64, f64),
    /// Vehicles whose paths made it.
    pub members: Vec<u16>,
}

/// The road section's bytes.
pub fn road_bytes(road: &RoadModel) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&(road.lanes.len() as u16).to_le_bytes());
    out.push(u8::from(road.declared));
    out.push(0);
    let f = |out: &mut Vec<u8>, v: f64| out.extend_from_slice(&(v as f32).to_le_bytes());
    f(&mut out, road.lane_width_m);
    for row in &road.homography {
        for &v in row {
            f(&mut out, v);
        }
    }
    f(&mut out, road.focal_px);
    for lane in &road.lanes {
        out.push(lane.direction);
        out.push(lane.points.len() as u8);
        out.extend_from_slice(&(lane.members.len() as u16).to_le_bytes());
        f(&mut out, lane.observed.0);
        f(&mut out, lane.observed.1);
        for p in &lane.points {
            f(&mut out, p[0]);
            f(&mut out, p[1]);
        }
        for &m in &lane.members {
            out.extend_from_slice(&m.to_le_bytes());
        }
    }
    out
}
