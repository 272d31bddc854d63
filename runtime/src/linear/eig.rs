//! Eigenvalues of a general real square matrix, robustly.
//!
//! nalgebra's `complex_eigenvalues()` neither balances nor bounds its iteration, so this
//! kernel does what LAPACK's `dgeev` driver does around the QR iteration:
//!
//! 1. *Isolation*: a column (or row) whose off-diagonal part is exactly zero isolates the
//!    eigenvalue `a_jj` (expand `det(A − λI)` along it); it is removed before iterating.
//!    This makes structurally exact eigenvalues (a rigid-body pole at 0) exact.
//! 2. *Balancing* (Parlett–Reinsch): a similarity `A ← S⁻¹ A S` with `S` a diagonal of
//!    powers of two (no rounding) making off-diagonal row and column 1-norms comparable;
//!    eigenvalue errors are `≈ ε‖A‖`, so shrinking `‖A‖` shrinks them.
//! 3. *Schur*: `Schur::try_new` (Francis double shift) with the cap
//!    [`schur_max_iter`]; non-convergence is [`LinearError::DecompositionFailed`].
//! 4. Eigenvalues are read from the 1×1 and 2×2 diagonal blocks with a cancellation-free
//!    formula, so complex pairs come out *exactly* conjugate.

use nalgebra::{DMatrix, DVector};

use super::{C64, LinearError, Result, sort_canonical};

/// Iteration cap for the Schur QR iteration: `30·max(10, dim)` sweeps, LAPACK's `ITMAX`.
pub fn schur_max_iter(dim: usize) -> usize {
    30 * dim.max(10)
}

/// Eigenvalues of the real square matrix `a`, sorted canonically ([`sort_canonical`]),
/// complex pairs exactly conjugate. `what` names the matrix in errors.
pub fn eigenvalues(a: &DMatrix<f64>, what: &'static str) -> Result<Vec<C64>> {
    let n = a.nrows();
    if a.ncols() != n {
        return Err(LinearError::Shape {
            name: what,
            rows: n,
            cols: a.ncols(),
            expected_rows: n,
            expected_cols: n,
        });
    }
    super::model::check_finite(what, a)?;
    let (mut out, rest) = isolate(a);
    let mut rest = rest;
    balance(&mut rest);
    out.extend(quasi_triangular_eigenvalues(rest, what)?);
    if out.iter().any(|z| !(z.re.is_finite() && z.im.is_finite())) {
        return Err(LinearError::NonFiniteResult {
            what,
            detail: "eigenvalue".into(),
        });
    }
    sort_canonical(&mut out);
    Ok(out)
}

/// Removes isolated eigenvalues (exactly-zero off-diagonal column or row); returns them and
/// the remaining principal submatrix.
fn isolate(a: &DMatrix<f64>) -> (Vec<C64>, DMatrix<f64>) {
    let mut active: Vec<usize> = (0..a.nrows()).collect();
    let mut found = Vec::new();
    loop {
        let pos = active.iter().position(|&j| {
            let col_zero = active.iter().all(|&i| i == j || a[(i, j)] == 0.0);
            let row_zero = active.iter().all(|&i| i == j || a[(j, i)] == 0.0);
            col_zero || row_zero
        });
        match pos {
            Some(p) => {
                let j = active.remove(p);
                found.push(C64::new(a[(j, j)], 0.0));
            }
            None => break,
        }
    }
    let rest = a.select_rows(active.iter()).select_columns(active.iter());
    (found, rest)
}

/// Parlett–Reinsch balancing in place: for each `i`, with off-diagonal column and row
/// 1-norms `c`, `r`, scale column `i` by `f` and row `i` by `1/f`, `f = 2^round(½ log2(r/c))`,
/// when that lowers `c + r` by more than 5 %. At most 100 sweeps (it converges in a few).
pub fn balance(a: &mut DMatrix<f64>) {
    balance_with_scaling(a);
}

/// As [`balance`], returning the diagonal `S` of the similarity `A ← S⁻¹ A S`.
pub fn balance_with_scaling(a: &mut DMatrix<f64>) -> DVector<f64> {
    let n = a.nrows();
    let mut scaling = DVector::from_element(n, 1.0);
    for _sweep in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let k = (0.5 * (r / c).log2()).round();
            if k == 0.0 || !k.is_finite() {
                continue;
            }
            let f = 2f64.powi(k as i32);
            if c * f + r / f < 0.95 * (c + r) {
                converged = false;
                scaling[i] *= f;
                for j in 0..n {
                    a[(j, i)] *= f;
                    a[(i, j)] /= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    scaling
}

/// Schur form `A = Q T Qᵀ` and the eigenvalues of its diagonal blocks.
fn quasi_triangular_eigenvalues(a: DMatrix<f64>, what: &'static str) -> Result<Vec<C64>> {
    let n = a.nrows();
    match n {
        0 => return Ok(Vec::new()),
        1 => return Ok(vec![C64::new(a[(0, 0)], 0.0)]),
        2 => {
            let (l1, l2) = eig2x2(a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
            return Ok(vec![l1, l2]);
        }
        _ => {}
    }
    let max_iter = schur_max_iter(n);
    let schur = crate::linalg::schur(what, a, max_iter).map_err(super::error::breakdown(
        LinearError::DecompositionFailed {
            what,
            dim: n,
            max_iter,
        },
    ))?;
    let (_, t) = schur.unpack();
    let mut out = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        if i + 1 < n && t[(i + 1, i)] != 0.0 {
            let (l1, l2) = eig2x2(t[(i, i)], t[(i, i + 1)], t[(i + 1, i)], t[(i + 1, i + 1)]);
            out.push(l1);
            out.push(l2);
            i += 2;
        } else {
            out.push(C64::new(t[(i, i)], 0.0));
            i += 1;
        }
    }
    Ok(out)
}

/// Eigenvalues of `[[a, b], [c, d]]`: `λ = (a+d)/2 ± sqrt(p² + bc)`, `p = (a−d)/2`.
/// Real case without cancellation: `z = p + sign(p)·sqrt(p² + bc)`, `λ₁ = d + z`,
/// `λ₂ = d − bc/z`. Complex case: `(a+d)/2 ± i·sqrt(−(p² + bc))`, exactly conjugate.
pub fn eig2x2(a: f64, b: f64, c: f64, d: f64) -> (C64, C64) {
    let p = 0.5 * (a - d);
    let bc = b * c;
    let disc = p * p + bc;
    if disc >= 0.0 {
        let z = p + disc.sqrt().copysign(p);
        if z == 0.0 {
            let m = 0.5 * (a + d);
            (C64::new(m, 0.0), C64::new(m, 0.0))
        } else {
            (C64::new(d + z, 0.0), C64::new(d - bc / z, 0.0))
        }
    } else {
        let re = d + p;
        let im = (-disc).sqrt();
        (C64::new(re, im), C64::new(re, -im))
    }
}
