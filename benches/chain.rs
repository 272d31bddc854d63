//! Benchmarks of chains with continuous links (issue 17): one evaluation of the nonlinear
//! integrator's M(q) and f(q, q̇, u) by `ChainMechanics` (the allocation-free assembly
//! `Chain::equations`) against the full snapshot `Chain::at`, and the whole 1.2 s swing of
//! `tests/models/two_link_swing_elements.flex` (elements(8) per link, 34 dof) as `simulate`
//! runs it: SDIRK4 at its default tolerance and at rtol 1e-5 (`simulate --rtol 1e-5`), position
//! error norm, each with its accuracy against a run at 100× tighter tolerance. Exudyn's
//! geometrically exact equivalent takes 6.2 s on the 2-core machine the issue measured, at an
//! accuracy rtol 1e-5 matches.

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
    // One run at relative tolerance `rtol` (atol rtol/100, as `--rtol`), and its wall time.
    let run = |rtol: f64| {
        let o = sim::nonlinear::NonlinearOptions {
            tol: sim::ode::Tolerances {
                rtol,
                atol: rtol * 1e-2,
            },
            ..options
        };
        let t0 = Instant::now();
        let r = sim::nonlinear::run(&mech, &[], &inputs, &z, &z, grid, o, &mut |_| {}, None)
            .expect("run");
        (r, t0.elapsed().as_secs_f64())
    };
    // Largest difference of output i (q1, q2) from a reference run.
    let diff = |a: &sim::Record, b: &sim::Record, i: usize| {
        a.y[i]
            .iter()
            .zip(&b.y[i])
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    // The default tolerance, and 1e-5: the accuracy of Exudyn's run (step 1e-4 s against
    // 5e-5 s: 2.5e-6 rad in q1, 1.5e-4 rad in q2; tests/reference/two_link_swing_exudyn.py)
    // is matched there. `FLEXDYN_BENCH_QUICK=1e-4,1e-5`: only the accuracy reports, at those.
    let quick = std::env::var_os("FLEXDYN_BENCH_QUICK");
    let rtols: Vec<f64> = match &quick {
        Some(q) => q
            .to_string_lossy()
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect(),
        None => vec![sim::nonlinear::NONLINEAR_TOLERANCES.rtol, 1e-5],
    };
    let tightest = rtols.iter().fold(f64::INFINITY, |a, &b| a.min(b)) * 1e-2;
    let (reference, _) = run(tightest);
    for &rtol in &rtols {
        let (r, wall) = run(rtol);
        eprintln!(
            "elements(8) swing ({n} dof), rtol {rtol:e}: {wall:.3} s, {} steps, {} rejected, {} evaluations; max |dq1| {:.2e}, |dq2| {:.2e} rad from rtol {tightest:e}",
            r.stats.steps,
            r.stats.rejected,
            r.stats.evaluations,
            diff(&r, &reference, 0),
            diff(&r, &reference, 1),
        );
    }
    if quick.is_some() {
        return;
    }
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(10));
    for &rtol in &rtols {
        g.bench_function(
            format!("elements(8) swing, 1.2 s, sdirk4, rtol {rtol:e}"),
            |b| b.iter(|| black_box(run(rtol)).0.t.len()),
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
