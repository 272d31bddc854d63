//! Time simulation (issue 6): the linear runs against an independent closed form, energy
//! conservation, dry friction against its analytic answers, the chapter-VI claims, and the
//! command's files and failures.
// The references here are computed independently of the runtime, with nalgebra's own
// decompositions (the checked wrappers of runtime::linalg are what is under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::nalgebra::{Complex, DMatrix, DVector};
use flexdyn::runtime::sim::nonlinear::Mechanics;
use flexdyn::simulate::{self, Mode, Settings};

type C = Complex<f64>;

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("test.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn run(model: &flexdyn::dsl::Model, settings: &Settings) -> simulate::Run {
    match simulate::run(model, settings, &mut |_| {}, None) {
        Ok(r) => r,
        Err(e) => panic!("{e:?}"),
    }
}

const SEED: &str = include_str!("../examples/seed_arm.flex");

/// x' = A x + B u through the eigen-decomposition A = V Λ V⁻¹ (eigenvalues by nalgebra's
/// Schur, eigenvectors by inverse iteration, complex arithmetic): for u constant on a
/// piece starting at t_a, ξ(t) = e^{Λτ} ξ(t_a) + τ φ₁(Λτ) V⁻¹B u with φ₁(z) = (e^z − 1)/z.
/// Shares nothing with the simulator but the model matrices.
struct EigenReference {
    lambda: Vec<C>,
    v: DMatrix<C>,
    vinv: DMatrix<C>,
}

impl EigenReference {
    fn new(a: &DMatrix<f64>) -> Self {
        let n = a.nrows();
        let lambda: Vec<C> = a.complex_eigenvalues().iter().copied().collect();
        let ac: DMatrix<C> = a.map(|x| C::new(x, 0.0));
        let mut v = DMatrix::<C>::zeros(n, n);
        for (k, &l) in lambda.iter().enumerate() {
            let shift = l + C::new(1e-9 * (1.0 + l.norm()), 1e-9 * (1.0 + l.norm()));
            let lu = (&ac - DMatrix::<C>::identity(n, n) * shift).lu();
            let mut x =
                DVector::<C>::from_fn(n, |i, _| C::new(1.0 + i as f64 * 0.37, 0.1 * i as f64));
            for _ in 0..4 {
                x = lu.solve(&x).expect("inverse iteration");
                let s = x.iter().map(|c| c.norm()).fold(0.0, f64::max);
                x /= C::new(s, 0.0);
            }
            v.set_column(k, &x);
        }
        let vinv = v.clone().try_inverse().expect("eigenvectors independent");
        EigenReference { lambda, v, vinv }
    }

    fn phi1(z: C) -> C {
        if z.norm() < 1e-5 {
            C::new(1.0, 0.0) + z / 2.0 + z * z / 6.0
        } else {
            (z.exp() - C::new(1.0, 0.0)) / z
        }
    }

    /// x(t_a + τ) from x(t_a) under constant input vector b·u.
    fn advance(&self, x: &DVector<f64>, bu: &DVector<f64>, tau: f64) -> DVector<f64> {
        let xc = x.map(|r| C::new(r, 0.0));
        let bc = bu.map(|r| C::new(r, 0.0));
        let xi = &self.vinv * xc;
        let w = &self.vinv * bc;
        let out = DVector::<C>::from_fn(xi.len(), |i, _| {
            let z = self.lambda[i] * tau;
            z.exp() * xi[i] + Self::phi1(z) * w[i] * tau
        });
        (&self.v * out).map(|c| c.re)
    }
}

#[test]
fn seed_bang_bang_matches_the_eigen_closed_form_to_1e_8() {
    let model = load(SEED);
    let r = run(&model, &Settings::default());
    assert_eq!(r.mode, Mode::Linear);
    assert_eq!(r.record.t.len(), 2001);
    assert_eq!(
        r.record.stats.exponentials, 1,
        "one propagator for the whole run"
    );
    let nm = flexdyn::pipeline::linear_model(&model).unwrap();
    let sys =
        flexdyn::runtime::linear::SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).unwrap();
    let ss = sys.state_space().unwrap();
    let eig = EigenReference::new(&ss.a);
    let b = ss.b.column(0).into_owned();
    // Pieces of the input: 8 on [0, 0.2), −8 on [0.2, 0.4), 0 after.
    let x0 = DVector::zeros(ss.a.nrows());
    let x02 = eig.advance(&x0, &(&b * 8.0), 0.2);
    let x04 = eig.advance(&x02, &(&b * -8.0), 0.2);
    let mut worst = [0.0f64; 2];
    let scale: Vec<f64> = r
        .record
        .y
        .iter()
        .map(|y| y.iter().fold(0.0f64, |a, x| a.max(x.abs())))
        .collect();
    for (k, &t) in r.record.t.iter().enumerate() {
        let x = if t <= 0.2 {
            eig.advance(&x0, &(&b * 8.0), t)
        } else if t <= 0.4 {
            eig.advance(&x02, &(&b * -8.0), t - 0.2)
        } else {
            eig.advance(&x04, &(&b * 0.0), t - 0.4)
        };
        let y = &ss.c * x;
        for i in 0..2 {
            let e = (r.record.y[i][k] - y[i]).abs() / scale[i];
            worst[i] = worst[i].max(e);
        }
    }
    println!("largest error relative to each output's peak: {worst:?}");
    assert!(worst.iter().all(|&e| e < 1e-8), "{worst:?}");
}

fn undamped_seed() -> flexdyn::dsl::Model {
    let src = SEED
        .replace(
            "joint_damping = 0.005 * cr",
            "joint_damping = 0 [N*m*s/rad]",
        )
        .replace("viscous = cr", "viscous = 0 [N*m*s/rad]");
    load(&src)
}

#[test]
fn undamped_linear_run_conserves_energy_over_1e4_periods_of_the_fastest_mode() {
    let model = undamped_seed();
    let nm = flexdyn::pipeline::linear_model(&model).unwrap();
    let sys = flexdyn::runtime::linear::SecondOrder::new(
        nm.m.clone(),
        nm.d.clone(),
        nm.k.clone(),
        nm.b.clone(),
        nm.cq.clone(),
        nm.cv.clone(),
    )
    .unwrap();
    let modal = flexdyn::runtime::linear::modal_analysis(&sys).unwrap();
    let wmax = modal.frequencies.max();
    let periods = 1e4;
    let duration = periods * 2.0 * std::f64::consts::PI / wmax;
    let src_model = {
        let mut m = model.clone();
        m.experiments[0].duration.value = duration;
        m
    };
    let (m, k) = (nm.m.clone(), nm.k.clone());
    let energy = |q: &[f64], qd: &[f64]| {
        let q = DVector::from_column_slice(q);
        let qd = DVector::from_column_slice(qd);
        0.5 * qd.dot(&(&m * &qd)) + 0.5 * q.dot(&(&k * &q))
    };
    let mut e_ref = None;
    let mut worst = 0.0f64;
    let mut obs = |t: f64, q: &[f64], qd: &[f64]| {
        if t >= 0.4 {
            let e = energy(q, qd);
            let e0 = *e_ref.get_or_insert(e);
            worst = worst.max((e - e0).abs() / e0);
        }
    };
    let r = simulate::run(
        &src_model,
        &Settings::default(),
        &mut |_| {},
        Some(&mut obs),
    )
    .unwrap();
    assert!(r.record.t.len() > 250_000);
    println!(
        "ω_max = {wmax:.2} rad/s, {} samples, energy drift {worst:e}",
        r.record.t.len()
    );
    assert!(worst < 1e-9, "relative energy drift {worst:e}");
}

#[test]
fn smooth_input_follows_the_closed_form_of_a_forced_oscillator() {
    // A rigid arm (J = 2 kg·m²) under T = sin(2π·3 t): θ = (t/ω − sin(ωt)/ω²)/J with ω = 6π.
    let src = "model rigid
link arm { length = 1 [m]; mass = 1.5 [kg] }
actuator motor { inertia = 1.5 [kg*m^2] }
chain = ground, motor, arm
input torque = motor.torque
output angle = motor.angle
experiment wave { duration = 2 [s]; sample = 0.01 [s]; torque = sin(2 * pi * 3 [Hz] * t) }
";
    let model = load(src);
    let r = run(&model, &Settings::default());
    assert_eq!(r.mode, Mode::Linear);
    let w = 6.0 * std::f64::consts::PI;
    let mut worst = 0.0f64;
    for (k, &t) in r.record.t.iter().enumerate() {
        let exact = (t / w - (w * t).sin() / (w * w)) / 2.0;
        worst = worst.max((r.record.y[0][k] - exact).abs());
    }
    let peak = 2.0 / w / 2.0;
    println!("smooth input: largest error {worst:e} (peak {peak})");
    assert!(worst < 1e-9 * peak, "{worst:e}");
}

const FRICTION: &str = "model stiction
link arm { length = 1 [m]; mass = 1.5 [kg] }
actuator motor { inertia = 1.5 [kg*m^2]; coulomb = 1 [N*m] }
chain = ground, motor, arm
input torque = motor.torque
output angle = motor.angle
output rate = motor.angle.rate
experiment weak { duration = 2 [s]; sample = 0.01 [s]; torque = if t < 1 then 0.9 else -0.99 }
experiment pulse { duration = 3 [s]; sample = 0.01 [s]; torque = if t < 0.5 then 3 else 0 }
";

#[test]
fn dry_friction_below_its_level_never_moves_the_arm() {
    let model = load(FRICTION);
    let r = run(&model, &Settings::default());
    assert_eq!(r.mode, Mode::Nonlinear);
    assert!(r.record.y[0].iter().all(|&x| x == 0.0), "angle exactly 0");
    assert!(r.record.y[1].iter().all(|&x| x == 0.0), "rate exactly 0");
}

#[test]
fn dry_friction_slips_decelerates_and_stops_dead() {
    // J = Ir + m l²/3 = 2: (T − a)/J = 1 rad/s² for 0.5 s, then −a/J = −0.5 rad/s² until the
    // stop at 1.5 s, θ = 0.375 rad, and exactly still afterwards.
    let model = load(FRICTION);
    let settings = Settings {
        experiment: Some("pulse".into()),
        ..Settings::default()
    };
    let r = run(&model, &settings);
    for (k, &t) in r.record.t.iter().enumerate() {
        let (theta, rate) = if t <= 0.5 {
            (0.5 * t * t, t)
        } else if t <= 1.5 {
            let s = t - 0.5;
            (0.125 + 0.5 * s - 0.25 * s * s, 0.5 - 0.5 * s)
        } else {
            (0.375, 0.0)
        };
        assert!((r.record.y[0][k] - theta).abs() < 1e-10, "t = {t}");
        assert!((r.record.y[1][k] - rate).abs() < 1e-10, "t = {t}");
    }
    let stop = r.record.t.iter().position(|&t| t > 1.5).unwrap();
    let rest = r.record.y[0][stop];
    assert!(
        r.record.y[0][stop..].iter().all(|&x| x == rest),
        "no creep after the stop"
    );
    assert!(r.record.y[1][stop..].iter().all(|&x| x == 0.0));
    assert_eq!(r.record.stats.events, 1, "one stop event");
}

#[test]
fn undamped_two_link_nonlinear_run_conserves_energy_to_the_tolerance() {
    let src = include_str!("../examples/two_link.flex")
        .replace(
            "joint_damping = 0.01 [N*m*s/rad]",
            "joint_damping = 0 [N*m*s/rad]",
        )
        .replace("viscous = 1.0 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
        .replace("viscous = 0.2 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]");
    let model = load(&src);
    let mech = simulate::TapeMechanics::new(&model).unwrap();
    let n = mech.dof();
    let k = mech.stiffness().clone();
    let mut worst = 0.0f64;
    let mut e_ref = None;
    let mut obs = |t: f64, q: &[f64], qd: &[f64]| {
        if t < 0.3 {
            return; // the inputs act until 0.3 s
        }
        let mut m = DMatrix::zeros(n, n);
        mech.mass(q, &mut m);
        let (qv, qdv) = (
            DVector::from_column_slice(q),
            DVector::from_column_slice(qd),
        );
        let e = 0.5 * qdv.dot(&(&m * &qdv)) + 0.5 * qv.dot(&(&k * &qv));
        let e0 = *e_ref.get_or_insert(e);
        worst = worst.max((e - e0).abs() / e0);
    };
    let tol = flexdyn::runtime::sim::ode::Tolerances {
        rtol: 1e-9,
        atol: 1e-12,
    };
    let settings = Settings {
        tolerances: Some(tol),
        ..Settings::default()
    };
    let r = simulate::run(&model, &settings, &mut |_| {}, Some(&mut obs)).unwrap();
    assert_eq!(r.mode, Mode::Nonlinear);
    println!(
        "two-link energy drift {worst:e} at rtol {:e} ({} steps)",
        tol.rtol, r.record.stats.steps
    );
    assert!(worst < 100.0 * tol.rtol, "{worst:e}");
}

#[test]
fn harmonic_drive_reducer_torque_claims_of_chapter_vi() {
    let model = load(include_str!("../examples/harmonic_drive.flex"));
    let settings = Settings {
        mode: Some(Mode::Linear),
        ..Settings::default()
    };
    let r = run(&model, &settings);
    let ts = &r.record.y[1];
    let peak = ts.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let level = r.friction_levels[1].expect("Ts has a friction level");
    assert!((level - 4.48).abs() < 1e-12);
    let inside = ts.iter().filter(|x| x.abs() <= level).count() as f64 / ts.len() as f64;
    println!(
        "T_s peak {peak:.3} N·m; inside ±{level} N·m {:.1} % of the first 2 s",
        100.0 * inside
    );
    assert!(
        (17.0..21.0).contains(&peak),
        "T_s swings to about ±19 N·m: {peak}"
    );
    assert!(
        inside > 0.5,
        "inside the dry-friction level more than half the time: {inside}"
    );
}

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_flexdyn"))
}

#[test]
fn cli_writes_csv_json_and_plots() {
    let dir = std::env::temp_dir().join(format!("flexdyn-sim-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("seed.csv");
    let out = bin()
        .args(["simulate", "examples/seed_arm.flex", "--csv"])
        .arg(&csv)
        .arg("--plot")
        .arg(dir.join("plots"))
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,rotor,load_angle,torque"));
    assert_eq!(text.lines().count(), 2002);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["mode"], "linear");
    assert_eq!(v["t"].as_array().unwrap().len(), 2001);
    assert_eq!(v["outputs"]["rotor"].as_array().unwrap().len(), 2001);
    assert_eq!(v["inputs"]["torque"][0], 8.0);
    let svgs = std::fs::read_dir(dir.join("plots")).unwrap().count();
    assert_eq!(svgs, 2);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_failure_reports_the_time_exits_1_and_leaves_no_file() {
    let dir = std::env::temp_dir().join(format!("flexdyn-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("blowup.flex");
    let src = SEED.replace(
        "torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0",
        "torque = exp(t / 1 [ms])",
    );
    std::fs::write(&model, src).unwrap();
    let csv = dir.join("out.csv");
    for mode in ["--linear", "--nonlinear"] {
        let out = bin()
            .arg("simulate")
            .arg(&model)
            .arg(mode)
            .arg("--csv")
            .arg(&csv)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{mode}: {err}");
        assert!(err.contains("t = "), "{mode}: the time is reported: {err}");
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .map(|e| e.file_name())
            .filter(|n| n != "blowup.flex")
            .collect();
        assert!(left.is_empty(), "{mode}: files left behind: {left:?}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cli_argument_errors_exit_2() {
    for args in [
        vec!["--experiment", "nope"],
        vec!["--method", "exact"],
        vec!["--linear", "--nonlinear"],
        vec!["--rtol", "0.5"],
        vec!["--rtol", "0"],
        vec!["--rtol", "NaN"],
        vec!["--rtol", "1e-13"],
        vec!["--rtol", "tight"],
    ] {
        let out = bin()
            .args(["simulate", "examples/seed_arm.flex"])
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
    }
}

/// `--rtol` reaches the integrator: on the two-link swing (nonlinear by default) a looser
/// tolerance takes fewer steps and a tighter one more, and each run is within its tolerance's
/// reach of the tightest (measured against rtol 1e-9, worst output relative to its peak:
/// 1.3e-6 at rtol 1e-5, 1.1e-7 at the default 1e-6; bounds 1e-4 and 1e-5).
#[test]
fn cli_rtol_sets_the_integrator_tolerance() {
    let run = |rtol: Option<&str>| -> serde_json::Value {
        let mut cmd = bin();
        cmd.args(["simulate", "examples/two_link.flex", "--json"]);
        if let Some(r) = rtol {
            cmd.args(["--rtol", r]);
        }
        let out = cmd.output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let (loose, default, tight) = (run(Some("1e-5")), run(None), run(Some("1e-9")));
    let steps = |v: &serde_json::Value| v["stats"]["steps"].as_u64().unwrap();
    assert!(
        steps(&loose) < steps(&default) && steps(&default) < steps(&tight),
        "steps {} / {} / {}",
        steps(&loose),
        steps(&default),
        steps(&tight)
    );
    let series = |v: &serde_json::Value, name: &str| -> Vec<f64> {
        v["outputs"][name]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let names: Vec<String> = tight["outputs"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    for (v, bound) in [(&loose, 1e-4), (&default, 1e-5)] {
        for name in &names {
            let (a, b) = (series(v, name), series(&tight, name));
            let peak = b.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
            let d = a
                .iter()
                .zip(&b)
                .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
            assert!(d <= bound * peak, "{name}: {:e} of its peak", d / peak);
        }
    }
}

fn uniform_chain(joints: usize) -> flexdyn::dsl::Model {
    load(&SEED.replace(
        "joints = 3",
        &format!("joints = {joints}, layout = uniform"),
    ))
}

/// The 10- and 40-joint uniform chains' bang-bang runs (the benchmarks' cases) against the
/// eigen closed form of the same scaled modal system (near-normal, so its eigenvectors are
/// well conditioned), and against runs on a 4× finer grid (other propagators).
#[test]
fn uniform_chain_bang_bang_runs_are_accurate_to_1e_6() {
    for joints in [10, 40] {
        let model = uniform_chain(joints);
        let nm = flexdyn::pipeline::linear_model(&model).unwrap();
        let sys = flexdyn::runtime::linear::SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
            .unwrap();
        let lin = flexdyn::runtime::sim::linear::LinearSim::new(&sys, Default::default()).unwrap();
        let inputs = simulate::ExperimentInputs::new(&model, &model.experiments[0]).unwrap();
        let n = sys.dof();
        let grid = flexdyn::runtime::sim::Grid {
            dt: 1e-3,
            count: 2001,
        };
        let r = lin
            .run(
                &inputs,
                &vec![0.0; n],
                &vec![0.0; n],
                grid,
                &mut |_| {},
                None,
            )
            .unwrap();
        let eig = EigenReference::new(lin.state_matrix());
        let b = lin.input_matrix().column(0).into_owned();
        let c = lin.output_matrix();
        let z0 = DVector::zeros(2 * n);
        let z02 = eig.advance(&z0, &(&b * 8.0), 0.2);
        let z04 = eig.advance(&z02, &(&b * -8.0), 0.2);
        let fine_grid = flexdyn::runtime::sim::Grid {
            dt: 2.5e-4,
            count: 8001,
        };
        let fine = lin
            .run(
                &inputs,
                &vec![0.0; n],
                &vec![0.0; n],
                fine_grid,
                &mut |_| {},
                None,
            )
            .unwrap();
        let mut worst = 0.0f64;
        let mut worst_fine = 0.0f64;
        for (k, &t) in r.t.iter().enumerate() {
            let z = if t <= 0.2 {
                eig.advance(&z0, &(&b * 8.0), t)
            } else if t <= 0.4 {
                eig.advance(&z02, &(&b * -8.0), t - 0.2)
            } else {
                eig.advance(&z04, &(&b * 0.0), t - 0.4)
            };
            let y = c * z;
            for i in 0..r.y.len() {
                let scale = r.y[i].iter().fold(0.0f64, |a, x| a.max(x.abs()));
                worst = worst.max((r.y[i][k] - y[i]).abs() / scale);
                worst_fine = worst_fine.max((r.y[i][k] - fine.y[i][4 * k]).abs() / scale);
            }
        }
        println!(
            "{joints} joints: vs eigen closed form {worst:e}, vs 4× finer grid {worst_fine:e}"
        );
        assert!(worst < 1e-6 && worst_fine < 1e-6);
    }
}

#[test]
fn initial_values_are_met_with_the_motor_held_at_zero() {
    let src = SEED.replace(
        "    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0\n",
        "    torque = 0\n    initial blade.tip.slope = 0.01\n",
    );
    let model = load(&src);
    for mode in [Mode::Linear, Mode::Nonlinear] {
        let settings = Settings {
            mode: Some(mode),
            ..Settings::default()
        };
        let r = run(&model, &settings);
        assert!(r.record.y[0][0].abs() < 1e-15, "{mode:?}: rotor held at 0");
        assert!(
            (r.record.y[1][0] - 0.01).abs() < 1e-12,
            "{mode:?}: {}",
            r.record.y[1][0]
        );
        // Released from a deflected shape, the blade vibrates.
        let later = r.record.y[1][100];
        assert!((later - 0.01).abs() > 1e-4, "{mode:?}");
    }
}

/// A lumped chain whose top modes are all but undamped (issue 17's two-link swing without
/// joint damping, 4 joints per link: ζ down to 2e-4 at 1.2e3 rad/s) runs with the position
/// error norm, says so in a note, and its joint angles at the default rtol 1e-6 agree with a
/// run at rtol 1e-8 to 2e-5 rad (measured 1.1e-5, 3e-6 of the 3.4 rad the elbow turns; the
/// rates are controlled through the positions only).
#[test]
fn lightly_damped_chains_run_with_the_position_norm() {
    let src = include_str!("../benches/models/two_link_swing.flex")
        .replace("    joint_damping = 0.01 [N*m*s/rad]\n", "");
    let model = load(&src);
    let coarse = run(&model, &Settings::default());
    assert!(
        coarse
            .notes
            .iter()
            .any(|n| n.contains("controls its error on the positions")),
        "{:?}",
        coarse.notes
    );
    let tight = Settings {
        tolerances: Some(flexdyn::runtime::sim::ode::Tolerances {
            rtol: 1e-8,
            atol: 1e-10,
        }),
        ..Settings::default()
    };
    let fine = run(&model, &tight);
    let mut worst = 0.0f64;
    for out in 0..2 {
        for (a, b) in coarse.record.y[out].iter().zip(&fine.record.y[out]) {
            worst = worst.max((a - b).abs());
        }
    }
    println!(
        "undamped swing: {} steps; joint angles within {worst:.2e} rad of rtol 1e-8",
        coarse.record.stats.steps
    );
    assert!(worst < 2e-5, "{worst:e}");
    // With joint damping every mode has ζ ≥ 0.026: the state norm, no note.
    let damped = load(include_str!("../benches/models/two_link_swing.flex"));
    let r = run(&damped, &Settings::default());
    assert!(
        !r.notes.iter().any(|n| n.contains("on the positions")),
        "{:?}",
        r.notes
    );
}
