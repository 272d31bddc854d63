//! Tests of the experiment-expression evaluator and its switch location.

use super::TimeFn;

const BASE: &str = "model m
param n = 80
param f0 = 5 [Hz]
link b { length = 1 [m]; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = lumped(joints = 1) }
actuator a { inertia = 1 [kg*m^2] }
chain = ground, a, b
input torque = a.torque
output y = a.angle
";

fn compile(expr: &str) -> TimeFn {
    let src = format!(
        "{BASE}experiment e {{\n duration = 2 [s]\n sample = 0.001 [s]\n torque = {expr}\n}}\n"
    );
    let loaded = match crate::load_str("t.flex", &src) {
        Ok(l) => l,
        Err(e) => panic!("{}", e.render()),
    };
    let m = &loaded.model;
    TimeFn::compile(m, &m.experiments[0].inputs[0]).expect("compiles")
}

#[test]
fn bang_bang_values_and_exact_switches() {
    let f = compile("if t < 0.2 then 8 else if t < 0.4 then -8 else 0");
    assert_eq!(f.eval(0.1), 8.0);
    assert_eq!(f.eval(0.3), -8.0);
    assert_eq!(f.eval(0.5), 0.0);
    assert_eq!(f.eval(0.2), -8.0);
    assert_eq!(f.switches(0.0, 2.0), vec![0.2, 0.4]);
    assert!(f.constant_near(0.1) && f.constant_near(0.3) && f.constant_near(1.0));
}

#[test]
fn units_and_parameters_are_si() {
    let f = compile("if t < 50 [ms] then 20 [N*m] / n else 0");
    assert_eq!(f.eval(0.0), 0.25);
    assert_eq!(f.eval(0.06), 0.0);
    assert_eq!(f.switches(0.0, 2.0), vec![0.05]);
    let g = compile("sin(2 * pi * f0 * t)");
    assert!((g.eval(0.05) - 1.0).abs() < 1e-15);
    assert!(g.switches(0.0, 2.0).is_empty());
    assert!(!g.constant_near(0.3));
}

#[test]
fn sign_switches_at_every_zero_to_full_precision() {
    let f = compile("sign(sin(2 * pi * f0 * t))");
    let s = f.switches(0.0, 2.0);
    // sin(20π) rounds to −2.4e-15, not 0: the last computed zero is an ulp before t = 2,
    // which counts as the end of the window.
    assert_eq!(s.len(), 19, "{s:?}");
    for (k, t) in s.iter().enumerate() {
        let exact = (k + 1) as f64 / 10.0;
        assert!((t - exact).abs() < 8e-16, "switch {k}: {t} vs {exact}");
        // The state differs within an ulp of the returned time.
        assert_ne!(f.eval(t.next_down()), f.eval(t.next_up()));
    }
    assert!(f.constant_near(0.05));
}

#[test]
fn kinks_of_abs_min_max_are_switches() {
    let f = compile("abs(t - 1) * 1 [N*m/s]");
    assert_eq!(f.switches(0.0, 2.0), vec![1.0]);
    assert!(!f.constant_near(0.5));
    let g = compile("min(t, 0.5 [s]) * 1 [N*m/s] + max(0, 1 - t / 1.5 [s])");
    let s = g.switches(0.0, 2.0);
    assert_eq!(s.len(), 2, "{s:?}");
    assert_eq!(s[0], 0.5);
    assert!((s[1] - 1.5).abs() <= 2.0 * f64::EPSILON * 1.5);
    // Past both kinks the expression is constant.
    assert!(g.constant_near(1.8));
    assert!(!g.constant_near(0.3));
}

#[test]
fn a_narrow_pulse_inside_one_bracket_is_found() {
    // Two zeros of one switching function 2 µs apart (the brackets are 122 µs wide).
    let f = compile("if abs(t - 1.3 [s]) < 1e-6 [s] then 1 else 0");
    let s = f.switches(0.0, 2.0);
    assert_eq!(s.len(), 3, "{s:?}"); // the pulse's two edges and the kink of abs
    assert!((s[0] - (1.3 - 1e-6)).abs() < 1e-15);
    assert!((s[2] - (1.3 + 1e-6)).abs() < 1e-15);
    assert_eq!(f.eval(1.3), 1.0);
    assert_eq!(f.eval(1.31), 0.0);
}

#[test]
fn logic_and_undefined_branches() {
    let f = compile("if t > 0.5 and not (t >= 1.5) then 2 else 0");
    let s = f.switches(0.0, 2.0);
    assert_eq!(s.len(), 2, "{s:?}");
    // `t > 0.5` changes at the float after 0.5; g = t − 0.5 is already 0 at 0.5.
    assert!(s[0] == 0.5 || s[0] == 0.5f64.next_up());
    assert_eq!(s[1], 1.5);
    assert_eq!(f.eval(1.0), 2.0);
    // sqrt of a negative number in the branch not taken is never evaluated for the value.
    let g = compile("if t < 1 then 0 else sqrt((t - 1 [s]) / 1 [s])");
    assert_eq!(g.eval(0.5), 0.0);
    assert_eq!(g.eval(2.0), 1.0);
    assert!(g.switches(0.0, 2.0).contains(&1.0));
}

#[test]
fn expressions_without_t_do_not_switch() {
    let f = compile("if n > 10 then 1 else 0");
    assert!(f.switches(0.0, 2.0).is_empty());
    assert_eq!(f.eval(0.3), 1.0);
    assert!(f.constant_near(0.3));
}

// ---------------------------------------------------------------------------------------
// Input laws: closed loop (outputs by name) and inputs reading inputs.

use super::{EvalError, InputLaws};

const TWO: &str = include_str!("../../../examples/two_link.flex");

/// The two-link robot with its experiment's two laws replaced. Outputs: q1, q2, tip, bend.
fn two_link(tau1: &str, tau2: &str) -> crate::Loaded {
    let src = TWO
        .replace(
            "tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0",
            &format!("tau1 = {tau1}"),
        )
        .replace(
            "tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
            &format!("tau2 = {tau2}"),
        );
    match crate::load_str("two.flex", &src) {
        Ok(l) => l,
        Err(e) => panic!("{}", e.render()),
    }
}

fn compile_laws(l: &crate::Loaded) -> InputLaws {
    InputLaws::compile(&l.model, &l.model.experiments[0]).expect("compiles")
}

#[test]
fn a_pd_law_reads_the_outputs() {
    let src = format!(
        "{BASE}output speed = a.angle.rate\nexperiment e {{\n duration = 1 [s]\n sample = 0.01 [s]\n torque = 60 * (0.3 - y) - 6 * speed\n}}\n"
    );
    let l = crate::load_str("pd.flex", &src).unwrap_or_else(|e| panic!("{}", e.render()));
    let laws = compile_laws(&l);
    assert_eq!((laws.count(), laws.output_count()), (1, 2));
    assert!(laws.reads_outputs());
    let mut u = [0.0];
    // y = [angle, rate]: 60·(0.3 − 0.1) − 6·0.5 = 9
    laws.eval(0.7, &[0.1, 0.5], &mut u);
    assert!((u[0] - 9.0).abs() < 1e-13, "{u:?}");
    assert!(!laws.constant_near(0.5));
    assert!(laws.switches(0.0, 1.0).is_empty());
    let a = laws.affine().expect("a PD law is affine");
    assert!((a.u0[0].eval(0.3) - 18.0).abs() < 1e-13);
    assert_eq!(a.f, vec![vec![-60.0, -6.0]]);
    // The old time-only compiler refuses it with a typed error, not a panic.
    assert!(matches!(
        TimeFn::compile(&l.model, &l.model.experiments[0].inputs[0]),
        Err(EvalError::UnknownName { .. })
    ));
}

#[test]
fn an_input_reading_an_input_is_evaluated_after_it() {
    // tau1 (index 0) reads tau2 (index 1): the order is not the file's.
    let l = two_link(
        "-0.5 * tau2 - 2 * q1",
        "(if t < 0.1 then 4 else 0) + 0.3 * tip",
    );
    let laws = compile_laws(&l);
    let y = [0.25, -1.0, 0.5, 7.0]; // q1, q2, tip, bend
    let mut u = [f64::NAN; 2];
    laws.eval(0.05, &y, &mut u);
    // tau2 = 4 + 0.15 = 4.15; tau1 = −2.075 − 0.5 = −2.575
    assert!((u[1] - 4.15).abs() < 1e-14, "{u:?}");
    assert!((u[0] + 2.575).abs() < 1e-14, "{u:?}");
    laws.eval(0.5, &y, &mut u);
    assert!(
        (u[1] - 0.15).abs() < 1e-14 && (u[0] + 0.575).abs() < 1e-14,
        "{u:?}"
    );
    // The step of tau2 is also a switch of tau1 (substituted), reported once.
    assert_eq!(laws.switches(0.0, 1.5), vec![0.1]);
    let a = laws.affine().expect("affine");
    assert_eq!(a.f[1], vec![0.0, 0.0, 0.3, 0.0]);
    assert_eq!(a.f[0], vec![-2.0, 0.0, -0.15, 0.0]);
    assert_eq!((a.u0[0].eval(0.05), a.u0[1].eval(0.05)), (-2.0, 4.0));
    assert_eq!((a.u0[0].eval(0.2), a.u0[1].eval(0.2)), (0.0, 0.0));
    assert_eq!(a.u0[0].switches(0.0, 1.5), vec![0.1]);
}

#[test]
fn open_loop_laws_that_read_inputs() {
    let l = two_link("if t < 0.1 then 4 else 0", "-0.5 * tau1");
    let laws = compile_laws(&l);
    assert!(!laws.reads_outputs());
    let mut u = [0.0; 2];
    laws.eval(0.05, &[], &mut u);
    assert_eq!(u, [4.0, -2.0]);
    assert!(laws.constant_near(0.05) && laws.constant_near(0.5));
    assert_eq!(laws.switches(0.0, 1.5), vec![0.1]);
    let a = laws.affine().expect("open loop is affine");
    assert_eq!(a.f, vec![vec![0.0; 4]; 2]);
    let ramp = two_link("if t < 0.1 then 4 else 0", "tau1 + 2 [N*m/s] * t");
    assert!(!compile_laws(&ramp).constant_near(0.5));
}

#[test]
fn affine_only_with_constant_gains() {
    let affine = |law: &str| {
        compile_laws(&two_link(law, "0"))
            .affine()
            .map(|a| a.f[0].clone())
    };
    // Constant factors, quotients, negation, and a parameter-free constant product.
    assert_eq!(
        affine("-(2 * 3 * q1) + tip / 4 - 0.5 * (q2 - tip)"),
        Some(vec![-6.0, -0.5, 0.75, 0.0])
    );
    assert_eq!(
        affine("sin(2 * pi * t / 0.3 [s]) - bend"),
        Some(vec![0.0, 0.0, 0.0, -1.0])
    );
    for law in [
        "60 * sign(0.3 - q1)",             // an output inside a function
        "min(8, 60 * q1)",                 // a saturation
        "if q1 > 0.1 then 1 else 0",       // inside a condition
        "2 [N*m/s] * t * q1",              // multiplied by t
        "q1 * q2",                         // by another output
        "(if t < 1 then 60 else 30) * q1", // a gain scheduled in time
        "q1 / (1 + q2)",                   // divided by an output
        "q1 ^ 2",
    ] {
        assert_eq!(affine(law), None, "{law}");
    }
    // One non-affine law makes the whole set non-affine, also through an input read.
    assert!(
        compile_laws(&two_link("0", "min(8, 60 * q1)"))
            .affine()
            .is_none()
    );
    assert!(
        compile_laws(&two_link("2 * tau2", "min(8, 60 * q1)"))
            .affine()
            .is_none()
    );
    assert!(
        compile_laws(&two_link("min(8, 2 * tau2)", "60 * q1"))
            .affine()
            .is_none()
    );
}

#[test]
fn state_dependent_switches_are_not_located_in_time() {
    let l = two_link(
        "if q1 > 0.1 then 1 else 0",
        "if t < 0.5 then 60 * q1 else 0",
    );
    let laws = compile_laws(&l);
    // Only the time condition of tau2 is a switch; q1 > 0.1 depends on the state.
    assert_eq!(laws.switches(0.0, 1.5), vec![0.5]);
    let mut u = [0.0; 2];
    laws.eval(0.2, &[0.2, 0.0, 0.0, 0.0], &mut u);
    assert_eq!(u, [1.0, 12.0]);
    laws.eval(0.7, &[0.05, 0.0, 0.0, 0.0], &mut u);
    assert_eq!(u, [0.0, 0.0]);
}

#[test]
fn compile_refuses_a_loop_the_checker_did_not_see() {
    let l = two_link("if t < 0.1 then 4 else 0", "-0.5 * tau1");
    let mut exp = l.model.experiments[0].clone();
    exp.inputs[0] = exp.inputs[1].clone(); // tau1 = -0.5 * tau1
    match InputLaws::compile(&l.model, &exp) {
        Err(e @ EvalError::AlgebraicLoop { .. }) => {
            assert_eq!(e.to_string(), "algebraic loop: tau1 → tau1")
        }
        other => panic!("{other:?}"),
    }
    exp.inputs.pop();
    assert!(matches!(
        InputLaws::compile(&l.model, &exp),
        Err(EvalError::InputCount {
            expected: 2,
            found: 1
        })
    ));
}

/// The input-pole scan is skipped only for laws that cannot have a pole or a NaN: each
/// law below is judged by the operations it uses, and each refused one does have a
/// non-finite value somewhere on a finite time axis.
#[test]
fn pole_free_laws_are_the_ones_without_singular_operations() {
    for law in [
        "if t < 0.2 then 8 else if t < 0.4 then -8 else 0",
        "20 [N*m] / n * sin(2*pi*f0*t)",
        "(t/1 [s])^3 - abs(t/1 [s] - 1) + max(t/1 [s], 0.5)",
        "tanh(t/1 [s]) * sign(cos(t/1 [s]))",
    ] {
        assert!(compile(law).pole_free(), "{law}");
    }
    for (law, t) in [
        ("1/(t/1 [s] - 1)", 1.0),
        ("log(t/1 [s])", 0.0),
        ("(t/1 [s])^(-2)", 0.0),
        ("tan(pi*t/0.5 [s])", 0.25),
        ("sqrt(t/1 [s] - 1)", 0.5),
        ("exp(1000*t/1 [s])", 1.0),
    ] {
        let f = compile(law);
        assert!(!f.pole_free(), "{law}");
        let v = f.eval(t);
        assert!(!v.is_finite() || v.abs() > 1e15, "{law} at {t}: {v}");
    }
}
