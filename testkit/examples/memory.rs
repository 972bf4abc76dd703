//! Memory figures of the benchmark scenes: the renderer's scratch
//! (`render::scratch_words`), the RAM of band rendering (band buffer plus
//! scratch), and pack bytes per vehicle at each K and basis precision.
//!
//! ```text
//! cargo run --release -p lanesprite --example memory
//! ```

use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{band_bytes, scratch_words};
use lanesprite_testkit::benchscene::{bench_model, truncated, BenchSize, BENCH_MODELS};

fn main() {
    for size in [BenchSize::Pal, BenchSize::Qvga] {
        let model = bench_model(size);
        let full = pack_bytes(&model, Precision::I16).expect("pack");
        let pack = ScenePack::parse(&full).expect("parse");
        let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
        let scratch = 4 * scratch_words(&pack);
        println!(
            "{size:?} {w}x{h} {layout:?}: max common width {}, scratch {} bytes ({:.1} KiB)",
            pack.max_common_width(),
            scratch,
            scratch as f64 / 1024.0
        );
        for rows in [16usize, 32, h] {
            let band = band_bytes(layout, w, h, 0, rows);
            println!(
                "  band of {rows:3} rows: buffer {band:7} bytes + scratch {scratch} = {:.1} KiB",
                (band + scratch) as f64 / 1024.0
            );
        }
        let empty = pack_bytes(&truncated(&model, 0), Precision::I16).expect("pack");
        let scene_bytes = {
            // Background, occlusion map, table: the pack without vehicles.
            let mut m = model.clone();
            m.vehicles.clear();
            pack_bytes(&m, Precision::I16).expect("pack").len()
        };
        println!("  scene without vehicles: {scene_bytes} bytes");
        println!("  pack bytes per vehicle (mean of {BENCH_MODELS}):");
        println!("      K        i16        i8");
        for k in [0usize, 5, 10, 20] {
            let per = |p| {
                let b = pack_bytes(&truncated(&model, k), p).expect("pack").len();
                (b - scene_bytes) / BENCH_MODELS
            };
            println!(
                "    {k:3} {:10} {:9}",
                per(Precision::I16),
                per(Precision::I8)
            );
        }
        let _ = empty;
    }
}
