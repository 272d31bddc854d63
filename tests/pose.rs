//! `--at` and gravity: the static equilibrium at a pose and the linearisation there, against
//! closed forms (the rigid double pendulum) and against matrices assembled here by numerical
//! differentiation of the chain's energies, computed from the positions of its masses.
// The references use nalgebra's own decompositions (the checked wrappers are under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::dsl::sym::{Env, Expr};
use flexdyn::pose::{Pose, linear_model_at, linear_model_posed};
use nalgebra::DMatrix;
use std::process::Command;

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("t.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

const G: f64 = 9.81;
const RIGID: [f64; 6] = [0.7, 0.5, 1.3, 0.6, 0.04, 0.01]; // l1, l2, m1, m2, Ir1, Ir2

fn double_pendulum() -> flexdyn::dsl::Model {
    let [l1, l2, m1, m2, ir1, ir2] = RIGID;
    load(&format!(
        "model pendulum\n\
         link upper {{ length = {l1} [m]; mass = {m1} [kg]; discretize = rigid }}\n\
         link fore {{ length = {l2} [m]; mass = {m2} [kg]; discretize = rigid }}\n\
         actuator shoulder {{ inertia = {ir1} [kg*m^2] }}\n\
         actuator elbow {{ inertia = {ir2} [kg*m^2] }}\n\
         chain = ground, shoulder, upper, elbow, fore\n\
         gravity = {G} [m/s^2]\n\
         input t1 = shoulder.torque\ninput t2 = elbow.torque\n\
         output a1 = shoulder.angle\noutput a2 = elbow.angle\n"
    ))
}

/// Hanging straight down, the rigid double pendulum (uniform rods, rotors on the joints,
/// absolute angles) has M = [[m1l1²/3 + m2l1² + Ir1, m2l1l2/2], [·, m2l2²/3 + Ir2]] and
/// gravity's stiffness diag(g(m1l1/2 + m2l1), g m2l2/2): its two frequencies are the roots of
/// det(K − ω²M) = 0, a quadratic in ω². No torque holds it.
#[test]
fn hanging_double_pendulum_has_the_textbook_frequencies_and_no_holding_torque() {
    let [l1, l2, m1, m2, ir1, ir2] = RIGID;
    let model = double_pendulum();
    let pose = Pose::parse("shoulder = -90 [deg]", &model).expect("pose");
    let (nm, op) = linear_model_at(&model, &pose).expect("equilibrium");
    for (name, t) in &op.holding {
        assert!(t.abs() < 1e-9, "holding torque {name} = {t}");
    }
    let (a, b, c) = (
        m1 * l1 * l1 / 3.0 + m2 * l1 * l1 + ir1,
        m2 * l2 * l2 / 3.0 + ir2,
        m2 * l1 * l2 / 2.0,
    );
    let (k1, k2) = (G * (m1 * l1 / 2.0 + m2 * l1), G * m2 * l2 / 2.0);
    // (k1 − λa)(k2 − λb) − λ²c² = 0.
    let (qa, qb, qc) = (a * b - c * c, -(k1 * b + k2 * a), k1 * k2);
    let disc = (qb * qb - 4.0 * qa * qc).sqrt();
    let mut expected = [(-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa)].map(f64::sqrt);
    expected.sort_by(f64::total_cmp);
    let r = flexdyn::analyze::analyze(&model.name, "rigid", &nm)
        .expect("analysis")
        .0;
    assert_eq!(r.undamped_frequencies.len(), 2);
    for (w, e) in r.undamped_frequencies.iter().zip(expected) {
        assert!((w - e).abs() <= 1e-10 * e, "ω = {w}, closed form {e}");
    }
    // The mass matrix itself, entry by entry.
    let want = DMatrix::from_row_slice(2, 2, &[a, c, c, b]);
    assert!((&nm.m - &want).amax() <= 1e-12 * a, "{} vs {want}", nm.m);
}

/// Held horizontal at rest (no `--at`: the rest pose's equilibrium), the shoulder carries the
/// whole arm and the elbow the forearm: τ₁ = g(m1l1/2 + m2(l1 + l2/2)), τ₂ = g m2l2/2. Rigid
/// links do not deflect, so this is exact.
#[test]
fn held_horizontal_the_holding_torques_are_the_weights_moments() {
    let [l1, l2, m1, m2, _, _] = RIGID;
    let model = double_pendulum();
    let (_, op) = linear_model_posed(&model, None).expect("equilibrium");
    let op = op.expect("an operating point under gravity");
    let t1 = G * (m1 * l1 / 2.0 + m2 * (l1 + l2 / 2.0));
    let t2 = G * m2 * l2 / 2.0;
    assert!(
        (op.holding[0].1 - t1).abs() <= 1e-12 * t1,
        "{:?}",
        op.holding
    );
    assert!(
        (op.holding[1].1 - t2).abs() <= 1e-12 * t2,
        "{:?}",
        op.holding
    );
    for (link, dx, dy) in &op.tip_displacement {
        assert!(dx.abs() < 1e-12 && dy.abs() < 1e-12, "{link}: {dx}, {dy}");
    }
}

/// The flexible two-link example under gravity at a general pose: the equilibrium satisfies
/// ∇V(q*) = B τ* and the linearisation's K and M are the Hessian of the potential energy and
/// of the kinetic energy, both computed here by central differences of energies built from the
/// masses' Cartesian positions (`kinetic_energy_cartesian`, not the mass matrix the
/// derivation assembles). Tolerances: 1e-6 relative, the differences' truncation error.
#[test]
fn flexible_two_link_under_gravity_matches_differentiated_energies() {
    let src = include_str!("../examples/two_link.flex").replace(
        "chain = ground, shoulder, upper, elbow, fore, gripper",
        "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
    );
    let model = load(&src);
    let pose = Pose::parse("shoulder=-60 [deg], elbow = 25 [deg]", &model).expect("pose");
    let (nm, op) = linear_model_at(&model, &pose).expect("equilibrium");
    let d = flexdyn::dsl::derive::derive(&model).expect("derive");
    let n = d.dof();
    let params = model.param_values();
    let eval = |e: &Expr, q: &[f64], qd: &[f64]| {
        e.eval(&Env {
            params: &params,
            q,
            qd,
            t: 0.0,
        })
    };
    let v = d.potential_energy();
    let t = d.kinetic_energy_cartesian();
    let q = op.q.clone();
    let h = 1e-4;
    let at = |dq: &[(usize, f64)]| {
        let mut x = q.clone();
        for (i, s) in dq {
            x[*i] += s;
        }
        eval(&v, &x, &[])
    };
    // ∇V(q*) = B τ*.
    let tau: Vec<f64> = op.holding.iter().map(|(_, t)| *t).collect();
    let weight = nm.b.column(0).amax() * tau.iter().fold(0.0f64, |m, t| m.max(t.abs()));
    for i in 0..n {
        let grad = (at(&[(i, h)]) - at(&[(i, -h)])) / (2.0 * h);
        let force: f64 = (0..tau.len()).map(|j| nm.b[(i, j)] * tau[j]).sum();
        assert!(
            (grad - force).abs() <= 1e-6 * weight,
            "coordinate {i}: ∂V/∂q = {grad}, B τ = {force}"
        );
    }
    // K + ∂g/∂q = ∂²V/∂q².
    let kmax = nm.k.amax();
    for i in 0..n {
        for j in 0..n {
            let hess = (at(&[(i, h), (j, h)]) - at(&[(i, h), (j, -h)]) - at(&[(i, -h), (j, h)])
                + at(&[(i, -h), (j, -h)]))
                / (4.0 * h * h);
            assert!(
                (hess - nm.k[(i, j)]).abs() <= 1e-6 * kmax,
                "K[{i}][{j}] = {}, Hessian {hess}",
                nm.k[(i, j)]
            );
        }
    }
    // M(q*): T is quadratic in the rates, so M_ij = T(e_i + e_j) − T(e_i) − T(e_j) exactly.
    let te = |rates: &[(usize, f64)]| {
        let mut qd = vec![0.0; n];
        for (i, r) in rates {
            qd[*i] += r;
        }
        eval(&t, &q, &qd)
    };
    let mmax = nm.m.amax();
    for i in 0..n {
        for j in 0..n {
            let mij = if i == j {
                2.0 * te(&[(i, 1.0)])
            } else {
                te(&[(i, 1.0), (j, 1.0)]) - te(&[(i, 1.0)]) - te(&[(j, 1.0)])
            };
            assert!(
                (mij - nm.m[(i, j)]).abs() <= 1e-12 * mmax,
                "M[{i}][{j}] = {}, from T {mij}",
                nm.m[(i, j)]
            );
        }
    }
    // The arm sags: its tip moves down, and the shoulder holds more than the elbow.
    let fore = op
        .tip_displacement
        .iter()
        .find(|(l, _, _)| l == "fore")
        .expect("fore");
    assert!(fore.2 < 0.0, "{fore:?}");
    assert!(tau[0].abs() > tau[1].abs(), "{tau:?}");
}

fn flexdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .output()
        .expect("flexdyn runs")
}

/// `analyze --at` end to end: the JSON carries the operating point, and wrong poses are
/// usage errors (exit 2) that say what is wrong.
#[test]
fn analyze_at_on_the_command_line() {
    let out = flexdyn(&[
        "analyze",
        "examples/two_link.flex",
        "--at",
        "shoulder=0.3, elbow=-30 [deg]",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let op = &j["operating_point"];
    assert!((op["pose"]["shoulder"].as_f64().expect("shoulder") - 0.3).abs() < 1e-15);
    let elbow = op["pose"]["elbow"].as_f64().expect("elbow");
    assert!((elbow + 30f64.to_radians()).abs() < 1e-15, "{elbow}");
    // No gravity: nothing to hold.
    assert_eq!(op["holding_torques"]["tau1"].as_f64(), Some(0.0));
    for (at, says) in [
        ("wrist=0.1", "no actuator `wrist`"),
        ("elbow=2 [m]", "unit"),
        ("elbow=1, elbow=2", "twice"),
        ("elbow", "expected ACTUATOR=ANGLE"),
    ] {
        let out = flexdyn(&["analyze", "examples/two_link.flex", "--at", at]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{at}: {err}");
        assert!(err.contains(says), "{at}: {err}");
    }
    let out = flexdyn(&[
        "analyze",
        "examples/seed_arm.flex",
        "--method",
        "elements:4",
        "--at",
        "motor=0.1",
    ]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("lumped:N"));
    // Held with the forearm above the elbow (upper arm 45° down, elbow +90°: the forearm
    // points 45° up), the two-link arm of elements is an unstable equilibrium, and says so:
    // its gravity mode has ω² ≈ −9 s⁻², far below ‖K‖ in plain eigenvalues (an earlier test
    // there let it through to the modal analysis's "not positive semidefinite").
    let out = flexdyn(&[
        "analyze",
        "examples/two_link_arm.flex",
        "--at",
        "shoulder=-45 [deg], elbow=90 [deg]",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("unstable equilibrium"), "{err}");
    assert!(err.contains("ω² = -9.0"), "{err}");
}

fn two_link_under_gravity(pulse: f64) -> flexdyn::dsl::Model {
    let src = include_str!("../examples/two_link.flex")
        .replace(
            "chain = ground, shoulder, upper, elbow, fore, gripper",
            "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
        )
        .replace(
            "tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0",
            &format!("tau1 = if t < 0.1 then {pulse} else 0"),
        )
        .replace(
            "tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
            &format!("tau2 = {pulse} * sin(2 * pi * t / 0.3 [s])"),
        )
        .replace("duration = 1.5 [s]", "duration = 0.4 [s]");
    load(&src)
}

fn run(model: &flexdyn::dsl::Model, mode: flexdyn::simulate::Mode) -> flexdyn::simulate::Run {
    let settings = flexdyn::simulate::Settings {
        mode: Some(mode),
        at: Some(Pose::parse("shoulder=-60 [deg], elbow=25 [deg]", model).expect("pose")),
        ..Default::default()
    };
    flexdyn::simulate::run(model, &settings, &mut |_| {}, None).unwrap_or_else(|e| panic!("{e}"))
}

/// Simulated from the held pose, the nonlinear equations stay at the equilibrium without
/// a disturbance (to the integrator's tolerance), and a small disturbance ε moves them as the
/// linearisation there predicts, to first order: the gap between the two runs shrinks as ε²
/// (halving ε divides it by about 4), and is a small fraction of the motion itself.
#[test]
fn a_small_motion_about_a_held_pose_follows_the_linearisation() {
    use flexdyn::simulate::Mode;
    let rest = run(&two_link_under_gravity(0.0), Mode::Nonlinear);
    for (name, y) in rest.outputs.iter().zip(&rest.record.y) {
        let drift = y.iter().map(|v| (v - y[0]).abs()).fold(0.0, f64::max);
        assert!(
            drift < 1e-7,
            "{name} drifts by {drift} from the equilibrium"
        );
    }
    let gap = |eps: f64| {
        let m = two_link_under_gravity(eps);
        let (nl, li) = (run(&m, Mode::Nonlinear), run(&m, Mode::Linear));
        // Joint angles q1, q2 (outputs 0 and 1): motion and nonlinear − linear gap.
        let mut motion = 0.0f64;
        let mut diff = 0.0f64;
        for i in 0..2 {
            for k in 0..nl.record.t.len() {
                motion = motion.max((li.record.y[i][k] - li.record.y[i][0]).abs());
                diff = diff.max((nl.record.y[i][k] - li.record.y[i][k]).abs());
            }
        }
        (motion, diff)
    };
    let (m1, d1) = gap(0.02);
    let (m2, d2) = gap(0.01);
    assert!(m1 > 1e-4, "the disturbance moves the arm: {m1}");
    assert!(d1 < 0.02 * m1, "gap {d1} against motion {m1}");
    let ratio = d1 / d2;
    assert!(
        (3.0..5.0).contains(&ratio),
        "gap ratio {ratio} ({d1} / {d2}); motion {m1}, {m2}"
    );
}

/// The rigid two-link arm's M(q) and h(q, q̇) from the derivation equal the planar two-link
/// manipulator of the textbooks (Spong, Hutchinson & Vidyasagar, ch. 7: uniform rods, centre
/// of mass at l/2, I = m l²/12), written in relative joint angles (q₁, q₂) — the derivation's
/// absolute angles are θ = S q, S = [[1, 0], [1, 1]], so M_rel = SᵀMS and h_rel = Sᵀh — plus
/// the rotors: Ir1 on q̇₁, Ir2 on the forearm's absolute rate q̇₁ + q̇₂ (gear 1). At random
/// poses and rates, to 1e-12 relative.
#[test]
fn rigid_two_link_equals_the_textbook_manipulator() {
    let [l1, l2, m1, m2, ir1, ir2] = RIGID;
    let model = double_pendulum();
    let d = flexdyn::dsl::derive::derive(&model).expect("derive");
    assert_eq!(d.dof(), 2);
    let params = model.param_values();
    let mass = d.mass_matrix();
    let h = d.velocity_terms();
    let (lc1, lc2) = (l1 / 2.0, l2 / 2.0);
    let (i1, i2) = (m1 * l1 * l1 / 12.0, m2 * l2 * l2 / 12.0);
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    for _ in 0..20 {
        let (q1, q2, w1, w2) = (rnd(), rnd(), rnd(), rnd());
        let theta = [q1, q1 + q2];
        let rates = [w1, w1 + w2];
        let env = Env {
            params: &params,
            q: &theta,
            qd: &rates,
            t: 0.0,
        };
        let ma = DMatrix::from_fn(2, 2, |i, j| mass[i][j].eval(&env));
        let ha = nalgebra::DVector::from_fn(2, |i, _| h[i].eval(&env));
        let s = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 1.0, 1.0]);
        let m_rel = s.transpose() * &ma * &s;
        let h_rel = s.transpose() * &ha;
        let c2 = q2.cos();
        let m11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let m12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let m22 = m2 * lc2 * lc2 + i2;
        let book =
            DMatrix::from_row_slice(2, 2, &[m11 + ir1 + ir2, m12 + ir2, m12 + ir2, m22 + ir2]);
        assert!(
            (&m_rel - &book).amax() <= 1e-12 * book.amax(),
            "{m_rel} vs {book}"
        );
        let hh = m2 * l1 * lc2 * q2.sin();
        let h_book = [-hh * (2.0 * w1 * w2 + w2 * w2), hh * w1 * w1];
        let scale = hh.abs() * (w1.abs() + w2.abs()).powi(2) + 1e-300;
        for i in 0..2 {
            assert!(
                (h_rel[i] - h_book[i]).abs() <= 1e-12 * scale,
                "h[{i}] = {}, textbook {}",
                h_rel[i],
                h_book[i]
            );
        }
    }
}

/// `sweep --at` linearises about the pose at every value: at the nominal value its poles are
/// those of `analyze --at` (sorted alike, to 1e-12), and they differ from the poles at rest.
#[test]
fn sweep_at_a_pose_is_analyze_at_that_pose() {
    let poles = |args: &[&str]| -> Vec<[f64; 2]> {
        let out = flexdyn(args);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let j: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let p = if j.get("values").is_some() {
            &j["poles"][0]
        } else {
            &j["poles"]
        };
        p.as_array()
            .expect("poles")
            .iter()
            .map(|z| [z[0].as_f64().expect("re"), z[1].as_f64().expect("im")])
            .collect()
    };
    let file = "examples/two_link.flex";
    let at = "elbow=90 [deg]";
    let swept = poles(&[
        "sweep", file, "--param", "l2", "--from", "1x", "--to", "1.1x", "--points", "2", "--at",
        at, "--json",
    ]);
    let analysed = poles(&["analyze", file, "--at", at, "--json"]);
    let rest = poles(&["analyze", file, "--json"]);
    assert_eq!(swept.len(), analysed.len());
    let scale = analysed.iter().fold(0.0f64, |a, z| a.max(z[0].hypot(z[1])));
    for (a, b) in swept.iter().zip(&analysed) {
        assert!(
            (a[0] - b[0]).abs() + (a[1] - b[1]).abs() <= 1e-12 * scale,
            "{a:?} vs {b:?}"
        );
    }
    let moved = rest
        .iter()
        .zip(&analysed)
        .any(|(a, b)| (a[1] - b[1]).abs() > 1e-3 * scale);
    assert!(moved, "the pose changes the modes");
}
