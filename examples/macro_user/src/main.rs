//! A user's crate: the seed's arm generated at compile time by `flexdyn::model!`, analysed
//! and simulated with the runtime the command line uses.
//!
//! * no argument: M(0), K and the poles; then the same arm by Rayleigh–Ritz
//!   (`ritz(degree = 5)` with modal damping), its lowest flexible pole; then the two-link
//!   arm (a lumped upper arm, a forearm by cubic elements) with gravity off, its lowest
//!   flexible pole;
//! * `simulate`: the file's `bang_bang` experiment, run from the generated model, as CSV on
//!   stdout (the columns and formatting of `flexdyn simulate --csv`);
//! * `pd`: the seed's arm under a PD hub controller written as a Rust closure, as CSV (the
//!   same law as the `hold` experiment of `examples/seed_arm_pd.flex`).
#![warn(missing_docs, missing_debug_implementations)]
#![warn(clippy::pedantic)]

use flexdyn::nalgebra::SVector;
use flexdyn::runtime::model::MechanicalModel;
use flexdyn::runtime::sim::Feedback;
use flexdyn::simulate::Mode;

// The path is relative to this crate's Cargo.toml.
flexdyn::model!("../seed_arm.flex");

flexdyn::model!("../seed_ritz.flex");

flexdyn::model!("../seed_arm_pd.flex");

// A chain with continuous links: checked here, assembled at run time by flexdyn's
// floating-frame chain.
flexdyn::model!("../two_link_arm.flex");

#[cfg(feature = "uniform10")]
flexdyn::model!("../uniform10.flex");

fn main() {
    match std::env::args().nth(1).as_deref() {
        None => report(),
        Some("simulate") => simulate(),
        Some("pd") => pd(),
        Some(other) => {
            eprintln!("usage: macro_user [simulate | pd] (not `{other}`)");
            std::process::exit(2);
        }
    }
}

/// The mode `flexdyn simulate` takes by default for the file.
fn default_mode(linear: bool) -> Mode {
    if linear { Mode::Linear } else { Mode::Nonlinear }
}

/// Print a run as `flexdyn simulate --csv` writes it.
fn print_csv(outputs: &[&str], inputs: &[&str], rec: &flexdyn::runtime::sim::Record) {
    let mut out = std::io::stdout().lock();
    if let Err(e) = flexdyn::simulate::write_csv(&mut out, outputs, inputs, rec) {
        eprintln!("cannot write the CSV: {e}");
        std::process::exit(1);
    }
}

fn simulate() {
    let p = seed_arm::Params::default();
    let experiment = seed_arm::experiments::BangBang(p);
    let mode = default_mode(seed_arm::LINEAR_BY_DEFAULT);
    match flexdyn::simulate::run_generated(&p, &experiment, mode) {
        Ok(rec) => print_csv(&seed_arm::OUTPUTS, &seed_arm::INPUTS, &rec),
        Err(e) => {
            eprintln!("simulation failed: {e}");
            std::process::exit(1);
        }
    }
}

/// torque = kp (0.3 − rotor) − kd · speed, as a closure of the outputs.
fn pd() {
    let p = seed_arm_pd::Params::default();
    let (rotor, speed) = (0, 1);
    let law = Feedback::new(seed_arm_pd::NU, |_t: f64, y: &[f64], u: &mut [f64]| {
        u[0] = p.kp * (0.3 - y[rotor]) - p.kd * y[speed];
    });
    let grid = flexdyn::runtime::sim::Grid {
        dt: 0.002,
        count: 1501,
    };
    // Tighter than the default, so the closure's run is a reference for the exact one.
    let tol = flexdyn::runtime::sim::ode::Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let mode = default_mode(seed_arm_pd::LINEAR_BY_DEFAULT);
    match flexdyn::simulate::run_mechanical(&p, &law, grid, mode, Some(tol), None, &mut |_| {}, None)
    {
        Ok(rec) => print_csv(&seed_arm_pd::OUTPUTS, &seed_arm_pd::INPUTS, &rec),
        Err(e) => {
            eprintln!("simulation failed: {e}");
            std::process::exit(1);
        }
    }
}

fn report() {
    let p = seed_arm::Params::default();
    let q = SVector::<f64, { seed_arm::DOF }>::zeros();
    println!("model {} ({} DOF): {:?}", seed_arm::NAME, seed_arm::DOF, seed_arm::COORDINATES);
    println!("M(0) ={}", seed_arm::mass_matrix(&p, &q));
    println!("K ={}", seed_arm::stiffness_matrix(&p));
    match p.poles() {
        Ok(poles) => {
            println!("poles:");
            for s in poles {
                println!("  {:>12.6} {:+12.6}i", s.re, s.im);
            }
        }
        Err(e) => {
            eprintln!("no poles: {e}");
            std::process::exit(1);
        }
    }
    // A continuous link: linear, M constant, D with the file's modal damping.
    let r = seed_ritz::Params::default();
    match seed_ritz::state_space(&r) {
        Ok(ss) => {
            let first = lowest_flexible_pole(&ss.to_dynamic().a);
            println!("seed_ritz ({} DOF): lowest flexible pole {first}", seed_ritz::DOF);
        }
        Err(e) => {
            eprintln!("seed_ritz: no state space: {e}");
            std::process::exit(1);
        }
    }
    // A chain with continuous links, without gravity so that rest is an equilibrium.
    let arm = two_link_arm::Params {
        g0: 0.0,
        ..two_link_arm::Params::default()
    };
    match two_link_arm::state_space(&arm) {
        Ok(ss) => {
            let first = lowest_flexible_pole(&ss.to_dynamic().a);
            println!("two_link_arm ({} DOF): lowest flexible pole {first}", two_link_arm::DOF);
        }
        Err(e) => {
            eprintln!("two_link_arm: no state space: {e}");
            std::process::exit(1);
        }
    }
    #[cfg(feature = "uniform10")]
    {
        let u = uniform10::Params::default();
        println!("uniform10: {} DOF, M(0)[0][0] = {}", u.dof(), u.mass(&[0.0; 11])[(0, 0)]);
    }
}

/// The pole with the smallest positive imaginary part (the first flexible mode). A free
/// rigid-body motion's double pole at 0 comes out of the eigensolver at rounding level
/// (√ε times the frequencies, ~1e-6 rad/s here): imaginary parts below 1e-3 rad/s are
/// not modes.
fn lowest_flexible_pole(a: &flexdyn::nalgebra::DMatrix<f64>) -> String {
    match flexdyn::runtime::linear::eig::eigenvalues(a, "A") {
        Ok(poles) => poles
            .iter()
            .filter(|s| s.im > 1e-3)
            .min_by(|x, y| x.im.total_cmp(&y.im))
            .map_or_else(|| "none".to_string(), |s| format!("{:.6} {:+.6}i", s.re, s.im)),
        Err(e) => format!("none ({e})"),
    }
}
