//! Zero stage, second half: refinement of each computed transmission zero on the
//! structured matrix polynomial it is an eigenvalue of, and a per-zero error estimate
//! (relative backward error × condition number), so that no zero is trusted — or dropped —
//! on a singular-value ratio alone.
//!
//! For a simple eigenvalue `μ` of `Q(μ) = A₂μ² + A₁μ + A₀` with right/left eigenvectors
//! `x`, `y` (Tisseur 2000, *Backward error and condition of polynomial eigenvalue
//! problems*): with `α(μ) = |μ|²‖A₂‖ + |μ|‖A₁‖ + ‖A₀‖` (Frobenius norms),
//! * backward error `η = ‖Q(μ)x‖ / (α‖x‖)` — the smallest relative perturbation of the
//!   coefficients that makes `μ` exact;
//! * relative condition number `κ = α‖x‖‖y‖ / (|μ| |yᴴQ′(μ)x|)`;
//! * relative forward error `≲ (η + η₀)·κ`, with `η₀ = 2ε` the rounding of the
//!   coefficients themselves.
//!
//! `κ` is the condition number for *unstructured* perturbations of the coefficients, so the
//! estimate is an upper-bound-like figure: zeros of long chains are much better
//! conditioned under the physical (entrywise) perturbations of `M`, `D`, `K`, and agree
//! with high-precision references better than the estimate says.
//!
//! Unlike `σ_min/σ_max` of the Rosenbrock matrix, `η·κ` is the size of the error itself: at
//! a value 1e-6 off a well-conditioned zero it is ≈ 1e-6, at the zero ≈ 1e-15.

use nalgebra::{DMatrix, DVector, SVD};

use super::{C64, LinearError, Result, eig};

/// A zero whose estimated relative error exceeds this is reported as uncertain (kept, with
/// its estimate, and named in a note by the CLI).
pub const ZERO_UNCERTAIN_REL_ERR: f64 = 1e-6;

/// Above this estimate after the cheap (Hessenberg-vector) refinement, a zero is refined
/// again with dense inverse iteration on `Q` (`O(dim³)`): the Hessenberg vectors are only as
/// accurate as the shift-and-invert matrix, which can leave the estimate pessimistic.
const DENSE_REFINE_ABOVE: f64 = 1e-10;

/// `Q(μ) = A₂μ² + A₁μ + A₀`, real coefficients, in scaled units (`s = γμ`).
#[derive(Debug, Clone)]
pub(crate) struct Quadratic {
    pub a2: DMatrix<f64>,
    pub a1: DMatrix<f64>,
    pub a0: DMatrix<f64>,
    n2: f64,
    n1: f64,
    n0: f64,
}

/// Real matrix times complex vector (two real products, no complex copy of the matrix).
fn rmul(a: &DMatrix<f64>, x: &DVector<C64>) -> DVector<C64> {
    let re = a * x.map(|z| z.re);
    let im = a * x.map(|z| z.im);
    DVector::from_fn(a.nrows(), |i, _| C64::new(re[i], im[i]))
}

/// ‖v‖₂ without overflow or underflow of the squares (scaled by the largest entry): a zero
/// near 1e302 makes entries of Q(μ)x near 1e302, whose squares overflow.
fn safe_norm<T: Copy>(v: impl Iterator<Item = T> + Clone, abs: impl Fn(T) -> f64) -> f64 {
    let big = v.clone().map(&abs).fold(0.0, f64::max);
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    big * v.map(|x| (abs(x) / big).powi(2)).sum::<f64>().sqrt()
}

fn cnorm(v: &DVector<C64>) -> f64 {
    safe_norm(v.iter().copied(), |z: C64| z.norm())
}

fn rnorm(a: &DMatrix<f64>) -> f64 {
    safe_norm(a.iter().copied(), f64::abs)
}

fn cdot(y: &DVector<C64>, v: &DVector<C64>) -> C64 {
    y.iter().zip(v.iter()).map(|(a, b)| a.conj() * b).sum()
}

impl Quadratic {
    pub(crate) fn new(a2: DMatrix<f64>, a1: DMatrix<f64>, a0: DMatrix<f64>) -> Self {
        let (n2, n1, n0) = (rnorm(&a2), rnorm(&a1), rnorm(&a0));
        Self {
            a2,
            a1,
            a0,
            n2,
            n1,
            n0,
        }
    }

    pub(crate) fn dim(&self) -> usize {
        self.a0.nrows()
    }

    /// The power of two nearest `|μ|` (1 for μ = 0 or non-finite): `Q(σt)/σ` at `t = μ/σ`
    /// has terms of the size of the coefficient matrices, where `μ²A₂` may overflow.
    fn scale_of(mu: C64) -> f64 {
        let r = mu.norm();
        if r > 0.0 && r.is_finite() {
            2f64.powi(r.log2().round() as i32)
        } else {
            1.0
        }
    }

    /// `Q(μ)/σ` ([`Quadratic::scale_of`]): the same null vectors as `Q(μ)`, no overflow.
    fn eval(&self, mu: C64) -> DMatrix<C64> {
        let n = self.dim();
        let sigma = Self::scale_of(mu);
        let t = mu / sigma;
        let (c2, c0) = (t * t * sigma, 1.0 / sigma);
        DMatrix::from_fn(n, n, |i, j| {
            c2 * self.a2[(i, j)] + t * self.a1[(i, j)] + self.a0[(i, j)] * c0
        })
    }

    /// `(η + η₀)·κ` at `μ` with eigenvector approximations `x`, `y`; `∞` when `yᴴQ′(μ)x`
    /// vanishes (a multiple zero to working precision).
    ///
    /// Evaluated on `Q(σt)/σ` at `t = μ/σ`, σ the power of two nearest `|μ|` (the estimate is
    /// a relative error, invariant under this change of variable): every term is then of
    /// the size of the matrices themselves, so a zero at 1e302 (a joint damping of 1e300)
    /// gets a finite estimate instead of one overflowing through `|μ|²`.
    pub(crate) fn error_estimate(&self, mu: C64, x: &DVector<C64>, y: &DVector<C64>) -> f64 {
        let sigma = Self::scale_of(mu);
        let t = mu / sigma;
        let rt = t.norm();
        let (a2x, a1x, a0x) = (rmul(&self.a2, x), rmul(&self.a1, x), rmul(&self.a0, x));
        let alpha = rt * rt * (sigma * self.n2) + rt * self.n1 + self.n0 / sigma;
        let (xn, yn) = (cnorm(x), cnorm(y));
        let q = &a2x * (t * t * sigma) + &a1x * t + &a0x * C64::new(1.0 / sigma, 0.0);
        let eta = cnorm(&q) / (alpha * xn);
        let eta0 = 2.0 * f64::EPSILON;
        let dq = &a2x * (t * (2.0 * sigma)) + &a1x;
        let denom = rt * cdot(y, &dq).norm();
        let est = (eta + eta0) * alpha * xn * yn / denom;
        if est.is_finite() { est } else { f64::INFINITY }
    }

    /// Two-sided Rayleigh functional: the root nearest `mu` of `yᴴQ(s)x = 0` (a scalar
    /// quadratic, solved without cancellation). Its error is second order in the
    /// eigenvector errors.
    fn rayleigh(&self, mu: C64, x: &DVector<C64>, y: &DVector<C64>) -> Option<C64> {
        let a = cdot(y, &rmul(&self.a2, x));
        let b = cdot(y, &rmul(&self.a1, x));
        let c = cdot(y, &rmul(&self.a0, x));
        let zero = C64::new(0.0, 0.0);
        let r = if a.norm() <= 1e-300 {
            if b == zero {
                return None;
            }
            -c / b
        } else {
            let disc = (b * b - a * c * 4.0).sqrt();
            let sgn = if (b.conj() * disc).re >= 0.0 {
                1.0
            } else {
                -1.0
            };
            let q = -(b + disc * sgn) * 0.5;
            if q == zero {
                return Some(zero);
            }
            let (r1, r2) = (q / a, c / q);
            if (r1 - mu).norm() <= (r2 - mu).norm() {
                r1
            } else {
                r2
            }
        };
        (r.re.is_finite() && r.im.is_finite()).then_some(r)
    }

    /// The Rayleigh-functional update of `mu` given eigenvector approximations, if it stays
    /// within a quarter of the distance to the nearest other zero (a step towards another
    /// zero is not a refinement). A real `mu` stays real (the coefficients are real; a real
    /// zero of a real problem is real) and one in the upper half plane stays there.
    fn update(&self, mu: C64, x: &DVector<C64>, y: &DVector<C64>, reach: f64) -> Option<C64> {
        let mut r = self.rayleigh(mu, x, y)?;
        if mu.im == 0.0 {
            r = C64::new(r.re, 0.0);
        }
        if mu.re == 0.0 && self.a1.iter().all(|&v| v == 0.0) {
            r = C64::new(0.0, r.im);
        }
        let ok = (r - mu).norm() <= reach && !(mu.im > 0.0 && r.im <= 0.0);
        ok.then_some(r)
    }

    /// Refinement without given eigenvectors: up to three rounds of inverse iteration on a
    /// dense LU of `Q(μ)` (and of `Q(μ)ᴴ` for the left vector) and the Rayleigh update;
    /// the value with the smallest error estimate is kept. `O(dim³)` per round.
    pub(crate) fn refine_dense(&self, mu0: C64, gap: f64) -> (C64, f64) {
        let n = self.dim();
        let start =
            DVector::<C64>::from_fn(n, |i, _| C64::new(1.0 + 0.37 * (i as f64 * 1.3).sin(), 0.0));
        let mut best = (mu0, f64::INFINITY);
        let mut mu = mu0;
        for _round in 0..3 {
            let q = self.eval(mu);
            let Some(x) = inverse_iteration(&q, &start) else {
                break;
            };
            let Some(y) = inverse_iteration(&q.adjoint(), &start) else {
                break;
            };
            let est = self.error_estimate(mu, &x, &y);
            if est < best.1 {
                best = (mu, est);
            }
            if est <= 8.0 * f64::EPSILON {
                break;
            }
            match self.update(mu, &x, &y, 0.25 * gap - (mu - mu0).norm()) {
                Some(r) if r != mu => mu = r,
                _ => break,
            }
        }
        best
    }
}

/// Two steps of `x ← A⁻¹x / ‖·‖_∞` from `start`; `None` if the LU breaks down.
///
/// A is first scaled by a power of two to largest entry ~1 (the same null vectors): the
/// complex divisions of the LU solve form |pivot|², which underflows for a pivot below
/// 1e-154 (A = Q(μ) at an exact zero near 1e300 is 7e-301) and gave ∞ instead of a vector.
/// If A is singular to working precision (a zero pivot, or a solve that overflows), μ is
/// exact and A + 4ε·I is solved instead (LAPACK's perturbation of inverse iteration): its
/// solution is the near-null vector, where a coordinate unit vector is not.
fn inverse_iteration(a: &DMatrix<C64>, start: &DVector<C64>) -> Option<DVector<C64>> {
    let big = a.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let scale = if big > 0.0 && big.is_finite() {
        2f64.powi(-(big.log2().round() as i32))
    } else {
        1.0
    };
    let scaled = a.map(|z| z * scale);
    let iterate = |m: DMatrix<C64>| -> Option<DVector<C64>> {
        let lu = crate::linalg::lu("zero-check inverse iteration matrix", m).ok()?;
        let mut x = start.clone();
        for _ in 0..2 {
            x = lu.solve_vector(&x).ok()?;
            let s = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
            if !(s.is_finite() && s > 0.0) {
                return None;
            }
            // (By the real s, part by part: dividing by a complex s forms s², which
            // overflows past 1e154; multiplying by 1/s overflows below 1e-308.)
            x.apply(|z| *z /= s);
        }
        Some(x)
    };
    iterate(scaled.clone()).or_else(|| {
        let n = scaled.nrows();
        let shift = C64::new(4.0 * f64::EPSILON, 0.0);
        iterate(scaled + DMatrix::from_diagonal_element(n, n, shift))
    })
}

/// Solves `(H − θI)x = r` for upper Hessenberg `H` (entries below the subdiagonal
/// ignored) by Gaussian elimination with adjacent-row pivoting, `O(N²)`. A zero pivot is
/// replaced by `ε‖H‖` (inverse iteration wants the near-singular solve).
fn hessenberg_solve(h: &DMatrix<C64>, theta: C64, r: &DVector<C64>, hnorm: f64) -> DVector<C64> {
    let n = h.nrows();
    let mut u = h.clone();
    for i in 0..n {
        u[(i, i)] -= theta;
    }
    let mut b = r.clone();
    let tiny = f64::EPSILON * hnorm.max(f64::MIN_POSITIVE);
    for k in 0..n {
        if k + 1 < n && u[(k + 1, k)].norm() > u[(k, k)].norm() {
            for j in k..n {
                let t = u[(k, j)];
                u[(k, j)] = u[(k + 1, j)];
                u[(k + 1, j)] = t;
            }
            b.swap_rows(k, k + 1);
        }
        if u[(k, k)].norm() < tiny {
            u[(k, k)] = C64::new(tiny, 0.0);
        }
        if k + 1 < n {
            let l = u[(k + 1, k)] / u[(k, k)];
            if l != C64::new(0.0, 0.0) {
                for j in k..n {
                    let t = u[(k, j)];
                    u[(k + 1, j)] -= l * t;
                }
                let t = b[k];
                b[k + 1] -= l * t;
            }
        }
    }
    let mut x = DVector::<C64>::zeros(n);
    for i in (0..n).rev() {
        let mut s = b[i];
        for j in i + 1..n {
            s -= u[(i, j)] * x[j];
        }
        x[i] = s / u[(i, i)];
    }
    x
}

fn normalised(mut x: DVector<C64>) -> Option<DVector<C64>> {
    let s = x.iter().map(|z| z.norm()).fold(0.0, f64::max);
    if !(s.is_finite() && s > 0.0) {
        return None;
    }
    x.apply(|z| *z /= s);
    Some(x)
}

/// The quadratic eigenproblem `Q(μ) = M̂μ² + D̂μ + K̂` (`M̂` invertible but possibly nearly
/// singular), by shift-and-invert on its first companion linearisation
/// `L(μ) = A − μB`, `A = [[0, I], [−K̂, −D̂]]`, `B = diag(I, M̂)`:
/// `C = (A − σB)⁻¹B` has eigenvalues `θ = 1/(μ − σ)`. No `M̂⁻¹` is formed: a nearly
/// singular `M̂` only sends genuinely large zeros to `θ ≈ 0`, where they do not disturb the
/// others (the companion `M̂⁻¹K̂` instead spreads `ε‖M̂⁻¹K̂‖` over every eigenvalue).
/// Eigenvectors come from inverse iteration on the Hessenberg form of `C` (`O(N²)` each);
/// each eigenvalue is then refined on `Q` itself ([`Quadratic::refine_with`]).
pub(crate) struct ShiftInvert {
    q: Quadratic,
    sigma: f64,
    c: DMatrix<f64>,
    hq: DMatrix<f64>,
    h: DMatrix<C64>,
    hnorm: f64,
    lu_t: crate::linalg::Lu<f64>,
}

/// Candidate shifts (scaled units, where the spectrum is spread around |μ| ≈ 1): irrational
/// so that no model's structure puts a zero on them; the first with a well-conditioned
/// `A − σB` is used.
const SHIFTS: [f64; 4] = [
    -0.618_033_988_7,
    0.414_213_562_4,
    -1.732_050_807_6,
    0.267_949_192_4,
];

impl ShiftInvert {
    pub(crate) fn new(q: Quadratic) -> Result<Self> {
        let m = q.dim();
        let mut best: Option<(f64, f64, DMatrix<f64>)> = None;
        for &sigma in &SHIFTS {
            let mut l = DMatrix::<f64>::zeros(2 * m, 2 * m);
            for i in 0..m {
                l[(i, i)] = -sigma;
                l[(i, m + i)] = 1.0;
            }
            for j in 0..m {
                for i in 0..m {
                    l[(m + i, j)] = -q.a0[(i, j)];
                    l[(m + i, m + j)] = -q.a1[(i, j)] - sigma * q.a2[(i, j)];
                }
            }
            let u = crate::linalg::lu("shifted zero pencil A − σB", l.clone())?.u();
            let (lo, hi) = (0..2 * m).fold((f64::INFINITY, 0.0f64), |(lo, hi), i| {
                let v = u[(i, i)].abs();
                (lo.min(v), hi.max(v))
            });
            let ratio = if hi > 0.0 { lo / hi } else { 0.0 };
            if best.as_ref().is_none_or(|b| ratio > b.0) {
                best = Some((ratio, sigma, l));
            }
            if ratio > 1e-8 {
                break;
            }
        }
        let Some((_, sigma, l)) = best else {
            return Err(LinearError::Singular {
                what: "shifted zero pencil A − σB",
            });
        };
        let mut bmat = DMatrix::<f64>::zeros(2 * m, 2 * m);
        for i in 0..m {
            bmat[(i, i)] = 1.0;
        }
        bmat.view_mut((m, m), (m, m)).copy_from(&q.a2);
        let c = crate::linalg::solve("shifted zero pencil A − σB", l.clone(), &bmat).map_err(
            super::error::breakdown(LinearError::Singular {
                what: "shifted zero pencil A − σB",
            }),
        )?;
        super::model::check_result_finite("shift-and-invert zero matrix", &c)?;
        let lu_t = crate::linalg::lu("transposed zero pencil (A − σB)ᵀ", l.transpose())?;
        let (hq, h) = c.clone().hessenberg().unpack();
        let hnorm = h.norm();
        let h = h.map(|v| C64::new(v, 0.0));
        Ok(Self {
            q,
            sigma,
            c,
            hq,
            h,
            hnorm,
            lu_t,
        })
    }

    /// Eigenvalues `μ = σ + 1/θ` of `Q`, unrefined, all `2·dim` of them.
    pub(crate) fn eigenvalues(&self) -> Result<Vec<C64>> {
        let theta = eig::eigenvalues(&self.c, "shift-and-invert zero matrix")?;
        // θ = 0 exactly is a zero too large to resolve (M̂ invertible, so it is finite):
        // it is kept, started at the largest value rounding allows, and refinement plus the
        // estimate then say how well it is known.
        let floor = f64::EPSILON * self.c.norm();
        Ok(theta
            .into_iter()
            .map(|t| {
                let t = if t.norm() > 0.0 {
                    t
                } else {
                    C64::new(floor, 0.0)
                };
                C64::new(self.sigma, 0.0) + t.inv()
            })
            .collect())
    }

    /// Right and left eigenvectors of `Q` at `μ` (from those of `C`).
    fn vectors(&self, mu: C64) -> Option<(DVector<C64>, DVector<C64>)> {
        let m = self.q.dim();
        let n2 = 2 * m;
        let d = mu - self.sigma;
        if d.norm() == 0.0 {
            return None;
        }
        let theta = d.inv();
        let start = DVector::<C64>::from_fn(n2, |i, _| {
            C64::new(1.0 + 0.37 * (i as f64 * 1.3).sin(), 0.0)
        });
        let mut xh = start.clone();
        for _ in 0..2 {
            xh = normalised(hessenberg_solve(&self.h, theta, &xh, self.hnorm))?;
        }
        // Left: (H − θI)ᴴ y = r; flipping rows and columns makes it upper Hessenberg.
        let g = DMatrix::<C64>::from_fn(n2, n2, |i, j| self.h[(n2 - 1 - j, n2 - 1 - i)].conj());
        let mut yh = start;
        for _ in 0..2 {
            let flipped = DVector::from_fn(n2, |i, _| yh[n2 - 1 - i]);
            let sol = hessenberg_solve(&g, theta.conj(), &flipped, self.hnorm);
            yh = normalised(DVector::from_fn(n2, |i, _| sol[n2 - 1 - i]))?;
        }
        let xc = rmul(&self.hq, &xh);
        let uc = rmul(&self.hq, &yh);
        // w = (A − σB)⁻ᴴ u: left eigenvector of the pencil; its lower half is that of Q.
        let wr = self.lu_t.solve_vector(&uc.map(|z| z.re)).ok()?;
        let wi = self.lu_t.solve_vector(&uc.map(|z| z.im)).ok()?;
        let x = DVector::from_fn(m, |i, _| xc[i]);
        let y = DVector::from_fn(m, |i, _| C64::new(wr[m + i], wi[m + i]));
        Some((normalised(x)?, normalised(y)?))
    }

    /// Refines `mu` (an eigenvalue estimate from any method) and estimates its error:
    /// vectors by Hessenberg inverse iteration (`O(N²)`) at `mu` and at its Rayleigh update,
    /// the better estimate kept; if that is still above [`DENSE_REFINE_ABOVE`] (the
    /// Hessenberg vectors are only as good as `C`), [`Quadratic::refine_dense`] from there.
    pub(crate) fn refine(&self, mu: C64, gap: f64) -> (C64, f64) {
        let mut best = (mu, f64::INFINITY);
        if let Some((x, y)) = self.vectors(mu) {
            best = (mu, self.q.error_estimate(mu, &x, &y));
            if let Some(r) = self.q.update(mu, &x, &y, 0.25 * gap)
                && let Some((x1, y1)) = self.vectors(r)
            {
                let e1 = self.q.error_estimate(r, &x1, &y1);
                if e1 < best.1 {
                    best = (r, e1);
                }
            }
        }
        if best.1 > DENSE_REFINE_ABOVE {
            let gap_left = gap - (best.0 - mu).norm();
            let (m2, e2) = self.q.refine_dense(best.0, gap_left.max(0.0));
            if e2 < best.1 {
                best = (m2, e2);
            }
        }
        best
    }

    pub(crate) fn quadratic(&self) -> &Quadratic {
        &self.q
    }
}

/// Refines the zeros through `refine` (given the distance to the nearest other zero) one
/// symmetry orbit at a time, so the structure of a real problem survives exactly: complex
/// pairs exactly conjugate, real zeros real, and for an `even` problem (`Q(μ) = Q(−μ)`:
/// undamped, position output) exact `±` pairs, purely imaginary zeros with real part 0.
/// Structural zeros at the origin are set to exactly 0 (see
/// [`origin_multiplicity_tolerance`]). Returns zeros and estimated relative errors,
/// canonically ordered, as many as given.
pub(crate) fn refine_all(
    zeros: &[C64],
    even: bool,
    origin_singular: impl FnOnce() -> Result<bool>,
    origin_radius: f64,
    mut refine: impl FnMut(C64, f64) -> (C64, f64),
) -> Result<Vec<(C64, f64)>> {
    let near_origin = zeros.iter().any(|z| z.norm() <= origin_radius);
    let snap = near_origin && origin_singular()?;
    let mut out = Vec::with_capacity(zeros.len());
    let mut used = vec![false; zeros.len()];
    for i in 0..zeros.len() {
        if used[i] {
            continue;
        }
        let z = zeros[i];
        if snap && z.norm() <= origin_radius {
            used[i] = true;
            out.push((C64::new(0.0, 0.0), 0.0));
            continue;
        }
        // The orbit's representative: upper half plane, and right half plane if even.
        let mut rep = C64::new(if even { z.re.abs() } else { z.re }, z.im.abs());
        let axis = 1e-12 * z.norm();
        if even && z.re.abs() <= axis {
            rep.re = 0.0;
        }
        if z.im.abs() <= axis && (z.im == 0.0 || even) {
            rep.im = 0.0;
        }
        let gap = zeros
            .iter()
            .enumerate()
            .filter(|&(j, q)| j != i && (q - z).norm() > 0.0)
            .map(|(_, q)| (q - z).norm())
            .fold(f64::INFINITY, f64::min);
        let (mut r, e) = refine(rep, gap);
        if rep.re == 0.0 {
            r.re = 0.0;
        }
        if rep.im == 0.0 {
            r.im = 0.0;
        }
        let mut orbit = vec![r];
        for w in [r.conj(), -r, -r.conj()]
            .into_iter()
            .take(if even { 3 } else { 1 })
        {
            if !orbit.contains(&w) {
                orbit.push(w);
            }
        }
        // Each orbit member replaces the nearest unused computed zero.
        for w in orbit {
            let nearest = (0..zeros.len())
                .filter(|&j| !used[j])
                .min_by(|&a, &b| (zeros[a] - w).norm().total_cmp(&(zeros[b] - w).norm()));
            if let Some(j) = nearest {
                used[j] = true;
                out.push((w, e));
            }
        }
    }
    sort_pairs(&mut out);
    Ok(out)
}

/// Canonical order ([`super::sort_canonical`]) carrying the error estimates along.
pub(crate) fn sort_pairs(v: &mut [(C64, f64)]) {
    v.sort_by(|(a, _), (b, _)| {
        a.norm()
            .total_cmp(&b.norm())
            .then(a.im.total_cmp(&b.im))
            .then(a.re.total_cmp(&b.re))
    });
}

/// A zero at the origin of multiplicity `k` is perturbed by rounding to a cluster of radius
/// `≈ (c·ε)^{1/k}` (scaled units); zeros within `sqrt(ORIGIN_TOL·dim)` of 0 are taken as the
/// structural zero at 0 when `Q(0)` is singular to `ORIGIN_TOL·dim` relative.
pub(crate) const ORIGIN_TOL: f64 = 1e3 * f64::EPSILON;

/// Radius (scaled units) within which computed zeros are candidates for the origin.
pub(crate) fn origin_multiplicity_tolerance(dim: usize) -> f64 {
    (ORIGIN_TOL * dim as f64).sqrt()
}

/// Whether `a` is singular to `ORIGIN_TOL·dim` relative (smallest singular value).
pub(crate) fn numerically_singular(a: &DMatrix<f64>) -> Result<bool> {
    let n = a.nrows();
    let an = a.norm();
    if an == 0.0 {
        return Ok(true);
    }
    let max_iter = eig::schur_max_iter(n);
    let svd = SVD::try_new(a.clone(), false, false, f64::EPSILON, max_iter).ok_or(
        LinearError::DecompositionFailed {
            what: "SVD of the zero pencil at s = 0",
            dim: n,
            max_iter,
        },
    )?;
    Ok(svd.singular_values.min() <= ORIGIN_TOL * n as f64 * an)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(a2: f64, a1: f64, a0: f64) -> Quadratic {
        let m = |v| DMatrix::from_element(1, 1, v);
        Quadratic::new(m(a2), m(a1), m(a0))
    }

    #[test]
    fn error_estimate_is_the_closed_form_and_does_not_overflow() {
        let one = DVector::from_element(1, C64::new(1.0, 0.0));
        // μ² + 3μ + 2 at its root −2: η = 0, α = 4 + 6 + 2 = 12, Q′(−2) = −1, so
        // (η + 2ε)·α/(|μ|·|Q′|) = 2ε·6.
        let est = scalar(1.0, 3.0, 2.0).error_estimate(C64::new(-2.0, 0.0), &one, &one);
        assert!((est - 12.0 * f64::EPSILON).abs() <= 1e-3 * est, "{est:e}");
        // μ² + 1e300 μ + 1 at its large root −1e300 (μ² overflows): α ≈ 2e600, |μ|·|Q′| ≈
        // 1e600, so κ ≈ 2 and the estimate ≈ 4ε — finite, where it was ∞.
        let est = scalar(1.0, 1e300, 1.0).error_estimate(C64::new(-1e300, 0.0), &one, &one);
        assert!(est.is_finite() && est < 1e-14, "{est:e}");
        // And through the dense refinement, whose Q(μ) = μ²A₂ + … overflowed before the LU.
        let (mu, est) = scalar(1.0, 1e300, 1.0).refine_dense(C64::new(-1e300, 0.0), 1e299);
        assert!((mu.re + 1e300).abs() <= 1e286, "{mu:e}");
        assert!(est.is_finite() && est < 1e-14, "{est:e}");
    }
}
