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
//! * Zeros of y(l)/T: the torque is free, so the hub row (and with it ε and θ = Y'(0))
//!   drops out; Y(1) = 0 makes the shear condition Y'''(1) = 0 and removes η; the 3×3
//!   determinant of {Y''(1) − κλ⁴Y'(1) = 0, Y'''(1) = 0, Y(1) = 0} over (a, c, B) is
//!   −2T(λ) with T(λ) = sin λ + sinh λ + κλ³(cos λ − cosh λ) (linear in κλ³, both
//!   coefficients expanded by hand), independent of ε and η; for κ = 0 it is eq. 2.48:
//!   **confirmed**, and the 4×4 determinant in s of tests/reference/hub_beam_tip_zeros.py
//!   (classical basis, dimensional) agrees for κ > 0. T(iλ) = iT(λ) and T(−λ) = −T(λ),
//!   so each λ⁴ (one pair ±s) is met once in a quarter sector.
//!   - Real pairs: on λ = u(1 + i) (λ⁴ = −4u⁴ < 0), λ³ = 2u³(i − 1) and
//!     cos λ − cosh λ = −2i sin u sinh u give T = (1 + i)(sin u cosh u + cos u sinh u +
//!     4κu³ sin u sinh u), zero iff tan u = −q(u), q = 1/(coth u + 4κu³) ∈ (0, 1).
//!     No root in (0, π/2] (the bracket is positive there); on ((k − ½)π, kπ) it changes
//!     sign, and tan u + q(u) is increasing (sec² ≥ 1, q' ≥ −12κu²/(coth u + 4κu³)² ≥
//!     −¾/(u coth u) ≥ −¾ by (a + b)² ≥ 4ab): exactly one root u_k there, and
//!     s = ±2u_k²√(EI/ρl⁴) (μ = √2 u): **confirmed** for κ = 0.
//!   - Imaginary pairs (κ > 0 only): on real λ (λ⁴ > 0, s = ±iλ²√(EI/ρl⁴)), T = 0 iff
//!     φ(λ) = κλ³ − p(λ) = 0, p = (sinh λ + sin λ)/(cosh λ − cos λ) → ∞ at 0, → 1 at ∞,
//!     so φ goes from −∞ to +∞. p' = −2 sin λ sinh λ/(cosh λ − cos λ)², so at a root
//!     φ' = 3p/λ − p' has the sign of 3(S + s)(C − c) + 2λ sS > 0 (sin λ ≥ 0 below π;
//!     beyond, 3(S − 1)(C − 1) > 2λS): every root is an upward crossing, so there is
//!     exactly one. For κ = 0, T = sin λ + sinh λ > 0 for real λ > 0: none.
//!   - Zeros off both axes: asymptotically none (Rouché on e^{(1+i)λ} =
//!     1 + (1 + i)/(κλ³ − 1) puts one root near each kπ(1 + i), the diagonal ones), and
//!     [`ExactBeam::tip_zero_pairs`] certifies each answer: it counts the zeros in the
//!     disc by the argument principle, with a step rule that cannot skip a winding, and
//!     refuses to answer when the count differs from the roots found on the axes.
//! * Zeros of y'(l)/T: Y'(1) = 0 makes the moment condition Y''(1) = 0 and removes κ; the
//!   determinant of {Y'(1)/λ, Y''(1)/λ², Y'''(1)/λ³ + ηλY(1)} over (a, c, B) is 2Sl(λ),
//!   Sl(λ) = cos λ + cosh λ + ηλ(sinh λ − sin λ) (expanded by hand; the 4×4 determinant of
//!   the script agrees). Sl(iλ) = Sl(λ), Sl(0) = 2. On real λ > 0 both terms are positive
//!   (cosh λ > 1, sinh λ > sin λ): no imaginary pairs. On the diagonal
//!   Sl = 2[cos u cosh u − ηu(sin u cosh u − cos u sinh u)], real: real pairs
//!   s = ±2u_k²√(EI/ρl⁴), found by a scan and certified by the same argument-principle
//!   count ([`ExactBeam::tip_slope_zeros`]). η = 0 gives cos u = 0, u_k = (k − ½)π.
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
//!   then refines by Brent to 4 ulp. The tip zeros (not a self-adjoint problem: no
//!   Wittrick–Williams count) are bracketed one per proved interval and certified by the
//!   argument principle.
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
    /// The tip-zero count by the argument principle failed or disagrees with the roots
    /// found on the axes.
    #[error("tip zeros not certified on |λ| = {radius}: {why}")]
    TipZeroCount {
        /// Radius of the counting circle in the λ plane.
        radius: f64,
        /// What went wrong.
        why: String,
    },
    /// A supposed eigenvalue does not make the BVP singular.
    #[error("λ = {lambda} is not an eigenvalue (null-vector residual {residual})")]
    NotAnEigenvalue {
        /// The λ tried.
        lambda: f64,
        /// Relative residual of the best null vector.
        residual: f64,
    },
}

/// One pair of zeros of the tip position y(l)/T.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TipZeroPair {
    /// s = ±σ, σ > 0 (1/s): non-minimum phase.
    Real(f64),
    /// s = ±iω, ω > 0 (rad/s): only with payload rotary inertia.
    Imaginary(f64),
}

impl TipZeroPair {
    /// |s| of both zeros of the pair.
    pub fn modulus(&self) -> f64 {
        match *self {
            Self::Real(x) | Self::Imaginary(x) => x,
        }
    }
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

    /// Moduli μ_k = √2 u_k of the first k roots λ = μe^{iπ/4} of T(λ) on the diagonal
    /// (u_k: the root of sin u cosh u + cos u sinh u + 4κu³ sin u sinh u in
    /// ((k − ½)π, kπ), exactly one there; see the module docs). The real tip zeros are
    /// s = ±μ_k²√(EI/ρl⁴).
    pub fn tip_zero_mus(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let kappa = self.nondimensional()?.kappa;
        let pi = std::f64::consts::PI;
        (1..=k)
            .map(|j| {
                let a = (j as f64 - 0.5) * pi;
                let b = j as f64 * pi;
                let u = brent(|u| characteristic::tip_zero_function(kappa, u), a, b)?;
                Ok(std::f64::consts::SQRT_2 * u)
            })
            .collect()
    }

    /// The real root λ of T(λ) (only with J_c > 0; exactly one, see the module docs): the
    /// tip zeros s = ±iλ²√(EI/ρl⁴). None for J_c = 0.
    pub fn tip_imaginary_zero_lambda(&self) -> Result<Option<f64>, ExactError> {
        let kappa = self.nondimensional()?.kappa;
        if kappa == 0.0 {
            return Ok(None);
        }
        let f = |x: f64| characteristic::tip_imaginary_function(kappa, x);
        // −T < 0 while κλ⁴ < 2 (there −T ≈ κλ⁵ − 2λ), and −T > 0 once κλ³ is large.
        let a = 0.5 * (2.0 / kappa).powf(0.25).min(1.0);
        let mut b = 2.0 * a;
        // (NaN is not > 0: it keeps doubling into the error below.)
        while f(b).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            b *= 2.0;
            if !b.is_finite() || b > 1e6 {
                return Err(ExactError::NonFinite("imaginary tip zero bracket"));
            }
        }
        Ok(Some(brent(f, a, b)?))
    }

    /// The k tip-position zero pairs of smallest modulus, ascending |s|: real pairs ±σ
    /// and, with payload rotary inertia, one imaginary pair ±iω.
    ///
    /// Certified: the roots on the two axes are found by bracketing (exactly one per
    /// interval, proved in the module docs), and the argument principle on a circle
    /// between the k-th and the next (`characteristic::count_tip_zeros_inside`, with a
    /// step rule that cannot skip a winding) must count exactly k pairs inside, i.e. no zero
    /// off the axes and none missed; otherwise an error, never a shorter list.
    pub fn tip_zero_pairs(&self, k: usize) -> Result<Vec<TipZeroPair>, ExactError> {
        let kappa = self.nondimensional()?.kappa;
        let w = self.frequency_scale()?;
        if k == 0 {
            return Ok(Vec::new());
        }
        // (|λ|, pair): |s| = |λ|²√(EI/ρl⁴) is monotone in |λ|.
        let mut found: Vec<(f64, TipZeroPair)> = self
            .tip_zero_mus(k + 1)?
            .into_iter()
            .map(|m| (m, TipZeroPair::Real(w * m * m)))
            .collect();
        if let Some(x) = self.tip_imaginary_zero_lambda()? {
            found.push((x, TipZeroPair::Imaginary(w * x * x)));
        }
        found.sort_by(|a, b| a.0.total_cmp(&b.0));
        let radius = 0.5 * (found[k - 1].0 + found[k].0);
        let counted = characteristic::count_tip_zeros_inside(kappa, radius)
            .map_err(|e| count_error(radius, e))?;
        if counted != k {
            return Err(ExactError::TipZeroCount {
                radius,
                why: format!(
                    "the argument principle counts {counted} pairs, {k} lie on the axes \
                     (zeros off the axes are not computed)"
                ),
            });
        }
        Ok(found.into_iter().take(k).map(|(_, p)| p).collect())
    }

    /// First k real zeros of y(l)/T: the zeros are s = ±σ_k, σ_k = μ_k²√(EI/ρl⁴)
    /// (non-minimum phase). Returns the positive σ_k (1/s), certified as in
    /// [`Self::tip_zero_pairs`].
    pub fn tip_zeros(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let extra = usize::from(self.nondimensional()?.kappa > 0.0);
        Ok(self
            .tip_zero_pairs(k + extra)?
            .into_iter()
            .filter_map(|p| match p {
                TipZeroPair::Real(s) => Some(s),
                TipZeroPair::Imaginary(_) => None,
            })
            .take(k)
            .collect())
    }

    /// Moduli μ_k = √2 u_k of the first k roots λ = μe^{iπ/4} of the tip-slope function
    /// Sl(λ) (u_k: the roots of cos u cosh u − ηu(sin u cosh u − cos u sinh u), by a
    /// sign-change scan; their completeness is certified in [`Self::tip_slope_zeros`]).
    pub fn tip_slope_zero_mus(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let eta = self.nondimensional()?.eta;
        let cfg = ScanConfig {
            start: 0.0,
            step: std::f64::consts::FRAC_PI_8,
            max_x: (k as f64 + 3.0) * std::f64::consts::PI,
        };
        let us = first_roots_with(|u| characteristic::slope_zero_function(eta, u), k, &cfg)?;
        Ok(us
            .into_iter()
            .map(|u| std::f64::consts::SQRT_2 * u)
            .collect())
    }

    /// First k zeros of the tip slope y'(l)/T: s = ±σ_k, σ_k = μ_k²√(EI/ρl⁴), real pairs
    /// only (see the module docs; independent of J_c). Returns the positive σ_k (1/s).
    ///
    /// Certified as [`Self::tip_zero_pairs`]: the argument principle on a circle between
    /// the k-th root and the next must count exactly k pairs inside.
    pub fn tip_slope_zeros(&self, k: usize) -> Result<Vec<f64>, ExactError> {
        let eta = self.nondimensional()?.eta;
        let w = self.frequency_scale()?;
        if k == 0 {
            return Ok(Vec::new());
        }
        let mus = self.tip_slope_zero_mus(k + 1)?;
        let radius = 0.5 * (mus[k - 1] + mus[k]);
        let counted = characteristic::count_slope_zeros_inside(eta, radius)
            .map_err(|e| count_error(radius, e))?;
        if counted != k {
            return Err(ExactError::TipZeroCount {
                radius,
                why: format!(
                    "tip slope: the argument principle counts {counted} pairs, {k} lie on \
                     the diagonal (zeros off it are not computed)"
                ),
            });
        }
        Ok(mus.into_iter().take(k).map(|m| w * m * m).collect())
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
            clamped: false,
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

    /// The first k modes of the beam clamped at the root (θ ≡ 0, Ir irrelevant): the
    /// clamped–free beam with the tip payload (mc, J_c), at the colocated zeros λ
    /// ([`Self::colocated_zero_lambdas`]). Indices 1…k, no rigid mode; normalised so that
    ///   ∫ρ yₖyⱼ + mc yₖ(l)yⱼ(l) + J_c yₖ'(l)yⱼ'(l) = I_c δₖⱼ,  ∫EI yₖ''yⱼ'' = ωₖ² I_c δₖⱼ,
    /// I_c = ρl³/3 + mc l² + J_c (the same orthogonality argument as the free modes', whose
    /// hub term vanishes with θ), tip displacement > 0, `hub_slope` exactly 0.
    pub fn clamped_modes(&self, k: usize) -> Result<Vec<Mode>, ExactError> {
        let ctx = modes::ModeContext {
            nd: self.nondimensional()?,
            clamped: true,
            ir: 0.0,
            rho: self.rho,
            l: self.l,
            mc: self.mc,
            jc: self.jc,
            omega_scale: self.frequency_scale()?,
            total_inertia: self.rho * self.l.powi(3) / 3.0 + self.mc * self.l * self.l + self.jc,
        };
        self.colocated_zero_lambdas(k)?
            .into_iter()
            .enumerate()
            .map(|(i, lam)| modes::flexible_mode(&ctx, i + 1, lam))
            .collect()
    }
}

fn count_error(radius: f64, e: characteristic::CountFailure) -> ExactError {
    ExactError::TipZeroCount {
        radius,
        why: match e {
            characteristic::CountFailure::TooClose => {
                "the circle passes within rounding of a zero".into()
            }
            characteristic::CountFailure::Budget => "the step budget ran out".into(),
        },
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
