//! A user's crate: the seed's arm generated at compile time by `flexdyn::model!`, analysed
//! with the runtime the command line uses. Prints M(0), K and the poles.
#![warn(missing_docs, missing_debug_implementations)]
#![warn(clippy::pedantic)]

use flexdyn::nalgebra::SVector;
use flexdyn::runtime::model::MechanicalModel;

// The path is relative to this crate's Cargo.toml.
flexdyn::model!("../seed_arm.flex");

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
    #[cfg(feature = "uniform10")]
    {
        let u = uniform10::Params::default();
        println!("uniform10: {} DOF, M(0)[0][0] = {}", u.dof(), u.mass(&[0.0; 11])[(0, 0)]);
    }
}
