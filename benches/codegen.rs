//! Generated code against the interpreter: M(q) of the 11-DOF uniform chain
//! (examples/uniform10.flex, 10 fictitious joints) through `flexdyn::model!`, through the
//! sym tape (`Tape::eval`, the same expressions with shared subexpressions) and through the
//! expression tree (`Expr::eval`). Target: generated well under 1 µs, the interpreter at
//! least 10× slower.

use criterion::{Criterion, criterion_group, criterion_main};
use flexdyn::dsl::sym::{Env, Expr, compile};
use flexdyn::nalgebra::SVector;
use std::hint::black_box;

flexdyn::model!("examples/uniform10.flex");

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

criterion_group!(benches, mass_matrix);
criterion_main!(benches);
