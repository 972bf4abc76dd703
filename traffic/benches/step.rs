//! ns per vehicle-step of the engine on the sample road, exact (libm) and,
//! with `--features micromath`, approximate maths. The per-step time is
//! reported per frame; divide by the mean vehicle count printed first.

use criterion::{criterion_group, criterion_main, Criterion};
use lanesprite_traffic::math::Math;
use lanesprite_traffic::{sample, Road, Traffic};
use std::hint::black_box;

fn bench_backend<M: Math>(c: &mut Criterion, road: &Road) {
    let cfg = sample::config(1);
    let mut t: Traffic<'_, M> = Traffic::new(road, &cfg).unwrap();
    t.warm_up(5_000);
    // The mean load over the frames the bench will see.
    let mut probe = t.clone();
    let n: usize = (0..20_000)
        .map(|_| {
            probe.step();
            probe.vehicles().len()
        })
        .sum();
    eprintln!(
        "{}: mean {:.1} vehicles per frame",
        M::NAME,
        n as f64 / 20_000.0
    );
    c.bench_function(&format!("traffic/step/{}", M::NAME), |b| {
        b.iter(|| {
            t.step();
            black_box(t.vehicles().len())
        })
    });
}

fn benches(c: &mut Criterion) {
    let road = sample::road().unwrap();
    bench_backend::<lanesprite_traffic::math::Libm>(c, &road);
    #[cfg(feature = "micromath")]
    bench_backend::<lanesprite_traffic::math::Micromath>(c, &road);
}

criterion_group!(benches_group, benches);
criterion_main!(benches_group);
