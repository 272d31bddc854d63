//! Generated code against the interpreter: M(q) of the 11-DOF uniform chain
//! (examples/uniform10.flex, 10 fictitious joints) through `flexdyn::model!`, through the
//! sym tape (`Tape::eval`, the same expressions with shared subexpressions) and through the
//! expression tree (`Expr::eval`). Target: generated well under 1 µs, the interpreter at
//! least 10× slower.
//!
//! Continuous links: what one call of the generated `linear_model` costs when it computes
//! (`linear_model_uncached`: the assumed modes of examples/seed_modes.flex, the modal damping
//! of examples/seed_elements.flex) and when the per-thread cache answers; and the
//! straight-line M of the 17-DOF element model.

use criterion::{Criterion, criterion_group, criterion_main};
use flexdyn::dsl::sym::{Env, Expr, compile};
use flexdyn::nalgebra::SVector;
use std::hint::black_box;

flexdyn::model!("examples/uniform10.flex");
flexdyn::model!("examples/seed_modes.flex");
flexdyn::model!("examples/seed_elements.flex");
flexdyn::model!("examples/seed_ritz.flex");
flexdyn::model!("examples/two_link_arm.flex");

fn mass_matrix(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/uniform10.flex");
    let bytes = std::fs::read(path).expect("examples/uniform10.flex");
    let l = flexdyn::dsl::load_bytes("uniform10.flex", &bytes).expect("loads");
    let d = flexdyn::dsl::derive::derive(&l.model).expect("derives");
    let entries: Vec<Expr> = d.mass_matrix().into_iter().flatten().collect();
    let tape = compile(&entries);
    let params = l.model.param_values();
    let q: Vec<f64> = (0..uniform10::DOF).map(|i| 0.1 * i as f64 - 0.4).collect();
    let qs = SVector::<f64, { uniform10::DOF }>::from_column_slice(&q);
    let p = uniform10::Params::default();

    let mut g = c.benchmark_group("uniform10 mass_matrix (11x11)");
    g.bench_function("generated", |b| {
        b.iter(|| uniform10::mass_matrix(black_box(&p), black_box(&qs)))
    });
    // The floor of the generated function: the sines and cosines of the 11 coordinates.
    g.bench_function("11 sin_cos alone", |b| {
        b.iter(|| {
            let q = black_box(&qs);
            let mut acc = 0.0;
            for x in q.iter() {
                let (s, c) = x.sin_cos();
                acc += s + c;
            }
            acc
        })
    });
    let mut out = vec![0.0; entries.len()];
    g.bench_function("Tape::eval", |b| {
        b.iter(|| {
            let env = Env {
                params: black_box(&params),
                q: black_box(&q),
                qd: &[],
                t: 0.0,
            };
            tape.eval(&env, &mut out);
            black_box(&out);
        })
    });
    g.bench_function("Expr::eval", |b| {
        b.iter(|| {
            let env = Env {
                params: black_box(&params),
                q: black_box(&q),
                qd: &[],
                t: 0.0,
            };
            for (o, e) in out.iter_mut().zip(&entries) {
                *o = e.eval(&env);
            }
            black_box(&out);
        })
    });
    g.finish();
}

fn continuous(c: &mut Criterion) {
    let mut g = c.benchmark_group("continuous links");
    let modes = seed_modes::Params::default();
    g.bench_function("seed_modes linear_model_uncached (modes:3)", |b| {
        b.iter(|| seed_modes::linear_model_uncached(black_box(&modes)))
    });
    g.bench_function("seed_modes linear_model, cached", |b| {
        b.iter(|| seed_modes::linear_model(black_box(&modes)))
    });
    let ritz = seed_ritz::Params::default();
    g.bench_function("seed_ritz linear_model_uncached (ritz:5)", |b| {
        b.iter(|| seed_ritz::linear_model_uncached(black_box(&ritz)))
    });
    let el = seed_elements::Params::default();
    g.bench_function("seed_elements linear_model_uncached (elements:8)", |b| {
        b.iter(|| seed_elements::linear_model_uncached(black_box(&el)))
    });
    g.bench_function("seed_elements linear_model, cached", |b| {
        b.iter(|| seed_elements::linear_model(black_box(&el)))
    });
    let q = SVector::<f64, { seed_elements::DOF }>::zeros();
    g.bench_function("seed_elements mass_matrix (17x17)", |b| {
        b.iter(|| seed_elements::mass_matrix(black_box(&el), black_box(&q)))
    });
    g.finish();
}

/// A chain with continuous links (examples/two_link_arm.flex, 19 DOF): what building the chain
/// at new parameter values costs, and M(q) at a new pose (one floating-frame assembly) and at
/// the last one (the snapshot cache).
fn chain(c: &mut Criterion) {
    let mut g = c.benchmark_group("chain with continuous links");
    let p = two_link_arm::Params::default();
    let values = two_link_arm::parameter_values(&p);
    g.bench_function("two_link_arm Assembled::new", |b| {
        b.iter(|| {
            flexdyn::generated::Assembled::new(
                two_link_arm::SOURCE_NAME,
                two_link_arm::SOURCE,
                black_box(&values),
            )
        })
    });
    let mut q = SVector::<f64, { two_link_arm::DOF }>::zeros();
    g.bench_function("two_link_arm mass_matrix, new pose", |b| {
        b.iter(|| {
            q[0] += 1e-3;
            two_link_arm::mass_matrix(black_box(&p), black_box(&q))
        })
    });
    g.bench_function("two_link_arm mass_matrix, same pose", |b| {
        b.iter(|| two_link_arm::mass_matrix(black_box(&p), black_box(&q)))
    });
    g.finish();
}

criterion_group!(benches, mass_matrix, continuous, chain);
criterion_main!(benches);
