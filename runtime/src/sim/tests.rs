//! Tests of the simulation stage on hand-made systems with closed-form answers.

use super::nonlinear::{self, Dry, Mechanics, NonlinearOptions};
use super::*;

/// One law of time, no switches, never constant (shared by the stage's test modules).
pub(crate) struct Law(pub(crate) fn(f64) -> f64);

impl Inputs for Law {
    fn count(&self) -> usize {
        1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        out[0] = (self.0)(t);
    }
    fn switches(&self, _: f64, _: f64) -> Vec<f64> {
        Vec::new()
    }
    fn constant_near(&self, _: f64) -> bool {
        false
    }
}

/// Piecewise-constant inputs given as (switch times, values on each piece).
struct Steps {
    times: Vec<f64>,
    values: Vec<f64>,
}

impl Inputs for Steps {
    fn count(&self) -> usize {
        1
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        let k = self.times.iter().filter(|&&s| t >= s).count();
        out[0] = self.values[k];
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        self.times
            .iter()
            .copied()
            .filter(|&s| s > t0 && s < t1)
            .collect()
    }
    fn constant_near(&self, _t: f64) -> bool {
        true
    }
}

/// A rigid rotor J θ̈ = T (+ friction), output θ and θ̇.
struct Rotor {
    j: f64,
}

impl Mechanics for Rotor {
    fn dof(&self) -> usize {
        1
    }
    fn outputs(&self) -> usize {
        2
    }
    fn mass(&self, _q: &[f64], m: &mut nalgebra::DMatrix<f64>) {
        m[(0, 0)] = self.j;
    }
    fn forces(&self, _q: &[f64], _qd: &[f64], u: &[f64], f: &mut [f64]) {
        f[0] = u[0];
    }
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        y[0] = q[0];
        y[1] = qd[0];
    }
}

fn rotor_run(torque: f64, on: f64, level: f64, duration: f64) -> Record {
    let inputs = Steps {
        times: vec![on],
        values: vec![torque, 0.0],
    };
    let grid = Grid {
        dt: 0.01,
        count: (duration / 0.01).round() as usize + 1,
    };
    nonlinear::run(
        &Rotor { j: 2.0 },
        &[Dry {
            w: vec![1.0],
            level,
        }],
        &inputs,
        &[0.0],
        &[0.0],
        grid,
        NonlinearOptions::default(),
        &mut |_| {},
        None,
    )
    .expect("runs")
}

#[test]
fn torque_below_the_friction_level_never_moves_the_rotor() {
    let rec = rotor_run(0.9, 0.5, 1.0, 1.0);
    assert!(rec.y[0].iter().all(|&x| x == 0.0));
    assert!(rec.y[1].iter().all(|&x| x == 0.0));
}

#[test]
fn slip_and_stop_follow_the_closed_form() {
    // J = 2, T = 3 for 0.5 s, a = 1: accelerates at (T − a)/J = 1 rad/s², reaches 0.5 rad/s,
    // decelerates at a/J = 0.5 rad/s² and stops at t = 1.5 s, θ = 0.125 + 0.25 = 0.375 rad.
    let rec = rotor_run(3.0, 0.5, 1.0, 3.0);
    for (k, &t) in rec.t.iter().enumerate() {
        let (theta, rate) = if t <= 0.5 {
            (0.5 * t * t, t)
        } else if t <= 1.5 {
            let s = t - 0.5;
            (0.125 + 0.5 * s - 0.25 * s * s, 0.5 - 0.5 * s)
        } else {
            (0.375, 0.0)
        };
        assert!(
            (rec.y[0][k] - theta).abs() < 1e-12,
            "t = {t}: θ = {} vs {theta}",
            rec.y[0][k]
        );
        assert!(
            (rec.y[1][k] - rate).abs() < 1e-12,
            "t = {t}: rate {} vs {rate}",
            rec.y[1][k]
        );
        if t > 1.5 {
            assert_eq!(rec.y[1][k], 0.0, "at rest exactly after the stop");
        }
    }
    let last = rec.y[0][rec.t.len() - 1];
    assert!(
        rec.y[0].iter().rev().take(100).all(|&x| x == last),
        "no creep"
    );
}

/// y' = y², y(0) = 1 blows up at t = 1: the integrator must stop with a typed error that
/// says when, not loop or panic.
struct BlowUp;

impl super::ode::System for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[0] * y[0];
    }
}

#[test]
fn a_finite_time_blow_up_is_reported_with_its_time() {
    let sys = BlowUp;
    let mut s = super::ode::radau5(&sys, 0.0, &[1.0], 2.0, Default::default(), 0.0).unwrap();
    let err = loop {
        match s.step(2.0) {
            Ok(()) if s.t() < 2.0 => continue,
            Ok(()) => panic!("integrated through the singularity"),
            Err(e) => break e,
        }
    };
    let time = match err {
        SimError::StepSizeTooSmall { time }
        | SimError::NonFiniteState { time }
        | SimError::IntegratorFailed { time, .. } => time,
        other => panic!("unexpected error {other:?}"),
    };
    assert!((time - 1.0).abs() < 1e-2, "{err:?}");
}

/// An undamped oscillator q̈ = −ω² q, ω = 100 rad/s: some 30 steps a period.
struct Fast;

impl Mechanics for Fast {
    fn dof(&self) -> usize {
        1
    }
    fn outputs(&self) -> usize {
        1
    }
    fn mass(&self, _q: &[f64], m: &mut nalgebra::DMatrix<f64>) {
        m[(0, 0)] = 1.0;
    }
    fn forces(&self, q: &[f64], _qd: &[f64], _u: &[f64], f: &mut [f64]) {
        f[0] = -1e4 * q[0];
    }
    fn output(&self, q: &[f64], _qd: &[f64], y: &mut [f64]) {
        y[0] = q[0];
    }
}

#[test]
fn a_spent_step_budget_stops_the_run_and_says_how_far_it_got() {
    // 160 periods over 10 s, sampled each second (11 samples): thousands of steps, so a
    // budget of 100 beyond the samples (111) is spent early in the run.
    let inputs = Steps {
        times: vec![],
        values: vec![0.0],
    };
    let options = NonlinearOptions {
        max_steps: 100,
        ..NonlinearOptions::default()
    };
    let err = nonlinear::run(
        &Fast,
        &[],
        &inputs,
        &[1.0],
        &[0.0],
        Grid { dt: 1.0, count: 11 },
        options,
        &mut |_| {},
        None,
    )
    .expect_err("the budget stops the run");
    match &err {
        SimError::Stopped {
            steps, time, end, ..
        } => {
            assert_eq!(*steps, 111);
            assert!(*time > 0.0 && *time < 2.0, "{err}");
            assert_eq!(*end, 10.0);
        }
        other => panic!("unexpected error {other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.starts_with("stopped after 111 steps at t = "), "{msg}");
    assert!(
        msg.contains("of 10 s: the step budget of 111 steps"),
        "{msg}"
    );
}

/// q̈ = q̇², q̇(0) = 1: q̇ = 1/(1 − t) blows up at t = 1.
struct Runaway;

impl Mechanics for Runaway {
    fn dof(&self) -> usize {
        1
    }
    fn outputs(&self) -> usize {
        1
    }
    fn mass(&self, _q: &[f64], m: &mut nalgebra::DMatrix<f64>) {
        m[(0, 0)] = 1.0;
    }
    fn forces(&self, _q: &[f64], qd: &[f64], _u: &[f64], f: &mut [f64]) {
        f[0] = qd[0] * qd[0];
    }
    fn output(&self, q: &[f64], _qd: &[f64], y: &mut [f64]) {
        y[0] = q[0];
    }
}

#[test]
fn a_blow_up_stops_the_default_integrator_soon_with_its_time() {
    // Sampled at 0.5 s, so the steps near t = 1 are the integrator's own choice.
    let inputs = Steps {
        times: vec![],
        values: vec![0.0],
    };
    let err = nonlinear::run(
        &Runaway,
        &[],
        &inputs,
        &[0.0],
        &[1.0],
        Grid { dt: 0.5, count: 5 },
        NonlinearOptions::default(),
        &mut |_| {},
        None,
    )
    .expect_err("no solution past t = 1");
    match &err {
        SimError::Stopped { steps, time, .. } => {
            assert!((time - 1.0).abs() < 1e-3, "{err}");
            // Giving up is quick: the step size halves to rounding in some tens of tries
            // per step, not millions of steps.
            assert!(*steps < 5_000, "{err}");
        }
        other => panic!("unexpected error {other:?}"),
    }
}

#[test]
fn relative_tolerances_keep_the_default_ratio_and_their_range() {
    use super::ode::Tolerances;
    let t = Tolerances::relative(1e-5).expect("in range");
    assert_eq!(t.rtol, 1e-5);
    assert!((t.atol - 1e-7).abs() <= 1e-22, "{}", t.atol);
    assert!(Tolerances::relative(1e-12).is_some() && Tolerances::relative(1e-2).is_some());
    for bad in [0.0, -1e-6, 0.5, 1e-13, f64::NAN, f64::INFINITY] {
        assert!(Tolerances::relative(bad).is_none(), "{bad}");
    }
}
