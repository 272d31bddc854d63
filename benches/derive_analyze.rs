//! Benchmarks of derive + analyse: the seed's 6-joint chain and uniform chains.
//!
//! * `derive+analyse`: the library's numbers — derivation, evaluation at the file's values,
//!   poles, modes and every pair's zeros (`pipeline::linear_model`, `runtime::linear`);
//! * `report`: the same plus the report of `flexdyn analyze` (`analyze::analyze_model`:
//!   state space, polynomials, JSON rows);
//! * `derive only`: the symbolic derivation and linearisation.
//!
//! The whole `flexdyn analyze` process is timed outside criterion (README, "Speed").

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
    use flexdyn::runtime::linear::{Analysis, SecondOrder};
    let nm = flexdyn::pipeline::linear_model(m).expect("linear model");
    let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).expect("second order");
    let an = Analysis::new(sys).expect("analysis");
    let mut count = an.poles().len();
    for j in 0..nm.inputs.len() {
        for i in 0..nm.outputs.len() {
            if let Ok(flexdyn::runtime::linear::SisoZeros::Zeros(z)) = an.zeros(j, i) {
                count += z.zeros.len();
            }
        }
    }
    count
}

fn report(m: &flexdyn::dsl::Model) -> usize {
    flexdyn::analyze::analyze_model(m)
        .expect("report")
        .poles
        .len()
}

fn bench(c: &mut Criterion) {
    let seed6 = model("joints = 6");
    c.bench_function("derive+analyse seed lumped:6", |b| {
        b.iter(|| run(black_box(&seed6)))
    });
    c.bench_function("report seed lumped:6", |b| {
        b.iter(|| report(black_box(&seed6)))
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
    // Issue 15: a two-link arm with 10 joints per link (23 dof, 2 inputs × 4 outputs), held
    // at a pose: equilibrium, linearisation there, poles and every pair's zeros.
    let two = flexdyn::dsl::load_str(
        "two_link.flex",
        &include_str!("../examples/two_link.flex").replace("joints = 2", "joints = 10"),
    )
    .map(|l| l.model)
    .unwrap_or_else(|e| panic!("{}", e.render()));
    let pose = flexdyn::pose::Pose::parse("shoulder=0.3, elbow=-30 [deg]", &two).expect("pose");
    c.bench_function("derive+analyse two-link lumped:10 at a pose", |b| {
        b.iter(|| {
            let (nm, _) = flexdyn::pose::linear_model_at(black_box(&two), &pose).expect("pose");
            flexdyn::analyze::analyze(&two.name, "lumped:10", &nm)
                .expect("analysis")
                .0
                .poles
                .len()
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
