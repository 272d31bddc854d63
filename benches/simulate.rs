//! Benchmarks of time simulation (issue 6): the 2 s bang-bang run of the seed's blade cut
//! into 10 and 40 equal parts (uniform chains; the 40-joint one has modes up to 1.4e6
//! rad/s). Three figures each: the propagation alone (a prepared `LinearSim`), preparing
//! and propagating from the evaluated matrices (modal analysis + matrix exponential + steps),
//! and the whole `simulate::run` from the resolved model (derivation included). The
//! accuracy of the same runs (≤ 1e-6, measured 3e-11) is checked in tests/simulate.rs.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use flexdyn::runtime::linear::SecondOrder;
use flexdyn::runtime::sim::{Grid, linear::LinearSim};

const SEED: &str = include_str!("../examples/seed_arm.flex");

fn model(joints: usize) -> flexdyn::dsl::Model {
    let src = SEED.replace(
        "joints = 3",
        &format!("joints = {joints}, layout = uniform"),
    );
    match flexdyn::dsl::load_str("bench.flex", &src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate bang-bang 2 s");
    g.sample_size(20);
    for joints in [10, 40] {
        let m = model(joints);
        let nm = flexdyn::pipeline::linear_model(&m).expect("linear model");
        let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).expect("model");
        let inputs =
            flexdyn::simulate::ExperimentInputs::new(&m, &m.experiments[0]).expect("inputs");
        let n = sys.dof();
        let zeros = vec![0.0; n];
        let grid = Grid {
            dt: 1e-3,
            count: 2001,
        };
        let lin = LinearSim::new(&sys, Default::default()).expect("prepared");
        g.bench_function(format!("uniform:{joints} propagate"), |b| {
            b.iter(|| {
                lin.run(&inputs, &zeros, &zeros, grid, &mut |_| {}, None)
                    .expect("run")
                    .t
                    .len()
            })
        });
        g.bench_function(format!("uniform:{joints} prepare+propagate"), |b| {
            b.iter(|| {
                let lin = LinearSim::new(black_box(&sys), Default::default()).expect("prepared");
                lin.run(&inputs, &zeros, &zeros, grid, &mut |_| {}, None)
                    .expect("run")
                    .t
                    .len()
            })
        });
        g.bench_function(
            format!("uniform:{joints} simulate::run (with derive)"),
            |b| {
                b.iter(|| {
                    flexdyn::simulate::run(black_box(&m), &Default::default(), &mut |_| {}, None)
                        .expect("run")
                        .record
                        .t
                        .len()
                })
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
