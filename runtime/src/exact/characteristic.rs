//! Characteristic functions of the hub–beam–payload boundary-value problem and
//! the Wittrick–Williams eigenvalue counts that certify their roots.
//!
//! Everything here is nondimensional: ξ = x/l, λ⁴ = ρω²l⁴/EI, ε = Ir/(ρl³),
//! η = mc/(ρl), κ = J_c/(ρl³). All functions are divided by cosh λ, so they stay
//! polynomially bounded and never overflow; below λ = 1 the cancelling
//! combinations (sin λ cosh λ − cos λ sinh λ ~ 2λ³/3, 1 − cos λ cosh λ ~ λ⁴/6, …)
//! come from their power series instead of from differences.

use super::response::C64;

/// Nondimensional parameters of the rotating beam.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nondimensional {
    /// ε = Ir/(ρl³), hub inertia ratio.
    pub epsilon: f64,
    /// η = mc/(ρl), payload mass ratio.
    pub eta: f64,
    /// κ = J_c/(ρl³), payload rotary-inertia ratio.
    pub kappa: f64,
}

/// The six trigonometric–hyperbolic combinations that appear in the
/// characteristic functions and the dynamic stiffness, all divided by cosh λ.
#[derive(Debug, Clone, Copy)]
pub(super) struct Combos {
    /// 1/cosh λ.
    pub sech: f64,
    /// (sin λ cosh λ − cos λ sinh λ)/cosh λ.
    pub a: f64,
    /// (sin λ cosh λ + cos λ sinh λ)/cosh λ.
    pub r: f64,
    /// sin λ sinh λ / cosh λ.
    pub p: f64,
    /// (1 − cos λ cosh λ)/cosh λ.
    pub d: f64,
    /// (cosh λ − cos λ)/cosh λ.
    pub ch_m_c: f64,
    /// (sinh λ − sin λ)/cosh λ.
    pub sh_m_s: f64,
}

/// Σ_{n ≥ n0} factor^n x^{4n+m}/(4n+m)!, for |x| ≤ 1 (terms fall by ≥ 1/360 each;
/// summed until below 1e-18 of the sum, i.e. to full double precision).
fn kseries(x: f64, m: u32, factor: f64, n0: u32) -> f64 {
    let x4 = x.powi(4);
    // First term: factor^{n0} x^{4n0+m}/(4n0+m)!
    let first_pow = 4 * n0 + m;
    let mut term = factor.powi(n0 as i32) * x.powi(first_pow as i32);
    for j in 1..=first_pow {
        term /= f64::from(j);
    }
    let mut sum = 0.0;
    let mut n = n0;
    loop {
        sum += term;
        let k = f64::from(4 * n + m);
        term *= factor * x4 / ((k + 1.0) * (k + 2.0) * (k + 3.0) * (k + 4.0));
        n += 1;
        if term.abs() <= 1e-18 * sum.abs() || n > n0 + 30 {
            sum += term;
            return sum;
        }
    }
}

impl Combos {
    /// Formula: the combinations listed on the fields, for λ ≥ 0.
    /// Tolerance: a few ulp relative for λ < 1 (series), and absolute error ~1e-16
    /// relative to cosh λ for λ ≥ 1 (direct, where no term is below ~0.1).
    pub(super) fn new(lam: f64) -> Self {
        if lam < 1.0 {
            let ch = lam.cosh();
            Self {
                sech: 1.0 / ch,
                a: 4.0 * kseries(lam, 3, -4.0, 0) / ch,
                r: 2.0 * kseries(lam, 1, -4.0, 0) / ch,
                p: 2.0 * kseries(lam, 2, -4.0, 0) / ch,
                d: -kseries(lam, 0, -4.0, 1) / ch,
                ch_m_c: 2.0 * kseries(lam, 2, 1.0, 0) / ch,
                sh_m_s: 2.0 * kseries(lam, 3, 1.0, 0) / ch,
            }
        } else {
            let (s, c) = lam.sin_cos();
            let t = lam.tanh();
            // cosh overflows to ∞ beyond λ ≈ 710, where 1/cosh correctly becomes 0.
            let sech = 1.0 / lam.cosh();
            Self {
                sech,
                a: s - c * t,
                r: s + c * t,
                p: s * t,
                d: sech - c,
                ch_m_c: 1.0 - c * sech,
                sh_m_s: t - s * sech,
            }
        }
    }
}

/// Pole characteristic function divided by cosh λ.
///
/// Formula (derived in the module docs of `super`; for κ = 0 it is the
/// dissertation's eq. 2.43 divided by 2 cosh λ):
/// F(λ) = (sC − cS)(1 − gh) + 2h sS + 2g cC
///      + ελ³[1 + cC + h(cS − sC) − g(sC + cS) + gh(1 − cC)],
/// s = sin λ, c = cos λ, S = sinh λ, C = cosh λ, h = ηλ, g = κλ³.
/// Returns F(λ)/C. Tolerance: absolute rounding ~1e-16 × (1 + ελ³)(1 + h)(1 + g).
pub(super) fn pole_function(nd: &Nondimensional, lam: f64) -> f64 {
    let k = Combos::new(lam);
    let h = nd.eta * lam;
    let g = nd.kappa * lam.powi(3);
    let cc = k.sech - k.d; // cos λ cosh λ / cosh λ
    k.a * (1.0 - g * h)
        + 2.0 * h * k.p
        + 2.0 * g * cc
        + nd.epsilon * lam.powi(3) * (clamped_bracket(&k, h, g))
}

/// Clamped–free-with-payload bracket divided by cosh λ.
///
/// Formula: Z(λ) = 1 + cC + h(cS − sC) − g(sC + cS) + gh(1 − cC), returns Z/C, with
/// 1 + cC written as 2 − (1 − cC) so the series value of 1 − cC is used.
/// Tolerance: absolute ~1e-16 × (1 + h)(1 + g).
fn clamped_bracket(k: &Combos, h: f64, g: f64) -> f64 {
    (2.0 * k.sech - k.d) - h * k.a - g * k.r + g * h * k.d
}

/// Colocated-zero (θ/T) characteristic function divided by cosh λ.
///
/// Formula: Z(λ) = 1 + cC + ηλ(cS − sC) − κλ³(sC + cS) + κηλ⁴(1 − cC), returns Z/C.
/// Tolerance: absolute rounding ~1e-16 × (1 + h)(1 + g).
pub(super) fn colocated_function(nd: &Nondimensional, lam: f64) -> f64 {
    let k = Combos::new(lam);
    clamped_bracket(&k, nd.eta * lam, nd.kappa * lam.powi(3))
}

/// Tip-position zero function on the diagonal λ = u(1 + i) (real pairs s = ±σ).
///
/// Formula: T(λ) = sin λ + sinh λ + κλ³(cos λ − cosh λ) there equals
/// (1 + i)[sin u cosh u + cos u sinh u + 4κu³ sin u sinh u] (λ³ = 2u³(i − 1),
/// cos λ − cosh λ = −2i sin u sinh u); returns the bracket divided by
/// cosh u (1 + 4κu³), a positive factor. Tolerance: ~1 ulp absolute (all terms O(1)).
pub(super) fn tip_zero_function(kappa: f64, u: f64) -> f64 {
    let (s, c) = u.sin_cos();
    let t = u.tanh();
    let g = 4.0 * kappa * u.powi(3);
    (s * (1.0 + g * t) + c * t) / (1.0 + g)
}

/// Tip-position zero function on the real λ axis (imaginary pairs s = ±iω).
///
/// Formula: −T(λ) = κλ³(cosh λ − cos λ) − (sinh λ + sin λ) for real λ; returns it divided
/// by cosh λ (1 + κλ³), a positive factor; cosh λ − cos λ from its series below λ = 1.
/// Tolerance: ~1e-16 absolute.
pub(super) fn tip_imaginary_function(kappa: f64, lam: f64) -> f64 {
    let k = Combos::new(lam);
    let g = kappa * lam.powi(3);
    // (sinh λ + sin λ)/cosh λ: two positive terms below π, no cancellation.
    let sinh_plus_sin = lam.tanh() + lam.sin() * k.sech;
    (g * k.ch_m_c - sinh_plus_sin) / (1.0 + g)
}

/// T(λ) e^{−m}, m = max(|Re λ|, |Im λ|), at complex λ (the tip-position zero function
/// of the module docs of `super`, scaled so that no exponential exceeds 1).
///
/// Formula: sin, cos, sinh, cosh from e^{±iλ − m}, e^{±λ − m}. Tolerance: absolute
/// ~1e-16 (4 + 4κ|λ|³).
fn tip_function_scaled(kappa: f64, lam: C64) -> C64 {
    let [sin, cos, sinh, cosh] = scaled_trig(lam);
    sin + sinh + kappa * lam.powi(3) * (cos - cosh)
}

/// Tip-slope zero function on the diagonal λ = u(1 + i) (real pairs s = ±σ).
///
/// Formula: Sl(λ) = cos λ + cosh λ + ηλ(sinh λ − sin λ) there equals
/// 2[cos u cosh u − ηu(sin u cosh u − cos u sinh u)] (cos λ + cosh λ = 2 cos u cosh u,
/// sinh λ − sin λ = (i − 1)(sin u cosh u − cos u sinh u)); returns the bracket divided by
/// cosh u (1 + ηu), a positive factor, with the cancelling difference from its series
/// below u = 1. Tolerance: ~1 ulp absolute.
pub(super) fn slope_zero_function(eta: f64, u: f64) -> f64 {
    let k = Combos::new(u);
    (u.cos() - eta * u * k.a) / (1.0 + eta * u)
}

/// Sl(λ) e^{−m}, m = max(|Re λ|, |Im λ|), at complex λ (the tip-slope zero function).
///
/// Formula: as [`tip_function_scaled`]. Tolerance: absolute ~1e-16 (4 + 4η|λ|).
fn slope_function_scaled(eta: f64, lam: C64) -> C64 {
    let [sin, cos, sinh, cosh] = scaled_trig(lam);
    cos + cosh + eta * lam * (sinh - sin)
}

/// sin λ, cos λ, sinh λ, cosh λ, each times e^{−m}, m = max(|Re λ|, |Im λ|), from
/// e^{±iλ − m} and e^{±λ − m}, none of which exceeds 1.
fn scaled_trig(lam: C64) -> [C64; 4] {
    let m = lam.re.abs().max(lam.im.abs());
    let i = C64::new(0.0, 1.0);
    let e = |z: C64| (z - m).exp();
    let (ep, em) = (e(i * lam), e(-i * lam));
    let (hp, hm) = (e(lam), e(-lam));
    [
        (ep - em) / (2.0 * i),
        (ep + em) / 2.0,
        (hp - hm) / 2.0,
        (hp + hm) / 2.0,
    ]
}

/// Why a tip-zero count could not be made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum CountFailure {
    /// The circle passes within rounding of a zero.
    TooClose,
    /// The step budget ran out.
    Budget,
}

/// Number of zeros λ of T(λ) = sin λ + sinh λ + κλ³(cos λ − cosh λ) with 0 < |λ| < r and
/// −π/8 ≤ arg λ < 3π/8, counted with multiplicity: the number of tip-position zero pairs
/// ±s with |λ| < r (λ⁴ = −ρl⁴s²/EI, one λ per pair in such a quarter sector).
///
/// Formula: T(iλ) = iT(λ) and T(0) = 0 simple (T'(0) = 2), so the winding of T on
/// |λ| = r is 1 + 4n and the arg change over a quarter circle is (π/2)(1 + 4n); counted
/// by [`quarter_winding`] with |T'| ≤ B e^{max(|Re λ|, |Im λ|)}, B = 2 + 6κr² + 2κr³
/// (|sin|, |cos| ≤ e^{|Im λ|}, |sinh|, |cosh| ≤ e^{|Re λ|}).
pub(super) fn count_tip_zeros_inside(kappa: f64, r: f64) -> Result<usize, CountFailure> {
    let b = 2.0 + 6.0 * kappa * r * r + 2.0 * kappa * r.powi(3);
    quarter_winding(|z| tip_function_scaled(kappa, z), b, r, 1.0)
}

/// Number of tip-slope zero pairs with |λ| < r: the zeros of
/// Sl(λ) = cos λ + cosh λ + ηλ(sinh λ − sin λ) in the quarter sector, as
/// [`count_tip_zeros_inside`]. Sl(iλ) = Sl(λ) and Sl(0) = 2: the arg change over a quarter
/// circle is 2πn; |Sl'| ≤ (2 + 2η + 2ηr) e^{max(|Re λ|, |Im λ|)}.
pub(super) fn count_slope_zeros_inside(eta: f64, r: f64) -> Result<usize, CountFailure> {
    let b = 2.0 + 2.0 * eta + 2.0 * eta * r;
    quarter_winding(|z| slope_function_scaled(eta, z), b, r, 0.0)
}

/// n from the arg change (π/2)(offset + 4n) of f on the arc |λ| = r, −π/8 ≤ arg λ ≤ 3π/8,
/// f(λ) = F(λ)e^{−m} with |F'| ≤ B e^{m} on the circle.
///
/// Formula: the arc is walked in steps of length ρ_j with ρ_j e^{ρ_j} B ≤ |f(λ_j)|/2; then
/// |F − F(λ_j)| < |F(λ_j)| on the step (m grows by at most ρ_j along it), so F has no zero
/// there and its arg change is the principal arg of F(λ_{j+1})/F(λ_j). The count is
/// therefore exact up to the rounding of F, which the factor 2 and the refusal below
/// |f| < 1e-10 B cover.
fn quarter_winding<F: Fn(C64) -> C64>(
    f: F,
    b: f64,
    r: f64,
    offset: f64,
) -> Result<usize, CountFailure> {
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_8};
    let at = |theta: f64| f(C64::from_polar(r, theta));
    let (start, end) = (-FRAC_PI_8, 3.0 * FRAC_PI_8);
    let mut theta = start;
    let mut fv = at(theta);
    let mut total = 0.0;
    let mut steps = 0usize;
    while theta < end {
        let size = fv.norm();
        if size.is_nan() || size < 1e-10 * b {
            return Err(CountFailure::TooClose);
        }
        // x eˣ ≤ c for x = min(c, 1)/e (e^{1/e}/e < 1), c = |f|/(2B).
        let c = size / (2.0 * b);
        let arc = c.min(1.0) / std::f64::consts::E;
        let next = (theta + arc / r).min(end);
        let g = at(next);
        total += (g / fv).arg();
        theta = next;
        fv = g;
        steps += 1;
        if steps > 10_000_000 {
            return Err(CountFailure::Budget);
        }
    }
    let quarters = total / FRAC_PI_2;
    let n = ((quarters - offset) / 4.0).round();
    // The sum is exact up to rounding: anything else is a failure, not a count.
    let off = (quarters - (offset + 4.0 * n)).abs();
    if n.is_nan() || n < 0.0 || off.is_nan() || off >= 1e-6 {
        return Err(CountFailure::TooClose);
    }
    // n is a small non-negative integer here.
    Ok(n as usize)
}

/// Positive scale that keeps the pole function O(1) for the root finder
/// (a positive factor does not move roots or sign changes).
pub(super) fn pole_scale(nd: &Nondimensional, lam: f64) -> f64 {
    (1.0 + nd.epsilon * lam.powi(3)) * (1.0 + nd.eta * lam) * (1.0 + nd.kappa * lam.powi(3))
}

/// Positive scale for the colocated-zero function.
pub(super) fn colocated_scale(nd: &Nondimensional, lam: f64) -> f64 {
    (1.0 + nd.eta * lam) * (1.0 + nd.kappa * lam.powi(3))
}

/// Number of clamped–clamped beam eigenvalues (cos λ cosh λ = 1) strictly below λ.
///
/// Formula (Williams & Wittrick): i = ⌊λ/π⌋, J₀ = i − (1 − (−1)^i sgn(1 − cos λ cosh λ))/2,
/// with J₀ = 0 for λ < π (no root there). Exact except within rounding of a root.
fn clamped_clamped_count(lam: f64, k: &Combos) -> usize {
    let i = (lam / std::f64::consts::PI).floor();
    if i < 1.0 {
        return 0;
    }
    // i < 2^53 for any λ we can represent meaningfully; truncation is exact.
    let i_u = i as usize;
    let parity = if i_u.is_multiple_of(2) { 1.0 } else { -1.0 };
    let sgn = if k.d >= 0.0 { 1.0 } else { -1.0 };
    if parity * sgn > 0.0 { i_u } else { i_u - 1 }
}

/// Exact dynamic stiffness entries of the uniform beam element on ξ ∈ [0, 1]
/// (unit EI and length) for DOFs (Y(0), Y'(0), Y(1), Y'(1)); only the ones needed
/// with Y(0) = 0 are returned: (K22, K23, K24, K33, K34, K44).
///
/// Formula (Δ = 1 − cC): K22 = K44 = λ(sC − cS)/Δ, K23 = −λ²(C − c)/Δ,
/// K24 = λ(S − s)/Δ, K33 = λ³(sC + cS)/Δ, K34 = −λ² sS/Δ (checked against a
/// direct 4×4 solve in the tests). Tolerance: relative ~1e-16/|Δ/C| (only the
/// signs of the eigenvalues are used). Returns None when Δ = 0 exactly.
fn beam_stiffness(lam: f64, k: &Combos) -> Option<[f64; 6]> {
    if k.d == 0.0 {
        return None;
    }
    let l2 = lam * lam;
    let out = [
        lam * k.a / k.d,
        -l2 * k.ch_m_c / k.d,
        lam * k.sh_m_s / k.d,
        l2 * lam * k.r / k.d,
        -l2 * k.p / k.d,
        lam * k.a / k.d,
    ];
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Picks a λ' within a few ulp of λ at which the stiffness is finite
/// (only exact clamped–clamped roots are excluded).
fn stiffness_near(lam: f64) -> (f64, Combos, [f64; 6]) {
    let mut x = lam;
    loop {
        let k = Combos::new(x);
        if let Some(st) = beam_stiffness(x, &k) {
            return (x, k, st);
        }
        x = x.next_up();
    }
}

/// Number of flexible poles λ_k < λ of the free hub–beam–payload system.
///
/// Formula (Wittrick–Williams): J(λ) = J₀(λ) + s{K(λ)}, K the 3×3 dynamic
/// stiffness on (θ, y(l), y'(l)) = beam − λ⁴ diag(ε, η, κ); J counts the rigid
/// mode (ω = 0), so the result is J − 1. Exact away from rounding of a root.
pub(super) fn count_poles_below(nd: &Nondimensional, lam: f64) -> usize {
    if lam <= 0.0 {
        return 0;
    }
    let (x, k, st) = stiffness_near(lam);
    let l4 = x.powi(4);
    let m = nalgebra::Matrix3::new(
        st[0] - nd.epsilon * l4,
        st[1],
        st[2],
        st[1],
        st[3] - nd.eta * l4,
        st[4],
        st[2],
        st[4],
        st[5] - nd.kappa * l4,
    );
    // Fixed 2×2/3×3 (never empty) of a finite dynamic stiffness: outside the checked
    // wrapper's cases.
    #[allow(clippy::disallowed_methods)]
    let negatives = m
        .symmetric_eigenvalues()
        .iter()
        .filter(|&&v| v < 0.0)
        .count();
    (clamped_clamped_count(x, &k) + negatives).saturating_sub(1)
}

/// Number of colocated zeros (hub-clamped eigenvalues) λ < λ.
///
/// Formula: J = J₀ + s{K₂}, K₂ the 2×2 dynamic stiffness on (y(l), y'(l)) with the
/// hub clamped; no rigid mode. Exact away from rounding of a root.
pub(super) fn count_colocated_below(nd: &Nondimensional, lam: f64) -> usize {
    if lam <= 0.0 {
        return 0;
    }
    let (x, k, st) = stiffness_near(lam);
    let l4 = x.powi(4);
    let m = nalgebra::Matrix2::new(st[3] - nd.eta * l4, st[4], st[4], st[5] - nd.kappa * l4);
    // Fixed 2×2/3×3 (never empty) of a finite dynamic stiffness: outside the checked
    // wrapper's cases.
    #[allow(clippy::disallowed_methods)]
    let negatives = m
        .symmetric_eigenvalues()
        .iter()
        .filter(|&&v| v < 0.0)
        .count();
    clamped_clamped_count(x, &k) + negatives
}

#[cfg(test)]
mod tests {
    use super::*;

    fn direct(lam: f64) -> [f64; 7] {
        let (s, c) = lam.sin_cos();
        let (sh, ch) = (lam.sinh(), lam.cosh());
        [
            1.0 / ch,
            (s * ch - c * sh) / ch,
            (s * ch + c * sh) / ch,
            s * sh / ch,
            (1.0 - c * ch) / ch,
            (ch - c) / ch,
            (sh - s) / ch,
        ]
    }

    #[test]
    fn series_and_direct_agree_at_the_switch() {
        for lam in [0.999_999, 1.0] {
            let k = Combos::new(lam);
            let got = [k.sech, k.a, k.r, k.p, k.d, k.ch_m_c, k.sh_m_s];
            for (g, d) in got.iter().zip(direct(lam)) {
                assert!((g - d).abs() < 1e-14 * d.abs().max(1.0), "{g} vs {d}");
            }
        }
    }

    #[test]
    fn series_leading_terms() {
        let lam = 1e-3;
        let k = Combos::new(lam);
        let rel = |a: f64, b: f64| ((a - b) / b).abs();
        assert!(rel(k.a / k.sech, 2.0 * lam.powi(3) / 3.0) < 1e-6);
        assert!(rel(k.d / k.sech, lam.powi(4) / 6.0) < 1e-6);
        assert!(rel(k.p / k.sech, lam * lam) < 1e-6);
    }

    #[test]
    fn no_overflow_for_huge_lambda() {
        let nd = Nondimensional {
            epsilon: 1.0,
            eta: 1.0,
            kappa: 0.1,
        };
        for lam in [700.0, 720.0, 5000.0] {
            assert!(pole_function(&nd, lam).is_finite());
            assert!(colocated_function(&nd, lam).is_finite());
            let _ = count_poles_below(&nd, lam);
        }
    }

    #[test]
    fn clamped_clamped_count_matches_known_roots() {
        let roots = [
            4.730_040_744_862_704,
            7.853_204_624_095_838,
            10.995_607_838_001_67,
        ];
        for lam in [1.0, 4.0, 4.8, 7.0, 7.9, 10.9, 11.1] {
            let expected = roots.iter().filter(|&&r| r < lam).count();
            assert_eq!(
                clamped_clamped_count(lam, &Combos::new(lam)),
                expected,
                "λ={lam}"
            );
        }
    }

    #[test]
    fn dynamic_stiffness_matches_direct_solve() {
        // K = F·B⁻¹ with B: coefficients → (Y(0), Y'(0), Y(1), Y'(1)) and
        // F: coefficients → (Y'''(0), −Y''(0), −Y'''(1), Y''(1)), classical basis.
        for lam in [0.3f64, 0.7, 2.3, 5.1, 9.0] {
            let rows = |xi: f64| {
                let (s, c) = (lam * xi).sin_cos();
                let (sh, ch) = ((lam * xi).sinh(), (lam * xi).cosh());
                let l = lam;
                [
                    [s, c, sh, ch],
                    [l * c, -l * s, l * ch, l * sh],
                    [-l * l * s, -l * l * c, l * l * sh, l * l * ch],
                    [
                        -l.powi(3) * c,
                        l.powi(3) * s,
                        l.powi(3) * ch,
                        l.powi(3) * sh,
                    ],
                ]
            };
            let (d0, d1) = (rows(0.0), rows(1.0));
            let b = nalgebra::Matrix4::from_fn(|i, j| [d0[0], d0[1], d1[0], d1[1]][i][j]);
            let neg = |r: [f64; 4]| r.map(|v| -v);
            let f = nalgebra::Matrix4::from_fn(|i, j| [d0[3], neg(d0[2]), neg(d1[3]), d1[2]][i][j]);
            let k = f * b.try_inverse().unwrap();
            let st = beam_stiffness(lam, &Combos::new(lam)).unwrap();
            let want = [
                k[(1, 1)],
                k[(1, 2)],
                k[(1, 3)],
                k[(2, 2)],
                k[(2, 3)],
                k[(3, 3)],
            ];
            for (g, w) in st.iter().zip(want) {
                assert!(
                    (g - w).abs() < 1e-8 * w.abs().max(1.0),
                    "λ={lam}: {g} vs {w}"
                );
            }
        }
    }
}
