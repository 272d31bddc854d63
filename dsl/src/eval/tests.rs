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
