//! Timing of the full analysis (run: `cargo test --release -- --ignored --nocapture bench`).

use std::time::{Duration, Instant};

use super::models::{beam, uniform_chain};
use crate::linear::*;

/// Poles, modes, natural frequencies, colocated and non-colocated zeros, both transfer
/// functions (when their coefficients fit in f64). Returns (elapsed, TF outcome).
fn full(sys: &SecondOrder) -> (Duration, String) {
    let t0 = Instant::now();
    let an = Analysis::new(sys.clone()).expect("analysis");
    let mut outcome = String::new();
    for out in [0, 1] {
        let z = an.zeros(0, out).expect("zeros");
        match TransferFunction::from_poles_zeros(an.poles(), &z) {
            Ok(tf) => {
                outcome += &format!(
                    "out {out}: deg {} / {}; ",
                    tf.numerator.degree(),
                    tf.denominator.degree()
                )
            }
            Err(e) => outcome += &format!("out {out}: {e}; "),
        }
    }
    (t0.elapsed(), outcome)
}

fn report(name: &str, sys: &SecondOrder) {
    let runs = 7;
    let mut times: Vec<Duration> = Vec::new();
    let mut outcome = String::new();
    for _ in 0..runs {
        let (t, o) = full(sys);
        times.push(t);
        outcome = o;
    }
    times.sort();
    println!(
        "{name}: {} states, median {:.3} ms, min {:.3} ms, max {:.3} ms; {outcome}",
        2 * sys.dof(),
        times[runs / 2].as_secs_f64() * 1e3,
        times[0].as_secs_f64() * 1e3,
        times[runs - 1].as_secs_f64() * 1e3,
    );
}

#[test]
#[ignore = "benchmark; run in release with --ignored --nocapture"]
fn bench_full_analysis() {
    report("beam N=6", &beam(6, true));
    report("uniform chain, 101 parts", &uniform_chain(101, true));
}

#[test]
#[ignore = "benchmark; run in release with --ignored --nocapture"]
fn bench_parts() {
    use crate::linear::poles::*;
    let sys = uniform_chain(101, true);
    let t = Instant::now();
    let modal = modal_analysis(&sys).unwrap();
    println!("modal {:?}", t.elapsed());
    let dm = damping_in_modes(&modal, sys.d());
    let t = Instant::now();
    let mut p = poles_from_modal(&modal, &dm, false).unwrap();
    println!("schur {:?}", t.elapsed());
    let t = Instant::now();
    polish_poles(sys.m(), sys.d(), sys.k(), &mut p);
    println!("polish {:?}", t.elapsed());
    let an = Analysis::new(sys.clone()).unwrap();
    for out in [0, 1] {
        let t = Instant::now();
        an.zeros(0, out).unwrap();
        println!("zeros {out} {:?}", t.elapsed());
    }
}
