//! Continuous links (`elements`, `ritz`, `modes`) in switched runs (issue 15): dry friction
//! with real stiction and initial deflections, against the exact linear propagation, the
//! physics of stiction and the cantilever's closed form.

use flexdyn::simulate::{self, Mode, Settings};

fn model(method: &str, coulomb: f64, torque: &str, initial: &str) -> flexdyn::dsl::Model {
    model_for(method, coulomb, torque, initial, 0.6)
}

fn model_for(
    method: &str,
    coulomb: f64,
    torque: &str,
    initial: &str,
    duration: f64,
) -> flexdyn::dsl::Model {
    let src = format!(
        "model arm\nparam l = 1.61 [m]\nparam EI = 77 [N*m^2]\n\
         link blade {{ length = l; density = 1.35 [kg/m]; EI = EI; discretize = {method} }}\n\
         actuator motor {{ inertia = 0.37568 [kg*m^2]; viscous = 2.56 [N*m*s/rad]{} }}\n\
         payload load {{ mass = 6.1 [kg] }}\nchain = ground, motor, blade, load\n\
         input torque = motor.torque\noutput rotor = motor.angle\n\
         output tip = blade.tip.position\noutput slope = blade.tip.slope\n\
         experiment e {{ duration = {duration} [s]; sample = 0.002 [s]; torque = {torque}\n{initial} }}\n",
        if coulomb > 0.0 {
            format!("; coulomb = {coulomb} [N*m]")
        } else {
            String::new()
        }
    );
    match flexdyn::dsl::load_str("arm.flex", &src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn run(m: &flexdyn::dsl::Model, mode: Mode) -> simulate::Run {
    let settings = Settings {
        mode: Some(mode),
        ..Default::default()
    };
    simulate::run(m, &settings, &mut |_| {}, None).unwrap_or_else(|e| panic!("{e}"))
}

/// Without friction the switched run of a continuous link is the linear model integrated by
/// the stiff integrator: it must agree with the exact (matrix-exponential) propagation, for
/// each continuous method — the rotor angle and the tip position within 1e-6 of their size.
/// The tip slope carries the beam's undamped high modes (10³–10⁵ rad/s), which Radau IIA
/// steps of ~1.5 ms do not resolve and, being L-stable, damp instead of following (its error
/// estimate treats stiff components as decaying, so a tighter rtol does not change that): 2e-4
/// there. (The exact run itself agrees with an mpmath matrix exponential to 10 digits.)
#[test]
fn frictionless_runs_agree_with_the_exact_propagation() {
    for method in ["elements(6)", "ritz(degree = 6)", "modes(3)"] {
        let m = model(method, 0.0, "if t < 0.2 then 8 else 0", "");
        let (nl, li) = (run(&m, Mode::Nonlinear), run(&m, Mode::Linear));
        for (i, name) in nl.outputs.iter().enumerate() {
            let size = li.record.y[i].iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let gap = nl.record.y[i]
                .iter()
                .zip(&li.record.y[i])
                .fold(0.0f64, |a, (x, y)| a.max((x - y).abs()));
            let tol = if name == "slope" { 2e-4 } else { 1e-6 };
            assert!(gap <= tol * size, "{method} {name}: gap {gap}, size {size}");
        }
    }
}

/// Stiction: a torque below the breakaway level (0.3 < 0.5 N·m, gear 1) never moves the
/// rotor, and with the rotor held nothing pushes the beam either: everything stays at rest,
/// exactly. Above it (0.8 N·m) the arm moves, and after the torque ends friction stops the
/// rotor for good.
#[test]
fn stiction_holds_below_the_breakaway_torque() {
    let held = run(&model("elements(6)", 0.5, "0.3", ""), Mode::Nonlinear);
    for (name, y) in held.outputs.iter().zip(&held.record.y) {
        let most = y.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(
            most == 0.0,
            "{name} moved by {most} under a torque below breakaway"
        );
    }
    let moved = run(
        &model_for("elements(6)", 0.5, "if t < 0.2 then 8 else 0", "", 4.0),
        Mode::Nonlinear,
    );
    let rotor = &moved.record.y[0];
    assert!(rotor.iter().any(|v| v.abs() > 1e-3), "the arm did not move");
    assert!(moved.record.stats.events > 0);
    // Once stuck after the push, the rotor stays where it stopped (last tenth of the run).
    let tail = &rotor[rotor.len() * 9 / 10..];
    let spread = tail.iter().fold(0.0f64, |a, v| a.max((v - tail[0]).abs()));
    assert!(
        spread < 1e-9,
        "the rotor still moves by {spread} at the end"
    );
}

/// `initial blade.tip.position = 0.01` on a continuous link starts from the shape of least
/// strain energy with that tip deflection and the rotor at 0: the static deflection under a
/// tip force, w(x) = F x²(3l − x)/(6EI), whose tip slope is 3/(2l) times its tip deflection.
/// Cubic elements reproduce it exactly at the nodes; the tolerance 1e-6 covers the small
/// mass term that breaks ties in rigid directions.
#[test]
fn an_initial_tip_deflection_is_the_cantilevers_static_shape() {
    let l = 1.61;
    for method in ["elements(4)", "ritz(degree = 5)"] {
        let m = model(method, 0.5, "0", "initial blade.tip.position = 0.01 [m]");
        let r = run(&m, Mode::Nonlinear);
        let (rotor, tip, slope) = (r.record.y[0][0], r.record.y[1][0], r.record.y[2][0]);
        assert!(rotor.abs() < 1e-15, "{method}: rotor {rotor}");
        assert!((tip - 0.01).abs() < 1e-12, "{method}: tip {tip}");
        let want = 1.5 / l * 0.01;
        assert!(
            (slope - want).abs() <= 1e-6 * want,
            "{method}: slope {slope}, closed form {want}"
        );
    }
}
