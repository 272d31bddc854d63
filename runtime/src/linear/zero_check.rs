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

/// A zero whose relative backward error `η` with the first Hessenberg vectors is at most
/// this is at rounding level: the Rayleigh update and a second pair of vectors
/// ([`Pencil::refine`]) cannot lower its error bound `(η + η₀)·κ` by more than
/// `(ROUNDING_BACKWARD_ERROR + η₀)/η₀ = 3`-fold (`κ` is the problem's, `η₀ = 2ε` stays), and
/// are skipped. The dense fallback is not: on the 41-DOF chain's ill-conditioned tip zeros
/// (estimates 1e-5…0.1) the dense rounds still lowered estimates whose `η` was at `4ε` by
/// up to 2.3× (and skipping at `16ε` left them 2–8× higher).
const ROUNDING_BACKWARD_ERROR: f64 = 4.0 * f64::EPSILON;

/// `Q(μ) = A₂μ² + A₁μ + A₀`, real coefficients, in scaled units (`s = γμ`).
#[derive(Debug, Clone)]
pub(crate) struct Quadratic {
    pub a2: DMatrix<f64>,
    pub a1: DMatrix<f64>,
    pub a0: DMatrix<f64>,
    n2: f64,
    n1: f64,
    n0: f64,
    /// `A₁ = 0` (an even problem: zeros in `±` pairs).
    a1_zero: bool,
}

/// `A₂x`, `A₁x`, `A₀x` of a [`Quadratic`] and a vector `x`.
struct Applied {
    a2x: DVector<C64>,
    a1x: DVector<C64>,
    a0x: DVector<C64>,
}

/// Real matrix times complex vector, column by column into one complex result (no copies
/// of `x`'s parts, one allocation: these products run several times for every zero).
fn rmul(a: &DMatrix<f64>, x: &DVector<C64>) -> DVector<C64> {
    let rows = a.nrows();
    let mut out = vec![C64::new(0.0, 0.0); rows];
    if rows > 0 {
        for (col, xj) in a.as_slice().chunks_exact(rows).zip(x.iter()) {
            if xj.re == 0.0 && xj.im == 0.0 {
                continue;
            }
            for (o, &aij) in out.iter_mut().zip(col) {
                o.re += aij * xj.re;
                o.im += aij * xj.im;
            }
        }
    }
    DVector::from_vec(out)
}

/// `Aᵀx` for real `A`, complex `x`.
fn tmul(a: &DMatrix<f64>, x: &DVector<C64>) -> DVector<C64> {
    let rows = a.nrows();
    let x = x.as_slice();
    let out: Vec<C64> = if rows == 0 {
        vec![C64::new(0.0, 0.0); a.ncols()]
    } else {
        a.as_slice()
            .chunks_exact(rows)
            .map(|col| {
                let (mut re, mut im) = (0.0, 0.0);
                for (&aij, xi) in col.iter().zip(x) {
                    re += aij * xi.re;
                    im += aij * xi.im;
                }
                C64::new(re, im)
            })
            .collect()
    };
    DVector::from_vec(out)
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

/// ‖v‖₂ of a complex vector, as [`safe_norm`] over its real and imaginary parts (the same
/// value, without a `hypot` per entry).
fn cnorm(v: &DVector<C64>) -> f64 {
    let big = v
        .iter()
        .map(|z| z.re.abs().max(z.im.abs()))
        .fold(0.0, f64::max);
    if big == 0.0 || !big.is_finite() {
        return big;
    }
    let s: f64 = v
        .iter()
        .map(|z| (z.re / big).powi(2) + (z.im / big).powi(2))
        .sum();
    big * s.sqrt()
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
        let a1_zero = a1.iter().all(|&v| v == 0.0);
        Self {
            a1_zero,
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
    #[cfg(test)]
    pub(crate) fn error_estimate(&self, mu: C64, x: &DVector<C64>, y: &DVector<C64>) -> f64 {
        self.estimate_with_backward_error(mu, &self.apply(x), x, y)
            .0
    }

    /// `A₂x`, `A₁x`, `A₀x`: what both the estimate and the Rayleigh update read of `x`.
    fn apply(&self, x: &DVector<C64>) -> Applied {
        Applied {
            a2x: rmul(&self.a2, x),
            a1x: rmul(&self.a1, x),
            a0x: rmul(&self.a0, x),
        }
    }

    /// [`Quadratic::error_estimate`] with the products `p` of `x` already formed, and the
    /// backward error `η` it is made of.
    fn estimate_with_backward_error(
        &self,
        mu: C64,
        p: &Applied,
        x: &DVector<C64>,
        y: &DVector<C64>,
    ) -> (f64, f64) {
        let sigma = Self::scale_of(mu);
        let t = mu / sigma;
        let rt = t.norm();
        let alpha = rt * rt * (sigma * self.n2) + rt * self.n1 + self.n0 / sigma;
        let (xn, yn) = (cnorm(x), cnorm(y));
        let (c2, c0, d2) = (t * t * sigma, 1.0 / sigma, t * (2.0 * sigma));
        let n = x.len();
        // Q(μ)x/σ and yᴴQ′(μ)x in one pass over the products.
        let mut q = DVector::<C64>::zeros(n);
        let mut ydq = C64::new(0.0, 0.0);
        for i in 0..n {
            q[i] = p.a2x[i] * c2 + p.a1x[i] * t + p.a0x[i] * c0;
            ydq += y[i].conj() * (p.a2x[i] * d2 + p.a1x[i]);
        }
        let eta = cnorm(&q) / (alpha * xn);
        let eta0 = 2.0 * f64::EPSILON;
        let denom = rt * ydq.norm();
        let est = (eta + eta0) * alpha * xn * yn / denom;
        let eta = if eta.is_finite() { eta } else { f64::INFINITY };
        (if est.is_finite() { est } else { f64::INFINITY }, eta)
    }

    /// Two-sided Rayleigh functional: the root nearest `mu` of `yᴴQ(s)x = 0` (a scalar
    /// quadratic, solved without cancellation), given the products `p` of `x`. Its error is
    /// second order in the eigenvector errors.
    fn rayleigh(&self, mu: C64, p: &Applied, y: &DVector<C64>) -> Option<C64> {
        let a = cdot(y, &p.a2x);
        let b = cdot(y, &p.a1x);
        let c = cdot(y, &p.a0x);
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
    fn update(&self, mu: C64, p: &Applied, y: &DVector<C64>, reach: f64) -> Option<C64> {
        let mut r = self.rayleigh(mu, p, y)?;
        if mu.im == 0.0 {
            r = C64::new(r.re, 0.0);
        }
        if mu.re == 0.0 && self.a1_zero {
            r = C64::new(0.0, r.im);
        }
        let ok = (r - mu).norm() <= reach && !(mu.im > 0.0 && r.im <= 0.0);
        ok.then_some(r)
    }

    /// Refinement without given eigenvectors: up to three rounds of inverse iteration on a
    /// dense LU of `Q(μ)` (its solves give the right vector, its adjoint solves the left one,
    /// [`inverse_iteration`]) and the Rayleigh update; the value with the smallest error
    /// estimate is kept. `O(dim³)` per round.
    pub(crate) fn refine_dense(&self, mu0: C64, gap: f64) -> (C64, f64) {
        let start = start_vector(self.dim());
        let mut best = (mu0, f64::INFINITY);
        let mut mu = mu0;
        for _round in 0..3 {
            let q = self.eval(mu);
            let Some((x, y)) = inverse_iteration(&q, &start) else {
                break;
            };
            let p = self.apply(&x);
            let (est, _) = self.estimate_with_backward_error(mu, &p, &x, &y);
            if est < best.1 {
                best = (mu, est);
            }
            if est <= 8.0 * f64::EPSILON {
                break;
            }
            match self.update(mu, &p, &y, 0.25 * gap - (mu - mu0).norm()) {
                Some(r) if r != mu => mu = r,
                _ => break,
            }
        }
        best
    }
}

/// A fixed, generic start vector for inverse iteration (no structure shared with
/// mechanical modes).
fn start_vector(n: usize) -> DVector<C64> {
    DVector::<C64>::from_fn(n, |i, _| C64::new(1.0 + 0.37 * (i as f64 * 1.3).sin(), 0.0))
}

/// `|Re z| + |Im z|` (LAPACK's `cabs1`): within √2 of `|z|`, enough to choose pivots and
/// scales, without the `hypot` of `|z|`.
fn cabs1(z: C64) -> f64 {
    z.re.abs() + z.im.abs()
}

/// `a / b` by Smith's algorithm: the plain complex division forms `|b|²`, which underflows
/// for `|b|` below 1e-154 and overflows above 1e154.
fn cdiv(a: C64, b: C64) -> C64 {
    if b.re.abs() >= b.im.abs() {
        let r = b.im / b.re;
        let d = b.re + b.im * r;
        C64::new((a.re + a.im * r) / d, (a.im - a.re * r) / d)
    } else {
        let r = b.re / b.im;
        let d = b.re * r + b.im;
        C64::new((a.re * r + a.im) / d, (a.im * r - a.re) / d)
    }
}

/// Two steps of `x ← A⁻¹x / ‖·‖_∞` and two of `y ← A⁻ᴴy / ‖·‖_∞` from `start`: the right
/// and left near-null vectors of `A`, on one LU of it (`Aᴴ = UᴴLᴴP` for `PA = LU`); `None`
/// if the LU breaks down.
///
/// A is first scaled by a power of two to largest entry ~1 (the same null vectors): the
/// complex divisions of the LU solve form |pivot|², which underflows for a pivot below
/// 1e-154 (A = Q(μ) at an exact zero near 1e300 is 7e-301) and gave ∞ instead of a vector.
/// If A is singular to working precision (a zero pivot, or a solve that overflows), μ is
/// exact and A + 4ε·I is solved instead (LAPACK's perturbation of inverse iteration): its
/// solution is the near-null vector, where a coordinate unit vector is not.
fn inverse_iteration(
    a: &DMatrix<C64>,
    start: &DVector<C64>,
) -> Option<(DVector<C64>, DVector<C64>)> {
    let big = a.iter().map(|z| z.norm()).fold(0.0, f64::max);
    let scale = if big > 0.0 && big.is_finite() {
        2f64.powi(-(big.log2().round() as i32))
    } else {
        1.0
    };
    let scaled = a.map(|z| z * scale);
    let factor = |m: DMatrix<C64>| crate::linalg::lu("zero-check inverse iteration matrix", m).ok();
    let iterate = |lu: &crate::linalg::Lu<C64>, adjoint: bool| -> Option<DVector<C64>> {
        // The triangular factors for the adjoint solves, unpacked once for both steps.
        let factors = adjoint.then(|| (lu.inner().l(), lu.inner().u()));
        let mut x = start.clone();
        for _ in 0..2 {
            x = if let Some((l, u)) = &factors {
                adjoint_solve(lu, l, u, &x)?
            } else {
                lu.solve_vector(&x).ok()?
            };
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
    let plain = factor(scaled.clone());
    let mut perturbed: Option<Option<crate::linalg::Lu<C64>>> = None;
    let mut vector = |adjoint: bool| -> Option<DVector<C64>> {
        if let Some(v) = plain.as_ref().and_then(|lu| iterate(lu, adjoint)) {
            return Some(v);
        }
        let lu = perturbed.get_or_insert_with(|| {
            let n = scaled.nrows();
            let shift = C64::new(4.0 * f64::EPSILON, 0.0);
            factor(&scaled + DMatrix::from_diagonal_element(n, n, shift))
        });
        lu.as_ref().and_then(|lu| iterate(lu, adjoint))
    };
    let x = vector(false)?;
    let y = vector(true)?;
    Some((x, y))
}

/// `A⁻ᴴ r` from the LU `PA = LU` of `A` (`Aᴴ = UᴴLᴴP`; `l`, `u` its unpacked factors);
/// `None` on a zero pivot or overflow.
fn adjoint_solve(
    lu: &crate::linalg::Lu<C64>,
    l: &DMatrix<C64>,
    u: &DMatrix<C64>,
    r: &DVector<C64>,
) -> Option<DVector<C64>> {
    let w = u.ad_solve_upper_triangular(r)?;
    let mut v = l.ad_solve_lower_triangular(&w)?;
    lu.inner().p().inv_permute_rows(&mut v);
    v.iter().all(|z| z.is_finite()).then_some(v)
}

/// Gaussian elimination with adjacent-row pivoting of the upper Hessenberg `S = H − μT`
/// (`H` upper Hessenberg, `T` upper triangular), `O(N²)`, kept for solves with `S` and with
/// `Sᴴ` (`E_{N−2}⋯E_0 S = U`, `E_k` a swap of rows `k, k+1` or none, then
/// `row k+1 −= l_k·row k`). A pivot below `ε·scale` is replaced by it (inverse iteration
/// wants the near-singular solve).
struct HessenbergLu {
    n: usize,
    /// `U`, row-major (rows contiguous: the elimination, the back substitution and the
    /// column-oriented `Uᴴ` substitution all run along rows).
    u: Vec<C64>,
    /// `1/u_kk` (Smith's division once per pivot; the solves then multiply).
    inv: Vec<C64>,
    l: Vec<C64>,
    swap: Vec<bool>,
}

impl HessenbergLu {
    fn new(h: &DMatrix<f64>, t: &DMatrix<f64>, mu: C64, scale: f64) -> Self {
        let n = h.nrows();
        let zero = C64::new(0.0, 0.0);
        let mut u = vec![zero; n * n];
        for i in 0..n {
            for j in i.saturating_sub(1)..n {
                u[i * n + j] = C64::new(h[(i, j)], 0.0) - mu * t[(i, j)];
            }
        }
        let mut l = vec![zero; n.saturating_sub(1)];
        let mut swap = vec![false; n.saturating_sub(1)];
        let tiny = f64::EPSILON * scale.max(f64::MIN_POSITIVE);
        for k in 0..n {
            let (upper, lower) = u.split_at_mut((k + 1) * n);
            let row_k = &mut upper[k * n..];
            if k + 1 < n && cabs1(lower[k]) > cabs1(row_k[k]) {
                row_k[k..].swap_with_slice(&mut lower[k..n]);
                swap[k] = true;
            }
            if cabs1(row_k[k]) < tiny {
                row_k[k] = C64::new(tiny, 0.0);
            }
            if k + 1 < n {
                let lk = cdiv(lower[k], row_k[k]);
                lower[k] = zero;
                if lk != zero {
                    for (dst, &src) in lower[k + 1..n].iter_mut().zip(&row_k[k + 1..]) {
                        *dst -= lk * src;
                    }
                }
                l[k] = lk;
            }
        }
        let one = C64::new(1.0, 0.0);
        let inv = (0..n).map(|k| cdiv(one, u[k * n + k])).collect();
        Self { n, u, inv, l, swap }
    }

    /// `S⁻¹ r`.
    fn solve(&self, mut b: DVector<C64>) -> DVector<C64> {
        let n = self.n;
        for k in 0..n.saturating_sub(1) {
            if self.swap[k] {
                b.swap_rows(k, k + 1);
            }
            let t = b[k];
            b[k + 1] -= self.l[k] * t;
        }
        let x = b.as_mut_slice();
        for i in (0..n).rev() {
            let row = &self.u[i * n..(i + 1) * n];
            let mut s = x[i];
            for (uij, xj) in row[i + 1..].iter().zip(&x[i + 1..]) {
                s -= uij * xj;
            }
            x[i] = s * self.inv[i];
        }
        b
    }

    /// `S⁻ᴴ r`: `Uᴴ v = r` (by rows of `U`), then `y = E_0ᴴ⋯E_{N−2}ᴴ v`.
    fn solve_adjoint(&self, mut v: DVector<C64>) -> DVector<C64> {
        let n = self.n;
        let x = v.as_mut_slice();
        for j in 0..n {
            let row = &self.u[j * n..(j + 1) * n];
            let vj = x[j] * self.inv[j].conj();
            x[j] = vj;
            for (xi, uji) in x[j + 1..].iter_mut().zip(&row[j + 1..]) {
                *xi -= uji.conj() * vj;
            }
        }
        for k in (0..n.saturating_sub(1)).rev() {
            let t = v[k + 1];
            v[k] -= self.l[k].conj() * t;
            if self.swap[k] {
                v.swap_rows(k, k + 1);
            }
        }
        v
    }
}

fn normalised(mut x: DVector<C64>) -> Option<DVector<C64>> {
    let s = x
        .iter()
        .map(|z| z.re.abs().max(z.im.abs()))
        .fold(0.0, f64::max);
    if !(s.is_finite() && s > 0.0) {
        return None;
    }
    x.apply(|z| *z /= s);
    Some(x)
}

/// Givens rotation `(c, s)` with `[c s; −s c]·[f; g] = [r; 0]`.
fn givens(f: f64, g: f64) -> (f64, f64) {
    let r = f.hypot(g);
    if r == 0.0 { (1.0, 0.0) } else { (f / r, g / r) }
}

/// Rows `i−1`, `i` of `m` (columns `from..`) ← `[c s; −s c]` times them.
fn rotate_rows(m: &mut DMatrix<f64>, i: usize, from: usize, c: f64, s: f64) {
    let n = m.nrows();
    let cols = m.ncols();
    let d = m.as_mut_slice();
    for col in from..cols {
        let k = col * n + i;
        let (x, y) = (d[k - 1], d[k]);
        d[k - 1] = c * x + s * y;
        d[k] = -s * x + c * y;
    }
}

/// Columns `i−1`, `i` of `m` (rows `..to`) ← them times `[c s; −s c]`
/// (`x ← c·x − s·y`, `y ← s·x + c·y`); contiguous in column-major storage.
fn rotate_columns(m: &mut DMatrix<f64>, i: usize, to: usize, c: f64, s: f64) {
    let n = m.nrows();
    let (left, right) = m.as_mut_slice().split_at_mut(i * n);
    let p = &mut left[(i - 1) * n..(i - 1) * n + to];
    for (x, y) in p.iter_mut().zip(&mut right[..to]) {
        let (a, b) = (*x, *y);
        *x = c * a - s * b;
        *y = s * a + c * b;
    }
}

/// Hessenberg–triangular reduction of the pencil `(A, B)` in place: orthogonal `U`, `V`
/// with `UᵀAV = H` upper Hessenberg and `UᵀBV = T` upper triangular (Householder QR of `B`,
/// then Givens rotations that zero `A` below its subdiagonal from the left and restore
/// `T` from the right; Golub–Van Loan, algorithm 7.7.1). Returns `(U, V)`.
fn hessenberg_triangular(
    a: &mut DMatrix<f64>,
    b: &mut DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut u = DMatrix::<f64>::identity(n, n);
    let mut v = DMatrix::<f64>::identity(n, n);
    // B = QR by Householder reflections; columns already triangular (the identity block of
    // the companion form) are skipped.
    for k in 0..n.saturating_sub(1) {
        if (k + 1..n).all(|i| b[(i, k)] == 0.0) {
            continue;
        }
        let big = (k..n).map(|i| b[(i, k)].abs()).fold(0.0, f64::max);
        let mut w: Vec<f64> = (k..n).map(|i| b[(i, k)] / big).collect();
        let wn = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        w[0] += if w[0] >= 0.0 { wn } else { -wn };
        let f = 2.0 / w.iter().map(|x| x * x).sum::<f64>();
        // H = I − f·wwᵀ on rows k.. of B and A; U ← U H on columns k...
        for j in k..n {
            let s = f * (0..n - k).map(|i| w[i] * b[(k + i, j)]).sum::<f64>();
            for i in 0..n - k {
                b[(k + i, j)] -= s * w[i];
            }
        }
        for j in 0..n {
            let s = f * (0..n - k).map(|i| w[i] * a[(k + i, j)]).sum::<f64>();
            for i in 0..n - k {
                a[(k + i, j)] -= s * w[i];
            }
        }
        for r in 0..n {
            let s = f * (0..n - k).map(|i| w[i] * u[(r, k + i)]).sum::<f64>();
            for i in 0..n - k {
                u[(r, k + i)] -= s * w[i];
            }
        }
        for i in k + 1..n {
            b[(i, k)] = 0.0;
        }
    }
    for j in 0..n.saturating_sub(2) {
        for i in (j + 2..n).rev() {
            if a[(i, j)] != 0.0 {
                // Rows i−1, i: zero A[i, j] (fills B[i, i−1]); U ← U Gᵀ.
                let (c, s) = givens(a[(i - 1, j)], a[(i, j)]);
                rotate_rows(a, i, j, c, s);
                rotate_rows(b, i, i - 1, c, s);
                a[(i, j)] = 0.0;
                rotate_columns(&mut u, i, n, c, -s);
            }
            if b[(i, i - 1)] != 0.0 {
                // Columns i−1, i: zero B[i, i−1] again.
                let (c, s) = givens(b[(i, i)], b[(i, i - 1)]);
                rotate_columns(a, i, n, c, s);
                rotate_columns(b, i, i + 1, c, s);
                rotate_columns(&mut v, i, n, c, s);
                b[(i, i - 1)] = 0.0;
            }
        }
    }
    (u, v)
}

/// Eigenvalues of the quadratic eigenproblem `Q(μ) = M̂μ² + D̂μ + K̂` (`M̂` invertible but
/// possibly nearly singular), unrefined, all `2·dim` of them, by shift-and-invert on its first
/// companion linearisation `L(μ) = A − μB`, `A = [[0, I], [−K̂, −D̂]]`, `B = diag(I, M̂)`:
/// `C = (A − σB)⁻¹B` has eigenvalues `θ = 1/(μ − σ)`. No `M̂⁻¹` is formed: a nearly singular
/// `M̂` only sends genuinely large zeros to `θ ≈ 0`, where they do not disturb the others
/// (the companion `M̂⁻¹K̂` instead spreads `ε‖M̂⁻¹K̂‖` over every eigenvalue). Each is then
/// refined on `Q` itself ([`Pencil::refine`]).
pub(crate) fn shift_invert_eigenvalues(q: &Quadratic) -> Result<Vec<C64>> {
    let m = q.dim();
    let mut bmat = DMatrix::<f64>::zeros(2 * m, 2 * m);
    for i in 0..m {
        bmat[(i, i)] = 1.0;
    }
    bmat.view_mut((m, m), (m, m)).copy_from(&q.a2);
    // Every shift is tried and the one with the smallest ‖C‖_F kept: the eigenvalues of C
    // are computed with absolute errors ≈ ε‖C‖, so μ = σ + 1/θ with ≈ ε‖C‖·|μ − σ|², and
    // ‖C‖ is what varies by orders of magnitude between shifts. (A pivot-ratio test on
    // A − σB does not see it: the seed's arm by 24 undamped elements, tip output, has
    // ‖C‖_F = 1.9e14 at σ = −0.618, where the three lowest came out 13–106 % off (±32.59 as
    // 39.7 and −40.5), and 3.8e6 at σ = 6.2e-4, where the lowest three are within 1.2e-9
    // before any refinement.)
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
        // A shift on a zero (singular A − σB) or one whose C overflows is skipped.
        let Ok(lu) = crate::linalg::lu("shifted zero pencil A − σB", l) else {
            continue;
        };
        let Ok(c) = lu.solve(&bmat) else {
            continue;
        };
        let norm = rnorm(&c);
        if !(norm.is_finite() && c.iter().all(|x| x.is_finite())) {
            continue;
        }
        if best.as_ref().is_none_or(|b| norm < b.0) {
            best = Some((norm, sigma, c));
        }
    }
    let Some((_, sigma, c)) = best else {
        return Err(LinearError::Singular {
            what: "shifted zero pencil A − σB",
        });
    };
    super::model::check_result_finite("shift-and-invert zero matrix", &c)?;
    let theta = eig::eigenvalues(&c, "shift-and-invert zero matrix")?;
    // θ = 0 exactly is a zero too large to resolve (M̂ invertible, so it is finite): it is
    // kept, started at the largest value rounding allows, and refinement plus the estimate
    // then say how well it is known.
    let floor = f64::EPSILON * c.norm();
    Ok(theta
        .into_iter()
        .map(|t| {
            let t = if t.norm() > 0.0 {
                t
            } else {
                C64::new(floor, 0.0)
            };
            C64::new(sigma, 0.0) + t.inv()
        })
        .collect())
}

/// Candidate shifts (scaled units, where the spectrum is spread around |μ| ≈ 1, and the
/// lowest zeros of a long chain or a fine mesh are near 1e-3): irrational so that no model's
/// structure puts a zero on them; small ones for spectra whose bulk lies around |μ| ≈ 1.
const SHIFTS: [f64; 6] = [
    0.000_618_033_988_7,
    -0.004_142_135_624,
    0.026_794_919_24,
    -0.618_033_988_7,
    0.414_213_562_4,
    -1.732_050_807_6,
];

/// The refinement of the zeros of one pair: `Q` with its first companion linearisation
/// `L(μ) = A − μB` (`A = [[0, I], [−A₀, −A₁]]`, `B = diag(I, A₂)`; `L(μ)[x; μx] = 0` iff
/// `Q(μ)x = 0`, and the lower half of a left null vector of `L(μ)` is one of `Q(μ)`) in
/// Hessenberg–triangular form `H = UᵀAV`, `T = UᵀBV`, reduced once (`O(N³)`, `N = 2·dim`).
/// `H − μT` is upper Hessenberg for every `μ`, so the inverse iteration of each zero costs
/// `O(N²)` per solve, and its vectors come from an orthogonal (backward stable) reduction
/// of the pencil itself, with no inverse of `A − σB` in between.
pub(crate) struct Pencil {
    q: Quadratic,
    h: DMatrix<f64>,
    t: DMatrix<f64>,
    /// Rows `0..dim` of `V`: a right vector of `Q` is the upper half of `V ẑ`.
    v_top: DMatrix<f64>,
    /// Rows `dim..N` of `U`: a left vector of `Q` is the lower half of `U ŵ`.
    u_bottom: DMatrix<f64>,
    hnorm: f64,
    tnorm: f64,
    /// The start vector of inverse iteration ([`start_vector`], `N` entries).
    start: DVector<C64>,
}

impl Pencil {
    pub(crate) fn new(q: Quadratic) -> Self {
        let m = q.dim();
        let n2 = 2 * m;
        let mut a = DMatrix::<f64>::zeros(n2, n2);
        let mut b = DMatrix::<f64>::zeros(n2, n2);
        for i in 0..m {
            a[(i, m + i)] = 1.0;
            b[(i, i)] = 1.0;
        }
        for j in 0..m {
            for i in 0..m {
                a[(m + i, j)] = -q.a0[(i, j)];
                a[(m + i, m + j)] = -q.a1[(i, j)];
                b[(m + i, m + j)] = q.a2[(i, j)];
            }
        }
        let (u, v) = hessenberg_triangular(&mut a, &mut b);
        Self {
            start: start_vector(n2),
            hnorm: rnorm(&a),
            tnorm: rnorm(&b),
            v_top: v.rows(0, m).into_owned(),
            u_bottom: u.rows(m, m).into_owned(),
            h: a,
            t: b,
            q,
        }
    }

    /// Right and left eigenvectors of `Q` at `μ`: two steps of inverse iteration each on
    /// `H − μT` (one factorisation, [`HessenbergLu`]), mapped back through `V` and `U`, then
    /// one step of inverse iteration on `Q(μ)` itself through the same factorisation:
    /// `Q(μ)⁻¹x = −(upper half of (A − μB)⁻¹[0; x])`, `Q(μ)⁻ᴴy = −(lower half of
    /// (A − μB)⁻ᴴ[y; 0])`. Why the last step: the upper half of a pencil eigenvector carries
    /// the linearisation's backward error, which on `Q` can be `(1 + |μ|)`-fold and more
    /// (estimates up to 600× those of dense vectors on the Ritz arm); after one step on `Q`
    /// the residual is on `Q`'s own scale again (within a few × of dense vectors).
    fn vectors(&self, mu: C64) -> Option<(DVector<C64>, DVector<C64>)> {
        let lu = HessenbergLu::new(&self.h, &self.t, mu, self.hnorm + mu.norm() * self.tnorm);
        let mut xh = self.start.clone();
        for _ in 0..2 {
            xh = normalised(lu.solve(xh))?;
        }
        let mut yh = self.start.clone();
        for _ in 0..2 {
            yh = normalised(lu.solve_adjoint(yh))?;
        }
        let x = normalised(rmul(&self.v_top, &xh))?;
        let y = normalised(rmul(&self.u_bottom, &yh))?;
        // (The sign of −(…) is dropped: the vectors are directions.)
        let x = normalised(rmul(&self.v_top, &lu.solve(tmul(&self.u_bottom, &x))))?;
        let y = normalised(rmul(
            &self.u_bottom,
            &lu.solve_adjoint(tmul(&self.v_top, &y)),
        ))?;
        Some((x, y))
    }

    /// Refines `mu` (an eigenvalue estimate from any method) and estimates its error:
    /// vectors by Hessenberg–triangular inverse iteration (`O(N²)`) at `mu` and at its
    /// Rayleigh update, the better estimate kept; if that is still above
    /// [`DENSE_REFINE_ABOVE`], [`Quadratic::refine_dense`] from there.
    pub(crate) fn refine(&self, mu: C64, gap: f64) -> (C64, f64) {
        let mut best = (mu, f64::INFINITY);
        if let Some((x, y)) = self.vectors(mu) {
            let p = self.q.apply(&x);
            let (e0, eta0) = self.q.estimate_with_backward_error(mu, &p, &x, &y);
            best = (mu, e0);
            if eta0 > ROUNDING_BACKWARD_ERROR
                && let Some(r) = self.q.update(mu, &p, &y, 0.25 * gap)
                && let Some((x1, y1)) = self.vectors(r)
            {
                let p1 = self.q.apply(&x1);
                let (e1, _) = self.q.estimate_with_backward_error(r, &p1, &x1, &y1);
                if e1 < best.1 {
                    best = (r, e1);
                }
            }
        }
        // Not skipped when η is already at rounding (see ROUNDING_BACKWARD_ERROR).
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
        // A zero is on an axis of symmetry when no other computed zero is nearer its mirror
        // image than it is itself: the orbit then has half the members, and giving it the
        // full orbit would take the places of other zeros (ill-conditioned imaginary pairs
        // of cubic elements come out with real parts 1e-5 of their modulus, and four
        // members each pushed the two lowest zeros of the seed's arm by 24 elements out).
        let mirror_alone = |m: C64| {
            let own = (z - m).norm();
            (0..zeros.len())
                .filter(|&j| j != i && !used[j])
                .all(|j| (zeros[j] - m).norm() > own)
        };
        if even && (z.re.abs() <= axis || mirror_alone(-z.conj())) {
            rep.re = 0.0;
        }
        if (z.im.abs() <= axis && (z.im == 0.0 || even)) || (even && mirror_alone(z.conj())) {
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
    // |z| once per entry, not twice per comparison.
    let mut keyed: Vec<(f64, (C64, f64))> = v.iter().map(|p| (p.0.norm(), *p)).collect();
    keyed.sort_by(|(na, (a, _)), (nb, (b, _))| {
        na.total_cmp(nb)
            .then(a.im.total_cmp(&b.im))
            .then(a.re.total_cmp(&b.re))
    });
    for (dst, (_, p)) in v.iter_mut().zip(keyed) {
        *dst = p;
    }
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

    /// A fixed, generic test matrix (no structure to hide an indexing error behind).
    fn generic(n: usize, seed: f64) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| {
            (seed + 1.7 * i as f64 + 0.61 * (j * j) as f64).sin()
        })
    }

    #[test]
    fn hessenberg_triangular_form_is_an_orthogonal_equivalence() {
        let n = 7;
        let (a0, b0) = (generic(n, 0.3), generic(n, 1.1));
        let (mut h, mut t) = (a0.clone(), b0.clone());
        let (u, v) = hessenberg_triangular(&mut h, &mut t);
        let eye = DMatrix::<f64>::identity(n, n);
        assert!((u.transpose() * &u - &eye).amax() < 1e-14);
        assert!((v.transpose() * &v - &eye).amax() < 1e-14);
        // Structure is exact (entries set to 0), the equivalence holds to rounding.
        for j in 0..n {
            for i in j + 1..n {
                assert_eq!(t[(i, j)], 0.0, "T({i},{j})");
                if i > j + 1 {
                    assert_eq!(h[(i, j)], 0.0, "H({i},{j})");
                }
            }
        }
        assert!((&u * &h * v.transpose() - &a0).amax() < 1e-14 * a0.amax() * n as f64);
        assert!((&u * &t * v.transpose() - &b0).amax() < 1e-14 * b0.amax() * n as f64);
    }

    #[test]
    fn hessenberg_lu_solves_with_the_matrix_and_its_adjoint() {
        let n = 6;
        let (mut h, mut t) = (generic(n, 0.7), generic(n, 2.3));
        hessenberg_triangular(&mut h, &mut t);
        let mu = C64::new(0.4, -1.3);
        let s = DMatrix::<C64>::from_fn(n, n, |i, j| C64::new(h[(i, j)], 0.0) - mu * t[(i, j)]);
        let lu = HessenbergLu::new(&h, &t, mu, 1.0);
        let r = DVector::<C64>::from_fn(n, |i, _| C64::new(1.0 + i as f64, 0.5 - i as f64));
        let x = lu.solve(r.clone());
        let y = lu.solve_adjoint(r.clone());
        let scale = s.iter().map(|z| z.norm()).fold(0.0, f64::max);
        assert!(cnorm(&(&s * &x - &r)) < 1e-13 * scale * cnorm(&x));
        assert!(cnorm(&(s.adjoint() * &y - &r)) < 1e-13 * scale * cnorm(&y));
    }

    #[test]
    fn pencil_vectors_are_null_vectors_of_the_quadratic() {
        // Q(μ) = diag(μ² + 3μ + 2, μ² + 1) coupled by an off-diagonal 0.5 in A₀ and A₁: the
        // vectors at each eigenvalue (from the shift-and-invert eigenvalues) leave a
        // residual at rounding level, so the estimate is small.
        let a2 = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 1.0]);
        let a1 = DMatrix::from_row_slice(2, 2, &[3.0, 0.5, 0.5, 0.0]);
        let a0 = DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 1.0]);
        let q = Quadratic::new(a2, a1, a0);
        let mus = shift_invert_eigenvalues(&q).expect("eigenvalues");
        assert_eq!(mus.len(), 4);
        let p = Pencil::new(q);
        for mu in mus {
            let (r, est) = p.refine(mu, 0.5);
            assert!(est < 1e-13, "{mu}: estimate {est:e}");
            let qm = p.quadratic().eval(r);
            let det = qm[(0, 0)] * qm[(1, 1)] - qm[(0, 1)] * qm[(1, 0)];
            assert!(det.norm() < 1e-12, "{r}: det Q = {det}");
        }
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
