//! Benchmarks of chains with continuous links (issue 17): one evaluation of the nonlinear
//! integrator's M(q) and f(q, q̇, u) by `ChainMechanics` (the allocation-free assembly
//! `Chain::equations`) against the full snapshot `Chain::at`, and the whole 1.2 s swing of
//! `tests/models/two_link_swing_elements.flex` (elements(8) per link, 34 dof) as `simulate`
//! runs it: SDIRK4 at its default tolerances, position error norm. Exudyn's geometrically
//! exact equivalent takes 6.2 s on the 2-core machine the issue measured.

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::{Duration, Instant};

use flexdyn::chain::{Chain, ChainMechanics};
use flexdyn::runtime::sim::{self, nonlinear::Mechanics};
use flexdyn::simulate::ExperimentInputs;

const SWING: &str = include_str!("../tests/models/two_link_swing_elements.flex");

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("bench.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn bench(cr: &mut Criterion) {
    let m = load(SWING);
    let mech = ChainMechanics::new(&m).expect("chain");
    let chain = Chain::new(&m).expect("chain");
    let n = chain.dof();
    // A bent, moving pose (the angles turned, every deflection and rate nonzero).
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.01 * (i as f64).sin()).collect();
    let qd: Vec<f64> = (0..n).map(|i| 1.0 + 0.5 * (i as f64).cos()).collect();
    let u = [4.0, -4.0];
    let mut mm = DMatrix::zeros(n, n);
    let mut f = vec![0.0; n];
    let mut g = cr.benchmark_group("chain");
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(3));
    g.bench_function("elements(8) swing: M and f by ChainMechanics", |b| {
        b.iter(|| {
            mech.mass_forces(black_box(&q), black_box(&qd), &u, &mut mm, &mut f);
            f[0]
        })
    });
    g.bench_function("elements(8) swing: M and f by Chain::at", |b| {
        b.iter(|| chain.at(&m, black_box(&q), black_box(&qd)).expect("at").h[0])
    });
    let exp = &m.experiments[0];
    let inputs = ExperimentInputs::new(&m, exp).expect("inputs");
    let grid = sim::Grid {
        dt: exp.sample.value,
        count: exp.samples(),
    };
    let options = sim::nonlinear::NonlinearOptions {
        norm: sim::sdirk::ErrorNorm::Positions,
        max_wall: None,
        ..Default::default()
    };
    let z = vec![0.0; n];
    let run = || {
        sim::nonlinear::run(
            &mech,
            &[],
            &inputs,
            &z,
            &z,
            grid,
            options,
            &mut |_| {},
            None,
        )
        .expect("run")
    };
    let t0 = Instant::now();
    let r = run();
    eprintln!(
        "elements(8) swing ({n} dof): {:.3} s, {} steps, {} rejected, {} evaluations",
        t0.elapsed().as_secs_f64(),
        r.stats.steps,
        r.stats.rejected,
        r.stats.evaluations
    );
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    g.bench_function("elements(8) swing, 1.2 s, sdirk4", |b| {
        b.iter(|| black_box(run()).t.len())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
