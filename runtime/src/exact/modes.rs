//! Exact eigenfunctions of the hub–beam–payload system (assumed-modes data).
//!
//! Mode k: y_k(x) = xθ_k + w_k(x), with Y(ξ) = y(lξ) solving Y'''' = λ⁴Y, Y(0) = 0,
//! hub −ελ⁴Y'(0) − Y''(0) = 0, tip Y''(1) = κλ⁴Y'(1), Y'''(1) = −ηλ⁴Y(1). In the
//! classical form y_k(x) = C1 sin βx + C2 cos βx + C3 sinh βx + C4 cosh βx
//! (β = λ/l, C2 = −C4). Orthonormality (from the BVP by two integrations by
//! parts, see `super` docs):
//!   Ir θ_kθ_j + ∫₀ˡ ρ y_k y_j dx + mc y_k(l)y_j(l) + J_c y_k'(l)y_j'(l) = I_T δ_kj,
//!   ∫₀ˡ EI y_k'' y_j'' dx = ω_k² I_T δ_kj,
//! I_T = Ir + ρl³/3 + mc l² + J_c, so the rigid mode is y_0 = x (θ_0 = 1).
//! Sign convention: θ_k < 0 for flexible modes, which is the same as C4 > 0 when
//! Ir > 0 (the hub equation gives C4 = −Ir ω² θ_k/(2EIβ²)); it reproduces the
//! dissertation's C41 = 1.8912, C42 = 3.1696, C43 = 2.9715.
//!
//! Shapes are stored in bounded bases (never sinh/cosh, whose coefficients
//! nearly cancel for large λ): sin λξ, cos λξ, e^{−λξ}, e^{λ(ξ−1)} for λ ≥ 1, and
//! the Krylov–Duncan functions for λ < 1.

use nalgebra::{Matrix3, Vector3};

use super::ExactError;
use super::characteristic::Nondimensional;
use super::quadrature::GaussLegendre;

/// Internal representation of Y(ξ) (Y in metres, ξ = x/l).
#[derive(Debug, Clone, Copy, PartialEq)]
enum Shape {
    /// Y = lξ.
    Rigid,
    /// Y = c₀ sin λξ + c₁ cos λξ + c₂ e^{−λξ} + c₃ e^{λ(ξ−1)}.
    Exponential { lam: f64, c: [f64; 4] },
    /// Y = p₀u₁ + p₁u₂ + p₂u₃, uₘ = Σ qⁿξ⁴ⁿ⁺ᵐ/(4n+m)!, q = λ⁴.
    Krylov { lam: f64, p: [f64; 3] },
}

/// One normalised mode of the hub–beam–payload system.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// 0 for the rigid mode, k ≥ 1 for the k-th flexible mode.
    pub index: usize,
    /// λ_k = β_k l (0 for the rigid mode).
    pub lambda: f64,
    /// ω_k (rad/s).
    pub omega: f64,
    /// Hub slope θ_k = y_k'(0) (rad).
    pub hub_slope: f64,
    /// Tip displacement y_k(l) (m).
    pub tip_displacement: f64,
    /// Tip slope y_k'(l) (rad).
    pub tip_slope: f64,
    /// Classical coefficients [C1, C2, C3, C4] of sin βx, cos βx, sinh βx, cosh βx
    /// (m) (all 0 for the rigid mode).
    pub classical: [f64; 4],
    /// The dissertation's normalisation constant C4k = coefficient of cosh βx
    /// (= −C2). For the rigid mode: θ_0 = 1.
    pub normalization_constant: f64,
    length: f64,
    shape: Shape,
}

impl Mode {
    /// y, y', y'', y''' at x ∈ [0, l] in SI units (m, rad, 1/m, 1/m²).
    ///
    /// Formula: Y⁽ᵏ⁾(ξ)/lᵏ from the stored bounded basis. Tolerance: ~1e-15 relative
    /// to the mode amplitude (no cancelling terms).
    pub fn derivatives(&self, x: f64) -> Result<[f64; 4], ExactError> {
        let l = self.length;
        if !(x.is_finite() && (-1e-12 * l..=l * (1.0 + 1e-12)).contains(&x)) {
            return Err(ExactError::InvalidParameter {
                name: "x (must lie in [0, l])",
                value: x,
            });
        }
        let xi = (x / l).clamp(0.0, 1.0);
        let d = shape_derivatives(&self.shape, l, xi);
        Ok([d[0], d[1] / l, d[2] / (l * l), d[3] / (l * l * l)])
    }

    /// y_k(x) (m).
    pub fn displacement(&self, x: f64) -> Result<f64, ExactError> {
        Ok(self.derivatives(x)?[0])
    }
}

/// ξ-derivatives Y, Y', Y'', Y''' of a shape at ξ.
///
/// Formula: exponential basis (sin, cos, e^{−λξ}, e^{λ(ξ−1)}) with derivative
/// factors λᵏ; Krylov basis with uₘ⁽ᵏ⁾ = uₘ₋ₖ (k ≤ m), q·uₘ₋ₖ₊₄ (k > m).
/// Tolerance: ~1e-16 relative to the coefficient sizes (all basis functions ≤ 1
/// in modulus on [0, 1], no cancellation).
fn shape_derivatives(shape: &Shape, l: f64, xi: f64) -> [f64; 4] {
    match *shape {
        Shape::Rigid => [l * xi, l, 0.0, 0.0],
        Shape::Exponential { lam, c } => {
            let (s, co) = (lam * xi).sin_cos();
            let em = (-lam * xi).exp();
            let ep = (lam * (xi - 1.0)).exp();
            let hat = [
                c[0] * s + c[1] * co + c[2] * em + c[3] * ep,
                c[0] * co - c[1] * s - c[2] * em + c[3] * ep,
                -c[0] * s - c[1] * co + c[2] * em + c[3] * ep,
                -c[0] * co + c[1] * s - c[2] * em + c[3] * ep,
            ];
            [
                hat[0],
                lam * hat[1],
                lam * lam * hat[2],
                lam.powi(3) * hat[3],
            ]
        }
        Shape::Krylov { lam, p } => {
            let q = lam.powi(4);
            let u = krylov(q, xi);
            // uₘ⁽ᵏ⁾ = uₘ₋ₖ for k ≤ m, q·uₘ₋ₖ₊₄ otherwise.
            let du = |m: usize, k: usize| if k <= m { u[m - k] } else { q * u[m + 4 - k] };
            let mut out = [0.0; 4];
            for (k, o) in out.iter_mut().enumerate() {
                *o = p[0] * du(1, k) + p[1] * du(2, k) + p[2] * du(3, k);
            }
            out
        }
    }
}

/// Krylov–Duncan functions at ξ ∈ [0, 1], for |q| ≤ 1.
///
/// Formula: uₘ(ξ) = Σₙ qⁿ ξ⁴ⁿ⁺ᵐ/(4n+m)!, m = 0..3, 13 terms. Tolerance: full
/// double precision (the last term is below 1/48!).
fn krylov(q: f64, xi: f64) -> [f64; 4] {
    let mut out = [0.0; 4];
    let x4 = q * xi.powi(4);
    for (m, o) in out.iter_mut().enumerate() {
        let mut term = xi.powi(m as i32);
        for j in 1..=m {
            term /= j as f64;
        }
        let mut sum = term;
        for n in 0..12usize {
            let k = (4 * n + m) as f64;
            term *= x4 / ((k + 1.0) * (k + 2.0) * (k + 3.0) * (k + 4.0));
            sum += term;
        }
        *o = sum;
    }
    out
}

/// Null vector of a rank-2 3×3 matrix.
///
/// Formula: v = rᵢ × rⱼ for the pair of normalised rows with the largest cross
/// product, |v| = 1. Tolerance: returns the residual maxᵢ |rᵢ·v| (≈ 1e-16 × the
/// condition of the pair at an exact eigenvalue) so the caller can reject.
fn null_vector(a: &Matrix3<f64>) -> (Vector3<f64>, f64) {
    let mut rows = [
        a.row(0).transpose(),
        a.row(1).transpose(),
        a.row(2).transpose(),
    ];
    for r in rows.iter_mut() {
        let n = r.norm();
        if n > 0.0 {
            *r /= n;
        }
    }
    let cands = [
        rows[0].cross(&rows[1]),
        rows[0].cross(&rows[2]),
        rows[1].cross(&rows[2]),
    ];
    let mut best = cands[0];
    for c in &cands[1..] {
        if c.norm() > best.norm() {
            best = *c;
        }
    }
    let n = best.norm();
    let v = if n > 0.0 { best / n } else { best };
    let res = rows.iter().map(|r| r.dot(&v).abs()).fold(0.0, f64::max);
    (v, res)
}

/// Physical data needed to build and normalise modes.
#[derive(Debug, Clone, Copy)]
pub(super) struct ModeContext {
    pub nd: Nondimensional,
    /// The root held (θ ≡ 0, the colocated-zero problem) instead of the hub equation.
    pub clamped: bool,
    pub ir: f64,
    pub rho: f64,
    pub l: f64,
    pub mc: f64,
    pub jc: f64,
    pub omega_scale: f64,
    pub total_inertia: f64,
}

/// Rigid mode y_0 = x.
pub(super) fn rigid_mode(ctx: &ModeContext) -> Mode {
    Mode {
        index: 0,
        lambda: 0.0,
        omega: 0.0,
        hub_slope: 1.0,
        tip_displacement: ctx.l,
        tip_slope: 1.0,
        classical: [0.0; 4],
        normalization_constant: 1.0,
        length: ctx.l,
        shape: Shape::Rigid,
    }
}

/// Flexible mode at a pole λ (or, with `ctx.clamped`, at a colocated zero λ: the beam
/// clamped at the root, Y'(0) = 0 in place of the hub row; its normalisation has no Ir term
/// and `ctx.total_inertia` then excludes Ir).
///
/// Formula: BVP null vector (rows hub, moment, shear after eliminating Y(0) = 0),
/// scaled so that Ir θ² + ρl∫₀¹Y²dξ + mc Y(1)² + J_c y'(l)² = I_T, sign θ < 0 (clamped: the
/// tip displacement > 0).
/// ∫₀¹Y² uses the identity 4λ⁴∫Y² = [ξ(λ⁴Y² + Y''² − 2Y'Y''') + 3YY''' − Y'Y'']₀¹
/// for λ ≥ 1 and 40-point Gauss–Legendre (exact to rounding: the integrand is
/// entire with |λ| < 1) below. Tolerance: residual of the null vector ≤ 1e-8
/// (else `ExactError::NotAnEigenvalue`), normalisation to ~1e-14.
pub(super) fn flexible_mode(ctx: &ModeContext, index: usize, lam: f64) -> Result<Mode, ExactError> {
    let nd = &ctx.nd;
    let l4 = lam.powi(4);
    let (shape, res) = if lam >= 1.0 {
        let l3 = lam.powi(3);
        let em = (-lam).exp();
        let (s, c) = lam.sin_cos();
        // Scaled-derivative rows over (sin, cos, e^{−λξ}, e^{λ(ξ−1)}):
        // hub ελ³Ŷ'(0) + Ŷ''(0), moment Ŷ''(1) − κλ³Ŷ'(1), shear Ŷ'''(1) + ηλŶ(1).
        let eps3 = nd.epsilon * l3;
        let kap3 = nd.kappa * l3;
        let h = nd.eta * lam;
        // Clamped: the hub row divided by ελ³, ε → ∞ (Ŷ'(0) = 0).
        let hub = if ctx.clamped {
            [1.0, 0.0, -1.0, em]
        } else {
            [eps3, -1.0, 1.0 - eps3, (eps3 + 1.0) * em]
        };
        let mom = [-s - kap3 * c, -c + kap3 * s, (1.0 + kap3) * em, 1.0 - kap3];
        let she = [-c + h * s, s + h * c, (-1.0 + h) * em, 1.0 + h];
        // Y(0) = 0 ⇒ c₁ = −c₂ − e^{−λ}c₃: unknowns (c₀, c₂, c₃).
        let reduce = |r: [f64; 4]| [r[0], r[2] - r[1], r[3] - em * r[1]];
        let [a, b, cc] = [reduce(hub), reduce(mom), reduce(she)];
        let m = Matrix3::new(a[0], a[1], a[2], b[0], b[1], b[2], cc[0], cc[1], cc[2]);
        let (v, res) = null_vector(&m);
        let c4 = [v[0], -v[1] - em * v[2], v[1], v[2]];
        (Shape::Exponential { lam, c: c4 }, res)
    } else {
        let [u0, u1, u2, u3] = krylov(l4, 1.0);
        let q = l4;
        // Unknowns (Y'(0), Y''(0), Y'''(0)).
        let y = [u1, u2, u3];
        let y1 = [u0, u1, u2];
        let y2 = [q * u3, u0, u1];
        let y3 = [q * u2, q * u3, u0];
        let hub = if ctx.clamped {
            [1.0, 0.0, 0.0]
        } else {
            [-nd.epsilon * l4, -1.0, 0.0]
        };
        let m = Matrix3::new(
            hub[0],
            hub[1],
            hub[2],
            y2[0] - nd.kappa * l4 * y1[0],
            y2[1] - nd.kappa * l4 * y1[1],
            y2[2] - nd.kappa * l4 * y1[2],
            y3[0] + nd.eta * l4 * y[0],
            y3[1] + nd.eta * l4 * y[1],
            y3[2] + nd.eta * l4 * y[2],
        );
        let (v, res) = null_vector(&m);
        (
            Shape::Krylov {
                lam,
                p: [v[0], v[1], v[2]],
            },
            res,
        )
    };
    if res.is_nan() || res > 1e-8 {
        return Err(ExactError::NotAnEigenvalue {
            lambda: lam,
            residual: res,
        });
    }
    let l = ctx.l;
    let d0 = shape_derivatives(&shape, l, 0.0);
    let d1 = shape_derivatives(&shape, l, 1.0);
    let integral = if lam >= 1.0 {
        // Identity above divided by 4λ⁴, in scaled derivatives Ŷ⁽ᵏ⁾ = Y⁽ᵏ⁾/λᵏ.
        let h1: Vec<f64> = (0..4).map(|k| d1[k] / lam.powi(k as i32)).collect();
        let h0: Vec<f64> = (0..4).map(|k| d0[k] / lam.powi(k as i32)).collect();
        0.25 * (h1[0] * h1[0] + h1[2] * h1[2] - 2.0 * h1[1] * h1[3]
            + (3.0 * h1[0] * h1[3] - h1[1] * h1[2] + h0[1] * h0[2]) / lam)
    } else {
        let gl = GaussLegendre::new(40)?;
        gl.integrate(
            |xi| shape_derivatives(&shape, l, xi)[0].powi(2),
            0.0,
            1.0,
            1,
        )
    };
    // Clamped, θ is 0 up to the rounding of the null vector: exactly 0.
    let theta = if ctx.clamped { 0.0 } else { d0[1] / l };
    let tip_slope = d1[1] / l;
    let modal_mass = ctx.ir * theta * theta
        + ctx.rho * l * integral
        + ctx.mc * d1[0] * d1[0]
        + ctx.jc * tip_slope * tip_slope;
    if !(modal_mass.is_finite() && modal_mass > 0.0) {
        return Err(ExactError::NotAnEigenvalue {
            lambda: lam,
            residual: res,
        });
    }
    let mut scale = (ctx.total_inertia / modal_mass).sqrt();
    let sign_ref = if theta != 0.0 { theta } else { -d1[0] };
    if sign_ref > 0.0 {
        scale = -scale;
    }
    let shape = match shape {
        Shape::Exponential { lam, c } => Shape::Exponential {
            lam,
            c: c.map(|v| v * scale),
        },
        Shape::Krylov { lam, p } => Shape::Krylov {
            lam,
            p: p.map(|v| v * scale),
        },
        Shape::Rigid => Shape::Rigid,
    };
    let classical = match shape {
        Shape::Exponential { lam, c } => {
            let em = (-lam).exp();
            // e^{−λξ} = cosh − sinh, e^{λ(ξ−1)} = e^{−λ}(cosh + sinh).
            [c[0], c[1], -c[2] + em * c[3], c[2] + em * c[3]]
        }
        Shape::Krylov { lam, p } => {
            // u₁ = (sinh + sin)/(2λ), u₂ = (cosh − cos)/(2λ²), u₃ = (sinh − sin)/(2λ³).
            let (a1, a2, a3) = (
                p[0] / (2.0 * lam),
                p[1] / (2.0 * lam * lam),
                p[2] / (2.0 * lam.powi(3)),
            );
            [a1 - a3, -a2, a1 + a3, a2]
        }
        Shape::Rigid => [0.0; 4],
    };
    Ok(Mode {
        index,
        lambda: lam,
        omega: ctx.omega_scale * lam * lam,
        hub_slope: theta * scale,
        tip_displacement: d1[0] * scale,
        tip_slope: tip_slope * scale,
        classical,
        normalization_constant: classical[3],
        length: l,
        shape,
    })
}
