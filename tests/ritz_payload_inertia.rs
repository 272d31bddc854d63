//! `ritz(degree = D)` with a payload's rotary inertia, against references computed outside
//! flexdyn: the roots of the hub–beam–payload frequency equation (4×4 boundary determinant,
//! mpmath at 40 digits, `tests/reference/hub_beam_tip_inertia.py` → `.csv`), and two other
//! methods of the code — assumed modes `modes(N)` (the runtime's exact eigenfunctions, which
//! carry the payload inertia) and converged cubic `elements(N)` with Richardson extrapolation
//! at their h⁴ rate. On the seed's arm with Jc = 0.05 kg·m² and on a second arm.
//!
//! Run with `--nocapture` to see the convergence tables.

use flexdyn::dsl::model::{Discretization, Model};
use flexdyn::pipeline::linear_model;
use flexdyn::runtime::modal::natural_frequencies;

/// The seed's arm with a payload rotary inertia.
const SEED_JC: &str = "model seed_jc
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]
param mc  = 6.1 [kg]
param Jc  = 0.05 [kg*m^2]
link blade { length = l; mass = rho * h * e * l; EI = EI; discretize = ritz(degree = 5) }
actuator motor { inertia = Ir }
payload load { mass = mc; inertia = Jc }
chain = ground, motor, blade, load
input  torque = motor.torque
output rotor  = motor.angle
";

/// A shorter, stiffer arm on a light hub with a light payload of large rotary inertia
/// (Jc/(mc l²) = 0.007 against 0.003 for the seed's).
const SECOND: &str = "model second
link arm { length = 1.2 [m]; mass = 3.6 [kg]; EI = 250 [N*m^2]; discretize = ritz(degree = 5) }
actuator hub { inertia = 0.05 [kg*m^2] }
payload tool { mass = 2 [kg]; inertia = 0.02 [kg*m^2] }
chain = ground, hub, arm, tool
input  torque = hub.torque
output angle  = hub.angle
";

const REFERENCE: &str = include_str!("reference/hub_beam_tip_inertia.csv");

/// The mpmath frequencies of one parameter set, mode 1 first.
fn reference(set: &str) -> Vec<f64> {
    let w: Vec<f64> = REFERENCE
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let mut f = l.split(',');
            (f.next() == Some(set)).then(|| f.nth(1).expect("omega").parse().expect("number"))
        })
        .collect();
    assert_eq!(w.len(), 4, "{set}");
    w
}

fn model(src: &str) -> Model {
    flexdyn::dsl::load_str("t.flex", src)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

/// Flexible frequencies (rad/s), ascending, of the model under a method.
fn frequencies(m: &Model, method: &Discretization) -> Vec<f64> {
    let nm = linear_model(&m.clone().with_method(method)).expect("linear model");
    let w = natural_frequencies(&nm.m, &nm.k).expect("frequencies");
    assert_eq!(w[0], 0.0, "the rigid mode first");
    w[1..].to_vec()
}

fn ritz(degree: usize, moment_free_tip: bool) -> Discretization {
    Discretization::RitzDegree {
        degree,
        moment_free_tip,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|e| format!("{e:+.2e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The external reference is the runtime's exact solution too (a check of the determinant
/// script as much as of the runtime), and the payload inertia matters: it moves the seed's
/// third frequency from 148.37 to 97.24 rad/s.
#[test]
fn reference_roots_are_the_exact_solution() {
    use flexdyn::runtime::exact::ExactBeam;
    let seed = reference("seed");
    // The seed's own first root (its bisection: 7–8 digits, reference-values.md).
    assert!((seed[0] - 17.50942188).abs() < 5e-6, "{seed:?}");
    for (set, (ir, rho, l, ei, mc, jc)) in [
        ("seed", (0.37568, 1.35, 1.61, 77.0, 6.1, 0.0)),
        ("seed_jc", (0.37568, 1.35, 1.61, 77.0, 6.1, 0.05)),
        ("second", (0.05, 3.0, 1.2, 250.0, 2.0, 0.02)),
    ] {
        let ex = ExactBeam::new(ir, rho, l, ei, mc)
            .and_then(|b| b.with_payload_inertia(jc))
            .and_then(|b| b.pole_frequencies(4))
            .expect("exact");
        for (k, (a, b)) in ex.iter().zip(reference(set)).enumerate() {
            assert!(rel(*a, b).abs() < 1e-11, "{set} mode {}: {a} vs {b}", k + 1);
        }
    }
    assert!(rel(reference("seed_jc")[2], seed[2]) < -0.3);
}

/// Rayleigh–Ritz on the geometric conditions only: with payload inertia every frequency is
/// an upper bound, falls with D (nested spaces), and converges exponentially in D — the
/// error of mode k drops by a factor of about 10–100 per degree once D passes a few times k
/// (printed); `ritz:10` is within 1e-7 of the reference on the first three modes on both
/// arms. Assumed modes `modes(4)` equal the reference, so ritz agrees with them as well.
#[test]
fn ritz_converges_with_payload_inertia() {
    for (name, src) in [("seed_jc", SEED_JC), ("second", SECOND)] {
        let m = model(src);
        let ex = reference(name);
        let modes = frequencies(&m, &Discretization::Modes(4));
        for k in 0..4 {
            assert!(
                rel(modes[k], ex[k]).abs() < 1e-10,
                "{name}: modes(4) mode {}: {} vs {}",
                k + 1,
                modes[k],
                ex[k]
            );
        }
        eprintln!("{name}: ritz(degree = D), relative error of ω1, ω2, ω3 against mpmath");
        let mut prev: Option<Vec<f64>> = None;
        let mut errors = Vec::new();
        for d in 2..=14 {
            let w = frequencies(&m, &ritz(d, false));
            assert_eq!(w.len(), d - 1);
            let e: Vec<f64> = (0..w.len().min(3)).map(|k| rel(w[k], ex[k])).collect();
            eprintln!("  D = {d:2}: {}", sci(&e));
            for (k, ek) in e.iter().enumerate() {
                assert!(
                    *ek > -1e-12,
                    "{name} D={d} mode {}: below exact, {ek}",
                    k + 1
                );
            }
            if let Some(p) = &prev {
                for (k, (a, b)) in w.iter().zip(p).enumerate() {
                    assert!(*a <= b * (1.0 + 1e-12), "{name} D={d} mode {} rose", k + 1);
                }
            }
            errors.push(e);
            prev = Some(w);
        }
        let at = |d: usize| &errors[d - 2];
        for k in 0..3 {
            assert!(
                at(10)[k].abs() < 1e-7,
                "{name}: ritz:10 mode {}: {:e}",
                k + 1,
                at(10)[k]
            );
            // Exponential, not algebraic: four degrees more gain at least 10³ while the
            // error is above rounding.
            let (a, b) = (at(6)[k], at(10)[k]);
            if b > 1e-12 {
                assert!(a / b > 1e3, "{name} mode {}: {a:e} → {b:e}", k + 1);
            }
        }
    }
}

/// Converged cubic elements, extrapolated at their h⁴ rate (ω(N) − ω ≈ C h⁴:
/// ω ≈ (16 ω(2N) − ω(N))/15), agree with the reference and with ritz at rising D.
#[test]
fn elements_with_richardson_agree_with_ritz() {
    for (name, src) in [("seed_jc", SEED_JC), ("second", SECOND)] {
        let m = model(src);
        let ex = reference(name);
        let e16 = frequencies(&m, &Discretization::Elements(16));
        let e32 = frequencies(&m, &Discretization::Elements(32));
        let r10 = frequencies(&m, &ritz(10, false));
        let r14 = frequencies(&m, &ritz(14, false));
        for k in 0..3 {
            // The h⁴ rate itself: halving h divides the error by 16.
            let ratio = rel(e16[k], ex[k]) / rel(e32[k], ex[k]);
            assert!(
                (14.0..18.0).contains(&ratio),
                "{name} mode {}: {ratio}",
                k + 1
            );
            let rich = (16.0 * e32[k] - e16[k]) / 15.0;
            eprintln!(
                "{name} mode {}: elements(32) {:+.1e}, Richardson {:+.1e}, ritz:10 {:+.1e}, \
                 ritz:14 {:+.1e}",
                k + 1,
                rel(e32[k], ex[k]),
                rel(rich, ex[k]),
                rel(r10[k], ex[k]),
                rel(r14[k], ex[k])
            );
            assert!(rel(rich, ex[k]).abs() < 1e-8, "{name} mode {}", k + 1);
            assert!(rel(r10[k], rich).abs() < 1e-7, "{name} mode {}", k + 1);
            assert!(rel(r14[k], rich).abs() < 1e-8, "{name} mode {}", k + 1);
        }
    }
}

/// The seed's chapter V basis (w''(l) = 0 imposed) is kept as `moment_free_tip = true`: on the
/// seed's arm (no payload inertia) the quintic gives the corrected chapter V poles; with
/// payload inertia it stays far from exact at D = 10, where the free basis is converged.
#[test]
fn moment_free_tip_is_the_seed_chapter_v_basis() {
    let seed = model(&SEED_JC.replace("; inertia = Jc", ""));
    let w = frequencies(&seed, &ritz(5, true));
    assert_eq!(w.len(), 3);
    for (got, want) in w.iter().zip([17.5101, 51.7751, 150.8022]) {
        assert!((got - want).abs() < 5e-5, "{w:?}");
    }
    let with_jc = model(SEED_JC);
    let ex = reference("seed_jc");
    let constrained = frequencies(&with_jc, &ritz(10, true));
    let free = frequencies(&with_jc, &ritz(10, false));
    eprintln!(
        "seed_jc, D = 10: moment-free tip {}, free {}",
        sci(&(0..3)
            .map(|k| rel(constrained[k], ex[k]))
            .collect::<Vec<_>>()),
        sci(&(0..3).map(|k| rel(free[k], ex[k])).collect::<Vec<_>>())
    );
    for k in 0..3 {
        assert!(constrained[k] > ex[k]);
        assert!(rel(constrained[k], ex[k]) > 1e3 * rel(free[k], ex[k]).abs().max(1e-13));
    }
}

/// `--method ritz:D` is the free basis, with the file's bounds; a file's moment-free tip
/// is kept.
#[test]
fn command_line_ritz_is_the_free_basis() {
    let method = |s: &str, file: &str| {
        let model = flexdyn::load_str("t.flex", file).expect("model");
        s.parse::<flexdyn::Method>()
            .and_then(|m| m.apply(&model))
            .map(|a| a.model.links[0].method.clone())
    };
    let seed = include_str!("../examples/seed_arm.flex");
    let moment_free = seed
        .replace(
            "lumped(joints = 3)",
            "ritz(degree = 5, moment_free_tip = true)",
        )
        .replace("joint_damping = 0.005 * cr", "modal_damping = [0.01]");
    assert_eq!(method("ritz:10", seed).ok(), Some(ritz(10, false)));
    assert_eq!(method("ritz:2", seed).ok(), Some(ritz(2, false)));
    assert_eq!(method("ritz:8", &moment_free).ok(), Some(ritz(8, true)));
    assert!(method("ritz:1", seed).is_err());
    assert!(method("ritz:31", seed).is_err());
    assert_eq!(ritz(10, false).label(), "ritz:10");
    assert_eq!(ritz(5, true).label(), "ritz:5 (moment-free tip)");
    assert_eq!((ritz(10, false).dof(), ritz(10, true).dof()), (10, 9));
}
