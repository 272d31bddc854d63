//! Numerical stage, checked dense decompositions: every symmetric eigenproblem, Cholesky,
//! LU, Schur and inverse of a dynamically sized matrix that the runtime and the facade
//! compute goes through here (clippy's `disallowed-methods`, clippy.toml, refuses the bare
//! nalgebra calls elsewhere). Each takes a name for the quantity and checks its input first
//! — non-empty, square, finite, symmetric where symmetry is assumed — and its output after
//! (finite, converged), so that a degenerate model ends in a [`DecompError`] that says which
//! quantity and which method broke down, never in nalgebra's panic ("symmetric tridiagonal
//! decomposition of an empty matrix"), an endless QR iteration on NaN, or NaN results.
#![allow(clippy::disallowed_methods)]

use nalgebra::linalg::{Cholesky, LU, Schur, SymmetricEigen};
use nalgebra::{ComplexField, DMatrix, DVector, Dyn};

/// Why a checked decomposition refused its input or broke down.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DecompError {
    /// A 0×0 (or 0-column) matrix where the method needs at least one row.
    #[error("{method} of {what}: the matrix is empty (the model has no such coordinates)")]
    Empty {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
    },
    /// Not square.
    #[error("{method} of {what}: the matrix is {rows}x{cols}, not square")]
    NotSquare {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
        /// Its rows.
        rows: usize,
        /// Its columns.
        cols: usize,
    },
    /// A NaN or infinite entry in the input.
    #[error("{method} of {what}: entry ({row}, {col}) is not finite")]
    NonFinite {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
        /// Row of the entry (1-based).
        row: usize,
        /// Column of the entry (1-based).
        col: usize,
    },
    /// Not symmetric beyond [`SYMMETRY_REL_TOL`] of its largest entry.
    #[error(
        "{method} of {what}: the matrix is not symmetric (|a[{row},{col}] - a[{col},{row}]| = {deviation:e})"
    )]
    NotSymmetric {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
        /// Row of the entry (1-based).
        row: usize,
        /// Column of the entry (1-based).
        col: usize,
        /// `|a_ij − a_ji|`.
        deviation: f64,
    },
    /// Cholesky found a pivot ≤ 0: the matrix is not (numerically) positive definite.
    #[error("Cholesky of {what} broke down: the matrix is not positive definite")]
    NotPositiveDefinite {
        /// The quantity decomposed.
        what: &'static str,
    },
    /// LU (or the inverse) found an exactly zero pivot.
    #[error("{method} of {what} broke down: the matrix is singular")]
    Singular {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
    },
    /// An iterative method stopped at its iteration limit.
    #[error("{method} of {what} ({dim}x{dim}) did not converge within {max_iter} iterations")]
    NoConvergence {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
        /// Dimension of the matrix.
        dim: usize,
        /// The iteration limit.
        max_iter: usize,
    },
    /// The method ran but its result overflowed.
    #[error("{method} of {what} gave a non-finite result (overflow)")]
    NonFiniteResult {
        /// The quantity decomposed (as the caller names it).
        what: &'static str,
        /// The decomposition.
        method: &'static str,
    },
}

/// Result of a checked decomposition.
pub type Result<T> = std::result::Result<T, DecompError>;

/// Relative asymmetry accepted before symmetrising, `√ε`: matrices assembled as L⁻¹KL⁻ᵀ
/// are symmetric only to rounding (κ·ε), a matrix that is not symmetric at all is wrong.
pub const SYMMETRY_REL_TOL: f64 = 1.49e-8;

/// Iteration limit of the symmetric QR and Schur iterations (nalgebra's default is none,
/// which loops forever when the input is degenerate): 30 sweeps per row, at least 300.
pub fn max_iterations(dim: usize) -> usize {
    30 * dim.max(10)
}

fn check_square<T: ComplexField>(
    what: &'static str,
    method: &'static str,
    a: &DMatrix<T>,
) -> Result<()> {
    let (rows, cols) = a.shape();
    if rows == 0 || cols == 0 {
        return Err(DecompError::Empty { what, method });
    }
    if rows != cols {
        return Err(DecompError::NotSquare {
            what,
            method,
            rows,
            cols,
        });
    }
    check_finite(what, method, a)
}

fn check_finite<T: ComplexField>(
    what: &'static str,
    method: &'static str,
    a: &DMatrix<T>,
) -> Result<()> {
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            if !a[(i, j)].is_finite() {
                return Err(DecompError::NonFinite {
                    what,
                    method,
                    row: i + 1,
                    col: j + 1,
                });
            }
        }
    }
    Ok(())
}

fn result_finite<T: ComplexField>(
    what: &'static str,
    method: &'static str,
    a: &DMatrix<T>,
) -> Result<()> {
    if a.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(DecompError::NonFiniteResult { what, method })
    }
}

/// The symmetric part (A + Aᵀ)/2 of a square, finite A that is symmetric to
/// [`SYMMETRY_REL_TOL`] of max|aᵢⱼ|.
fn symmetric(what: &'static str, method: &'static str, a: DMatrix<f64>) -> Result<DMatrix<f64>> {
    check_square(what, method, &a)?;
    let n = a.nrows();
    let tol = SYMMETRY_REL_TOL * a.amax();
    let mut s = a;
    for j in 0..n {
        for i in (j + 1)..n {
            let deviation = (s[(i, j)] - s[(j, i)]).abs();
            if deviation > tol {
                return Err(DecompError::NotSymmetric {
                    what,
                    method,
                    row: i + 1,
                    col: j + 1,
                    deviation,
                });
            }
            let avg = 0.5 * (s[(i, j)] + s[(j, i)]);
            s[(i, j)] = avg;
            s[(j, i)] = avg;
        }
    }
    Ok(s)
}

/// Eigenvalues and orthonormal eigenvectors of a real symmetric matrix (symmetric QR
/// iteration to ε, at most [`max_iterations`]); eigenvalues in nalgebra's order.
pub fn symmetric_eigen(what: &'static str, a: DMatrix<f64>) -> Result<SymmetricEigen<f64, Dyn>> {
    const METHOD: &str = "symmetric eigendecomposition";
    let a = symmetric(what, METHOD, a)?;
    let dim = a.nrows();
    let max_iter = max_iterations(dim);
    let e =
        SymmetricEigen::try_new(a, f64::EPSILON, max_iter).ok_or(DecompError::NoConvergence {
            what,
            method: METHOD,
            dim,
            max_iter,
        })?;
    if !e.eigenvalues.iter().all(|x| x.is_finite()) {
        return Err(DecompError::NonFiniteResult {
            what,
            method: METHOD,
        });
    }
    result_finite(what, METHOD, &e.eigenvectors)?;
    Ok(e)
}

/// Cholesky factor of a symmetric positive definite matrix.
pub fn cholesky(what: &'static str, a: DMatrix<f64>) -> Result<Cholesky<f64, Dyn>> {
    const METHOD: &str = "Cholesky";
    let a = symmetric(what, METHOD, a)?;
    let c = Cholesky::new(a).ok_or(DecompError::NotPositiveDefinite { what })?;
    result_finite(what, METHOD, &c.l_dirty().clone_owned())?;
    Ok(c)
}

/// LU with partial pivoting of a square, finite matrix, whose solves are checked.
pub fn lu<T: ComplexField>(what: &'static str, a: DMatrix<T>) -> Result<Lu<T>> {
    check_square(what, "LU", &a)?;
    Ok(Lu { what, lu: a.lu() })
}

/// A checked LU factorisation ([`lu`]).
#[derive(Debug, Clone)]
pub struct Lu<T: ComplexField> {
    what: &'static str,
    lu: LU<T, Dyn, Dyn>,
}

impl<T: ComplexField> Lu<T> {
    /// A⁻¹B; a zero pivot is [`DecompError::Singular`], an overflow
    /// [`DecompError::NonFiniteResult`].
    pub fn solve(&self, b: &DMatrix<T>) -> Result<DMatrix<T>> {
        let x = self.lu.solve(b).ok_or(DecompError::Singular {
            what: self.what,
            method: "LU solve",
        })?;
        result_finite(self.what, "LU solve", &x)?;
        Ok(x)
    }

    /// A⁻¹b for one right-hand side.
    pub fn solve_vector(&self, b: &DVector<T>) -> Result<DVector<T>> {
        let x = self.lu.solve(b).ok_or(DecompError::Singular {
            what: self.what,
            method: "LU solve",
        })?;
        if x.iter().all(|v| v.is_finite()) {
            Ok(x)
        } else {
            Err(DecompError::NonFiniteResult {
                what: self.what,
                method: "LU solve",
            })
        }
    }

    /// The upper triangular factor U (its diagonal measures how near singular A is).
    pub fn u(&self) -> DMatrix<T> {
        self.lu.u()
    }

    /// The factorisation itself, for what the wrapper does not cover.
    pub fn inner(&self) -> &LU<T, Dyn, Dyn> {
        &self.lu
    }
}

/// A⁻¹B by LU in one call.
pub fn solve<T: ComplexField>(
    what: &'static str,
    a: DMatrix<T>,
    b: &DMatrix<T>,
) -> Result<DMatrix<T>> {
    lu(what, a)?.solve(b)
}

/// The real Schur form A = Q T Qᵀ (QR iteration, at most `max_iter` iterations).
pub fn schur(what: &'static str, a: DMatrix<f64>, max_iter: usize) -> Result<Schur<f64, Dyn>> {
    const METHOD: &str = "Schur decomposition";
    check_square(what, METHOD, &a)?;
    let dim = a.nrows();
    let s = Schur::try_new(a, f64::EPSILON, max_iter).ok_or(DecompError::NoConvergence {
        what,
        method: METHOD,
        dim,
        max_iter,
    })?;
    Ok(s)
}

/// A⁻¹ of a square, finite, invertible matrix.
pub fn inverse(what: &'static str, a: DMatrix<f64>) -> Result<DMatrix<f64>> {
    const METHOD: &str = "inverse";
    check_square(what, METHOD, &a)?;
    let inv = a.try_inverse().ok_or(DecompError::Singular {
        what,
        method: METHOD,
    })?;
    result_finite(what, METHOD, &inv)?;
    Ok(inv)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_matrices_are_typed_errors_not_panics() {
        let e = DMatrix::<f64>::zeros(0, 0);
        assert!(matches!(
            symmetric_eigen("K", e.clone()),
            Err(DecompError::Empty { what: "K", .. })
        ));
        assert!(matches!(
            cholesky("M", e.clone()),
            Err(DecompError::Empty { .. })
        ));
        assert!(matches!(lu("A", e.clone()), Err(DecompError::Empty { .. })));
        assert!(matches!(
            schur("A", e.clone(), 300),
            Err(DecompError::Empty { .. })
        ));
        assert!(matches!(inverse("A", e), Err(DecompError::Empty { .. })));
    }

    #[test]
    fn non_finite_entries_are_named() {
        let mut a = DMatrix::<f64>::identity(3, 3);
        a[(1, 2)] = f64::NAN;
        a[(2, 1)] = f64::NAN;
        let err = symmetric_eigen("reduced stiffness", a).unwrap_err();
        assert_eq!(
            err.to_string(),
            "symmetric eigendecomposition of reduced stiffness: entry (3, 2) is not finite"
        );
        let mut b = DMatrix::<f64>::identity(2, 2);
        b[(0, 0)] = f64::INFINITY;
        assert!(matches!(
            cholesky("M", b),
            Err(DecompError::NonFinite { row: 1, col: 1, .. })
        ));
    }

    #[test]
    fn asymmetry_and_indefiniteness_are_refused() {
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 0.0, 2.0]);
        assert!(matches!(
            symmetric_eigen("K", a),
            Err(DecompError::NotSymmetric { row: 2, col: 1, .. })
        ));
        let b = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(
            cholesky("mass", b).unwrap_err().to_string(),
            "Cholesky of mass broke down: the matrix is not positive definite"
        );
    }

    #[test]
    fn overflowing_solves_are_refused() {
        // A = diag(1e-300, 1): A⁻¹·(1e300, 1) = (1e600, 1) overflows.
        let a = DMatrix::from_row_slice(2, 2, &[1e-300, 0.0, 0.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[1e300, 1.0]);
        assert!(matches!(
            solve("A", a, &b),
            Err(DecompError::NonFiniteResult { .. })
        ));
        let singular = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 4.0]);
        assert!(matches!(
            inverse("A", singular),
            Err(DecompError::Singular { .. })
        ));
    }

    #[test]
    fn good_inputs_give_nalgebras_answers() {
        // [[2, 1], [1, 2]]: eigenvalues 1 and 3; LLᵀ with l₁₁ = √2.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let mut ev: Vec<f64> = symmetric_eigen("A", a.clone())
            .unwrap()
            .eigenvalues
            .iter()
            .copied()
            .collect();
        ev.sort_by(f64::total_cmp);
        assert!((ev[0] - 1.0).abs() < 1e-15 && (ev[1] - 3.0).abs() < 1e-15);
        let l = cholesky("A", a.clone()).unwrap().l();
        assert!((l[(0, 0)] - 2f64.sqrt()).abs() < 1e-15);
        let x = lu("A", a)
            .unwrap()
            .solve_vector(&DVector::from_vec(vec![3.0, 3.0]))
            .unwrap();
        assert!((x[0] - 1.0).abs() < 1e-15 && (x[1] - 1.0).abs() < 1e-15);
    }
}
