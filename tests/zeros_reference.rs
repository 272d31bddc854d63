//! Transmission zeros against a 50-digit reference (issue 10): for each case in
//! tests/zeros/reference.json — made by tests/zeros/make_reference.py with mpmath from the
//! matrices `flexdyn analyze --json` prints — every position-output pair has the zero count
//! the structure implies (2n − 2: relative degree 2, c M⁻¹ b ≠ 0) and its 10 lowest zeros
//! agree with the reference to 1e-7 relative; the runtime's own error estimate for each of
//! them is not below the actual error by more than a factor 100.

use flexdyn::runtime::linear::{Analysis, C64, SecondOrder, SisoZeros};
use serde_json::Value;

fn load(file: &str, method: Option<&str>) -> flexdyn::dsl::Model {
    let src = std::fs::read_to_string(file).expect("case file");
    let model = match flexdyn::dsl::load_str(file, &src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    };
    match method {
        Some(m) => {
            m.parse::<flexdyn::Method>()
                .and_then(|me| me.apply(&model))
                .expect("method")
                .model
        }
        None => model,
    }
}

fn analysis(model: &flexdyn::dsl::Model) -> (Analysis, Vec<String>) {
    let nm = flexdyn::pipeline::linear_model(model).expect("linear model");
    let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).expect("model");
    (Analysis::new(sys).expect("analysis"), nm.outputs)
}

fn num(v: &Value) -> f64 {
    v.as_str().expect("string").parse().expect("number")
}

fn check_case(name: &str) {
    check_outputs(name, None);
}

/// As [`check_case`], for the pairs of the named outputs only (all when None).
fn check_outputs(name: &str, only: Option<&[&str]>) {
    let all: Value =
        serde_json::from_str(include_str!("zeros/reference.json")).expect("reference json");
    let case = &all[name];
    let file = case["file"].as_str().expect("file");
    let method = case["method"].as_str();
    let (an, outputs) = analysis(&load(file, method));
    let n = an.system().dof();
    assert_eq!(n as u64, case["dof"].as_u64().expect("dof"), "{name}");
    let pairs = case["pairs"].as_array().expect("pairs");
    assert!(!pairs.is_empty(), "{name}");
    for p in pairs {
        let out = p["output"].as_str().expect("output");
        if only.is_some_and(|o| !o.contains(&out)) {
            continue;
        }
        let oi = outputs.iter().position(|o| o == out).expect("output");
        let SisoZeros::Zeros(z) = an.zeros(0, oi).expect("zeros") else {
            panic!("{name} {out}: no transfer");
        };
        let count = p["count"].as_u64().expect("count") as usize;
        assert_eq!(count, 2 * n - 2, "{name} {out}: reference count");
        assert_eq!(z.zeros.len(), count, "{name} {out}: zero count");
        assert_eq!(z.errors.len(), count, "{name} {out}: error count");
        for r in p["lowest"].as_array().expect("lowest") {
            let want = C64::new(num(&r[0]), num(&r[1]));
            let (k, got) = z
                .zeros
                .iter()
                .enumerate()
                .min_by(|a, b| (a.1 - want).norm().total_cmp(&(b.1 - want).norm()))
                .expect("a zero");
            let err = (got - want).norm() / want.norm();
            assert!(
                err <= 1e-7,
                "{name} {out}: zero {got} vs reference {want}: relative error {err:e}"
            );
            // The estimate (unstructured condition) may be pessimistic — e.g. 6e-6 for a
            // Ritz zero correct to 1e-12 — but never far below the actual error.
            let est = z.errors[k];
            assert!(
                est * 100.0 >= err,
                "{name} {out}: zero {got}: estimate {est:e} below actual {err:e}"
            );
        }
    }
}

#[test]
fn elements_8() {
    check_case("elements8");
}
/// The tip pair has c M⁻¹ b ≈ 1.2e-14 ‖c‖‖M⁻¹b‖, below the rounding of a plain solve: the
/// runtime's refined gain resolves it (relative degree 2, 64 zeros; the 64th, −3.68e10, is
/// the escaped zero of the trace identity).
#[test]
fn elements_16() {
    check_case("elements16");
}
#[test]
fn assumed_modes() {
    check_case("modes3");
    check_case("modes8");
}
#[test]
fn ritz() {
    check_case("ritz5");
}
/// Monomial shapes x²…x⁷: κ(M) = 6e10. (The 5.6e-7 once seen on a tip zero here was the
/// reference's: its b, rebuilt as M·(M⁻¹b), was 4e-11 off the unit column.)
#[test]
fn ritz_shapes() {
    check_case("ritz_shapes6");
}
/// The largest Ritz degree on the seed's arm (examples/seed_ritz.flex, ritz:20).
#[test]
fn ritz_degree_20() {
    check_case("ritz20");
}
/// The largest element count on the seed's arm (examples/seed_elements.flex,
/// elements:40): the colocated pair.
#[test]
fn elements_40_colocated() {
    check_outputs("elements40", Some(&["rotor"]));
}
/// elements:40, the non-colocated pairs: tip position with c M⁻¹ b ≈ 1e-17 ‖c‖‖M⁻¹b‖
/// (160 zeros, where a plain solve took it as 0 and returned 159), tip slope (`load_angle`)
/// with 7e-15 (which a plain solve also took as 0, and the zero dynamics' gain then
/// overflowed: "gain inf").
#[test]
fn elements_40_non_colocated() {
    check_outputs("elements40", Some(&["tip", "load_angle"]));
}
#[test]
fn lumped_uniform_chains() {
    check_case("uniform10");
}
#[test]
fn another_parameter_set_with_payload_inertia() {
    check_case("other_elements12");
}

/// The seed's arm by 24 cubic elements, undamped (the exact solution has no damping): the
/// lowest tip-position zeros agree with those of the boundary-value problem (runtime::exact,
/// certified roots; ±32.593, ±176.131 rad/s) to 1e-4 relative.
#[test]
fn elements_24_tip_zeros_near_exact() {
    let model = load("examples/seed_elements.flex", Some("elements:24"));
    let exact = flexdyn::exact_model::exact_beam(&model).expect("exact beam");
    let tip = exact.beam.tip_zeros(2).expect("exact tip zeros");
    assert!(
        (tip[0] - 32.593).abs() < 1e-3 && (tip[1] - 176.131).abs() < 1e-3,
        "{tip:?}"
    );
    let nm = flexdyn::pipeline::linear_model(&model).expect("linear model");
    let n = nm.m.nrows();
    let undamped = SecondOrder::new(
        nm.m,
        nalgebra::DMatrix::zeros(n, n),
        nm.k,
        nm.b,
        nm.cq,
        nm.cv,
    )
    .expect("model");
    let an = Analysis::new(undamped).expect("analysis");
    let oi = nm.outputs.iter().position(|o| o == "tip").expect("tip");
    let z = an.zeros(0, oi).expect("zeros");
    let z = z.zero_set().expect("transfer");
    for w in &tip {
        for sign in [-1.0, 1.0] {
            let want = sign * w;
            let got = z
                .zeros
                .iter()
                .min_by(|a, b| (*a - want).norm().total_cmp(&(*b - want).norm()))
                .expect("a zero");
            assert!(got.im == 0.0, "{got}");
            assert!(
                (got.re - want).abs() <= 1e-4 * w,
                "{got} vs exact {want}: {:?}",
                &z.errors[..12]
            );
        }
    }
}
