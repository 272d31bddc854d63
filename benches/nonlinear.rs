//! Benchmarks of nonlinear simulation (issue 17): the two-link lumped arm's 1.2 s bang-bang
//! swing (benches/models/two_link_swing.flex; uniform layout, local stiffness; the elbow
//! turns 3.4 rad) at 4, 10 and 20 joints per link, and the single-link 25-joint run with
//! Coulomb friction on the rotor (benches/models/friction_arm.flex, 3 s, stick-slip).
//!
//! Before timing, each case is run once more at 100× tighter tolerances and the largest
//! difference of the angle outputs is printed: the accuracy the timed run delivers.
//! `FLEXDYN_BENCH_RADAU=1` also times one run of the `differential-equations` crate's Radau5
//! on the generic 2n system (the integrator before issue 17; ~50 s at 20 joints).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::{Duration, Instant};

use flexdyn::runtime::sim::{
    Grid, Record,
    nonlinear::{Integrator, NonlinearOptions},
    ode::Tolerances,
};
use flexdyn::simulate::{ExperimentInputs, TapeMechanics};

const SWING: &str = include_str!("models/two_link_swing.flex");
const FRICTION: &str = include_str!("models/friction_arm.flex");

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("bench.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

struct Case {
    mech: TapeMechanics,
    inputs: ExperimentInputs,
    grid: Grid,
    n: usize,
}

impl Case {
    fn new(m: &flexdyn::dsl::Model) -> Self {
        let exp = &m.experiments[0];
        let mech = TapeMechanics::new(m).expect("tapes");
        let n = flexdyn::runtime::sim::nonlinear::Mechanics::dof(&mech);
        Case {
            inputs: ExperimentInputs::new(m, exp).expect("inputs"),
            grid: Grid {
                dt: exp.sample.value,
                count: exp.samples(),
            },
            mech,
            n,
        }
    }
    fn run(&self, integrator: Integrator, rtol: f64) -> Record {
        let options = NonlinearOptions {
            tol: Tolerances {
                rtol,
                atol: rtol * 1e-2,
            },
            integrator,
            max_wall: None,
            ..NonlinearOptions::default()
        };
        let z = vec![0.0; self.n];
        flexdyn::runtime::sim::nonlinear::run(
            &self.mech,
            self.mech.dry(),
            &self.inputs,
            &z,
            &z,
            self.grid,
            options,
            &mut |_| {},
            None,
        )
        .expect("run")
    }
}

/// Largest difference over the first `angles` outputs and every sample.
fn max_diff(a: &Record, b: &Record, angles: usize) -> f64 {
    (0..angles)
        .flat_map(|i| a.y[i].iter().zip(&b.y[i]).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}

/// One timed run, its work and its accuracy against `reference` (run at `ref_rtol`).
fn report(
    name: &str,
    c: &Case,
    integrator: Integrator,
    rtol: f64,
    (reference, ref_rtol): (&Record, f64),
    angles: usize,
) {
    let t0 = Instant::now();
    let r = c.run(integrator, rtol);
    let wall = t0.elapsed();
    eprintln!(
        "{name} ({integrator:?}, {} dof, rtol {rtol:e}): {:.3} s, {} steps, {} rejected, {} evaluations, {} events; max angle difference from sdirk4 at rtol {:e}: {:.2e} rad",
        c.n,
        wall.as_secs_f64(),
        r.stats.steps,
        r.stats.rejected,
        r.stats.evaluations,
        r.stats.events,
        ref_rtol,
        max_diff(&r, reference, angles),
    );
}

fn bench(cr: &mut Criterion) {
    let radau = std::env::var_os("FLEXDYN_BENCH_RADAU").is_some();
    let mut g = cr.benchmark_group("nonlinear");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(5));
    // The default tolerance (the targets are at it), against a run at 100× tighter.
    let rtol = flexdyn::runtime::sim::nonlinear::NONLINEAR_TOLERANCES.rtol;
    let mut cases = Vec::new();
    for joints in [4, 10, 20] {
        let src = SWING.replace("joints = 4", &format!("joints = {joints}"));
        // Outputs q1, q2 (rad).
        cases.push((
            format!("two-link swing {joints} joints/link"),
            load(&src),
            2,
        ));
    }
    // Output rotor (rad); the others are a rate and the tip slope.
    cases.push(("friction arm 25 joints".to_string(), load(FRICTION), 1));
    // `FLEXDYN_BENCH_QUICK=1e-6,1e-7`: only the accuracy reports, at those tolerances.
    if let Some(q) = std::env::var_os("FLEXDYN_BENCH_QUICK") {
        let rtols: Vec<f64> = q
            .to_string_lossy()
            .split(',')
            .filter_map(|x| x.trim().parse().ok())
            .collect();
        let only = std::env::var("FLEXDYN_BENCH_CASE").unwrap_or_default();
        for (name, model, angles) in &cases {
            if !name.contains(&only) {
                continue;
            }
            let c = Case::new(model);
            let ref_rtol = rtols.iter().fold(f64::INFINITY, |a, &b| a.min(b)) * 1e-2;
            let reference = c.run(Integrator::Sdirk4, ref_rtol);
            for &rtol in &rtols {
                report(
                    name,
                    &c,
                    Integrator::Sdirk4,
                    rtol,
                    (&reference, ref_rtol),
                    *angles,
                );
                if radau {
                    report(
                        name,
                        &c,
                        Integrator::Radau5,
                        rtol,
                        (&reference, ref_rtol),
                        *angles,
                    );
                }
            }
        }
        return;
    }
    for (name, model, angles) in &cases {
        let c = Case::new(model);
        let reference = c.run(Integrator::Sdirk4, rtol * 1e-2);
        let r = (&reference, rtol * 1e-2);
        report(name, &c, Integrator::Sdirk4, rtol, r, *angles);
        if radau {
            // One run only: the crate's Radau5 takes up to a minute here.
            report(name, &c, Integrator::Radau5, rtol, r, *angles);
        }
        g.bench_function(format!("{name} sdirk4"), |b| {
            b.iter(|| black_box(c.run(Integrator::Sdirk4, rtol)).t.len())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
