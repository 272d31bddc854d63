//! Grammar-rule tests: each rule accepts its forms from the spec and refuses near misses.

use super::*;

/// The whole input must match `rule`.
fn full(rule: Rule, input: &str) -> bool {
    match FlexParser::parse(rule, input) {
        Ok(mut p) => p.next().is_some_and(|p| p.as_span().end() == input.len()),
        Err(_) => false,
    }
}

#[test]
fn numbers() {
    for ok in ["1", "1.61", "7.36e10", ".5", "2.", "1e-3", "6E+2"] {
        assert!(full(Rule::number, ok), "{ok}");
    }
    for bad in ["e5", "-1", "1e", "."] {
        assert!(!full(Rule::number, bad), "{bad}");
    }
}

#[test]
fn identifiers_exclude_keywords() {
    for ok in ["l", "EI", "_x", "joint_damping", "models", "iff"] {
        assert!(full(Rule::ident, ok), "{ok}");
    }
    for bad in ["model", "if", "then", "1a", "param"] {
        assert!(!full(Rule::ident, bad), "{bad}");
    }
}

#[test]
fn units() {
    for ok in [
        "[m]",
        "[GPa]",
        "[N*m*s/rad]",
        "[kg/m^3]",
        "[1/s]",
        "[m^-2]",
        "[ N * m ]",
    ] {
        assert!(full(Rule::unit, ok), "{ok}");
    }
    for bad in ["[]", "[m*]", "[2]", "m"] {
        assert!(!full(Rule::unit, bad), "{bad}");
    }
}

#[test]
fn expressions() {
    for ok in [
        "rho * h * e * l",
        "0.005 * cr",
        "-x^2",
        "2^-1",
        "(a + b) [m]",
        "sin(2*pi*t) + max(a, b)",
        "if t < 0.2 then 8 else if t < 0.4 then -8 else 0",
        "not a < b and c >= d or e != f",
        "73.6 [GPa] * 1.04e-9 [m^4]",
        "(1 +\n 2)",
        "max(a, # a comment inside brackets\n b)",
    ] {
        assert!(full(Rule::expr, &flatten_brackets(ok)), "{ok}");
    }
    for bad in ["1 +", "* 2", "if a then b", "f(,)", "1 < 2 < 3"] {
        assert!(!full(Rule::expr, bad), "{bad}");
    }
}

#[test]
fn precedence_and_associativity() {
    let (f, d) = parse("model m\nparam a = 1 - 2 - 3 * 4 ^ 2 ^ 3\n");
    assert!(d.is_empty());
    let StmtKind::Param(_, e) = &f.statements[1].kind else {
        panic!("not a param")
    };
    // ((1 - 2) - (3 * (4 ^ (2 ^ 3))))
    let ExprKind::Binary(BinOp::Sub, l, r) = &e.kind else {
        panic!("top is not a subtraction: {e:?}")
    };
    assert!(matches!(l.kind, ExprKind::Binary(BinOp::Sub, _, _)));
    let ExprKind::Binary(BinOp::Mul, _, p) = &r.kind else {
        panic!("expected a product")
    };
    let ExprKind::Binary(BinOp::Pow, _, p2) = &p.kind else {
        panic!("expected a power")
    };
    assert!(matches!(p2.kind, ExprKind::Binary(BinOp::Pow, _, _)));
}

#[test]
fn methods() {
    for ok in [
        "lumped(joints = 3)",
        "lumped(joints = 10, layout = uniform, stiffness = local)",
        "lumped(joints at [l/8, l/2, 7*l/8])",
        "lumped(\n  joints = 2,\n  layout = midpoints\n)",
        "modes(4)",
        "ritz(degree = 5)",
        "ritz(shapes = [x^2, x^3, x^4])",
        "elements(16)",
        "rigid",
    ] {
        assert!(full(Rule::method, ok), "{ok}");
    }
    for bad in ["lumpy(3)", "modes(", "rigid()x"] {
        assert!(!full(Rule::method, bad), "{bad}");
    }
}

#[test]
fn paths() {
    for ok in [
        "motor.angle",
        "motor.angle.rate",
        "blade.tip.position",
        "blade.joint(2).deflection",
        "motor.output_torque",
    ] {
        assert!(full(Rule::path, ok), "{ok}");
    }
    for bad in ["motor.", ".angle", "blade.joint(2"] {
        assert!(!full(Rule::path, bad), "{bad}");
    }
}

#[test]
fn statements() {
    for ok in [
        "model seed_arm",
        "param l = 1.61 [m]",
        "link blade { length = l; mass = 2 }",
        "link blade {\n  length = l\n  discretize = modes(3)\n  modal_damping = [0.01, 0.02]\n}",
        "actuator motor { inertia = Ir; viscous = cr }",
        "payload load { mass = mc }",
        "chain = ground, motor, blade, load",
        "chain = ground,\n  motor, blade",
        "gravity = 9.81 [m/s^2]",
        "input torque = motor.torque",
        "output tip = blade.tip.position",
        "experiment run {\n duration = 2 [s]\n sample = 0.001 [s]\n torque = 8\n initial blade.tip.position = 0.01\n}",
    ] {
        assert!(full(Rule::statement_only, ok), "{ok}");
    }
    for bad in [
        "model",
        "param l 1.61",
        "link blade length = l",
        "chain ground, motor",
        "input = motor.torque",
        "experiment { duration = 1 }",
    ] {
        assert!(!full(Rule::statement_only, bad), "{bad}");
    }
}

#[test]
fn comments_and_separators() {
    let src = "# header\nmodel m # trailing\n\nparam a = 1; param b = 2 ;\n\n";
    let (f, d) = parse(src);
    assert!(d.is_empty(), "{d:?}");
    assert_eq!(f.statements.len(), 3);
}

#[test]
fn spans_point_at_the_text() {
    let src = "model m\nparam mass = 2 * rho\n";
    let (f, _) = parse(src);
    let StmtKind::Param(id, e) = &f.statements[1].kind else {
        panic!("not a param")
    };
    assert_eq!(&src[id.span.start..id.span.end], "mass");
    assert_eq!(&src[e.span.start..e.span.end], "2 * rho");
}

#[test]
fn every_syntax_error_is_reported() {
    let src = "model m\nparam a = 1 +\nparam b 2\nparam c = 3\nlink x { length = }\n";
    let (f, d) = parse(src);
    assert_eq!(d.len(), 3, "{d:?}");
    // The good statements still parse.
    assert_eq!(f.statements.len(), 2);
    let lines: Vec<usize> =
        d.0.iter()
            .map(|d| src[..d.span.start].matches('\n').count() + 1)
            .collect();
    assert_eq!(lines, vec![2, 3, 5]);
}

#[test]
fn deep_nesting_is_an_error_not_a_crash() {
    let deep = format!(
        "model m\nparam a = {}1{}\n",
        "(".repeat(5000),
        ")".repeat(5000)
    );
    let (_, d) = parse(&deep);
    assert!(d.has_errors());
    assert!(d.0[0].message.contains("nested"), "{:?}", d.0[0]);
    let pow = format!("model m\nparam a = {}2\n", "2^".repeat(3000));
    let (_, d) = parse(&pow);
    assert!(d.has_errors());
}

#[test]
fn long_flat_chains_are_an_error_not_a_crash() {
    for body in [
        format!("6.1{}", "+1".repeat(20_000)),
        format!("{}1", "-".repeat(20_000)),
        format!("{}(1 < 2)", "not ".repeat(100_000)),
        format!("{}1", "2*(".repeat(30)) + &")".repeat(30) + &"*2".repeat(250),
    ] {
        let src = format!("model m\nparam a = {body}\n");
        let (_, d) = parse(&src);
        assert!(d.has_errors(), "accepted {} bytes", src.len());
    }
    // Long but reasonable expressions still parse.
    let ok = format!("model m\nparam a = 1{}\n", " + 1".repeat(200));
    assert!(!parse(&ok).1.has_errors());
}
