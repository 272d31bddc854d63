//! Benchmark of `compare` on the seed's arm (issue 4: under 5 s).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let m = flexdyn::dsl::load_str("seed_arm.flex", include_str!("../examples/seed_arm.flex"))
        .expect("seed arm")
        .model;
    let mut g = c.benchmark_group("compare");
    g.sample_size(10);
    g.bench_function("compare seed_arm (all methods, 23 orders)", |b| {
        b.iter(|| {
            flexdyn::compare::compare(black_box(&m))
                .expect("compare")
                .rows
                .len()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
