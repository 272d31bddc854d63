//! Check-stage tests: SI conversion, dimensions, resolution order, physical checks, the chain.

use crate::model::*;

const SEED: &str = include_str!("../../../examples/seed_arm.flex");

fn load(src: &str) -> Result<crate::Loaded, crate::LoadError> {
    crate::load_str("test.flex", src)
}

fn errors(src: &str) -> Vec<String> {
    match load(src) {
        Ok(_) => Vec::new(),
        Err(e) => e.diagnostics.errors().map(|d| d.message.clone()).collect(),
    }
}

fn with(old: &str, new: &str) -> String {
    assert!(SEED.contains(old), "{old}");
    SEED.replacen(old, new, 1)
}

#[test]
fn seed_arm_resolves_to_si() {
    let m = load(SEED).expect("seed arm").model;
    assert_eq!(m.name, "seed_arm");
    assert_eq!(m.dof(), 4);
    let blade = &m.links[0];
    // m_b = ρ·h·e·l = 2700·0.1·0.005·1.61 (reference-values.md)
    assert!((blade.total_mass() - 2.1735).abs() < 1e-12);
    assert!((blade.joint_damping.as_ref().map_or(0.0, |q| q.value) - 0.0128).abs() < 1e-15);
    assert!(matches!(
        blade.method,
        Discretization::Lumped {
            joints: 3,
            layout: Layout::Midpoints,
            stiffness: StiffnessRule::Seed,
            rotary_inertia: false,
            ..
        }
    ));
    assert_eq!(
        m.chain,
        vec![
            ChainItem::Actuator(0),
            ChainItem::Link(0),
            ChainItem::Payload(0)
        ]
    );
    assert_eq!(m.outputs[1].signal, Signal::TipSlope(0));
    assert_eq!(m.experiments[0].samples(), 2001);
}

#[test]
fn units_convert_to_si() {
    let src = with(
        "param EI  = 77 [N*m^2]",
        "param E = 73.6 [GPa]\nparam I = 1.04e-9 [m^4]\nparam EI = E * I\nparam a = 30 [deg]\nparam w = 500 [g]\nparam d = 16 [mm]",
    );
    let m = load(&src).expect("loads").model;
    let v = |n: &str| m.params[m.param_index(n).expect(n)].value;
    assert!((v("E") - 73.6e9).abs() < 1e-3);
    assert!((v("EI") - 76.544).abs() < 1e-9);
    assert!((v("a") - std::f64::consts::PI / 6.0).abs() < 1e-15);
    assert!((v("w") - 0.5).abs() < 1e-15);
    assert!((v("d") - 0.016).abs() < 1e-15);
}

#[test]
fn parameters_resolve_in_any_order() {
    let src = with(
        "param l   = 1.61 [m]",
        "param l = 2 * half\nparam half = quarter * 2\nparam quarter = 0.4025 [m]",
    );
    let m = load(&src).expect("loads").model;
    assert!((m.links[0].length.value - 1.61).abs() < 1e-12);
    // Evaluation order puts dependencies first.
    let pos = |n: &str| {
        let i = m.param_index(n).expect(n);
        m.param_order.iter().position(|&j| j == i).expect("ordered")
    };
    assert!(pos("quarter") < pos("half") && pos("half") < pos("l"));
}

#[test]
fn cycles_are_listed() {
    let e = errors(&with(
        "param l   = 1.61 [m]",
        "param l = a\nparam a = b\nparam b = l",
    ));
    assert_eq!(e.len(), 1, "{e:?}");
    assert!(e[0].contains("l → a → b → l"), "{e:?}");
    let e = errors(&with("param l   = 1.61 [m]", "param l = l + 1"));
    assert!(e[0].contains("l → l"), "{e:?}");
}

#[test]
fn dimensions_are_checked_per_field() {
    let e = errors(&with("    EI = EI", "    EI = mc"));
    assert_eq!(e, vec!["`EI` must have dimension N*m^2, found kg"]);
    let e = errors(&with(
        "param l   = 1.61 [m]",
        "param l   = 1.61 [m] + 2 [s]",
    ));
    assert_eq!(e, vec!["cannot add values of dimensions m and s"]);
    let e = errors(&with(
        "param l   = 1.61 [m]",
        "param l   = sin(1 [m]) * 1 [m]",
    ));
    assert!(e[0].contains("dimensionless argument"), "{e:?}");
    // Pure numbers are SI in any field, and parameters without units are SI where used.
    assert!(errors(&with("param l   = 1.61 [m]", "param l   = 1.61")).is_empty());
    assert!(
        errors(&with(
            "joint_damping = 0.005 * cr",
            "joint_damping = 0.0128"
        ))
        .is_empty()
    );
    assert!(
        errors(&with(
            "param l   = 1.61 [m]",
            "param l = sqrt(2.5921 [m^2])"
        ))
        .is_empty()
    );
}

#[test]
fn non_physical_values() {
    assert_eq!(
        errors(&with("param mc  = 6.1 [kg]", "param mc  = -6.1 [kg]")),
        vec!["payload mass cannot be negative, found -6.1"]
    );
    assert!(
        errors(&with("    length = l", "    length = 0 * l"))[0]
            .contains("length must be positive")
    );
    assert!(
        errors(&with(
            "param Ir  = 0.37568 [kg*m^2]",
            "param Ir  = -1 [kg*m^2]"
        ))[0]
            .contains("inertia")
    );
    assert!(errors(&with("joints = 3", "joints = 2.5"))[0].contains("whole number"));
    assert!(
        errors(&with("param l   = 1.61 [m]", "param l = 1 [m] / 0"))[0]
            .contains("division by zero")
    );
    assert!(
        errors(&with("param l   = 1.61 [m]", "param l = log(-1) * 1 [m]"))[0].contains("undefined")
    );
    assert!(
        errors(&with("param l   = 1.61 [m]", "param l = 1e400 [m]"))[0].contains("out of range")
    );
}

#[test]
fn bounds_name_their_limit() {
    let e = errors(&with("joints = 3", "joints = 101"));
    assert!(e[0].contains("limit of 100 joints per link"), "{e:?}");
    let e = errors(&with(
        "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
        "discretize = elements(51)",
    ));
    assert!(e[0].contains("limit of 50 elements per link"), "{e:?}");
    let e = errors(&with("sample = 0.001 [s]", "sample = 1e-7 [s]"));
    assert!(e[0].contains("limit of 10000000 samples"), "{e:?}");
}

#[test]
fn midpoints_past_six_joints_warns() {
    let l = load(&with("joints = 3", "joints = 7")).expect("a warning is not an error");
    let w: Vec<_> = l.warnings.warnings().collect();
    assert_eq!(w.len(), 1);
    assert!(w[0].help.as_deref().is_some_and(|h| h.contains("uniform")));
    assert!(
        load(&with("joints = 3", "joints = 6"))
            .expect("loads")
            .warnings
            .is_empty()
    );
    let uniform = load(&with("joints = 3", "joints = 40, layout = uniform")).expect("loads");
    assert!(uniform.warnings.is_empty());
    assert_eq!(uniform.model.dof(), 41);
}

#[test]
fn degrees_of_freedom_per_method() {
    let cases = [
        ("modes(3)", 4),
        ("ritz(degree = 5)", 5),
        ("ritz(degree = 2)", 2),
        ("ritz(degree = 5, moment_free_tip = true)", 4),
        ("ritz(moment_free_tip = false, degree = 5)", 5),
        ("ritz(shapes = [x^2, x^3])", 3),
        ("elements(4)", 9),
        ("rigid", 1),
        ("lumped(joints at [l/4, 3*l/4])", 3),
    ];
    for (m, dof) in cases {
        let src = with(
            "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
            &format!("discretize = {m}"),
        );
        let l = load(&src).unwrap_or_else(|e| panic!("{m}: {}", e.render()));
        assert_eq!(l.model.dof(), dof, "{m}");
    }
}

#[test]
fn ritz_degree_arguments() {
    let ritz = |m: &str| {
        errors(&with(
            "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
            &format!("discretize = ritz({m})"),
        ))
    };
    let src = with(
        "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
        "discretize = ritz(degree = 7, moment_free_tip = true)",
    );
    assert_eq!(
        load(&src).expect("valid").model.links[0].method,
        Discretization::RitzDegree {
            degree: 7,
            moment_free_tip: true
        }
    );
    assert_eq!(ritz("degree = 1"), ["degree must be at least 2, found 1"]);
    assert_eq!(
        ritz("degree = 2, moment_free_tip = true"),
        ["degree must be at least 3, found 2"]
    );
    assert_eq!(
        ritz("degree = 31"),
        ["degree is 31, over the limit of 30 (polynomial degree)"]
    );
    assert_eq!(
        ritz("degree = 5, moment_free_tip = yes"),
        ["`moment_free_tip` is `true` or `false`"]
    );
    assert_eq!(
        ritz("degree = 5, tip = free"),
        ["unknown argument `tip` of `ritz(degree = D, ...)`"]
    );
    assert_eq!(ritz("degree = 5, degree = 6"), ["`degree` given twice"]);
    assert_eq!(
        ritz("degree = 5, moment_free_tip = [true]"),
        ["`moment_free_tip` takes a single value"]
    );
    // Every error at once.
    assert_eq!(ritz("degree = 1, moment_free_tip = 2").len(), 2);
    assert_eq!(
        ritz("moment_free_tip = true"),
        ["`ritz` takes `degree = D` or `shapes = [...]`"]
    );
}

#[test]
fn shape_functions_are_validated() {
    let shapes = |s: &str| {
        errors(&with(
            "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
            &format!("discretize = ritz(shapes = [{s}])"),
        ))
    };
    assert!(shapes("x^2, x^3, (x/l)^4 * 1 [m^2]").is_empty());
    assert!(shapes("1 - cos(pi*x/(2*l))").is_empty());
    // Admissible although zero at the tip, and with an infinite f' on a flat argument.
    assert!(shapes("x^2 * (l - x) / 1 [m]").is_empty());
    assert!(shapes("sqrt(x^4)").is_empty());
    assert!(shapes("x^2 + 1 [m^2]")[0].contains("w(0)"));
    assert!(shapes("x^2, x * 1 [m]")[0].contains("w'(0)"));
    assert!(shapes("sin(pi*x/l)")[0].contains("w'(0)"));
}

#[test]
fn chain_rules() {
    let chain = |c: &str| errors(&with("chain = ground, motor, blade, load", c));
    assert!(chain("chain = ground, motor, blade, load").is_empty());
    assert!(chain("chain = ground, motor, load, blade")[0].contains("out of place"));
    assert!(
        chain("chain = ground, motor, blade, motor")
            .iter()
            .any(|e| e.contains("`motor` appears twice"))
    );
    assert!(
        chain("chain = ground, motor")
            .iter()
            .any(|e| e.contains("ends with an actuator"))
    );
    assert!(
        chain("chain = ground, motr, blade, load")
            .iter()
            .any(|e| e.contains("unknown name `motr` in the chain"))
    );
    // A payload may sit at the tip of any link, not only the last.
    let two = include_str!("../../../examples/two_link.flex");
    let mid = two
        .replace(
            "payload gripper",
            "payload elbow_mass { mass = 0.3 [kg] }\npayload gripper",
        )
        .replace("upper, elbow,", "upper, elbow_mass, elbow,");
    assert!(load(&mid).is_ok(), "{:?}", errors(&mid));
}

#[test]
fn outputs_valid_for_the_method() {
    let out = |p: &str| {
        errors(&with(
            "output load_angle = blade.tip.slope",
            &format!("output y = {p}"),
        ))
    };
    assert!(out("blade.joint(3).deflection").is_empty());
    assert!(out("blade.joint(3).deflection.rate").is_empty());
    assert!(out("motor.angle.rate").is_empty());
    assert!(out("blade.joint(4).deflection")[0].contains("over the limit of 3"));
    assert!(out("blade.joint(0).deflection")[0].contains("at least 1"));
    assert!(out("motor.output_torque")[0].contains("internal elasticity"));
    assert!(out("motor.speed")[0].contains("not a valid actuator path"));
    assert!(out("arm.tip.position")[0].contains("unknown name `arm`"));
}

#[test]
fn experiments_need_one_expression_per_input() {
    let e = errors(&with(
        "    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0\n",
        "",
    ));
    assert_eq!(
        e,
        vec!["experiment `bang_bang` gives no expression for input `torque`"]
    );
    let e = errors(&with(
        "    sample = 0.001 [s]",
        "    sample = 0.001 [s]\n    torq = 1",
    ));
    assert!(e[0].contains("unknown field `torq`"), "{e:?}");
    let e = errors(&with("torque = if t < 0.2", "torque = if t"));
    assert!(e[0].contains("not a comparison"), "{e:?}");
    let two = load(include_str!("../../../examples/two_link.flex")).expect("two-link");
    assert_eq!(two.model.experiments[0].inputs.len(), 2);
    let twice = with(
        "    sample = 0.001 [s]",
        "    sample = 0.001 [s]\n    initial motor.angle = 0.1\n    initial motor.angle = 0.2",
    );
    assert_eq!(
        errors(&twice),
        vec!["initial value of `motor.angle` given twice"]
    );
    let once = with(
        "    sample = 0.001 [s]",
        "    sample = 0.001 [s]\n    initial motor.angle = 0.1\n    initial motor.angle.rate = 0.2",
    );
    assert!(errors(&once).is_empty());
}

#[test]
fn method_override_replaces_flexible_links_only() {
    let two = load(include_str!("../../../examples/two_link.flex"))
        .expect("two-link")
        .model;
    let m = two.with_method(&Discretization::Modes(2));
    assert!(m.links.iter().all(|l| l.method == Discretization::Modes(2)));
    let rigid = load(&with(
        "discretize = lumped(joints = 3)\n    joint_damping = 0.005 * cr",
        "discretize = rigid",
    ))
    .expect("rigid")
    .model
    .with_method(&Discretization::Modes(2));
    assert_eq!(rigid.links[0].method, Discretization::Rigid);
}

#[test]
fn closed_loop_laws_resolve_outputs_and_inputs() {
    let pd = with(
        "output load_angle = blade.tip.slope",
        "output load_angle = blade.tip.slope\noutput speed = motor.angle.rate\noutput tip = blade.tip.position",
    );
    let law = |l: &str| with_law(&pd, l);
    // The language page's example: plain gains are SI in whatever dimension the term needs.
    assert!(errors(&law("60 * (0.3 - rotor) - 6 * speed")).is_empty());
    assert!(errors(&law("60 [N*m/rad] * (0.3 - rotor) - 6 [N*m*s/rad] * speed")).is_empty());
    assert!(errors(&law("speed / 2 + 3 [N*m/m] * tip")).is_empty());
    // A gain with a unit is checked.
    let e = errors(&law("60 [N*m] * tip"));
    assert_eq!(
        e,
        vec!["input `torque` is a torque: dimension N*m, found N*m^2"],
        "{e:?}"
    );
    let e = errors(&law("60 [N*m/rad] * (0.3 - rotor) - 6 [N*m] * speed"));
    assert!(
        e[0].starts_with("cannot subtract values of dimensions N*m and"),
        "{e:?}"
    );
    let e = errors(&law("sin(3 [1/s] * tip)"));
    assert!(e[0].contains("needs a dimensionless argument"), "{e:?}");
    // A misspelt output is suggested.
    let e = load(&law("60 * (0.3 - rotr)")).expect_err("unknown");
    let d = &e.diagnostics.0[0];
    assert_eq!(d.message, "unknown name `rotr`");
    assert_eq!(d.label, "no parameter, output or input has this name");
    assert_eq!(d.help.as_deref(), Some("did you mean `rotor`?"));
    // A parameter and an output of one name: ambiguous where a law reads it, fine elsewhere.
    let both = with(
        "param cr  = 2.56 [N*m*s/rad]",
        "param cr  = 2.56 [N*m*s/rad]\nparam rotor = 2",
    );
    assert!(errors(&both).is_empty());
    let e = errors(&with_law(&both, "60 * (0.3 - rotor)"));
    assert_eq!(e, vec!["`rotor` names both a parameter and an output"]);
    // `pi` cannot name a signal any more (a law would read the constant).
    let e = errors(&with(
        "output rotor  = motor.angle",
        "output pi = motor.angle",
    ));
    assert!(e[0].contains("`pi` is reserved"), "{e:?}");
}

/// The seed arm's bang-bang experiment with another law for `torque`.
fn with_law(src: &str, law: &str) -> String {
    let old = "torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0";
    assert!(src.contains(old));
    src.replacen(old, &format!("torque = {law}"), 1)
}

#[test]
fn inputs_reading_inputs_in_a_cycle_are_an_algebraic_loop() {
    let two = include_str!("../../../examples/two_link.flex");
    let laws = |a: &str, b: &str| {
        two.replace(
            "tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0",
            &format!("tau1 = {a}"),
        )
        .replace(
            "tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
            &format!("tau2 = {b}"),
        )
    };
    assert!(errors(&laws("if t < 0.1 then 4 else 0", "-0.5 * tau1")).is_empty());
    assert!(errors(&laws("-0.5 * tau2 - 2 * q1", "4 - 3 * tip")).is_empty());
    assert_eq!(
        errors(&laws("-0.5 * tau2 - 2 * q1", "tau1 + 1")),
        vec![
            "algebraic loop: input `tau1` depends on itself without dynamics in between: tau1 → tau2 → tau1"
        ]
    );
    assert_eq!(
        errors(&laws("tau1 / 2", "0")),
        vec![
            "algebraic loop: input `tau1` depends on itself without dynamics in between: tau1 → tau1"
        ]
    );
    // An input's dimension is N·m.
    let e = errors(&laws("0", "tau1 * 2 [s]"));
    assert_eq!(
        e,
        vec!["input `tau2` is a torque: dimension N*m, found N*m*s/rad"],
        "{e:?}"
    );
}

#[test]
fn echoes_of_a_syntax_error_are_dropped_by_category() {
    use crate::diag::Category;
    // `param EI 77` does not parse, so `EI` is unknown where the link reads it: an echo.
    // The wrong dimension of `length` is a finding of its own and stays.
    let src = with("param EI  = 77 [N*m^2]", "param EI 77 [N*m^2]")
        .replace("    length = l\n", "    length = l * 1 [kg]\n");
    let e = load(&src).expect_err("bad");
    let kinds: Vec<(Category, &str)> = e
        .diagnostics
        .0
        .iter()
        .map(|d| (d.category, d.message.as_str()))
        .collect();
    assert_eq!(kinds.len(), 2, "{kinds:?}");
    assert_eq!(kinds[0].0, Category::Syntax, "{kinds:?}");
    assert_eq!(
        kinds[1],
        (
            Category::Model,
            "`length` must have dimension m, found kg*m"
        )
    );
    // Without the syntax error the unknown name is reported, with its category.
    let src = with("    EI = EI\n", "    EI = EJ\n");
    let e = load(&src).expect_err("bad");
    let d = &e.diagnostics.0[0];
    assert_eq!(
        (d.category, d.message.as_str()),
        (Category::UnknownName, "unknown name `EJ`")
    );
    assert!(
        Category::UnknownName.may_echo_syntax_error() && !Category::Model.may_echo_syntax_error()
    );
}
