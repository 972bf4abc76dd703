//! Criterion benchmarks of the core renderer on the fixed benchmark scenes
//! (`lanesprite_testkit::benchscene`): vehicles on screen, PCA levels, basis
//! precision, resampling kernel, whole frames against bands of 16 rows, and
//! the 320×240 Y-only scene, and the still cache on a queue of stopped
//! vehicles. Short by default; for numbers in
//! docs/performance.md:
//!
//! ```text
//! cargo bench -p lanesprite --bench render -- --warm-up-time 1 --measurement-time 3
//! ```
//!
//! Each iteration renders the next output frame (cycling through the frames
//! every instance stays on screen), so nothing is rendered twice in a row.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use lanesprite::scene::writer::{pack_bytes, Precision};
use lanesprite_core::pack::ScenePack;
use lanesprite_core::render::{band_bytes, render_band_with, scratch_words, Band, RenderOptions};
use lanesprite_core::resample::Resample;
use lanesprite_core::scenario::{Instance, TimeMap};
use lanesprite_core::still::StillCache;
use lanesprite_testkit::benchscene::{bench_instances, bench_model, BenchSize, BENCH_RUN};
use std::time::Duration;

struct Setup {
    bytes: Vec<u8>,
}

impl Setup {
    fn new(size: BenchSize, precision: Precision) -> Setup {
        Setup {
            bytes: pack_bytes(&bench_model(size), precision).expect("bench pack"),
        }
    }
}

/// Render frames `f, f+1, …` (mod the run) whole (`band == 0`) or in bands.
struct Renderer<'a> {
    pack: ScenePack<'a>,
    inst: Vec<Instance>,
    opts: RenderOptions,
    band: usize,
    buf: Vec<u8>,
    scratch: Vec<i32>,
    still: Option<(Box<StillCache>, Vec<i16>)>,
    frame: u64,
}

impl<'a> Renderer<'a> {
    fn new(
        setup: &'a Setup,
        vehicles: usize,
        levels: usize,
        resample: Resample,
        band: usize,
    ) -> Self {
        let pack = ScenePack::parse(&setup.bytes).expect("parse");
        let (layout, w, h) = (pack.layout(), pack.width(), pack.height());
        let rows = if band == 0 { h } else { band };
        Renderer {
            inst: bench_instances(vehicles),
            opts: RenderOptions {
                levels,
                resample,
                fill_background: true,
                lod: None,
                ..RenderOptions::default()
            },
            band,
            buf: vec![0u8; band_bytes(layout, w, h, 0, rows)],
            scratch: vec![0i32; scratch_words(&pack)],
            still: None,
            frame: 0,
            pack,
        }
    }

    /// Every instance standing still at its frame-0 place; with a still
    /// cache sized for the scene when `cache`.
    fn stopped(mut self, cache: bool) -> Self {
        for inst in &mut self.inst {
            let t0 = inst.time.source_time(0).expect("on screen at 0");
            inst.time = TimeMap::new(0, t0, 0, &[]).expect("no events");
        }
        if cache {
            let slot = StillCache::slot_words_for(&self.pack, 288, 192);
            let c = Box::new(StillCache::new(slot, self.inst.len()));
            let words = c.words();
            self.still = Some((c, vec![0; words]));
        }
        self
    }

    fn next(&mut self) -> usize {
        let (layout, w, h) = (self.pack.layout(), self.pack.width(), self.pack.height());
        let f = self.frame % BENCH_RUN as u64;
        self.frame += 1;
        let rows = if self.band == 0 { h } else { self.band };
        let mut drawn = 0;
        let mut y0 = 0;
        while y0 < h {
            let y1 = (y0 + rows).min(h);
            let n = band_bytes(layout, w, h, y0, y1);
            drawn = render_band_with(
                &self.pack,
                &self.inst,
                f,
                &self.opts,
                Band {
                    y0,
                    y1,
                    data: &mut self.buf[..n],
                },
                &mut self.scratch,
                self.still.as_mut().map(|(c, d)| (&mut **c, &mut d[..])),
            )
            .expect("render");
            y0 = y1;
        }
        drawn
    }
}

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
}

fn pal(c: &mut Criterion) {
    let i16p = Setup::new(BenchSize::Pal, Precision::I16);
    let i8p = Setup::new(BenchSize::Pal, Precision::I8);

    let mut g = c.benchmark_group("pal/vehicles(K=20,bilinear,i16)");
    g.throughput(Throughput::Elements(1));
    for v in [1, 10, 50, 100] {
        let mut r = Renderer::new(&i16p, v, 20, Resample::Bilinear, 0);
        g.bench_with_input(BenchmarkId::from_parameter(v), &v, |b, _| {
            b.iter(|| r.next())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("pal/levels(10 vehicles,bilinear,i16)");
    g.throughput(Throughput::Elements(1));
    for k in [0, 5, 10, 20] {
        let mut r = Renderer::new(&i16p, 10, k, Resample::Bilinear, 0);
        g.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, _| {
            b.iter(|| r.next())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("pal/precision(10 vehicles,K=20,bilinear)");
    g.throughput(Throughput::Elements(1));
    for (name, s) in [("i16", &i16p), ("i8", &i8p)] {
        let mut r = Renderer::new(s, 10, 20, Resample::Bilinear, 0);
        g.bench_function(name, |b| b.iter(|| r.next()));
    }
    g.finish();

    let mut g = c.benchmark_group("pal/resample(10 vehicles,K=20,i16)");
    g.throughput(Throughput::Elements(1));
    for (name, k) in [
        ("nearest", Resample::Nearest),
        ("bilinear", Resample::Bilinear),
        ("bicubic", Resample::Bicubic),
    ] {
        let mut r = Renderer::new(&i16p, 10, 20, k, 0);
        g.bench_function(name, |b| b.iter(|| r.next()));
    }
    g.finish();

    let mut g = c.benchmark_group("pal/bands(50 vehicles,K=20,bilinear,i16)");
    g.throughput(Throughput::Elements(1));
    for (name, band) in [("frame", 0), ("16-rows", 16)] {
        let mut r = Renderer::new(&i16p, 50, 20, Resample::Bilinear, band);
        g.bench_function(name, |b| b.iter(|| r.next()));
    }
    g.finish();

    let mut g = c.benchmark_group("pal/stopped(50 vehicles,K=20,bilinear,i16)");
    g.throughput(Throughput::Elements(1));
    for (name, cache) in [("uncached", false), ("still-cache", true)] {
        let mut r = Renderer::new(&i16p, 50, 20, Resample::Bilinear, 0).stopped(cache);
        g.bench_function(name, |b| b.iter(|| r.next()));
    }
    g.finish();
}

fn qvga(c: &mut Criterion) {
    let s = Setup::new(BenchSize::Qvga, Precision::I16);
    let mut g = c.benchmark_group("qvga-y/levels(10 vehicles,bilinear,i16)");
    g.throughput(Throughput::Elements(1));
    for k in [0, 5, 20] {
        let mut r = Renderer::new(&s, 10, k, Resample::Bilinear, 0);
        g.bench_with_input(BenchmarkId::from_parameter(k), &k, |b, _| {
            b.iter(|| r.next())
        });
    }
    g.finish();
    let mut g = c.benchmark_group("qvga-y/resample(10 vehicles,K=5,i16)");
    g.throughput(Throughput::Elements(1));
    for (name, k) in [
        ("nearest", Resample::Nearest),
        ("bilinear", Resample::Bilinear),
        ("bicubic", Resample::Bicubic),
    ] {
        let mut r = Renderer::new(&s, 10, 5, k, 0);
        g.bench_function(name, |b| b.iter(|| r.next()));
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = config();
    targets = pal, qvga
}
criterion_main!(benches);
