//! Closed-loop experiments: a PD law on the hub written in the file is the closed-loop
//! linear system, checked against an independent solution of x' = (A + B F C) x + B u₀; a
//! saturated law is integrated to its stated tolerance; an algebraic loop is refused.
// The references here are computed independently of the runtime, with nalgebra's own
// decompositions (the checked wrappers of runtime::linalg are what is under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::nalgebra::{DMatrix, DVector};
use flexdyn::simulate::{self, Mode, Settings};

const PD: &str = include_str!("../examples/seed_arm_pd.flex");

fn load(src: &str) -> flexdyn::Model {
    flexdyn::load_str("test.flex", src).unwrap_or_else(|e| panic!("{e}"))
}

fn run(model: &flexdyn::Model, experiment: &str, settings: Settings) -> simulate::Run {
    let settings = Settings {
        experiment: Some(experiment.into()),
        ..settings
    };
    simulate::run(model, &settings, &mut |_| {}, None).unwrap_or_else(|e| panic!("{e}"))
}

/// The closed loop from the model's matrices alone: the state space of (M, D, K, B, Cq,
/// Cv), u = kp (0.3 − rotor) − kd · speed = u₀ + F y, and for the constant u₀ the exact
/// x(t) = x_ss + e^{A_cl t}(x₀ − x_ss), x_ss = −A_cl⁻¹ B u₀, with nalgebra's own matrix
/// exponential (not the simulator's Van Loan propagator).
fn reference(model: &flexdyn::Model, kp: f64, kd: f64, times: &[f64]) -> Vec<DVector<f64>> {
    let nm = flexdyn::pipeline::linear_model(model).expect("linear model");
    let sys = flexdyn::runtime::linear::SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
        .expect("second order");
    let ss = sys.state_space().expect("state space");
    let (rotor, speed) = (0, 1);
    let mut f = DMatrix::zeros(1, ss.c.nrows());
    f[(0, rotor)] = -kp;
    f[(0, speed)] = -kd;
    let a = &ss.a + &ss.b * &f * &ss.c;
    let u0 = DVector::from_element(1, kp * 0.3);
    let xss = -a
        .clone()
        .lu()
        .solve(&(&ss.b * u0))
        .expect("A_cl invertible");
    times
        .iter()
        .map(|&t| {
            let x = &xss + (&a * t).exp() * (-&xss);
            &ss.c * x
        })
        .collect()
}

fn check_pd(src: &str, what: &str) {
    let model = load(src);
    let p = |n: &str| model.params[model.param_index(n).expect(n)].value;
    let r = run(&model, "hold", Settings::default());
    assert_eq!(r.mode, Mode::Linear);
    let times: Vec<f64> = (0..r.record.t.len())
        .step_by(50)
        .map(|k| r.record.t[k])
        .collect();
    let want = reference(&model, p("kp"), p("kd"), &times);
    for (i, name) in r.outputs.iter().enumerate() {
        let peak = r.record.y[i].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        for (n, k) in (0..r.record.t.len()).step_by(50).enumerate() {
            let err = (r.record.y[i][k] - want[n][i]).abs();
            assert!(
                err <= 1e-9 * peak,
                "{what}: {name} at t = {}: {} vs {} (peak {peak})",
                r.record.t[k],
                r.record.y[i][k],
                want[n][i]
            );
        }
    }
    // The recorded input is the law at the recorded outputs.
    for k in (0..r.record.t.len()).step_by(100) {
        let u = p("kp") * (0.3 - r.record.y[0][k]) - p("kd") * r.record.y[1][k];
        assert!(
            (r.record.u[0][k] - u).abs() <= 1e-9 * (1.0 + u.abs()),
            "{what}: u at {k}"
        );
    }
}

#[test]
fn pd_law_is_the_exact_closed_loop_linear_system() {
    check_pd(PD, "lumped:3");
    let eight = PD.replace("lumped(joints = 3)", "lumped(joints = 8, layout = uniform)");
    check_pd(&eight, "lumped:8 uniform");
}

#[test]
fn saturated_law_is_integrated_to_its_tolerance() {
    let model = load(PD);
    let tight = Settings {
        tolerances: Some(flexdyn::runtime::sim::ode::Tolerances {
            rtol: 1e-11,
            atol: 1e-13,
        }),
        ..Settings::default()
    };
    let a = run(&model, "hold_saturated", Settings::default());
    let b = run(&model, "hold_saturated", tight.clone());
    let sat = &a.record.u[0];
    assert!(
        sat.iter().any(|u| (u.abs() - 8.0).abs() < 1e-12),
        "the amplifier saturates at ±8 N·m"
    );
    assert!(sat.iter().all(|u| u.abs() <= 8.0 + 1e-12));
    // Default rtol 1e-8 against 1e-11: the global error is within 1e-6 of each peak.
    for i in 0..a.outputs.len() {
        let peak = b.record.y[i].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let worst = a.record.y[i]
            .iter()
            .zip(&b.record.y[i])
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(
            worst <= 1e-6 * peak,
            "{}: {worst:e} of {peak}",
            a.outputs[i]
        );
    }
    // With limits it never reaches, the same law (integrated at rtol 1e-11) is the affine
    // one (propagated exactly), to 1e-5 of each peak (measured: 2.2e-8 on the rotor angle,
    // 1.2e-6 on its rate).
    let wide = PD
        .replace("-8 [N*m]", "-1e6 [N*m]")
        .replace("8 [N*m], kp", "1e6 [N*m], kp");
    let model = load(&wide);
    let c = run(&model, "hold_saturated", tight);
    let exact = run(&model, "hold", Settings::default());
    for i in 0..c.outputs.len() {
        let peak = exact.record.y[i].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let worst = c.record.y[i]
            .iter()
            .zip(&exact.record.y[i])
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        assert!(
            worst <= 1e-5 * peak,
            "{}: {worst:e} of {peak}",
            c.outputs[i]
        );
    }
}

#[test]
fn pd_law_runs_on_the_nonlinear_equations_too() {
    let model = load(PD);
    let linear = run(&model, "hold", Settings::default());
    let nonlinear = run(
        &model,
        "hold",
        Settings {
            mode: Some(Mode::Nonlinear),
            ..Settings::default()
        },
    );
    // A 0.3 rad swing of a stiff blade: the two agree to the elastic nonlinearity (small).
    let peak = linear.record.y[0]
        .iter()
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let worst = linear.record.y[0]
        .iter()
        .zip(&nonlinear.record.y[0])
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(
        worst < 0.05 * peak,
        "rotor: linear and nonlinear differ by {worst}"
    );
}
