//! Benchmarks of derive + analyse (issue 3): the seed's 6-joint chain and uniform chains.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

const SEED: &str = include_str!("../examples/seed_arm.flex");

fn model(joints: &str) -> flexdyn::dsl::Model {
    let src = SEED.replace("joints = 3", joints);
    match flexdyn::dsl::load_str("bench.flex", &src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn run(m: &flexdyn::dsl::Model) -> usize {
    let nm = flexdyn::pipeline::linear_model(m).expect("linear model");
    let (r, _) = flexdyn::analyze::analyze(&m.name, "bench", &nm).expect("analysis");
    r.poles.len()
}

fn bench(c: &mut Criterion) {
    let seed6 = model("joints = 6");
    c.bench_function("derive+analyse seed lumped:6", |b| {
        b.iter(|| run(black_box(&seed6)))
    });
    let mut g = c.benchmark_group("uniform");
    g.sample_size(10);
    for n in [10, 40, 100] {
        let m = model(&format!("joints = {n}, layout = uniform"));
        g.bench_function(format!("derive+analyse uniform:{n}"), |b| {
            b.iter(|| run(black_box(&m)))
        });
        g.bench_function(format!("derive only uniform:{n}"), |b| {
            b.iter(|| {
                flexdyn::dsl::derive::derive(black_box(&m))
                    .expect("derive")
                    .linearize()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
