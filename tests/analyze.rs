//! `analyze` end to end: independent eigenvalue computations, mass-matrix definiteness, the
//! tip-position output, the JSON schema, Bode plots and numerical failures.
// The references here are computed independently of the runtime, with nalgebra's own
// decompositions (the checked wrappers of runtime::linalg are what is under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::analyze::analyze;
use flexdyn::pipeline::linear_model;
use nalgebra::{Complex, DMatrix};
use std::process::Command;

const SEED: &str = include_str!("../examples/seed_arm.flex");

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("t.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

/// The poles of another parameter set against the eigenvalues of A built here from M, K, D
/// assembled by hand (two joints at l/4 and 3l/4, absolute part angles), through nalgebra's
/// plain Schur — a route sharing nothing with the runtime's modal, balanced pole solver.
#[test]
fn poles_agree_with_an_independent_state_matrix() {
    let (l, mb, mc, ir, ei, cr, c) = (0.9, 0.7, 0.4, 0.05, 12.0, 0.3, 0.02);
    let src = format!(
        "model other\nparam l = {l} [m]\nlink arm {{ length = l; mass = {mb} [kg]; EI = {ei} [N*m^2]\n discretize = lumped(joints = 2); joint_damping = {c} [N*m*s/rad] }}\n\
         actuator hub {{ inertia = {ir} [kg*m^2]; viscous = {cr} [N*m*s/rad] }}\npayload p {{ mass = {mc} [kg] }}\n\
         chain = ground, hub, arm, p\ninput u = hub.torque\noutput y = hub.angle\noutput tip = arm.tip.position\n"
    );
    let m = load(&src);
    let r = analyze(&m.name, "lumped:2", &linear_model(&m).expect("linear"))
        .expect("analysis")
        .0;
    let lens = [l / 4.0, l / 2.0, l / 4.0];
    let masses = [mb / 4.0, mb / 2.0, mb / 4.0];
    let mut mm = DMatrix::<f64>::zeros(3, 3);
    mm[(0, 0)] = ir;
    for k in 0..3 {
        let mut a = [0.0; 3];
        a[..k].copy_from_slice(&lens[..k]);
        a[k] = lens[k] / 2.0;
        for i in 0..3 {
            for j in 0..3 {
                mm[(i, j)] += masses[k] * a[i] * a[j];
            }
        }
    }
    for i in 0..3 {
        for j in 0..3 {
            mm[(i, j)] += mc * lens[i] * lens[j];
        }
    }
    let k = 2.0 * ei / l;
    let kk = DMatrix::from_row_slice(3, 3, &[k, -k, 0.0, -k, 2.0 * k, -k, 0.0, -k, k]);
    let dd = DMatrix::from_row_slice(3, 3, &[cr + c, -c, 0.0, -c, 2.0 * c, -c, 0.0, -c, c]);
    let minv = mm.clone().try_inverse().expect("invertible");
    let mut a = DMatrix::<f64>::zeros(6, 6);
    a.view_mut((0, 3), (3, 3))
        .copy_from(&DMatrix::identity(3, 3));
    a.view_mut((3, 0), (3, 3)).copy_from(&(-&minv * &kk));
    a.view_mut((3, 3), (3, 3)).copy_from(&(-&minv * &dd));
    let eig: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    assert_eq!(r.poles.len(), 6);
    for [re, im] in &r.poles {
        let p = Complex::new(*re, *im);
        let nearest = eig
            .iter()
            .map(|e| (e - p).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest <= 1e-8 * (1.0 + p.norm()),
            "pole {p} not among {eig:?}"
        );
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_at_random_configurations() {
    let m = load(&SEED.replace("joints = 3", "joints = 2"));
    let d = flexdyn::dsl::derive::derive(&m).expect("derive");
    let mq = d.mass_matrix();
    let p = m.param_values();
    // A fixed linear congruential sequence: reproducible "random" angles in (-π, π).
    let mut s: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * std::f64::consts::PI
    };
    for _ in 0..200 {
        let q = [next(), next(), next()];
        let env = flexdyn::dsl::sym::Env {
            params: &p,
            q: &q,
            qd: &[0.0; 3],
            t: 0.0,
        };
        let mat = DMatrix::from_fn(3, 3, |i, j| mq[i][j].eval(&env));
        assert!(
            (&mat - mat.transpose()).amax() == 0.0,
            "not symmetric at {q:?}"
        );
        assert!(
            mat.clone().cholesky().is_some(),
            "not positive definite at {q:?}: {mat}"
        );
    }
}

#[test]
fn tip_position_zeros_are_real_pairs_undamped_and_colocated_zeros_interlace() {
    let src = SEED
        .replace(
            "output load_angle = blade.tip.slope",
            "output tip = blade.tip.position",
        )
        .replace("param cr  = 2.56 [N*m*s/rad]", "param cr = 0")
        .replace("joint_damping = 0.005 * cr", "joint_damping = 0")
        .replace(
            "joints = 3",
            "joints = 8, layout = uniform, stiffness = local",
        );
    let m = load(&src);
    let r = analyze(&m.name, "lumped:8", &linear_model(&m).expect("linear"))
        .expect("analysis")
        .0;
    let tip = &r.transfer[1];
    assert_eq!(tip.zeros.len(), 2 * 9 - 2);
    for [re, im] in &tip.zeros {
        let scale = re.abs().max(1.0);
        assert!(im.abs() < 1e-6 * scale, "tip zero {re} {im:+}i is not real");
    }
    let mut pos: Vec<f64> = tip
        .zeros
        .iter()
        .filter(|z| z[0] > 0.0)
        .map(|z| z[0])
        .collect();
    let mut neg: Vec<f64> = tip
        .zeros
        .iter()
        .filter(|z| z[0] < 0.0)
        .map(|z| -z[0])
        .collect();
    pos.sort_by(f64::total_cmp);
    neg.sort_by(f64::total_cmp);
    for (a, b) in pos.iter().zip(&neg) {
        assert!((a - b).abs() < 1e-6 * a, "± pair {a} {b}");
    }
    // Colocated: undamped zeros ±iz and poles ±iω interlace, 0 < z1 < ω1 < z2 < ω2 < …
    let col = &r.transfer[0];
    let mut z: Vec<f64> = col
        .zeros
        .iter()
        .filter(|z| z[1] > 0.0)
        .map(|z| z[1])
        .collect();
    let mut w: Vec<f64> = r
        .poles
        .iter()
        .filter(|p| p[1] > 0.0)
        .map(|p| p[1])
        .collect();
    z.sort_by(f64::total_cmp);
    w.sort_by(f64::total_cmp);
    assert_eq!(z.len(), w.len());
    for i in 0..z.len() {
        assert!(z[i] < w[i], "z{i} = {} ≥ ω{i} = {}", z[i], w[i]);
        if i + 1 < z.len() {
            assert!(w[i] < z[i + 1]);
        }
    }
}

fn flexdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run flexdyn")
}

#[test]
fn json_follows_the_stable_schema() {
    let out = flexdyn(&["analyze", "examples/seed_arm.flex", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(v["model"], "seed_arm");
    assert_eq!(v["method"], "lumped:3");
    assert_eq!(v["dof"], 4);
    assert_eq!(v["coordinates"][0], "motor.angle");
    assert_eq!(v["mass"].as_array().map(Vec::len), Some(4));
    let ss = &v["state_space"];
    for k in ["A", "B", "C", "D"] {
        assert!(ss[k].is_array(), "{k}");
    }
    assert_eq!(ss["inputs"][0], "torque");
    assert_eq!(ss["outputs"][1], "load_angle");
    assert_eq!(v["poles"].as_array().map(Vec::len), Some(8));
    assert_eq!(v["modes"].as_array().map(Vec::len), Some(3));
    let t = &v["transfer"][0];
    assert_eq!(t["input"], "torque");
    assert_eq!(t["output"], "rotor");
    let den = t["denominator"].as_array().expect("denominator");
    assert_eq!(den.last().and_then(|x| x.as_f64()), Some(1.0), "monic");
    let num = t["numerator"].as_array().expect("numerator");
    assert_eq!(num.last().and_then(|x| x.as_f64()), t["gain"].as_f64());
}

#[test]
fn plots_are_written_one_per_pair() {
    let dir = std::env::temp_dir().join(format!("flexdyn-bode-{}", std::process::id()));
    let d = dir.to_str().expect("utf-8 path");
    let out = flexdyn(&["analyze", "examples/seed_arm.flex", "--plot", d]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for pair in ["torque_rotor", "torque_load_angle"] {
        let svg = std::fs::read_to_string(dir.join(format!("bode_{pair}.svg"))).expect("svg");
        assert!(
            svg.starts_with("<svg")
                && svg.contains("|G| (dB re 1 ")
                && svg.contains("phase ∠G (deg)")
        );
    }
    let leftovers = std::fs::read_dir(&dir)
        .expect("dir")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        })
        .count();
    assert_eq!(leftovers, 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn numerical_failures_exit_1_with_a_plain_message() {
    let dir = std::env::temp_dir().join(format!("flexdyn-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    // No rotor inertia and a vanishing first part: the mass matrix is singular.
    let singular = SEED
        .replace("param Ir  = 0.37568 [kg*m^2]", "param Ir = 0 [kg*m^2]")
        .replace(
            "lumped(joints = 3)",
            "lumped(joints at [1e-200 [m], 1 [m]])",
        );
    // A continuous link is linear about rest only, and rest is no equilibrium under gravity
    // (a lumped chain is analysed held there instead: tests/pose.rs).
    let gravity = include_str!("../examples/seed_elements.flex")
        .replace("chain = ground", "gravity = 9.81 [m/s^2]\nchain = ground");
    for (name, src, needle) in [
        ("singular", singular, "positive definite"),
        ("gravity", gravity, "equilibrium"),
    ] {
        let path = dir.join(format!("{name}.flex"));
        std::fs::write(&path, src).expect("write");
        let out = flexdyn(&["analyze", path.to_str().expect("path")]);
        assert_eq!(out.status.code(), Some(1), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{name}: {err}");
        assert!(out.stdout.is_empty(), "{name}: nothing printed on failure");
    }
    let out = flexdyn(&["analyze", "examples/seed_arm.flex", "--method", "lumped:0"]);
    assert_eq!(out.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn exact_method_reproduces_the_seed_frequencies_and_refuses_other_shapes() {
    let out = flexdyn(&[
        "analyze",
        "examples/seed_arm.flex",
        "--method",
        "exact",
        "--modes",
        "3",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert!(v.get("mass").is_none() && v["transfer"][0].get("numerator").is_none());
    let w: Vec<f64> = v["modes"]
        .as_array()
        .expect("modes")
        .iter()
        .filter_map(|m| m["frequency"].as_f64())
        .collect();
    // The seed's bisection (eight digits): 17.50942188, 148.36715; its printed 51.67329338
    // disagrees with its own λ2 = 4.21133013 (λ2²·sqrt(EI/ρl⁴) = 51.67319…), so ω2 is
    // checked through λ2.
    let scale = (77.0f64 / (1.35 * 1.61f64.powi(4))).sqrt();
    for (got, want) in [
        (w[0], 17.50942188),
        (w[1], 4.21133013f64.powi(2) * scale),
        (w[2], 148.36715),
    ] {
        assert!(
            (got - want).abs() < 3e-7 * want,
            "{got} vs the seed's {want}"
        );
    }
    let out = flexdyn(&["analyze", "examples/two_link.flex", "--method", "exact"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("exact solution not available for this model"),
        "{err}"
    );
    assert!(err.contains("two_link.flex:"), "{err}");
}

/// Stiff uniform chains: the lowest mode and the lowest colocated zero converge to the exact
/// solution (17.5094 rad/s, 2.89303 rad/s) instead of collapsing onto the rigid mode, which
/// the dense reduction alone does at 100 joints (its error n·ε·λ_max exceeds z1²).
#[test]
fn stiff_uniform_chains_keep_their_low_mode_and_zero() {
    let mut prev = (0.0, f64::INFINITY);
    for n in [40, 100] {
        let m = load(&SEED.replace("joints = 3", &format!("joints = {n}, layout = uniform")));
        let r = analyze(&m.name, "lumped", &linear_model(&m).expect("linear"))
            .expect("analysis")
            .0;
        assert_eq!(
            r.undamped_frequencies.iter().filter(|w| **w == 0.0).count(),
            1,
            "one rigid mode"
        );
        let w1 = r.undamped_frequencies[1];
        let z1 = r.transfer[0]
            .zeros
            .iter()
            .filter(|z| z[1] > 0.0)
            .map(|z| z[1])
            .fold(f64::INFINITY, f64::min);
        assert!(
            (w1 - 17.509426).abs() < 0.002 * 17.509426,
            "N = {n}: ω1 = {w1}"
        );
        assert!(
            (z1 - 2.893026).abs() < 0.01 * 2.893026,
            "N = {n}: z1 = {z1}"
        );
        // Converging from one side: ω1 rises to exact, z1 falls to it.
        assert!(
            w1 > prev.0 && z1 < prev.1,
            "N = {n}: {w1} {z1} after {prev:?}"
        );
        prev = (w1, z1);
    }
}

/// A gear n with n²-smaller rotor values is the same link seen through the reducer: the
/// exact poles and zeros are unchanged, and the motor-torque gain is n times larger.
#[test]
fn exact_solution_through_a_gear() {
    let geared = SEED.replace(
        "actuator motor { inertia = Ir; viscous = cr }",
        "actuator motor { inertia = Ir / 6400; viscous = cr / 6400; gear = 80 }",
    );
    let plain = flexdyn::exact_model::exact_report(&load(SEED), 3).expect("exact");
    let g = flexdyn::exact_model::exact_report(&load(&geared), 3).expect("exact");
    assert_eq!(plain.poles.len(), g.poles.len());
    for (a, b) in plain.poles.iter().zip(&g.poles) {
        assert!((a[1] - b[1]).abs() < 1e-9 * (1.0 + a[1].abs()));
    }
    assert!((g.transfer[0].gain / plain.transfer[0].gain - 80.0).abs() < 1e-9);
    // And the lumped model agrees on the gain's ratio (B scales with n).
    let lp = analyze("p", "l", &linear_model(&load(SEED)).expect("linear"))
        .expect("a")
        .0;
    let lg = analyze("g", "l", &linear_model(&load(&geared)).expect("linear"))
        .expect("a")
        .0;
    assert!((lg.transfer[0].gain / lp.transfer[0].gain - 80.0).abs() < 1e-9);
}
