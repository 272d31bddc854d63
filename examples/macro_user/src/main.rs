//! A user's crate: the seed's arm generated at compile time by `flexdyn::model!`, analysed
//! with the runtime the command line uses. Prints M(0), K and the poles; then the same arm
//! by Rayleigh–Ritz (`ritz(degree = 5)` with modal damping), its lowest flexible pole.
#![warn(missing_docs, missing_debug_implementations)]
#![warn(clippy::pedantic)]

use flexdyn::nalgebra::SVector;
use flexdyn::runtime::model::MechanicalModel;

// The path is relative to this crate's Cargo.toml.
flexdyn::model!("../seed_arm.flex");

flexdyn::model!("../seed_ritz.flex");

#[cfg(feature = "uniform10")]
flexdyn::model!("../uniform10.flex");

fn main() {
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
            let first = lowest_flexible_pole(&ss.to_dynamic().A);
            println!("seed_ritz ({} DOF): lowest flexible pole {first}", seed_ritz::DOF);
        }
        Err(e) => {
            eprintln!("seed_ritz: no state space: {e}");
            std::process::exit(1);
        }
    }
    #[cfg(feature = "uniform10")]
    {
        let u = uniform10::Params::default();
        println!("uniform10: {} DOF, M(0)[0][0] = {}", u.dof(), u.mass(&[0.0; 11])[(0, 0)]);
    }
}

/// The pole with the smallest positive imaginary part (the first flexible mode).
fn lowest_flexible_pole(a: &flexdyn::nalgebra::DMatrix<f64>) -> String {
    match flexdyn::runtime::model::eigenvalues(a.clone()) {
        Ok(poles) => poles
            .iter()
            .filter(|s| s.im > 1e-9)
            .min_by(|x, y| x.im.total_cmp(&y.im))
            .map_or_else(|| "none".to_string(), |s| format!("{:.6} {:+.6}i", s.re, s.im)),
        Err(e) => format!("none ({e})"),
    }
}
