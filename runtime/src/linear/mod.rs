//! Linear-analysis stage of the flexdyn pipeline: from a linearised second-order model
//! `M q'' + D q' + K q = B u`, `y = Cq q + Cv q'` to state space, poles, undamped modes,
//! transmission zeros, transfer-function polynomials and frequency responses.
//!
//! Numerical policy (why the code looks the way it does):
//!
//! * Nothing here forms `M⁻¹`; every solve with `M` goes through its Cholesky factor.
//! * Undamped modes come from `L⁻¹KL⁻ᵀ` (symmetric QR) and each flexible eigenvalue is then
//!   refined on the original pencil (inverse iteration + Rayleigh quotient, see
//!   `modal`); the dense reduction alone loses `(ω_max/ω)²·ε` on low modes of stiff
//!   chains.
//! * Poles are computed from a *modal, frequency-scaled* first-order form whose entries are
//!   of size `ω` rather than `ω²` (see [`poles`]), decoupled in closed form when the modal
//!   damping is diagonal, otherwise by Schur and then polished on `M s² + D s + K`.
//! * Zeros are computed by structured methods (constrained dynamics or state-space zero
//!   dynamics, see [`zeros`]), each refined and given an error estimate (see
//!   [`zero_check`]); polynomial coefficients are only ever *reported*, never rooted.
//! * General (non-symmetric) eigenvalues go through [`eig`]: isolation of decoupled
//!   eigenvalues, Parlett–Reinsch balancing and a Schur iteration with an iteration cap, so a
//!   failure is an error and never a hang.
//! * Failures are typed ([`LinearError`]); no function returns NaN.
//!
//! Tolerances (all relative, all named constants):
//!
//! | what | value | constant |
//! | --- | --- | --- |
//! | symmetry of `M`, `D`, `K` | `1e-10 · max abs(a_ij)` | [`SYMMETRY_REL_TOL`] |
//! | Cholesky pivot of `M` | `> 1e-12 · M_jj` | [`MASS_PIVOT_REL_TOL`] |
//! | rigid mode: eigenvalue of the equilibrated `K` below (`crate::modal::rigid_modes`) | `1e-12 · max` | `crate::modal::RIGID_STIFFNESS_REL_TOL` |
//! | `ω²` rounding of the reduced pencil (negative beyond it: an error) | `16ε · n · max ω²` | [`RIGID_MODE_REL_TOL`] |
//! | modal damping treated as diagonal | off-diagonal `≤ 64ε · max abs(Dm)` | [`poles::MODAL_DECOUPLING_REL_TOL`] |
//! | Markov parameter / `c M⁻¹ b` treated as zero | `1e-10` × its rounding scale | [`zeros::RELATIVE_DEGREE_REL_TOL`] |
//! | colocation `c ∥ b` | unit vectors equal to `64ε` | [`zeros::COLOCATION_TOL`] |
//! | zero reported as uncertain | estimated relative error `> 1e-6` | [`zero_check::ZERO_UNCERTAIN_REL_ERR`] |
//! | Schur / symmetric QR / SVD iteration cap | `30 · max(10, dim)` | [`eig::schur_max_iter`] |

mod analysis;
pub mod eig;
mod error;
mod freq;
mod modal;
mod model;
pub mod poles;
mod poly;
pub mod zero_check;
pub mod zeros;

#[cfg(test)]
mod tests;

pub use crate::modal::RIGID_MODE_REL_TOL;
pub use analysis::{Analysis, SisoAnalysis};
pub use error::LinearError;
pub use freq::{Bode, bode, frequency_response};
pub use modal::{Modal, modal_analysis};
pub use model::{MASS_PIVOT_REL_TOL, SYMMETRY_REL_TOL, SecondOrder, StateSpace};
pub use poles::{Mode, modes_from_poles, sort_canonical};
pub use poly::{Polynomial, TransferFunction};
pub use zero_check::ZERO_UNCERTAIN_REL_ERR;
pub use zeros::{
    Output, SisoZeros, ZeroMethod, ZeroReuse, ZeroSet, rosenbrock_relative_sigma_min,
    rosenbrock2_relative_sigma_min, siso_zeros,
};

/// Complex scalar used for poles, zeros and frequency responses.
pub type C64 = nalgebra::Complex<f64>;

/// Convenience alias for results of this module.
pub type Result<T> = std::result::Result<T, LinearError>;
