//! Benchmarks of the sweep library call (`flexdyn::sweep`): the derivation once, then poles
//! and every pair's zeros at each value, tracked into branches.
//!
//! * `seed lumped:3, 1e4 values`: the seed's 3-joint arm, rotor inertia from 1× to 10⁴×;
//! * `uniform lumped:40, 200 values`: a 40-joint chain (41 degrees of freedom).
//!
//! The rotor inertia does not enter the zero dynamics of these pairs (the input acts on the
//! rotor), so their zeros are computed once per thread and reused; the `EI` cases sweep the
//! blade's stiffness from 0.5× to 2×, which moves every zero, so each value computes them.
//!
//! The whole `flexdyn sweep` process is timed outside criterion (README, "Parameter studies").

use criterion::{Criterion, criterion_group, criterion_main};
use flexdyn::sweep::{Bound, Spec, sweep};
use std::hint::black_box;

const SEED: &str = include_str!("../examples/seed_arm.flex");

fn model(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("bench.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn spec(points: usize) -> Spec {
    Spec {
        param: "Ir".into(),
        from: Bound::Times(1.0),
        to: Bound::Times(1e4),
        points,
        log: true,
        skip_invalid: false,
        at: None,
    }
}

fn stiffness_spec(points: usize) -> Spec {
    Spec {
        param: "EI".into(),
        from: Bound::Times(0.5),
        to: Bound::Times(2.0),
        points,
        log: false,
        skip_invalid: false,
        at: None,
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    let seed = model(SEED);
    g.bench_function("seed lumped:3, 1e4 values", |b| {
        b.iter(|| sweep(black_box(&seed), &spec(10_000), &|_| {}).expect("sweep"))
    });
    g.bench_function("seed lumped:3, EI, 1e4 values", |b| {
        b.iter(|| sweep(black_box(&seed), &stiffness_spec(10_000), &|_| {}).expect("sweep"))
    });
    let chain = model(&SEED.replace("joints = 3", "joints = 40, layout = uniform"));
    g.bench_function("uniform lumped:40, 200 values", |b| {
        b.iter(|| sweep(black_box(&chain), &spec(200), &|_| {}).expect("sweep"))
    });
    g.bench_function("uniform lumped:40, EI, 200 values", |b| {
        b.iter(|| sweep(black_box(&chain), &stiffness_spec(200), &|_| {}).expect("sweep"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
