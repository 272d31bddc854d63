//! Exact-solution stage of the flexdyn pipeline: closed-form poles, zeros, modes and frequency response of the rotating hub–beam–payload.
//!
//! The model: a uniform Euler–Bernoulli beam (length l, mass per length ρ,
//! stiffness EI) clamped to a rotor (inertia Ir, angle θ, torque T), with a tip
//! payload of mass mc and optional rotary inertia J_c, moving in a horizontal
//! plane without damping; y(x, t) = xθ + w(x, t), small deflections. Everything
//! here is exact (no modal truncation) and is meant as the reference the
//! truncated models of later stages are checked against.
//!
//! # Derivation (checked, not copied)
//!
//! Hamilton's principle with T_kin = ½Irθ̇² + ½∫ρẏ² + ½mc ẏ(l)² + ½J_c ẏ'(l)²,
//! V = ½∫EI y''², virtual work Tδθ and y(0) = 0, y'(0) = θ gives
//!   EI y'''' + ρÿ = 0,  EI y'''(l) = mc ÿ(l),  EI y''(l) = −J_c ÿ'(l),
//!   Ir θ̈ − EI y''(0) = T.
//! With y = Y(ξ)e^{st}, ξ = x/l, λ⁴ = −ρl⁴s²/EI (so s = iω gives ω = λ²√(EI/ρl⁴)),
//! ε = Ir/ρl³, η = mc/ρl, κ = J_c/ρl³ and τ = Tl²/EI:
//!   Y'''' = λ⁴Y, Y(0) = 0, −ελ⁴Y'(0) − Y''(0) = τ,
//!   Y''(1) = κλ⁴Y'(1), Y'''(1) = −ηλ⁴Y(1).
//! Writing Y = a sin λξ + c sinh λξ + B(cos λξ − cosh λξ), the hub row gives
//! B = ελ³(a + c)/2 (free vibration) and the 2×2 tip determinant expands
//! (the B² terms cancel identically) to −F(λ) with, for κ = 0,
//!   F = sin λ cosh λ − cos λ sinh λ + 2ηλ sin λ sinh λ
//!     + ελ³[1 + cos λ cosh λ + ηλ(cos λ sinh λ − sin λ cosh λ)],
//! i.e. the dissertation's eq. 2.43 is D = 2F: **confirmed**. With J_c (g = κλ³,
//! h = ηλ; s, c, S, C for sin, cos, sinh, cosh of λ) it generalises to
//!   F = (sC − cS)(1 − gh) + 2h sS + 2g cC
//!     + ελ³[1 + cC + h(cS − sC) − g(sC + cS) + gh(1 − cC)].
//! * Colocated zeros of θ/T are the eigenvalues with θ ≡ 0 (hub clamped): the
//!   bracket multiplying ελ³, 1 + cC + ηλ(cS − sC) (+ κ terms) = 0:
//!   **confirmed** (it is the clamped–free beam with tip mass).
//! * Zeros of y(l)/T: Y(1) = 0 makes the shear condition Y'''(1) = 0 and removes
//!   η; the 3×3 determinant of {Y''(1) = 0, Y'''(1) = 0, Y(1) = 0} over (a, c, B)
//!   is exactly 2(sin λ + sinh λ), independent of ε and η: eq. 2.48 **confirmed**
//!   (for J_c = 0; with J_c it becomes 2(sin λ + sinh λ) + 2κλ³(cos λ − cosh λ),
//!   whose roots are not all on the diagonal, so [`ExactBeam::tip_zeros`] refuses
//!   J_c ≠ 0). On λ = u(1 + i): sin λ + sinh λ = (1 + i)(sin u cosh u + cos u sinh u),
//!   so the roots u_k ∈ ((k − ½)π, kπ) of tan u = −tanh u give λ⁴ = −4u⁴ < 0, i.e.
//!   real zeros s = ±2u_k²√(EI/ρl⁴) (μ = √2 u): **confirmed**. Zero density
//!   (indicator max(|cos φ|, |sin φ|) has corners only at the diagonals) and an
//!   argument-principle count in the tests show there are no other zeros.
//! * Orthogonality: for modes k ≠ j, multiply EI y_k'''' = ρω_k²y_k by y_j and
//!   integrate twice by parts; the boundary terms are −ω_k² times
//!   [Ir θ_kθ_j + mc y_k(l)y_j(l) + J_c y_k'(l)y_j'(l)], hence
//!   ω_k² M_kj = ∫EI y_k''y_j'' with
//!   M_kj = Irθ_kθ_j + ∫ρy_ky_j + mc y_k(l)y_j(l) + J_c y_k'(l)y_j'(l).
//!   The right side is symmetric, so M_kj = 0 for ω_k ≠ ω_j; normalising
//!   M_kk = I_T = Ir + ρl³/3 + mc l² + J_c makes the rigid mode y_0 = x.
//!
//! # Numerical approach
//! * Roots: [`roots::first_roots_counted`] scans the cosh-scaled characteristic
//!   function and certifies every bracket with the exact Wittrick–Williams count,
//!   then refines by Brent to 4 ulp.
//! * Frequency response: the 4×4 BVP solved at each complex s in a bounded
//!   exponential basis ([`response`]), never from modes.
//! * Modes: BVP null vector in a bounded basis, normalised to I_T ([`modes`]).

pub mod characteristic;
pub mod modes;
pub mod quadrature;
pub mod response;
pub mod roots;

#[cfg(test)]
mod tests;

use thiserror::Error;

pub use characteristic::Nondimensional;
pub use modes::Mode;
pub use quadrature::GaussLegendre;
pub use response::{C64, Response};
pub use roots::{RootError, ScanConfig, brent, first_roots, first_roots_counted, first_roots_with};

/// Errors of the exact-solution stage. No function returns NaN instead.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExactError {
    /// A physical or numerical parameter is out of range.
    #[error("invalid parameter {name} = {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// Root finding failed.
    #[error(transparent)]
    Root(#[from] RootError),
    /// The frequency response is evaluated at (or numerically on) a pole.
    #[error("boundary-value system is singular at s = {re} + {im}i (a pole)")]
    Singular {
        /// Re s.
        re: f64,
        /// Im s.
        im: f64,
    },
    /// An intermediate quantity overflowed.
    #[error("non-finite value: {0}")]
    NonFinite(&'static str),
    /// The requested quantity is not implemented for these parameters.
    #[error("unsupported: {0}")]
    Unsupported(&'static str),
    /// A supposed eigenvalue does not make the BVP singular.
    #[error("λ = {lambda} is not an eigenvalue (null-vector residual {residual})")]
    NotAnEigenvalue {
        /// The λ tried.
        lambda: f64,
        /// Relative residual of the best null vector.
        residual: f64,
    },
}

/// Uniform hub–beam–payload system, SI units.
///
/// The fields are public for convenience; every method validates them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactBeam {
    /// Rotor (hub) inertia Ir (kg·m²), ≥ 0.
    pub ir: f64,
    /// Mass per unit length ρ (kg/m), > 0.
    pub rho: f64,
    /// Beam length l (m), > 0.
    pub l: f64,
    /// Bending stiffness EI (N·m²), > 0.
    pub ei: f64,
    /// Tip payload mass mc (kg), ≥ 0.
    pub mc: f64,
    /// Payload rotary inertia about the tip J_c (kg·m²), ≥ 0 (0 in the dissertation).
    pub jc: f64,
}

/// Scan step for the characteristic functions. Correctness does not depend on
/// it (the Wittrick–Williams count forces subdivision); π/4 is a quarter of the
/// asymptotic root spacing, so subdivision is rare.
const SCAN_STEP: f64 = std::f64::consts::FRAC_PI_4;
/// Scan start: below the first root for any realistic parameters; checked by
/// the counter (a root below it is reported, not skipped silently).
const SCAN_START: f64 = 1e-3;

impl ExactBeam {
    /// Beam without payload rotary inertia (J_c = 0), validated.
    pub fn new(ir: f64, rho: f64, l: f64, ei: f64, mc: f64) -> Result<Self, ExactError> {
        let b = Self {
            ir,
            rho,
            l,
            ei,
            mc,
            jc: 0.0,
        };
        b.nondimensional()?;
        Ok(b)
    }

    /// The same beam with payload rotary inertia J_c (kg·m²).
    pub fn with_payload_inertia(self, jc: f64) -> Result<Self, ExactError> {
        let b = Self { jc, ..self };
        b.nondimensional()?;
        Ok(b)
    }

    /// Validates the fields and returns ε = Ir/ρl³, η = mc/ρl, κ = J_c/ρl³.
    pub fn nondimensional(&self) -> Result<Nondimensional, ExactError> {
        let positive = [("rho", self.rho), ("l", self.l), ("ei", self.ei)];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ExactError::InvalidParameter { name, value });
            }
        }
        let nonneg = [("ir", self.ir), ("mc", self.mc), ("jc", self.jc)];
        for (name, value) in nonneg {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ExactError::InvalidParameter { name, value });
            }
        }
        let rl3 = self.rho * self.l.powi(3);
        let nd = Nondimensional {
            epsilon: self.ir / rl3,
            eta: self.mc / (self.rho * self.l),
            kappa: self.jc / rl3,
        };
        if !(nd.epsilon.is_finite() && nd.eta.is_finite() && nd.kappa.is_finite()) {
            return Err(ExactError::NonFinite("nondimensional parameters"));
        }
        Ok(nd)
    }

    /// I_T = Ir + ρl³/3 + mc l² + J_c (kg·m²), the rigid-body inertia about the hub.
    pub fn total_inertia(&self) -> Result<f64, ExactError> {
        self.nondimensional()?;
        Ok(self.ir + self.rho * self.l.powi(3) / 3.0 + self.mc * self.l * self.l + self.jc)
    }

    /// √(EI/ρl⁴) (rad/s), so that ω = λ² × this. Formed as √(EI/ρ)/l², which is finite
    /// whenever the result is (l = 1e-9 m, EI = 1e300 N·m²: EI/ρl⁴ overflows, the scale is
    /// 8.6e167 rad/s); an unrepresentable scale is an error, not ∞.
    pub fn frequency_scale(&self) -> Result<f64, ExactError> {
        self.nondimensional()?;
        let scale = (self.ei / self.rho).sqrt() / (self.l * self.l);
        if scale.is_finite() && scale > 0.0 {
            Ok(scale)
        } else {
            Err(ExactError::NonFinite("frequency scale √(EI/ρl⁴)"))
        }
    }

    /// The pole characteristic function F(λ)/cosh λ (for J_c = 0, the dissertation's
    /// D(λ)/(2 cosh λ)); finite for every λ ≥ 0.
    pub fn characteristic_scaled(&self, lambda: f64) -> Result<f64, ExactError> {
        let nd = self.nondimensional()?;
        check_lambda(lambda)?;
        Ok(characteristic::pole_function(&nd, lambda))
    }

    /// The colocated-zero function Z(λ)/cosh λ (bracket multiplying ελ³).
    pub fn colocated_characteristic_scaled(&self, lambda: f64) -> Result<f64, ExactError> {
        let nd = self.nondimensional()?;
        check_lambda(lambda)?;
        Ok(characteristic::colocated_function(&nd, lambda))
    }

    /// Exact number of flexible poles with λ_k < λ (Wittrick–Williams).
    pub fn count_poles_below(&self, lambda: f64) -> Result<usize, ExactError> {
        let nd = self.nondimensional()?;
        check_lambda(lambda)?;
        Ok(characteristic::count_poles_below(&nd, lambda))
    }

    /// Exact number of colocated zeros with λ < λ (Wittrick–Williams, hub clamped).
    pub fn count_colocated_zeros_below(&self, lambda: f64) -> Result<usize, ExactError> {
        let nd = self.nondimensional()?;
        check_lambda(lambda)?;
        Ok(characteristic::count_colocated_below(&nd, lambda))
    }

    /// First k flexible-mode eigenvalues λ_k (ω_k = λ_k²√(EI/ρl⁴)), ascending,
    /// each certified by the exact count and refined to 4 ulp.
    pub fn pole_lambdas(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let nd = self.nondimensional()?;
        certified_roots(
            |x| characteristic::pole_function(&nd, x) / characteristic::pole_scale(&nd, x),
            |x| characteristic::count_poles_below(&nd, x),
            k,
        )
    }

    /// First k flexible natural frequencies ω_k (rad/s) (poles s = ±iω_k; the rigid
    /// mode adds a double pole at s = 0).
    pub fn pole_frequencies(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let w = self.frequency_scale()?;
        Ok(self
            .pole_lambdas(k)?
            .into_iter()
            .map(|x| w * x * x)
            .collect())
    }

    /// First k colocated-zero eigenvalues (clamped-hub beam with payload).
    pub fn colocated_zero_lambdas(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let nd = self.nondimensional()?;
        certified_roots(
            |x| {
                characteristic::colocated_function(&nd, x) / characteristic::colocated_scale(&nd, x)
            },
            |x| characteristic::count_colocated_below(&nd, x),
            k,
        )
    }

    /// First k zeros of θ/T as frequencies ω (rad/s): the zeros are s = ±iω.
    pub fn colocated_zero_frequencies(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let w = self.frequency_scale()?;
        Ok(self
            .colocated_zero_lambdas(k)?
            .into_iter()
            .map(|x| w * x * x)
            .collect())
    }

    /// Moduli μ_k = √2 u_k of the first k roots λ = μe^{iπ/4} of sin λ + sinh λ = 0
    /// (u_k: root of sin u cosh u + cos u sinh u in ((k − ½)π, kπ), exactly one there).
    /// Requires J_c = 0.
    pub fn tip_zero_mus(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        self.nondimensional()?;
        if self.jc != 0.0 {
            return Err(ExactError::Unsupported(
                "tip zeros with payload rotary inertia (they leave the real axis)",
            ));
        }
        let pi = std::f64::consts::PI;
        (1..=k)
            .map(|j| {
                let a = (j as f64 - 0.5) * pi;
                let b = j as f64 * pi;
                let u = brent(characteristic::tip_zero_function, a, b)?;
                Ok(std::f64::consts::SQRT_2 * u)
            })
            .collect()
    }

    /// First k real zeros of y(l)/T: the zeros are s = ±σ_k, σ_k = μ_k²√(EI/ρl⁴)
    /// (non-minimum phase). Returns the positive σ_k (1/s). Requires J_c = 0.
    pub fn tip_zeros(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let w = self.frequency_scale()?;
        Ok(self
            .tip_zero_mus(k)?
            .into_iter()
            .map(|m| w * m * m)
            .collect())
    }

    /// Exact θ/T, y(l)/T and y'(l)/T at complex s (s ≠ 0 and not a pole).
    ///
    /// Formula: the BVP of the module docs solved at s (no modes). Tolerance:
    /// ~1e-14 relative away from poles.
    pub fn response(&self, s: C64) -> Result<Response, ExactError> {
        let nd = self.nondimensional()?;
        if !(s.re.is_finite() && s.im.is_finite()) {
            return Err(ExactError::InvalidParameter {
                name: "s",
                value: if s.re.is_finite() { s.im } else { s.re },
            });
        }
        if s.re == 0.0 && s.im == 0.0 {
            // Rigid-body double pole.
            return Err(ExactError::Singular { re: 0.0, im: 0.0 });
        }
        let sigma = s * s * (self.rho * self.l.powi(4) / self.ei);
        let [d0, y1, d1] = response::solve_boundary(&nd, sigma, s)?;
        // τ = 1 ⇔ T = EI/l²: θ = Y'(0)/l, y(l) = Y(1), y'(l) = Y'(1)/l.
        let per_t = self.l * self.l / self.ei;
        let r = Response {
            rotor_angle: d0 * (per_t / self.l),
            tip_position: y1 * per_t,
            tip_slope: d1 * (per_t / self.l),
        };
        let ok = [r.rotor_angle, r.tip_position, r.tip_slope]
            .iter()
            .all(|z| z.re.is_finite() && z.im.is_finite());
        if ok {
            Ok(r)
        } else {
            Err(ExactError::Singular { re: s.re, im: s.im })
        }
    }

    /// Exact rotor-angle transfer function θ/T at s.
    pub fn rotor_angle_response(&self, s: C64) -> Result<C64, ExactError> {
        Ok(self.response(s)?.rotor_angle)
    }

    /// Exact tip-position transfer function y(l)/T at s.
    pub fn tip_position_response(&self, s: C64) -> Result<C64, ExactError> {
        Ok(self.response(s)?.tip_position)
    }

    /// Exact tip-slope transfer function y'(l)/T at s.
    pub fn tip_slope_response(&self, s: C64) -> Result<C64, ExactError> {
        Ok(self.response(s)?.tip_slope)
    }

    /// Responses at s = iω for each ω (rad/s).
    pub fn frequency_response(&self, omegas: &[f64]) -> Result<Vec<Response>, ExactError> {
        omegas
            .iter()
            .map(|&w| self.response(C64::new(0.0, w)))
            .collect()
    }

    /// The rigid mode (index 0) followed by the first k flexible modes, normalised
    /// to I_T (see [`modes`]).
    pub fn modes(&self, k: usize) -> Result<Vec<Mode>, ExactError> {
        let ctx = modes::ModeContext {
            nd: self.nondimensional()?,
            ir: self.ir,
            rho: self.rho,
            l: self.l,
            mc: self.mc,
            jc: self.jc,
            omega_scale: self.frequency_scale()?,
            total_inertia: self.total_inertia()?,
        };
        let mut out = Vec::with_capacity(k + 1);
        out.push(modes::rigid_mode(&ctx));
        for (i, lam) in self.pole_lambdas(k)?.into_iter().enumerate() {
            out.push(modes::flexible_mode(&ctx, i + 1, lam)?);
        }
        Ok(out)
    }
}

fn check_lambda(lambda: f64) -> Result<(), ExactError> {
    if lambda.is_finite() && lambda >= 0.0 {
        Ok(())
    } else {
        Err(ExactError::InvalidParameter {
            name: "lambda",
            value: lambda,
        })
    }
}

/// Counted scan over (SCAN_START, (k + 3)π + 1].
///
/// The upper end is provably enough: the count is ≥ J₀(λ) − 1 ≥ ⌊λ/π⌋ − 2
/// (clamped–clamped roots lie one per interval (iπ, (i+1)π), i ≥ 1), which is
/// ≥ k + 1 at λ = (k + 3)π. A root below SCAN_START (count > 0 there) is an error.
fn certified_roots<F, C>(f: F, count: C, k: usize) -> Result<Vec<f64>, ExactError>
where
    F: Fn(f64) -> f64,
    C: Fn(f64) -> usize,
{
    let below = count(SCAN_START);
    if below != 0 {
        return Err(ExactError::Root(RootError::Unresolved {
            a: 0.0,
            b: SCAN_START,
            count: below,
        }));
    }
    let cfg = ScanConfig {
        start: SCAN_START,
        step: SCAN_STEP,
        max_x: (k as f64 + 3.0) * std::f64::consts::PI + 1.0,
    };
    Ok(first_roots_counted(f, count, k, &cfg)?)
}
