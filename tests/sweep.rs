//! `sweep` end to end: the seed's chapter VI findings, poles at a swept value against a direct
//! analysis of the file edited to that value (an independent path: the file is re-read,
//! re-checked, re-derived), derived parameters, the `modes(N)` path, invalid values, units.

use flexdyn::runtime::linear::C64;
use flexdyn::sweep::{Bound, Spec, Sweep, sweep};
use std::process::Command;

const SEED: &str = include_str!("../examples/seed_arm.flex");
const HD: &str = include_str!("../examples/harmonic_drive.flex");

fn load(src: &str) -> flexdyn::Model {
    match flexdyn::dsl::load_str("t.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn run(src: &str, param: &str, from: Bound, to: Bound, points: usize, log: bool) -> Sweep {
    let spec = Spec {
        param: param.into(),
        from,
        to,
        points,
        log,
        skip_invalid: false,
        at: None,
    };
    sweep(&load(src), &spec, &|_| {}).expect("sweep")
}

/// Poles of the file analysed directly.
fn direct_poles(src: &str) -> Vec<C64> {
    let r = flexdyn::analyze::analyze_model(&load(src)).expect("analyze");
    r.poles.iter().map(|[a, b]| C64::new(*a, *b)).collect()
}

fn assert_same_poles(a: &[C64], b: &[C64], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).norm() <= tol * y.norm().max(1.0),
            "{x} vs {y} (tolerance {tol:e})"
        );
    }
}

/// Upper pole of each mode at value index k, lowest frequency first.
fn upper_poles(s: &Sweep, k: usize) -> Vec<C64> {
    s.modes
        .iter()
        .map(|m| s.branches[m.branches[0]][k].expect("pole"))
        .collect()
}

/// The seed's Figure 6.2: from 1× to 10⁴× the rotor inertia, each flexible pole ends within
/// 2 % of the colocated zero (torque → rotor, from `analyze` of the same file) of its mode.
#[test]
fn rotor_inertia_drives_the_free_poles_onto_the_colocated_zeros() {
    let s = run(SEED, "Ir", Bound::Times(1.0), Bound::Times(1e4), 121, true);
    let r = flexdyn::analyze::analyze_model(&load(SEED)).expect("analyze");
    let colocated = r
        .transfer
        .iter()
        .find(|t| t.input == "torque" && t.output == "rotor")
        .expect("pair");
    let zeros: Vec<C64> = colocated
        .zeros
        .iter()
        .filter(|z| z[1] > 0.0)
        .map(|z| C64::new(z[0], z[1]))
        .collect();
    assert_eq!(s.modes.len(), 3);
    assert_eq!(zeros.len(), 3);
    let last = s.values.len() - 1;
    let (start, end) = (upper_poles(&s, 0), upper_poles(&s, last));
    for k in 0..3 {
        let gap0 = (start[k] - zeros[k]).norm() / zeros[k].norm();
        let gap = (end[k] - zeros[k]).norm() / zeros[k].norm();
        assert!(
            gap < 0.02,
            "mode {}: pole {} vs zero {} ({gap})",
            k + 1,
            end[k],
            zeros[k]
        );
        // The branch really travelled (16 → 2.8 rad/s for the first mode).
        assert!(gap < gap0, "mode {}", k + 1);
    }
    assert!(start[0].norm() > 17.0 && end[0].norm() < 2.9);
    // Each branch is continuous: no jump above 15 % of its size between neighbouring values.
    for b in &s.branches {
        for w in b.windows(2) {
            let (x, y) = (w[0].expect("pole"), w[1].expect("pole"));
            assert!((x - y).norm() <= 0.15 * x.norm().max(1e-3), "{x} → {y}");
        }
    }
}

/// Poles at an intermediate swept value equal a direct analysis of the file with that value
/// written in (re-read, re-derived: nothing shared with the sweep's tape but the parser).
#[test]
fn poles_at_a_swept_value_equal_a_direct_analysis() {
    let s = run(SEED, "Ir", Bound::Times(1.0), Bound::Times(1e4), 9, true);
    let k = 4; // 100×
    let v = s.values[k];
    assert!((v / 37.568 - 1.0).abs() < 1e-12);
    let edited = SEED.replace(
        "param Ir  = 0.37568 [kg*m^2]",
        &format!("param Ir  = {v:e} [kg*m^2]"),
    );
    assert_ne!(edited, SEED);
    assert_same_poles(&s.poles[k], &direct_poles(&edited), 1e-9);
    // And the nominal poles are those of the file.
    assert_same_poles(&s.nominal_poles, &direct_poles(SEED), 1e-12);
}

/// A derived parameter follows the swept one: in uniform10, `c = 0.005 * cr` (joint damping)
/// is re-evaluated at each value of `cr`.
#[test]
fn derived_parameters_follow_the_swept_one() {
    let src = include_str!("../examples/uniform10.flex");
    let s = run(src, "cr", Bound::Value(1.0), Bound::Value(20.0), 5, false);
    let v = s.values[2];
    assert_eq!(v, 10.5);
    let edited = src.replace(
        "param cr  = 2.56 [N*m*s/rad]",
        &format!("param cr  = {v} [N*m*s/rad]"),
    );
    assert_same_poles(&s.poles[2], &direct_poles(&edited), 1e-9);
    // Had `c` stayed at its nominal value, the poles would differ.
    let frozen = edited.replace("param c   = 0.005 * cr", "param c   = 0.0128");
    let p = direct_poles(&frozen);
    assert!(
        s.poles[2]
            .iter()
            .zip(&p)
            .any(|(a, b)| (a - b).norm() > 1e-3)
    );
}

/// `modes(N)` links are rebuilt per value; the result matches the edited file too.
#[test]
fn assumed_modes_are_swept_per_value() {
    let src = include_str!("../examples/seed_modes.flex");
    let s = run(src, "mc", Bound::Times(0.5), Bound::Times(2.0), 4, false);
    let v = s.values[1];
    let edited = src.replace("param mc  = 6.1 [kg]", &format!("param mc  = {v:e} [kg]"));
    assert_same_poles(&s.poles[1], &direct_poles(&edited), 1e-9);
}

/// The seed's Figures 6.14–6.16 (harmonic drive, rotor inertia on the motor side only):
/// as K_e drops from 360000 to 200 N·m/rad the rotor mode falls from ≈10⁴ rad/s, and the
/// structural modes fall with it, the highest most. Figures checked against direct analyses
/// of the file at both stiffness values.
#[test]
fn a_softer_reducer_drags_the_structural_modes_down_the_highest_most() {
    let s = run(
        HD,
        "Ke",
        Bound::Value(360000.0),
        Bound::Value(200.0),
        61,
        true,
    );
    assert_eq!(s.modes.len(), 4);
    let last = s.values.len() - 1;
    let freq = |k: usize| -> Vec<f64> {
        s.modes
            .iter()
            .map(|m| m.frequency[k].expect("frequency"))
            .collect()
    };
    let (stiff, soft) = (freq(0), freq(last));
    // K_e = 360000 N·m/rad: 17.76, 55.64, 249.9 and the rotor mode 9116 rad/s.
    let want_stiff = [17.756, 55.637, 249.91, 9116.4];
    // K_e = 200 N·m/rad: 14.48, 42.42, 177.8 and the rotor mode 485.3 rad/s.
    let want_soft = [14.482, 42.425, 177.77, 485.29];
    for k in 0..4 {
        assert!((stiff[k] / want_stiff[k] - 1.0).abs() < 1e-3, "{stiff:?}");
        assert!((soft[k] / want_soft[k] - 1.0).abs() < 1e-3, "{soft:?}");
    }
    // Relative fall: 18 %, 24 %, 29 % for the structural modes, 95 % for the rotor mode.
    let fall: Vec<f64> = (0..4).map(|k| 1.0 - soft[k] / stiff[k]).collect();
    assert!(fall[0] > 0.1 && fall[0] < fall[1] && fall[1] < fall[2] && fall[2] < fall[3]);
    // Each mode falls monotonically along its branch.
    for m in &s.modes {
        let f: Vec<f64> = m.frequency.iter().map(|w| w.expect("w")).collect();
        assert!(f.windows(2).all(|w| w[1] <= w[0] * (1.0 + 1e-9)), "{f:?}");
    }
    for (k, v) in [(0, 360000.0), (last, 200.0)] {
        let edited = HD.replace(
            "param Ke  = 3400 [N*m/rad]",
            &format!("param Ke  = {v} [N*m/rad]"),
        );
        assert_same_poles(&s.poles[k], &direct_poles(&edited), 1e-9);
    }
}

fn flexdyn(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .output()
        .expect("run flexdyn")
}

/// A value that makes the model invalid stops the sweep (exit 2) naming the value and the
/// reason, and no plot is written; `--skip-invalid` leaves it out and says so.
#[test]
fn an_invalid_value_stops_the_sweep_and_writes_nothing() {
    let dir = std::env::temp_dir().join(format!("flexdyn-sweep-invalid-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = dir.to_str().expect("utf-8");
    let o = flexdyn(&[
        "sweep",
        "examples/seed_arm.flex",
        "--param",
        "mc",
        "--from",
        "-1",
        "--to",
        "6",
        "--points",
        "8",
        "--plot",
        d,
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("mc = -1 (value 1 of 8)"), "{err}");
    assert!(
        err.contains("mass of payload `load` cannot be negative"),
        "{err}"
    );
    assert!(!dir.exists(), "nothing may be written");
    let o = flexdyn(&[
        "sweep",
        "examples/seed_arm.flex",
        "--param",
        "mc",
        "--from",
        "-1",
        "--to",
        "6",
        "--points",
        "8",
        "--skip-invalid",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(j["values"].as_array().map(Vec::len), Some(7));
    assert_eq!(j["skipped"][0]["value"], -1.0);
    assert!(String::from_utf8_lossy(&o.stderr).contains("skipped mc = -1"));
    // With internal elasticity the rotor has its own coordinate: a zero inertia is refused.
    let o = flexdyn(&[
        "sweep",
        "examples/harmonic_drive.flex",
        "--param",
        "Ir",
        "--from",
        "1x",
        "--to",
        "0",
        "--points",
        "3",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("Ir = 0 (value 3 of 3)") && err.contains("must be positive"),
        "{err}"
    );
}

/// Bounds with units are read by the language and checked against the parameter; the JSON
/// carries the stable keys; plots are written.
#[test]
fn units_json_and_plots() {
    let o = flexdyn(&[
        "sweep",
        "examples/harmonic_drive.flex",
        "--param",
        "Ke",
        "--from",
        "200 [N*m/rad]",
        "--to",
        "1x",
        "--points",
        "3",
        "--json",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(j["param"], "Ke");
    assert_eq!(j["values"][0], 200.0);
    assert_eq!(j["values"][2], 3400.0);
    assert_eq!(j["poles"][0].as_array().map(Vec::len), Some(10));
    assert_eq!(j["zeros"].as_array().map(Vec::len), Some(3));
    let o = flexdyn(&[
        "sweep",
        "examples/harmonic_drive.flex",
        "--param",
        "Ke",
        "--from",
        "200 [kg]",
        "--to",
        "1x",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--from `200 [kg]`") && err.contains("`Ke`"),
        "{err}"
    );
    let o = flexdyn(&[
        "sweep",
        "examples/seed_arm.flex",
        "--param",
        "nope",
        "--from",
        "1x",
        "--to",
        "2x",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no such parameter"));

    let dir = std::env::temp_dir().join(format!("flexdyn-sweep-plots-{}", std::process::id()));
    let d = dir.to_str().expect("utf-8");
    let o = flexdyn(&[
        "sweep",
        "examples/seed_arm.flex",
        "--param",
        "Ir",
        "--from",
        "1x",
        "--to",
        "1e4x",
        "--points",
        "30",
        "--log",
        "--plot",
        d,
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    for f in [
        "root_locus_Ir_torque_rotor.svg",
        "root_locus_Ir_torque_load_angle.svg",
        "modes_Ir.svg",
    ] {
        let svg = std::fs::read_to_string(dir.join(f)).expect(f);
        assert!(svg.contains("rad/s"), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
