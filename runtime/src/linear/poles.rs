//! Poles of `M q'' + D q' + K q` from a modal, frequency-scaled first-order form.
//!
//! The textbook companion `A = [[0, I], [−M⁻¹K, −M⁻¹D]]` has `‖A‖ ≈ ω_max²`, so a backward
//! stable eigensolver perturbs every pole by `≈ ε·ω_max²` — for frequencies spanning
//! 1…1e6 rad/s that is 1e-4 absolute on the 1 rad/s mode. Instead:
//!
//! * mass-normalised modes `q = Φ η` (`ΦᵀMΦ = I`, `ΦᵀKΦ = Ω²`, `Dm = ΦᵀDΦ`) give
//!   `η'' + Dm η' + Ω² η = 0`;
//! * scaling `η_i = ξ_i/ω_i` (`ω_i > 0`; `1` for rigid modes), `v = η'` gives the similar
//!   matrix `A_s = [[0, W], [−W₀, −Dm]]`, `W = diag(ω_i or 1)`, `W₀ = diag(ω_i or 0)`,
//!   with entries of size `ω` instead of `ω²`: the pole error drops to `≈ ε·ω_max`;
//!   undamped, `A_s` is skew-symmetric (normal), so its poles `±iω_i` are perfectly
//!   conditioned;
//! * if `Dm` is diagonal (undamped, proportional/modal damping; off-diagonal entries
//!   `≤ MODAL_DECOUPLING_REL_TOL · max|Dm|`) the form decouples into `s² + d_i s + ω_i² = 0`,
//!   solved in closed form per mode — then undamped poles are exactly `±iω_i`.
//!
//! The remaining error is that of `ω_i` itself (the generalised symmetric eigenproblem,
//! `≈ n·ε·ω_max²` absolute on `ω_i²`), which no first-order method can improve from a dense
//! `K`.

use nalgebra::{DMatrix, DVector};

use super::modal::{Modal, generalized_eigen};
use super::{C64, LinearError, Result, eig};

/// Off-diagonal modal damping below `MODAL_DECOUPLING_REL_TOL · max|Dm|` is treated as zero
/// (it is rounding noise of `ΦᵀDΦ`); its effect on the poles is of the same order.
pub const MODAL_DECOUPLING_REL_TOL: f64 = 64.0 * f64::EPSILON;

/// One mode read off the poles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mode {
    /// Representative pole: the one with `Im λ > 0` of a conjugate pair, or the real pole.
    pub pole: C64,
    /// `|λ|` in rad/s.
    pub natural_frequency: f64,
    /// `ζ = −Re λ / |λ|`; `None` for a pole at the origin (undefined there).
    pub damping_ratio: Option<f64>,
    /// `true` for a complex-conjugate pair, `false` for a real pole.
    pub oscillatory: bool,
}

/// Canonical order: ascending `|λ|`, then ascending `Im λ`, then ascending `Re λ`.
pub fn sort_canonical(v: &mut [C64]) {
    // |λ| once per entry, not twice per comparison (a `hypot` each).
    let mut keyed: Vec<(f64, C64)> = v.iter().map(|z| (z.norm(), *z)).collect();
    keyed.sort_by(|(na, a), (nb, b)| {
        na.total_cmp(nb)
            .then(a.im.total_cmp(&b.im))
            .then(a.re.total_cmp(&b.re))
    });
    for (dst, (_, z)) in v.iter_mut().zip(keyed) {
        *dst = z;
    }
}

/// Modes from a pole list: one per conjugate pair (its `Im > 0` member) and one per real pole,
/// in the order of `poles`.
pub fn modes_from_poles(poles: &[C64]) -> Vec<Mode> {
    poles
        .iter()
        .filter(|p| p.im >= 0.0)
        .map(|&p| {
            let w = p.norm();
            Mode {
                pole: p,
                natural_frequency: w,
                damping_ratio: (w > 0.0).then(|| -p.re / w),
                oscillatory: p.im > 0.0,
            }
        })
        .collect()
}

/// Modal damping `Dm = ΦᵀDΦ` (symmetrised).
pub(crate) fn damping_in_modes(modal: &Modal, d: &DMatrix<f64>) -> DMatrix<f64> {
    let phi = &modal.shapes;
    let dm = phi.transpose() * d * phi;
    0.5 * (&dm + dm.transpose())
}

/// State scaling `s_i` with `η_i = s_i ξ_i`: `1/ω_i`, or 1 for a rigid mode.
pub(crate) fn modal_scale(modal: &Modal) -> DVector<f64> {
    modal
        .frequencies
        .map(|w| if w > 0.0 { 1.0 / w } else { 1.0 })
}

/// `A_s = [[0, S⁻¹], [−Ω² S, −Dm]]` for the state `[ξ; v]`, `η = S ξ`, `v = η'`.
pub(crate) fn scaled_first_order(modal: &Modal, dm: &DMatrix<f64>) -> DMatrix<f64> {
    let n = dm.nrows();
    let s = modal_scale(modal);
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    for i in 0..n {
        a[(i, n + i)] = 1.0 / s[i];
        a[(n + i, i)] = -modal.eigenvalues[i] * s[i];
    }
    a.view_mut((n, n), (n, n)).copy_from(&(-dm));
    a
}

pub(crate) fn is_diagonal(dm: &DMatrix<f64>) -> bool {
    let tol = MODAL_DECOUPLING_REL_TOL * dm.amax();
    let n = dm.nrows();
    (0..n).all(|j| (0..n).all(|i| i == j || dm[(i, j)].abs() <= tol))
}

/// Roots of `s² + d s + ω² = 0` (`d ≥ 0` typical): complex `−d/2 ± i·sqrt((ω − d/2)(ω + d/2))`
/// when `d/2 < ω`; otherwise real `r₁ = −(d/2 + sqrt((d/2 − ω)(d/2 + ω)))`,
/// `r₂ = ω²/r₁` (no cancellation); `ω = 0` gives `0` and `−d`. A product that would
/// overflow is split (`√a·√b`, `ω·(ω/r₁)`), so the roots are finite whenever they are
/// representable (`d = 1e300` gave `−∞` from `(d/2)²`).
pub(crate) fn quadratic_roots(d: f64, w: f64) -> (C64, C64) {
    let h = 0.5 * d;
    if w == 0.0 {
        return (C64::new(0.0, 0.0), C64::new(-d, 0.0));
    }
    // √(ab) from the product while it is finite (exact cases stay exact), else √a·√b.
    let sqrt_product = |a: f64, b: f64| {
        let p = a * b;
        if p.is_finite() {
            p.sqrt()
        } else {
            a.sqrt() * b.sqrt()
        }
    };
    if h.abs() < w {
        let im = sqrt_product(w - h, w + h);
        (C64::new(-h, im), C64::new(-h, -im))
    } else {
        let ha = h.abs();
        let r1 = -(h + sqrt_product(ha - w, ha + w).copysign(h));
        let w2 = w * w;
        let r2 = if w2.is_finite() {
            w2 / r1
        } else {
            w * (w / r1)
        };
        (C64::new(r1, 0.0), C64::new(r2, 0.0))
    }
}

/// Every pole finite, or [`LinearError::NonFiniteResult`] naming the first that is not:
/// a pole list is printed, so it must never carry ±∞ or NaN.
pub(crate) fn check_poles_finite(poles: &[C64], what: &'static str) -> Result<()> {
    match poles
        .iter()
        .position(|p| !(p.re.is_finite() && p.im.is_finite()))
    {
        None => Ok(()),
        Some(i) => Err(LinearError::NonFiniteResult {
            what,
            detail: format!(
                "pole {} of {} is {} {:+}i (the model's matrices span too many orders of magnitude)",
                i + 1,
                poles.len(),
                poles[i].re,
                poles[i].im
            ),
        }),
    }
}

/// Poles from the modal form; `force_general` skips the decoupled closed form (tests use it
/// to exercise the Schur path on undamped systems).
pub(crate) fn poles_from_modal(
    modal: &Modal,
    dm: &DMatrix<f64>,
    force_general: bool,
) -> Result<Vec<C64>> {
    let mut poles = if !force_general && is_diagonal(dm) {
        let mut v = Vec::with_capacity(2 * dm.nrows());
        for i in 0..dm.nrows() {
            let (a, b) = quadratic_roots(dm[(i, i)], modal.frequencies[i]);
            v.push(a);
            v.push(b);
        }
        v
    } else {
        eig::eigenvalues(&scaled_first_order(modal, dm), "modal first-order matrix")?
    };
    sort_canonical(&mut poles);
    check_poles_finite(&poles, "poles")?;
    Ok(poles)
}

/// Modal analysis and poles of the pencil `M s² + D s + K` given `M` and its Cholesky
/// factor `L`; `name` labels `K` in errors. Poles from the general (Schur) path are
/// polished on the original pencil ([`polish_pole`]).
pub(crate) fn second_order_poles(
    m: &DMatrix<f64>,
    l: &DMatrix<f64>,
    d: &DMatrix<f64>,
    k: &DMatrix<f64>,
    name: &'static str,
) -> Result<(Modal, DMatrix<f64>, Vec<C64>)> {
    let modal = generalized_eigen(m, l, k, name)?;
    let dm = damping_in_modes(&modal, d);
    let mut poles = poles_from_modal(&modal, &dm, false)?;
    if !is_diagonal(&dm) {
        polish_poles(m, d, k, &mut poles);
    }
    check_poles_finite(&poles, "poles")?;
    Ok((modal, dm, poles))
}

/// Polishes every non-zero pole with `Im ≥ 0` ([`polish_pole`]) and re-imposes exact
/// conjugate pairs and the canonical order.
pub(crate) fn polish_poles(
    m: &DMatrix<f64>,
    d: &DMatrix<f64>,
    k: &DMatrix<f64>,
    poles: &mut Vec<C64>,
) {
    let original = poles.clone();
    let mut out = Vec::with_capacity(poles.len());
    for (i, &p) in original.iter().enumerate() {
        if p.im < 0.0 {
            continue;
        }
        let gap = original
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != i)
            .map(|(_, q)| (q - p).norm())
            .fold(f64::INFINITY, f64::min);
        let q = if p == C64::new(0.0, 0.0) {
            p
        } else {
            polish_pole(m, d, k, p, gap).unwrap_or(p)
        };
        out.push(q);
        if q.im > 0.0 {
            out.push(q.conj());
        }
    }
    sort_canonical(&mut out);
    *poles = out;
}

/// Polishing of one simple eigenvalue `λ` of `P(s) = Ms² + Ds + K`: two steps of inverse
/// iteration `x ← P(λ)⁻¹x` give the eigenvector `x`, then the Rayleigh functional — the
/// root nearest `λ` of `(xᵀMx) s² + (xᵀDx) s + xᵀKx = 0` (bilinear forms: `P` is complex
/// symmetric, so `x` is also the left eigenvector).
///
/// Why: the first-order form leaves an absolute error `≈ ε·ω_max` and inherits the error
/// of the modal damping `ΦᵀDΦ`; the functional is evaluated on `M, D, K` themselves, so a
/// low mode of a stiff chain keeps its relative accuracy. Accepted only if it moves by less
/// than a tenth of the distance to the nearest other pole (and a real pole stays real);
/// `None` otherwise.
pub(crate) fn polish_pole(
    m: &DMatrix<f64>,
    d: &DMatrix<f64>,
    k: &DMatrix<f64>,
    lambda: C64,
    gap: f64,
) -> Option<C64> {
    let n = m.nrows();
    let p = DMatrix::<C64>::from_fn(n, n, |i, j| {
        lambda * lambda * m[(i, j)] + lambda * d[(i, j)] + k[(i, j)]
    });
    let lu = crate::linalg::lu("λ²M + λD + K in the pole polish", p).ok()?;
    // A fixed, generic start vector (no structure shared with mechanical modes).
    let mut x =
        DVector::<C64>::from_fn(n, |i, _| C64::new(1.0 + 0.37 * (i as f64 * 1.3).sin(), 0.0));
    for _ in 0..2 {
        x = lu.solve_vector(&x).ok()?;
        let s = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
        if !(s.is_finite() && s > 0.0) {
            return None;
        }
        x.apply(|z| *z /= s);
    }
    let form = |a: &DMatrix<f64>| -> C64 {
        let mut acc = C64::new(0.0, 0.0);
        for j in 0..n {
            let mut col = C64::new(0.0, 0.0);
            for i in 0..n {
                col += x[i] * a[(i, j)];
            }
            acc += col * x[j];
        }
        acc
    };
    let (a, b, c) = (form(m), form(d), form(k));
    // Roots of a s² + b s + c without cancellation: q = −(b + sgn·sqrt(b² − 4ac))/2.
    let disc = (b * b - a * c * 4.0).sqrt();
    let sgn = if (b.conj() * disc).re >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let q = -(b + disc * sgn) * 0.5;
    if q == C64::new(0.0, 0.0) || a == C64::new(0.0, 0.0) {
        return None;
    }
    let r1 = q / a;
    let r2 = c / q;
    let r = if (r1 - lambda).norm() <= (r2 - lambda).norm() {
        r1
    } else {
        r2
    };
    let ok = r.re.is_finite() && r.im.is_finite() && (r - lambda).norm() <= 0.1 * gap;
    if !ok {
        return None;
    }
    if lambda.im == 0.0 {
        // A real pole must stay real; tiny imaginary parts are rounding of the complex forms.
        return (r.im.abs() <= 1e-12 * r.norm()).then(|| C64::new(r.re, 0.0));
    }
    // Keep it in the upper half plane (the conjugate is added by the caller).
    (r.im > 0.0).then_some(r)
}
