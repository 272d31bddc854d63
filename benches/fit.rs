//! Benchmark of the damping fit (issue 14: 3 modes on 10⁴ frequency points under 100 ms):
//! the seed's arm by assumed modes (rigid mode and 3 flexible modes, the rotor's friction as
//! physical damping), data from the model with ratios [0.02, 0.015, 0.03] and 1 % noise.

use criterion::{Criterion, criterion_group, criterion_main};
use flexdyn::runtime::fit::{FitOptions, FrequencyData, fit_frequency_response};
use flexdyn::runtime::linear::{SecondOrder, frequency_response};
use nalgebra::Complex;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let src = include_str!("../examples/seed_modes.flex");
    let load = |s: &str| {
        flexdyn::dsl::load_str("seed_modes.flex", s)
            .expect("model")
            .model
    };
    let model = load(src);
    let truth = load(&src.replace(
        "modal_damping = [0.01, 0.01, 0.01]",
        "modal_damping = [0.02, 0.015, 0.03]",
    ));
    let nm = flexdyn::pipeline::linear_model(&truth).expect("linear model");
    let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).expect("system");
    // A fixed pseudo-random sequence (an LCG is enough for noise in a benchmark).
    let mut state: u64 = 12345;
    let mut noise = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 0.02
    };
    let points = 10_000;
    let omega: Vec<f64> = (0..points)
        .map(|i| 8.0 * (400.0f64 / 8.0).powf(i as f64 / (points - 1) as f64))
        .collect();
    let h = omega
        .iter()
        .map(|&w| {
            frequency_response(&sys, 0, 1, w).expect("response")
                * Complex::new(1.0 + noise(), noise())
        })
        .collect();
    let data = FrequencyData { omega, h };
    let pair = flexdyn::fit::Pair {
        input: 0,
        output: 1,
    };
    let prepared = flexdyn::fit::prepare(&model, pair).expect("prepared");
    let opts = FitOptions {
        prior: prepared.prior.clone(),
        ..FitOptions::default()
    };
    let mut g = c.benchmark_group("fit");
    g.sample_size(20);
    g.bench_function(
        "3 modes, 10^4 frequency points (seed_modes, torque -> tip)",
        |b| {
            b.iter(|| {
                fit_frequency_response(black_box(&prepared.fit_model), black_box(&data), &opts)
                    .expect("fit")
                    .modes
                    .len()
            })
        },
    );
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
