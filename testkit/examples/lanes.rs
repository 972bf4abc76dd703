//! Prints the lanes the generators see in a scene pack (geometry check).
fn main() {
    let path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "fixtures/toy/toy-yuv420.lspk".into());
    let bytes = match std::fs::read(&path) {
        Ok(b) => b,
        Err(e) => return eprintln!("{path}: {e}"),
    };
    let pack = match lanesprite_core::pack::ScenePack::parse(&bytes) {
        Ok(p) => p,
        Err(e) => return eprintln!("{path}: {e}"),
    };
    let lanes = lanesprite::scenario::distinct_lanes(&pack);
    for v in 0..pack.vehicle_count() as u16 {
        let name = pack.vehicle(v as usize).map_or("", |m| m.name());
        let g = lanesprite::scenario::lane_geometry(&pack, v);
        println!("{v} {name}: lane {} {g:?}", lanes.contains(&v));
    }
}
