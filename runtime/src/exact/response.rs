//! Exact frequency response: the boundary-value problem solved at each complex s.
//!
//! Nondimensional form (ξ = x/l, σ = ρl⁴s²/EI = −λ⁴, torque scaled τ = Tl²/EI):
//!   Y'''' = λ⁴Y on (0, 1),
//!   Y(0) = 0,  εσY'(0) − Y''(0) = τ,  Y''(1) + κσY'(1) = 0,  Y'''(1) − ησY(1) = 0,
//! and θ = Y'(0)/l, y(l) = Y(1), y'(l) = Y'(1)/l. No modal truncation is involved.
//!
//! Two bases keep the 4×4 (3×3) system well conditioned for every s:
//! * |λ| > 1: exponentials e^{rξ}, r ∈ {±λ, ±iλ}, each anchored at the end where it
//!   is largest (e^{r(ξ−1)} if Re r ≥ 0, else e^{rξ}), so every basis function and
//!   its scaled derivatives are bounded by 1 on [0, 1]: no cosh/sinh overflow, and
//!   the growing and decaying parts never cancel.
//! * |λ| ≤ 1: the Taylor-regular (Krylov–Duncan) basis uₘ(ξ) = Σ λ⁴ⁿ ξ⁴ⁿ⁺ᵐ/(4n+m)!,
//!   whose Wronskian is 1 at ξ = 0, where the exponentials would become nearly
//!   dependent (s → 0).

use nalgebra::{Complex, Matrix3, Matrix4, Vector3, Vector4};

use super::ExactError;
use super::characteristic::Nondimensional;

/// Complex double.
pub type C64 = Complex<f64>;

/// Exact transfer functions from hub torque T at one complex frequency s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Response {
    /// Rotor angle θ/T (rad/(N·m)) (colocated).
    pub rotor_angle: C64,
    /// Tip position y(l)/T = (lθ + w(l))/T (m/(N·m)).
    pub tip_position: C64,
    /// Absolute tip slope y'(l)/T = (θ + w'(l))/T (rad/(N·m)).
    pub tip_slope: C64,
}

/// Nondimensional boundary quantities for τ = 1: (Y'(0), Y(1), Y'(1)).
pub(super) type Boundary = [C64; 3];

/// Solves the BVP for τ = 1 at σ = ρl⁴s²/EI, choosing the basis by |λ| = |σ|^{1/4}.
///
/// Formula: see module docs. Tolerance: relative error ~ cond × 1e-16, with the
/// condition number O(1) away from poles (row-equilibrated, bounded basis).
/// `s` is only used to label the error at a pole.
pub(super) fn solve_boundary(
    nd: &Nondimensional,
    sigma: C64,
    s: C64,
) -> Result<Boundary, ExactError> {
    if !(sigma.re.is_finite() && sigma.im.is_finite()) {
        return Err(ExactError::NonFinite("s²ρl⁴/EI overflowed"));
    }
    let solved = if sigma.norm() <= 1.0 {
        solve_series(nd, sigma)
    } else {
        solve_exponential(nd, sigma)
    };
    solved.ok_or(ExactError::Singular { re: s.re, im: s.im })
}

/// Krylov–Duncan values uₘ(1) = Σₙ qⁿ/(4n+m)!, m = 0..3, q = λ⁴ = −σ, |q| ≤ 1.
/// Tolerance: full double precision (13 terms, the last below 1/48!).
fn krylov_at_one(q: C64) -> [C64; 4] {
    let mut out = [C64::new(0.0, 0.0); 4];
    for (m, o) in out.iter_mut().enumerate() {
        let mut term = C64::new(1.0, 0.0);
        for j in 1..=m {
            term /= j as f64;
        }
        let mut sum = term;
        for n in 0..12usize {
            let k = (4 * n + m) as f64;
            term *= q / ((k + 1.0) * (k + 2.0) * (k + 3.0) * (k + 4.0));
            sum += term;
        }
        *o = sum;
    }
    out
}

/// Small-|λ| solve in the Krylov–Duncan basis; unknowns p = (Y'(0), Y''(0), Y'''(0)).
///
/// Formula: Y = p₁u₁ + p₂u₂ + p₃u₃ (Y(0) = 0 built in), uₘ' = uₘ₋₁, u₀' = q u₃;
/// rows: hub εσp₁ − p₂ = 1; moment Y''(1) + κσY'(1) = 0; shear Y'''(1) − ησY(1) = 0.
/// Tolerance: ~1e-15 relative away from poles (|q| ≤ 1, entries O(1)).
pub(super) fn solve_series(nd: &Nondimensional, sigma: C64) -> Option<Boundary> {
    let q = -sigma;
    let [u0, u1, u2, u3] = krylov_at_one(q);
    let zero = C64::new(0.0, 0.0);
    let one = C64::new(1.0, 0.0);
    // Rows of Y(1), Y'(1), Y''(1), Y'''(1) in terms of (p1, p2, p3).
    let y = [u1, u2, u3];
    let y1 = [u0, u1, u2];
    let y2 = [q * u3, u0, u1];
    let y3 = [q * u2, q * u3, u0];
    let es = sigma * nd.epsilon;
    let ks = sigma * nd.kappa;
    let ns = sigma * nd.eta;
    let m = Matrix3::new(
        es,
        -one,
        zero,
        y2[0] + ks * y1[0],
        y2[1] + ks * y1[1],
        y2[2] + ks * y1[2],
        y3[0] - ns * y[0],
        y3[1] - ns * y[1],
        y3[2] - ns * y[2],
    );
    let rhs = Vector3::new(one, zero, zero);
    let (m, rhs) = equilibrate3(m, rhs);
    // Fixed size 3×3/4×4; a singular system is None, passed on to the caller.
    #[allow(clippy::disallowed_methods)]
    let p = m.lu().solve(&rhs)?;
    let out = [
        p[0],
        p[0] * y[0] + p[1] * y[1] + p[2] * y[2],
        p[0] * y1[0] + p[1] * y1[1] + p[2] * y1[2],
    ];
    finite(out)
}

/// Large-|λ| solve in the anchored exponential basis.
///
/// Formula: Y = Σⱼ cⱼ φⱼ(ξ), φⱼ = e^{rⱼ(ξ−ξⱼ)} with rⱼ = ρⱼλ, ρⱼ ∈ {1, −1, i, −i},
/// ξⱼ = 1 if Re rⱼ ≥ 0 else 0; scaled derivatives Y⁽ᵏ⁾/λᵏ = Σ ρⱼᵏ cⱼ φⱼ. Rows
/// (divided by λ², λ², λ³): Y(0) = 0; −ελ³Ŷ'(0) − Ŷ''(0) = 1/λ²;
/// Ŷ''(1) − κλ³Ŷ'(1) = 0; Ŷ'''(1) + ηλŶ(1) = 0. Tolerance: ~1e-15 relative away
/// from poles (all entries bounded, rows equilibrated).
pub(super) fn solve_exponential(nd: &Nondimensional, sigma: C64) -> Option<Boundary> {
    let q = -sigma;
    // Principal fourth root: arg λ ∈ (−π/4, π/4], hence Re λ ≥ |Im λ|.
    let lam = q.sqrt().sqrt();
    let i = C64::i();
    let one = C64::new(1.0, 0.0);
    let rho = [one, -one, i, -i];
    let mut phi0 = [one; 4];
    let mut phi1 = [one; 4];
    for j in 0..4 {
        let r = rho[j] * lam;
        if r.re >= 0.0 {
            phi0[j] = (-r).exp();
        } else {
            phi1[j] = r.exp();
        }
    }
    let l3 = lam * lam * lam;
    let mut m = Matrix4::<C64>::zeros();
    for j in 0..4 {
        let p = rho[j];
        m[(0, j)] = phi0[j];
        m[(1, j)] = (-(l3 * nd.epsilon) * p - p * p) * phi0[j];
        m[(2, j)] = (p * p - l3 * nd.kappa * p) * phi1[j];
        m[(3, j)] = (p * p * p + lam * nd.eta) * phi1[j];
    }
    let rhs = Vector4::new(
        C64::new(0.0, 0.0),
        one / (lam * lam),
        C64::new(0.0, 0.0),
        C64::new(0.0, 0.0),
    );
    let (m, rhs) = equilibrate4(m, rhs);
    // Fixed size 3×3/4×4; a singular system is None, passed on to the caller.
    #[allow(clippy::disallowed_methods)]
    let c = m.lu().solve(&rhs)?;
    let mut d0 = C64::new(0.0, 0.0);
    let mut v1 = C64::new(0.0, 0.0);
    let mut d1 = C64::new(0.0, 0.0);
    for j in 0..4 {
        d0 += rho[j] * phi0[j] * c[j];
        v1 += phi1[j] * c[j];
        d1 += rho[j] * phi1[j] * c[j];
    }
    finite([lam * d0, v1, lam * d1])
}

/// None (reported as a pole) when the solve produced ±∞/NaN: s is numerically on a pole.
fn finite(out: Boundary) -> Option<Boundary> {
    out.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(out)
}

/// Divides each row (and its right-hand side) by its largest entry modulus.
fn equilibrate4(mut m: Matrix4<C64>, mut rhs: Vector4<C64>) -> (Matrix4<C64>, Vector4<C64>) {
    for r in 0..4 {
        let scale = (0..4).map(|c| m[(r, c)].norm()).fold(0.0, f64::max);
        if scale > 0.0 && scale.is_finite() {
            for c in 0..4 {
                m[(r, c)] /= scale;
            }
            rhs[r] /= scale;
        }
    }
    (m, rhs)
}

fn equilibrate3(mut m: Matrix3<C64>, mut rhs: Vector3<C64>) -> (Matrix3<C64>, Vector3<C64>) {
    for r in 0..3 {
        let scale = (0..3).map(|c| m[(r, c)].norm()).fold(0.0, f64::max);
        if scale > 0.0 && scale.is_finite() {
            for c in 0..3 {
                m[(r, c)] /= scale;
            }
            rhs[r] /= scale;
        }
    }
    (m, rhs)
}
