//! Numeric extremes end to end (issue 11, items 1, 7, 8): parameter values at the edge of
//! double precision and inputs with poles give a clear failure (exit 1) or finite numbers
//! (exit 0), never a panic (exit 101) and never ∞, NaN or `null` printed as a result.

use std::process::Command;

/// Runs `flexdyn VERB model ARGS…` on `text`; (exit code, stdout, stderr).
fn run(verb: &str, text: &str, args: &[&str]) -> (i32, String, String) {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (verb, text, args).hash(&mut h);
    let dir = std::env::temp_dir().join(format!(
        "flexdyn-extremes-{}-{:x}",
        std::process::id(),
        h.finish()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("m.flex");
    std::fs::write(&file, text).expect("write model");
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .arg(verb)
        .arg(&file)
        .args(args)
        .output()
        .expect("flexdyn runs");
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Words of the output that spell a non-finite number.
fn non_finite(text: &str) -> Vec<String> {
    text.split(|c: char| !(c.is_ascii_alphanumeric()))
        .filter(|w| {
            matches!(
                *w,
                "inf" | "infi" | "Inf" | "NaN" | "nan" | "null" | "infinity"
            )
        })
        .map(str::to_string)
        .collect()
}

fn edit(example: &str, from: &str, to: &str) -> String {
    assert!(example.contains(from), "{from}");
    example.replace(from, to)
}

const MODES: &str = include_str!("../examples/seed_modes.flex");
const RITZ: &str = include_str!("../examples/seed_ritz.flex");
const ARM: &str = include_str!("../examples/seed_arm.flex");

/// Exit 1 with a message containing `why`, nothing on stdout that looks like a result.
fn fails_numerically(verb: &str, text: &str, args: &[&str], why: &str) {
    let (code, out, err) = run(verb, text, args);
    assert_eq!(code, 1, "{verb} {args:?}: exit {code}\n{err}");
    assert!(err.contains(why), "{verb}: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(non_finite(&out).is_empty(), "{out}");
}

/// Exit 0 and every printed number finite.
fn finite_result(verb: &str, text: &str, args: &[&str]) -> String {
    let (code, out, err) = run(verb, text, args);
    assert_eq!(code, 0, "{verb} {args:?}: exit {code}\n{err}");
    assert!(
        non_finite(&out).is_empty(),
        "{verb} {args:?}: {:?}",
        non_finite(&out)
    );
    out
}

#[test]
fn a_stiffness_that_underflows_against_the_inertia_is_a_clear_error() {
    // l = 1e6 m and EI = 1e-300 N·m²: ω² = 1.8e-322 rad²/s² (subnormal). This panicked in
    // nalgebra ("symmetric tridiagonal decomposition of an empty matrix"), then printed
    // poles that were rounding noise.
    let text = edit(MODES, "param l   = 1.61 [m]", "param l   = 1e6 [m]");
    let text = edit(
        &text,
        "param EI  = 77 [N*m^2]",
        "param EI  = 1e-300 [N*m^2]",
    );
    for verb in ["analyze", "simulate"] {
        fails_numerically(verb, &text, &[], "natural frequency underflows");
    }
}

#[test]
fn one_extreme_parameter_at_a_time_gives_finite_numbers() {
    // Each alone is representable: the analysis and the run are finite.
    let long = edit(MODES, "param l   = 1.61 [m]", "param l   = 1e6 [m]");
    let soft = edit(
        MODES,
        "param EI  = 77 [N*m^2]",
        "param EI  = 1e-300 [N*m^2]",
    );
    let ritz = edit(RITZ, "param l   = 1.61 [m]", "param l   = 1e9 [m]");
    for text in [&long, &soft, &ritz] {
        finite_result("analyze", text, &[]);
        finite_result("simulate", text, &[]);
    }
}

#[test]
fn a_stiffness_that_overflows_fails_but_the_exact_solution_is_finite() {
    // l = 1e-9 m, EI = 1e300 N·m²: the modal stiffness I_T·ω² (1e336) overflows, an error;
    // the exact solution works with ω = λ²·√(EI/ρ)/l² (1e163 … 1e169 rad/s), finite. It
    // printed `inf` frequencies and `null` imaginary parts.
    let text = edit(MODES, "param l   = 1.61 [m]", "param l   = 1e-9 [m]");
    let text = edit(&text, "param EI  = 77 [N*m^2]", "param EI  = 1e300 [N*m^2]");
    fails_numerically("analyze", &text, &[], "non-finite entry in the stiffness");
    let out = finite_result("analyze", &text, &["--method", "exact"]);
    assert!(out.contains("e16"), "{out}");
    finite_result("analyze", &text, &["--method", "exact", "--json"]);
}

#[test]
fn a_huge_joint_damping_gives_finite_poles_and_zeros() {
    // joint_damping = 1e300 N·m·s/rad: overdamped poles near −1e302 (they printed as −inf,
    // (d/2)² overflowing), zeros with finite error estimates (they were `null` in JSON).
    let text = edit(
        ARM,
        "joint_damping = 0.005 * cr      # the seed prints \"c = 0.005c\": c = 0.005·c_r",
        "joint_damping = 1e300 [N*m*s/rad]",
    );
    let out = finite_result("analyze", &text, &[]);
    assert!(out.contains("e302"), "{out}");
    finite_result("analyze", &text, &["--json"]);
    finite_result("simulate", &text, &[]);
}

fn with_torque(law: &str) -> String {
    edit(
        ARM,
        "    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0",
        &format!("    torque = {law}"),
    )
}

#[test]
fn inputs_with_poles_fail_with_the_time_of_the_pole() {
    // They wrote `inf` into the CSV (1/(t − 1), log t, t⁻²) or were integrated straight
    // through their poles (tan).
    for (law, at) in [
        ("1 [N*m*s]/(t - 1 [s])", "t = 1 s"),
        ("log(t/1 [s])", "t = 0 s"),
        ("(t/1 [s])^(-2)", "t = 0 s"),
        ("tan(pi*t/0.5 [s])", "t = 0.25"),
    ] {
        fails_numerically("simulate", &with_torque(law), &[], at);
        // The nonlinear integrator locates them the same way before it starts.
        fails_numerically("simulate", &with_torque(law), &["--nonlinear"], at);
        // And the message names the input as the file does.
        fails_numerically("simulate", &with_torque(law), &[], "input `torque`");
    }
}

#[test]
fn a_smooth_input_crossing_zero_at_every_sample_is_followed() {
    // sin(2π·500 Hz·t) sampled every 1 ms is 0 at every sample: the input's scale came out
    // ~1e-13 and the run failed ("input cannot be followed … near t = 3e-10 s").
    let out = finite_result("simulate", &with_torque("sin(2*pi*500 [Hz]*t)"), &[]);
    assert!(out.contains("2001 samples"), "{out}");
}
