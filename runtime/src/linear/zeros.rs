//! Transmission zeros of a SISO pair (input `j`, output `i`) by structured methods —
//! never by rooting a numerator polynomial.
//!
//! * **Position output** `y = c q`: on the zero dynamics `y ≡ 0`, so `q = T z` with
//!   `cT = 0`, and `M q'' + D q' + K q = b u` must hold for some `u`; left-multiplying by
//!   `Wᵀ` (`Wᵀb = 0`) removes `u`. The zeros are the eigenvalues of the square
//!   `(n−1)`-dimensional quadratic problem `Wᵀ(M s² + D s + K)T z = 0`, `2(n−1)` of them
//!   (relative degree 2) when `M̂ = WᵀMT` is invertible, which holds iff the high-frequency
//!   gain `c M⁻¹ b ≠ 0` (`det[[M, b], [c, 0]] = −det M · c M⁻¹ b`).
//!   `T`, `W` are orthonormal (Householder) null-space bases. The gain is decided for the
//!   matrices as given (binary), not to a fixed tolerance: `M⁻¹b` by Cholesky with
//!   iterative refinement on residuals formed in twice the working precision, `c·M⁻¹b` by
//!   a compensated dot product, with an error bound (`high_frequency_gain`); any value
//!   above twice its bound is genuine. Cubic elements have tip gains of
//!   `1.2e-14 ‖c‖‖M⁻¹b‖` (16 elements) and `≈ 1e-17` (40), resolved to `≈ 1e-25`; a plain
//!   solve, wrong by `≈ nε·κ(M)`, took them as 0 and dropped a zero.
//!   - *Colocated* (`c ∥ b`): take `W = T`; the constrained pencil is symmetric with
//!     `M̂ ≻ 0`, so its eigenvalues are poles of a constrained mechanical system and use the
//!     accurate modal path of [`super::poles`] (undamped zeros then interlace the poles).
//!   - Otherwise: shift-and-invert on the companion linearisation of
//!     `Q(s) = M̂ s² + D̂ s + K̂` after the eigenvalue scaling `s = γμ`,
//!     `γ = sqrt(‖K̂‖_F/‖M̂‖_F)` (Fan–Lin–Van Dooren): `M̂` is never inverted, so a nearly
//!     singular `M̂` (cubic elements: `c M⁻¹ b` small, some zeros very large) does not spoil
//!     the low zeros (`zero_check::shift_invert_eigenvalues`, with the shift of smallest
//!     `‖(A − σB)⁻¹B‖` among six).
//!   - When `c M⁻¹ b` is tiny, one zero (damped) or a `±` pair (undamped) escapes to
//!     `≈ −m₂/g` (`z² ≈ −m₃/g`), where `M̂`'s near-null direction, known only to rounding,
//!     decides the eigenvalue (elements:40, tip slope: `+8.9e11` came out `−1.0e5`,
//!     estimate 17). It is then taken from the exact power sums of the zeros, `Σ zᵢ =
//!     Σ pⱼ − m₂/g` and (undamped) `Σ zᵢ² = −2(m₃/g + Σ ωⱼ²)`, with the Markov parameters
//!     `m₂ = −c M⁻¹DM⁻¹b`, `m₃ = −c M⁻¹KM⁻¹b` refined like the gain, when the error bound of
//!     that value is below the eigenvalue's estimate (`escaped_zero`, `escaped_pair`;
//!     elements:16 tip `−3.680896e10`, estimate 5e-12; elements:40 tip slope `8.948784e11`,
//!     3e-6). Then `g·Π(s − zᵢ)` keeps the low-frequency gain of the transfer function.
//!   - Every zero is then refined on `Q` (two-sided Rayleigh functional with eigenvectors
//!     from inverse iteration on the Hessenberg–triangular form of the companion pencil,
//!     reduced once per pair, `zero_check::Pencil`; dense inverse iteration on `Q` where
//!     those vectors leave the estimate above 1e-10) and given an error estimate
//!     (backward error × condition);
//!     zeros within rounding of the origin where `K̂` is singular are the structural zeros
//!     at 0 and are set to exactly 0.
//! * **Rate output** `y = c q'`: `G(s) = s · c P(s)⁻¹ b`, so a zero at `s = 0` plus the
//!   position-output zeros of `c`; relative degree 1.
//! * **Mixed output**, or `c M⁻¹ b = 0` within its bound (`M̂` singular): state-space zero
//!   dynamics. With
//!   relative degree `r` (first `k` with `C A^k B ≠ 0`, see [`RELATIVE_DEGREE_REL_TOL`]) and
//!   `N` an orthonormal basis of `null([C; CA; …; CA^{r−1}])`, the zeros are
//!   `eig(Nᵀ (A − B (CA^{r−1}B)⁻¹ C A^r) N)`, `2n − r` of them. This runs on the modal,
//!   frequency-scaled realization of [`super::poles`] (similar to the physical one, so the
//!   zeros are the same, but with `‖A‖ ≈ ω_max` instead of `ω_max²`), then refines each
//!   zero on the second-order Rosenbrock polynomial `[[P(s), b], [c_q + s c_v, 0]]`.
//!
//! The high-frequency gain is `C A^{r−1} B` (`c M⁻¹ b` for position and rate outputs): the
//! leading numerator coefficient when the denominator is monic.

use nalgebra::{DMatrix, DVector, SVD};

use super::modal::Modal;
use super::poles::{damping_in_modes, modal_scale, scaled_first_order, second_order_poles};
use super::zero_check::{
    Pencil, Quadratic, numerically_singular, origin_multiplicity_tolerance, refine_all,
    shift_invert_eigenvalues, sort_pairs,
};
use super::{C64, LinearError, Result, SecondOrder, StateSpace, eig};

/// A Markov parameter `C A^k B` of the state-space zero dynamics (mixed outputs, or a
/// structured gain `c M⁻¹ b` that is 0 within its error bound) counts as zero when
/// `|C A^k B| ≤ RELATIVE_DEGREE_REL_TOL · ‖C A^{k−1}‖ ‖A‖_F ‖B‖` (for `k = 0`:
/// `· ‖C‖ ‖B‖`). Rounding in these products is
/// `≈ dim·ε ≈ 1e-14` relative, so 1e-10 is well clear of noise; a genuine coefficient that
/// small would only contribute a zero beyond `1e10` × the system's frequency scale.
pub const RELATIVE_DEGREE_REL_TOL: f64 = 1e-10;

/// Input and position/rate rows are colocated when their unit vectors agree (up to sign)
/// within this ∞-norm distance.
pub const COLOCATION_TOL: f64 = 64.0 * f64::EPSILON;

/// What the output row measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// `y = c q` (`Cv` row is exactly zero).
    Position,
    /// `y = c q'` (`Cq` row is exactly zero).
    Rate,
    /// Both rows non-zero.
    Mixed,
}

/// Which structured method produced the zeros.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZeroMethod {
    /// Constrained dynamics with `W = T`, solved as a symmetric second-order pencil.
    ConstrainedColocated,
    /// Constrained dynamics, non-symmetric quadratic eigenproblem (companion linearisation).
    ConstrainedQuadratic,
    /// State-space zero dynamics `Nᵀ(A − B(CA^{r−1}B)⁻¹CA^r)N`.
    ZeroDynamics,
}

/// Finite transmission zeros of a SISO pair with a non-zero transfer function.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroSet {
    /// Zeros, canonical order, complex pairs exactly conjugate; `2n − relative_degree`.
    pub zeros: Vec<C64>,
    /// High-frequency gain `C A^{r−1} B` (leading numerator coefficient).
    pub gain: f64,
    /// Relative degree `r`.
    pub relative_degree: usize,
    /// Output classification.
    pub output: Output,
    /// Method used.
    pub method: ZeroMethod,
    /// Estimated relative error of each zero (same order as `zeros`): relative backward
    /// error × condition number on the structured polynomial, after refinement (see
    /// [`super::zero_check`]). Exactly 0 for a structural zero at the origin.
    pub errors: Vec<f64>,
}

impl ZeroSet {
    /// The zeros whose estimated relative error exceeds
    /// [`super::zero_check::ZERO_UNCERTAIN_REL_ERR`], with their estimates. They are kept
    /// in `zeros` (never dropped); callers should report them.
    pub fn uncertain(&self) -> Vec<(C64, f64)> {
        self.zeros
            .iter()
            .zip(&self.errors)
            .filter(|(_, e)| e.is_nan() || **e > super::zero_check::ZERO_UNCERTAIN_REL_ERR)
            .map(|(z, e)| (*z, *e))
            .collect()
    }
}

/// Zeros of a SISO pair, or the explicit statement that the output does not depend on the
/// input at all (`G(s) ≡ 0`).
#[derive(Debug, Clone, PartialEq)]
pub enum SisoZeros {
    /// `C A^k B = 0` for all `k < 2n` (within tolerance): no path from input to output.
    NoTransfer,
    /// A genuine transfer function.
    Zeros(ZeroSet),
}

impl SisoZeros {
    /// The zero set, if there is a transfer.
    pub fn zero_set(&self) -> Option<&ZeroSet> {
        match self {
            Self::NoTransfer => None,
            Self::Zeros(z) => Some(z),
        }
    }
}

/// Zeros of the pair (input `input`, output `output`); performs its own modal analysis.
pub fn siso_zeros(sys: &SecondOrder, input: usize, output: usize) -> Result<SisoZeros> {
    let modal = super::modal_analysis(sys)?;
    let dm = damping_in_modes(&modal, sys.d());
    siso_zeros_with(sys, &modal, &dm, input, output, None)
}

/// The last constrained quadratic `(WᵀMT, WᵀDT, WᵀKT)` of each pair and its refined zeros,
/// kept between analyses of models that differ in a few entries (the values of a sweep):
/// a parameter that the zero dynamics do not read — the rotor inertia or the rotor's
/// friction for a pair whose input acts on the rotor — leaves the quadratic bit for bit
/// the same (its entries of `M`, `D` meet exact zeros of `T`, `W`), and then the zeros are
/// those already computed, exactly what the computation would give again. Any other
/// change, however small, recomputes them.
#[derive(Debug, Clone, Default)]
pub struct ZeroReuse {
    entries: Vec<ReuseEntry>,
    reused: usize,
}

impl ZeroReuse {
    /// How many zero sets were taken from an earlier analysis instead of computed.
    pub fn reused(&self) -> usize {
        self.reused
    }
}

#[derive(Debug, Clone)]
struct ReuseEntry {
    /// Input, output, and which output row (position or rate) the quadratic is of.
    key: (usize, usize, Output),
    /// `M̂`, `D̂`, `K̂` before any symmetrisation or scaling.
    quadratic: [DMatrix<f64>; 3],
    colocated: bool,
    zeros: Checked,
    method: ZeroMethod,
}

/// Equal bit for bit (`==` would take `0.0` for `−0.0`, which can change a result's sign).
fn same_bits(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
    a.shape() == b.shape()
        && a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// As [`siso_zeros`] with a precomputed modal analysis and modal damping `ΦᵀDΦ`.
pub(crate) fn siso_zeros_with(
    sys: &SecondOrder,
    modal: &Modal,
    dm: &DMatrix<f64>,
    input: usize,
    output: usize,
    mut reuse: Option<&mut ZeroReuse>,
) -> Result<SisoZeros> {
    let b = sys.input_column(input)?;
    let (cq, cv) = sys.output_rows(output)?;
    let q_zero = cq.iter().all(|&x| x == 0.0);
    let v_zero = cv.iter().all(|&x| x == 0.0);
    if b.iter().all(|&x| x == 0.0) || (q_zero && v_zero) {
        return Ok(SisoZeros::NoTransfer);
    }
    let kind = match (q_zero, v_zero) {
        (false, true) => Output::Position,
        (true, false) => Output::Rate,
        _ => Output::Mixed,
    };
    let structured = match kind {
        Output::Position => constrained(
            sys,
            modal,
            dm,
            &b,
            &cq,
            reuse.as_deref_mut().map(|r| (r, (input, output, kind))),
        )?,
        Output::Rate => constrained(
            sys,
            modal,
            dm,
            &b,
            &cv,
            reuse.map(|r| (r, (input, output, kind))),
        )?
        .map(|(mut zs, g, method)| {
            // G(s) = s·c_v P(s)⁻¹ b: the factor s is an exact zero.
            zs.push((C64::new(0.0, 0.0), 0.0));
            sort_pairs(&mut zs);
            (zs, g, method)
        }),
        Output::Mixed => None,
    };
    let result = match structured {
        Some((checked, gain, method)) => {
            let (zeros, errors) = checked.into_iter().unzip();
            SisoZeros::Zeros(ZeroSet {
                zeros,
                gain,
                relative_degree: if kind == Output::Rate { 1 } else { 2 },
                output: kind,
                method,
                errors,
            })
        }
        None => {
            let (a, bs, cs) = modal_realization(sys, modal, dm, &b, &cq, &cv);
            match zero_dynamics(&a, &bs, &cs)? {
                None => SisoZeros::NoTransfer,
                Some((zeros, gain, relative_degree)) => {
                    let checked = refine_on_rosenbrock(sys, &b, &cq, &cv, &zeros)?;
                    let (zeros, errors) = checked.into_iter().unzip();
                    SisoZeros::Zeros(ZeroSet {
                        zeros,
                        gain,
                        relative_degree,
                        output: kind,
                        method: ZeroMethod::ZeroDynamics,
                        errors,
                    })
                }
            }
        }
    };
    if let SisoZeros::Zeros(z) = &result {
        let finite =
            z.gain.is_finite() && z.zeros.iter().all(|x| x.re.is_finite() && x.im.is_finite());
        if !finite {
            return Err(LinearError::NonFiniteResult {
                what: "transmission zeros",
                detail: format!("gain {}", z.gain),
            });
        }
    }
    Ok(result)
}

/// Zeros of (input, output) forced through the state-space zero dynamics on the modal
/// realization, whatever the output kind (an independent cross-check of the structured path).
#[cfg(test)]
pub(crate) fn siso_zeros_via_zero_dynamics(
    sys: &SecondOrder,
    modal: &Modal,
    dm: &DMatrix<f64>,
    input: usize,
    output: usize,
) -> Result<Option<(Vec<C64>, f64, usize)>> {
    let b = sys.input_column(input)?;
    let (cq, cv) = sys.output_rows(output)?;
    let (a, bs, cs) = modal_realization(sys, modal, dm, &b, &cq, &cv);
    zero_dynamics(&a, &bs, &cs)
}

/// `(A_s, B_s, C_s)` of the modal, frequency-scaled realization: state `[ξ; v]`,
/// `q = ΦSξ`, `q' = Φv`, so `B_s = [0; Φᵀb]`, `C_s = [c_qᵀΦS, c_vᵀΦ]`.
fn modal_realization(
    sys: &SecondOrder,
    modal: &Modal,
    dm: &DMatrix<f64>,
    b: &DVector<f64>,
    cq: &DVector<f64>,
    cv: &DVector<f64>,
) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let n = sys.dof();
    let s = modal_scale(modal);
    let a = scaled_first_order(modal, dm);
    let phi = &modal.shapes;
    let mut bs = DVector::zeros(2 * n);
    bs.rows_mut(n, n).copy_from(&(phi.transpose() * b));
    let mut cs = DVector::zeros(2 * n);
    cs.rows_mut(0, n)
        .copy_from(&(phi.transpose() * cq).component_mul(&s));
    cs.rows_mut(n, n).copy_from(&(phi.transpose() * cv));
    (a, bs, cs)
}

/// Zeros with their estimated relative errors (see [`super::zero_check`]).
type Checked = Vec<(C64, f64)>;

/// Eigenvalue scaling `γ = sqrt(‖K‖_F/‖M‖_F)` (or `‖D‖_F/‖M‖_F` if `K = 0`, else 1)
/// (Fan–Lin–Van Dooren): in `s = γμ` the three coefficients have comparable norms.
fn eigenvalue_scale(m: &DMatrix<f64>, d: &DMatrix<f64>, k: &DMatrix<f64>) -> f64 {
    let (nm, nd, nk) = (m.norm(), d.norm(), k.norm());
    let g = if nk > 0.0 {
        (nk / nm).sqrt()
    } else if nd > 0.0 {
        nd / nm
    } else {
        1.0
    };
    if g.is_finite() && g > 0.0 { g } else { 1.0 }
}

/// Structured zeros of `c P(s)⁻¹ b`, `P(s) = M s² + D s + K`. `None` if `c M⁻¹ b ≈ 0`
/// (then `WᵀMT` is singular and the caller falls back to the zero dynamics).
///
/// With orthogonal `Q_R = [T, ĉ]`, `Q_L = [W, b̂]` the Rosenbrock matrix
/// `[[P, b], [cᵀ, 0]]` becomes block triangular and `det = ±‖b‖‖c‖ det(WᵀPT)`: the
/// deflation of the two infinite zeros is exact and orthogonal (backward stable), leaving
/// the square quadratic `Q(s) = WᵀP(s)T`. Its eigenvalues come from shift-and-invert
/// ([`super::zero_check::shift_invert_eigenvalues`], no `(WᵀMT)⁻¹`), colocated ones from the
/// symmetric modal path; every one is then refined and error-estimated on `Q`
/// ([`super::zero_check::Pencil`]).
fn constrained(
    sys: &SecondOrder,
    modal: &Modal,
    dm: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
    reuse: Option<(&mut ZeroReuse, (usize, usize, Output))>,
) -> Result<Option<(Checked, f64, ZeroMethod)>> {
    let n = sys.dof();
    // Relative degree 2 iff c M⁻¹ b ≠ 0 for these matrices: a value that its own error
    // bound does not cover is genuine, however small (then M̂ is nearly singular and some
    // zeros are huge and ill-determined; shift-and-invert keeps them off the others).
    let (gain, gain_err, minv_b) = high_frequency_gain(sys, b, c)?;
    if gain.abs() <= 2.0 * gain_err {
        return Ok(None);
    }
    if n == 1 {
        return Ok(Some((Vec::new(), gain, ZeroMethod::ConstrainedColocated)));
    }
    let t = householder_null(c);
    let cu = c / c.norm();
    let bu = b / b.norm();
    let colocated = (&cu - &bu).amax() <= COLOCATION_TOL || (&cu + &bu).amax() <= COLOCATION_TOL;
    let w = if colocated {
        t.clone()
    } else {
        householder_null(b)
    };
    let wt = w.transpose();
    let mut mh = &wt * sys.m() * &t;
    let mut dh = &wt * sys.d() * &t;
    let mut kh = &wt * sys.k() * &t;
    let slot = match reuse {
        Some((r, key)) => {
            let at = r.entries.iter().position(|e| e.key == key);
            if let Some(e) = at.map(|i| &r.entries[i])
                && e.colocated == colocated
                && same_bits(&e.quadratic[0], &mh)
                && same_bits(&e.quadratic[1], &dh)
                && same_bits(&e.quadratic[2], &kh)
            {
                let found = (e.zeros.clone(), gain, e.method);
                r.reused += 1;
                return Ok(Some(found));
            }
            Some((r, key, at, [mh.clone(), dh.clone(), kh.clone()]))
        }
        None => None,
    };
    if colocated {
        mh = 0.5 * (&mh + mh.transpose());
        dh = 0.5 * (&dh + dh.transpose());
        kh = 0.5 * (&kh + kh.transpose());
    }
    let gamma = eigenvalue_scale(&mh, &dh, &kh);
    let (initial, method) = if colocated {
        let lh = super::model::cholesky("constrained mass TᵀMT", &mh)?;
        let (_, _, zeros) = second_order_poles(&mh, &lh, &dh, &kh, "constrained stiffness TᵀKT")?;
        (Some(zeros), ZeroMethod::ConstrainedColocated)
    } else {
        (None, ZeroMethod::ConstrainedQuadratic)
    };
    let q = Quadratic::new(mh, dh / gamma, kh / (gamma * gamma));
    let m = q.dim();
    let mu: Vec<C64> = match initial {
        Some(z) => z.iter().map(|s| s / gamma).collect(),
        None => shift_invert_eigenvalues(&q)?,
    };
    let pencil = Pencil::new(q);
    let even = pencil.quadratic().a1.iter().all(|&x| x == 0.0);
    let checked = refine_all(
        &mu,
        even,
        || numerically_singular(&pencil.quadratic().a0),
        origin_multiplicity_tolerance(m),
        |z, gap| pencil.refine(z, gap),
    )?;
    let mut zeros: Checked = checked.into_iter().map(|(z, e)| (z * gamma, e)).collect();
    if !colocated {
        let xerr = gain_err / norm2(c.as_slice());
        if even && sys.d().iter().all(|&v| v == 0.0) {
            let m3 = markov_through(sys, sys.k(), &minv_b, xerr, c)?;
            let w2: f64 = modal.frequencies.iter().map(|w| w * w).sum();
            let w2 = mass_trace(sys, sys.k(), w2)?;
            escaped_pair(&mut zeros, (gain, gain_err), m3, w2);
        } else if !even {
            let m2 = markov_through(sys, sys.d(), &minv_b, xerr, c)?;
            let (trace, trace_err) = mass_trace(sys, sys.d(), dm.diagonal().sum())?;
            escaped_zero(&mut zeros, (gain, gain_err), m2, (-trace, trace_err));
        }
    }
    if let Some((r, key, at, quadratic)) = slot {
        let entry = ReuseEntry {
            key,
            quadratic,
            colocated,
            zeros: zeros.clone(),
            method,
        };
        match at {
            Some(i) => r.entries[i] = entry,
            None => r.entries.push(entry),
        }
    }
    Ok(Some((zeros, gain, method)))
}

/// `a + b = s + e` exactly (Knuth's TwoSum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let v = s - a;
    (s, (a - (s - v)) + (b - v))
}

/// `a·b = p + e` exactly (the rounding error of a product by one fused multiply-add).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// `Σ uᵢvᵢ` over every pair of slices, compensated (Ogita–Rump–Oishi `Dot2`): as accurate
/// as if formed in twice the working precision, then rounded. Returns the value and the
/// bound `ε|value| + (2Nε)²Σ|uᵢvᵢ|` on its error (`N` terms; γ_{2N}² of their theorem, with
/// `γ_k ≤ 2kε` for the `N` here).
fn dot2<'a>(pairs: impl Iterator<Item = (&'a [f64], &'a [f64])>) -> (f64, f64) {
    let (mut s, mut e, mut abs, mut terms) = (0.0, 0.0, 0.0, 0usize);
    for (u, v) in pairs {
        for (&a, &b) in u.iter().zip(v) {
            let (p, ep) = two_prod(a, b);
            let (t, es) = two_sum(s, p);
            s = t;
            e += ep + es;
            abs += p.abs();
            terms += 1;
        }
    }
    let value = s + e;
    let g = 2.0 * terms as f64 * f64::EPSILON;
    (value, f64::EPSILON * value.abs() + g * g * abs)
}

/// ‖v‖₂ scaled by the largest entry: the entries of `M⁻¹Dx` for a joint damping of 1e300
/// are ≈ 1e300, whose squares overflow.
fn norm2(v: &[f64]) -> f64 {
    let big = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * v.iter().map(|x| (x / big).powi(2)).sum::<f64>().sqrt()
}

/// `M⁻¹r` for the exact (binary) `M`, `r`, as a sum of pieces `x₀ + d₁ + d₂ + …`, and a
/// bound on the 2-norm of its error.
///
/// Each `dₖ` is the Cholesky solve of the residual `r − M(x₀ + … + d_{k−1})`, formed with
/// error-free products and sums (as in twice the working precision), until the correction
/// stops mattering (`‖dₖ‖ ≤ ε²‖x₀‖`) or stops shrinking. With `κ(M)ε < 1` each correction
/// is `≈ κ(M)ε` times the one before, so two or three reach the `ε²` level. The bound is
/// the norm of the last correction computed: the error of the sum before it (an
/// overestimate of the error after it), or, if it did not shrink, about the error left.
fn refined_mass_solve(sys: &SecondOrder, r: &DVector<f64>) -> Result<(Vec<DVector<f64>>, f64)> {
    let n = sys.dof();
    let m = sys.m();
    let solve = |r: &DVector<f64>| -> Result<DVector<f64>> {
        let x = sys.solve_mass(&DMatrix::from_column_slice(n, 1, r.as_slice()))?;
        Ok(x.column(0).into_owned())
    };
    let mut pieces = vec![solve(r)?];
    let x0 = norm2(pieces[0].as_slice());
    let mut last = x0;
    for _ in 0..6 {
        let res = DVector::from_fn(n, |i, _| {
            let (mut s, mut e) = (r[i], 0.0);
            for piece in &pieces {
                for j in 0..n {
                    let (p, ep) = two_prod(m[(i, j)], piece[j]);
                    let (t, es) = two_sum(s, -p);
                    s = t;
                    e += es - ep;
                }
            }
            s + e
        });
        let d = solve(&res)?;
        let dn = norm2(d.as_slice());
        let shrinking = dn < 0.5 * last;
        last = dn;
        if !shrinking {
            break;
        }
        pieces.push(d);
        if dn <= f64::EPSILON * f64::EPSILON * x0 {
            break;
        }
    }
    Ok((pieces, last))
}

/// `c·M⁻¹r` ([`refined_mass_solve`], then one compensated dot product over the pieces) with
/// a bound on its error (`‖c‖·` the solve's bound, plus the dot product's), and the pieces.
fn refined_mass_form(
    sys: &SecondOrder,
    r: &DVector<f64>,
    c: &DVector<f64>,
) -> Result<(f64, f64, Vec<DVector<f64>>)> {
    let (pieces, err) = refined_mass_solve(sys, r)?;
    let (v, dot_err) = dot2(pieces.iter().map(|p| (c.as_slice(), p.as_slice())));
    let bound = norm2(c.as_slice()) * err + dot_err;
    if !(v.is_finite() && bound.is_finite()) {
        return Err(LinearError::NonFiniteResult {
            what: "c M⁻¹ r",
            detail: format!("{v} ± {bound}"),
        });
    }
    Ok((v, bound, pieces))
}

/// The high-frequency gain `g = c M⁻¹ b` of the exact (binary) `M`, `b`, `c`, a bound on
/// the error of the value returned, and `M⁻¹b` as pieces.
///
/// Cubic elements put genuine values far below the rounding of a plain solve: the seed's
/// arm by 16 elements has `c M⁻¹ b ≈ 1.2e-14 ‖c‖‖M⁻¹b‖` for the tip, by 40 elements
/// `≈ 1e-17`, where a Cholesky solve and a dot product are wrong by `≈ nε·κ(M)` relative
/// and even the sign is noise; [`refined_mass_form`] gets them to `≈ 1e-25` relative.
fn high_frequency_gain(
    sys: &SecondOrder,
    b: &DVector<f64>,
    c: &DVector<f64>,
) -> Result<(f64, f64, Vec<DVector<f64>>)> {
    refined_mass_form(sys, b, c)
}

/// `−c M⁻¹ A M⁻¹ b` for `A = D` (`m₂`, `G(s) = g/s² + m₂/s³ + …`) or `A = K` with `D = 0`
/// (`m₃`, `G(s) = g/s² + m₃/s⁴ + …`), from `M⁻¹b` as pieces, and a bound on its error: the
/// refined form's, plus the rounding of `A·M⁻¹b` and the error `xerr` of `M⁻¹b` carried
/// through `|M⁻¹c|` and `‖M⁻¹c‖‖A‖`.
fn markov_through(
    sys: &SecondOrder,
    a: &DMatrix<f64>,
    x: &[DVector<f64>],
    xerr: f64,
    c: &DVector<f64>,
) -> Result<(f64, f64)> {
    let n = sys.dof();
    let mut ax = DVector::zeros(n);
    for piece in x {
        ax += a * piece;
    }
    let (v, bound, _) = refined_mass_form(sys, &ax, c)?;
    // Rounding of A·x is at most (kε)|A||x| entrywise (k terms per entry, summed over the
    // pieces), and reaches the value through |M⁻¹c|.
    let minv_c = sys.solve_mass(&DMatrix::from_column_slice(n, 1, c.as_slice()))?;
    let minv_c = minv_c.column(0);
    let xabs = x
        .iter()
        .fold(DVector::zeros(n), |acc: DVector<f64>, p| acc + p.abs());
    let rounding = minv_c.abs().dot(&(a.abs() * xabs));
    let k = (n + x.len()) as f64 * f64::EPSILON;
    let carried = k * rounding + norm2(minv_c.as_slice()) * norm2(a.as_slice()) * xerr;
    Ok((-v, bound + carried))
}

/// `tr(M⁻¹A)` (`A = D`: minus the sum of the poles; `A = K`: `Σ ωⱼ²`) as `tr(L⁻¹AL⁻ᵀ)`
/// from the Cholesky factor, and a bound on its error: its distance from `modal`, the same
/// trace from the modal basis (`tr(ΦᵀAΦ)`, or `Σ ωⱼ²`), two independent computations,
/// plus `64nε Σ|(L⁻¹AL⁻ᵀ)ᵢᵢ|`.
fn mass_trace(sys: &SecondOrder, a: &DMatrix<f64>, modal: f64) -> Result<(f64, f64)> {
    let n = sys.dof();
    let l = sys.mass_cholesky();
    let singular = || LinearError::Singular {
        what: "mass matrix",
    };
    let y = l.solve_lower_triangular(a).ok_or_else(singular)?;
    let z = l
        .solve_lower_triangular(&y.transpose())
        .ok_or_else(singular)?;
    let trace = z.diagonal().sum();
    let abs: f64 = z.diagonal().iter().map(|v| v.abs()).sum();
    let bound = (trace - modal).abs() + 64.0 * n as f64 * f64::EPSILON * abs;
    Ok((trace, bound))
}

/// The one zero of a damped pair that the shift-and-invert eigenvalues cannot give, when
/// `g = c M⁻¹ b` is tiny: as `g → 0` a single real zero escapes to `≈ −m₂/g` (the zero of
/// `g s + m₂`, the leading terms of `s³G(s)`), where `M̂`'s near-null direction, known
/// only to rounding, decides it (elements:40, tip slope: `+8.9e11` computed as `−1.0e5`,
/// estimate 17). The sum of all zeros is exact from the first two numerator coefficients:
/// `Σ zᵢ = Σ pⱼ − m₂/g` (`N = G·Δ`, `Δ` monic, `Σ pⱼ = −tr(M⁻¹D) = −tr(ΦᵀDΦ)`), so with
/// every other zero known, `z = Σ pⱼ − m₂/g − Σ_{i≠k} zᵢ`. That value replaces the real zero
/// with the largest estimate when its own error bound — the bounds of `m₂/g` and `Σ pⱼ`,
/// plus `Σ_{i≠k} errᵢ|zᵢ|`, relative to `|z|` — is smaller than that estimate and
/// below 1 (the other zeros known, so the identity tells the missing one).
fn escaped_zero(zeros: &mut Checked, gain: (f64, f64), m2: (f64, f64), pole_sum: (f64, f64)) {
    let Some(k) = (0..zeros.len())
        .filter(|&i| zeros[i].0.im == 0.0)
        .max_by(|&a, &b| zeros[a].1.total_cmp(&zeros[b].1))
    else {
        return;
    };
    let (est, g, ge) = (zeros[k].1, gain.0, gain.1);
    if est <= super::zero_check::ZERO_UNCERTAIN_REL_ERR {
        return;
    }
    let ratio = m2.0 / g;
    let ratio_err = (m2.1 + ratio.abs() * ge) / g.abs();
    let mut others = 0.0;
    let mut others_err = 0.0;
    for (i, (z, e)) in zeros.iter().enumerate() {
        if i != k {
            others += z.re;
            others_err += e * z.norm();
        }
    }
    let z = pole_sum.0 - ratio - others;
    let err =
        (pole_sum.1 + ratio_err + others_err + f64::EPSILON * (pole_sum.0.abs() + ratio.abs()))
            / z.abs();
    if z.is_finite() && err < est.min(1.0) {
        zeros[k] = (C64::new(z, 0.0), err);
        sort_pairs(zeros);
    }
}

/// [`escaped_zero`] for an undamped pair (`D = 0`, zeros in `±` pairs): as `g → 0` a pair
/// `±z` escapes with `z² ≈ −m₃/g` (`m₃ = −c M⁻¹KM⁻¹b`), real or imaginary by its sign.
/// The second power sum is exact from the numerator's first coefficients:
/// `Σ zᵢ² = −2(m₃/g + Σ ωⱼ²)` (`N = G·Δ`, `Δ = Π(s² + ωⱼ²)`, odd coefficients 0), so
/// `z² = −(m₃/g + Σ ωⱼ²) − ½ Σ_{others} zᵢ²`. It replaces the real or imaginary pair with
/// the largest estimate when its own bound (`|δ(z²)|/(2|z²|)`) is smaller and below 1.
fn escaped_pair(zeros: &mut Checked, gain: (f64, f64), m3: (f64, f64), w2: (f64, f64)) {
    let on_axis = |z: C64| z.re == 0.0 || z.im == 0.0;
    let Some(k) = (0..zeros.len())
        .filter(|&i| on_axis(zeros[i].0) && zeros[i].0.norm() > 0.0)
        .max_by(|&a, &b| zeros[a].1.total_cmp(&zeros[b].1))
    else {
        return;
    };
    let zk = zeros[k].0;
    let Some(partner) = (0..zeros.len()).find(|&i| i != k && zeros[i].0 == -zk) else {
        return;
    };
    let est = zeros[k].1;
    if est <= super::zero_check::ZERO_UNCERTAIN_REL_ERR {
        return;
    }
    let (g, ge) = gain;
    let ratio = m3.0 / g;
    let ratio_err = (m3.1 + ratio.abs() * ge) / g.abs();
    let (mut others, mut others_err) = (0.0, 0.0);
    for (i, (z, e)) in zeros.iter().enumerate() {
        if i != k && i != partner {
            others += (z * z).re;
            others_err += 2.0 * e * z.norm_sqr();
        }
    }
    let z2 = -(ratio + w2.0) - 0.5 * others;
    let abs2 = z2.abs();
    let err = 0.5
        * (ratio_err + w2.1 + 0.5 * others_err + f64::EPSILON * (ratio.abs() + w2.0.abs()))
        / abs2;
    if !(z2.is_finite() && abs2 > 0.0 && err < est.min(1.0)) {
        return;
    }
    let z = if z2 > 0.0 {
        C64::new(z2.sqrt(), 0.0)
    } else {
        C64::new(0.0, (-z2).sqrt())
    };
    zeros[k] = (z, err);
    zeros[partner] = (-z, err);
    sort_pairs(zeros);
}

/// Refines zero-dynamics zeros (computed on the modal realization) on the second-order
/// Rosenbrock polynomial `R₂(s) = [[P(s), βb], [ρ(c_q + s c_v)ᵀ, 0]]` (`β`, `ρ` put `b` and
/// the output row on the scale of `K`; zeros do not depend on them), in `s = γμ`.
fn refine_on_rosenbrock(
    sys: &SecondOrder,
    b: &DVector<f64>,
    cq: &DVector<f64>,
    cv: &DVector<f64>,
    zeros: &[C64],
) -> Result<Checked> {
    let n = sys.dof();
    let gamma = eigenvalue_scale(sys.m(), sys.d(), sys.k());
    let scale = (sys.k().norm()).max(sys.m().norm() * gamma * gamma);
    let beta = scale / b.norm();
    let rho = scale / (cq.norm() + gamma * cv.norm());
    let mut a2 = DMatrix::zeros(n + 1, n + 1);
    let mut a1 = DMatrix::zeros(n + 1, n + 1);
    let mut a0 = DMatrix::zeros(n + 1, n + 1);
    a2.view_mut((0, 0), (n, n))
        .copy_from(&(sys.m() * (gamma * gamma)));
    a1.view_mut((0, 0), (n, n)).copy_from(&(sys.d() * gamma));
    a0.view_mut((0, 0), (n, n)).copy_from(sys.k());
    for i in 0..n {
        a0[(i, n)] = beta * b[i];
        a0[(n, i)] = rho * cq[i];
        a1[(n, i)] = rho * gamma * cv[i];
    }
    let q = Quadratic::new(a2, a1, a0);
    let mu: Vec<C64> = zeros.iter().map(|s| s / gamma).collect();
    let even = q.a1.iter().all(|&x| x == 0.0);
    let checked = refine_all(
        &mu,
        even,
        || numerically_singular(&q.a0),
        origin_multiplicity_tolerance(n + 1),
        |z, gap| q.refine_dense(z, gap),
    )?;
    Ok(checked.into_iter().map(|(z, e)| (z * gamma, e)).collect())
}

/// Orthonormal basis `T` (`n×(n−1)`) of `{x : cᵀx = 0}`: columns 2…n of the Householder
/// reflector `H = I − 2vvᵀ/(vᵀv)`, `v = ĉ + sign(ĉ₁)e₁`, `ĉ = c/‖c‖` (`Hĉ ∝ e₁`, `H`
/// orthogonal and symmetric; `vᵀv = 2(1 + |ĉ₁|) ≥ 2`, no cancellation).
pub(crate) fn householder_null(c: &DVector<f64>) -> DMatrix<f64> {
    let n = c.len();
    let mut v = c / c.norm();
    let sign = if v[0] >= 0.0 { 1.0 } else { -1.0 };
    v[0] += sign;
    let vv = v.norm_squared();
    let mut t = DMatrix::zeros(n, n - 1);
    for j in 1..n {
        for i in 0..n {
            let delta = if i == j { 1.0 } else { 0.0 };
            t[(i, j - 1)] = delta - 2.0 * v[i] * v[j] / vv;
        }
    }
    t
}

/// Orthonormal basis of the orthogonal complement of `span(cols)` (`cols` linearly
/// independent, `dim×r`): the last `dim − r` columns of the full `Q` of a Householder QR.
fn orthogonal_complement(cols: &DMatrix<f64>) -> DMatrix<f64> {
    let dim = cols.nrows();
    let r = cols.ncols();
    let mut a = cols.clone();
    let mut q = DMatrix::<f64>::identity(dim, dim);
    for k in 0..r {
        let x = a.view((k, k), (dim - k, 1)).into_owned();
        let alpha = x.norm();
        if alpha == 0.0 {
            continue;
        }
        let mut v = x / alpha;
        let sign = if v[0] >= 0.0 { 1.0 } else { -1.0 };
        v[0] += sign;
        let vv = v.norm_squared();
        // A ← H A on rows k.., Q ← Q H on columns k.. (H = I − 2vvᵀ/vᵀv).
        for j in k..r {
            let s = 2.0 * v.dot(&a.view((k, j), (dim - k, 1))) / vv;
            for i in 0..dim - k {
                a[(k + i, j)] -= s * v[i];
            }
        }
        for i in 0..dim {
            let s = 2.0 * v.dot(&q.view((i, k), (1, dim - k)).transpose()) / vv;
            for l in 0..dim - k {
                q[(i, k + l)] -= s * v[l];
            }
        }
    }
    q.columns(r, dim - r).into_owned()
}

/// Zero dynamics of `(A, b, cᵀ)`: returns `None` if every Markov parameter `cᵀA^k b`,
/// `k < dim`, is zero within [`RELATIVE_DEGREE_REL_TOL`]; else `(zeros, gain, r)`.
///
/// Recurrence on unit vectors (to avoid overflow of `‖A‖^k`): `u₀ = c/‖c‖`,
/// `t_k = Aᵀu_{k−1}`, `u_k = t_k/‖t_k‖`; `cᵀA^k = (‖c‖ Π_{j≤k} ‖t_j‖) u_kᵀ`. With
/// `β = u_{r−1}ᵀb`, `(CA^{r−1}B)⁻¹ C A^r = t_rᵀ/β`, so `Ā = A − b t_rᵀ/β`.
pub(crate) fn zero_dynamics(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
) -> Result<Option<(Vec<C64>, f64, usize)>> {
    let dim = a.nrows();
    let an = a.norm();
    let bn = b.norm();
    let cn = c.norm();
    if bn == 0.0 || cn == 0.0 {
        return Ok(None);
    }
    let mut us: Vec<DVector<f64>> = vec![c / cn];
    let mut scale = cn;
    let mut found = None;
    for k in 0..dim {
        let (value, beta) = if k == 0 {
            let v = us[0].dot(b);
            (v, v)
        } else {
            let t = a.tr_mul(&us[k - 1]);
            let tn = t.norm();
            if tn == 0.0 {
                break;
            }
            let v = t.dot(b);
            us.push(t / tn);
            scale *= tn;
            (v, v / tn)
        };
        let threshold = RELATIVE_DEGREE_REL_TOL * bn * if k == 0 { 1.0 } else { an };
        if value.abs() > threshold {
            found = Some((k + 1, beta));
            break;
        }
    }
    let Some((r, beta)) = found else {
        return Ok(None);
    };
    let gain = scale * beta;
    let t_r = a.tr_mul(&us[r - 1]);
    let abar = a - b * (t_r.transpose() / beta);
    let basis = DMatrix::from_columns(&us[..r]);
    let nmat = orthogonal_complement(&basis);
    let z = nmat.transpose() * abar * &nmat;
    let zeros = eig::eigenvalues(&z, "zero-dynamics matrix")?;
    Ok(Some((zeros, gain, r)))
}

/// Rosenbrock cross-check: `σ_min(R(z)) / σ_max(R(z))` for
/// `R(z) = [[A − zI, b], [c, d]]` of pair (`input`, `output`). It is (numerically) zero iff
/// `z` is an invariant zero. To make the ratio meaningful for stiff systems, `A` is first
/// balanced (`S⁻¹AS`, `b ← S⁻¹b`, `c ← cS` — a similarity, zeros unchanged) and `b`, `c`
/// scaled to unit norm (input/output scaling, zeros unchanged).
pub fn rosenbrock_relative_sigma_min(
    ss: &StateSpace,
    input: usize,
    output: usize,
    z: C64,
) -> Result<f64> {
    let dim = ss.a.nrows();
    if input >= ss.b.ncols() {
        return Err(LinearError::IndexOutOfRange {
            what: "input",
            index: input,
            len: ss.b.ncols(),
        });
    }
    if output >= ss.c.nrows() {
        return Err(LinearError::IndexOutOfRange {
            what: "output",
            index: output,
            len: ss.c.nrows(),
        });
    }
    let mut a = ss.a.clone();
    let s = eig::balance_with_scaling(&mut a);
    let mut b = ss.b.column(input).into_owned();
    let mut c = ss.c.row(output).transpose();
    for i in 0..dim {
        b[i] /= s[i];
        c[i] *= s[i];
    }
    let (bn, cn) = (b.norm(), c.norm());
    if bn == 0.0 || cn == 0.0 {
        return Ok(0.0);
    }
    let mut r = DMatrix::<C64>::zeros(dim + 1, dim + 1);
    for j in 0..dim {
        for i in 0..dim {
            r[(i, j)] = C64::new(a[(i, j)], 0.0);
        }
        r[(j, j)] -= z;
        r[(j, dim)] = C64::new(b[j] / bn, 0.0);
        r[(dim, j)] = C64::new(c[j] / cn, 0.0);
    }
    r[(dim, dim)] = C64::new(ss.d[(output, input)] / (bn * cn), 0.0);
    let max_iter = eig::schur_max_iter(dim + 1);
    let svd = SVD::try_new(r, false, false, f64::EPSILON, max_iter).ok_or(
        LinearError::DecompositionFailed {
            what: "SVD of the Rosenbrock matrix",
            dim: dim + 1,
            max_iter,
        },
    )?;
    let sv = &svd.singular_values;
    let smax = sv.max();
    let smin = sv.min();
    Ok(if smax > 0.0 { smin / smax } else { 0.0 })
}

/// Second-order Rosenbrock cross-check: `σ_min/σ_max` of
/// `R₂(z) = [[P(z)/ν, b/‖b‖], [c(z)ᵀ/μ, 0]]`, `P(z) = Mz² + Dz + K`,
/// `c(z) = c_q + z c_v`, `ν = |z|²‖M‖_F + |z|‖D‖_F + ‖K‖_F`, `μ = ‖c_q‖ + |z|‖c_v‖`
/// (coefficient scales, not the norms of the values, so a zero where `c(z)` itself
/// vanishes stays a zero). For finite `z` it is singular
/// iff the state-space Rosenbrock matrix is (Schur complement of the `q' = z q` rows), but
/// it lives on the `n×n` dynamic stiffness, which is well scaled (the normalisation by `ν`
/// is the quadratic-eigenvalue backward-error scaling), so it discriminates zeros sharply
/// even for stiff chains, where the physical `A` (`‖A‖ ≈ ω_max²`) does not.
pub fn rosenbrock2_relative_sigma_min(
    sys: &SecondOrder,
    input: usize,
    output: usize,
    z: C64,
) -> Result<f64> {
    let b = sys.input_column(input)?;
    let (cq, cv) = sys.output_rows(output)?;
    let n = sys.dof();
    let c: Vec<C64> = (0..n).map(|i| C64::new(cq[i], 0.0) + z * cv[i]).collect();
    let s = z.norm();
    let cn = cq.norm() + s * cv.norm();
    let bn = b.norm();
    if bn == 0.0 || cn == 0.0 {
        return Ok(0.0);
    }
    let nu = s * s * sys.m().norm() + s * sys.d().norm() + sys.k().norm();
    let mut r = DMatrix::<C64>::zeros(n + 1, n + 1);
    for j in 0..n {
        for i in 0..n {
            r[(i, j)] = (z * z * sys.m()[(i, j)] + z * sys.d()[(i, j)] + sys.k()[(i, j)]) / nu;
        }
        r[(j, n)] = C64::new(b[j] / bn, 0.0);
        r[(n, j)] = c[j] / cn;
    }
    let max_iter = eig::schur_max_iter(n + 1);
    let svd = SVD::try_new(r, false, false, f64::EPSILON, max_iter).ok_or(
        LinearError::DecompositionFailed {
            what: "SVD of the second-order Rosenbrock matrix",
            dim: n + 1,
            max_iter,
        },
    )?;
    let sv = &svd.singular_values;
    let smax = sv.max();
    Ok(if smax > 0.0 { sv.min() / smax } else { 0.0 })
}
