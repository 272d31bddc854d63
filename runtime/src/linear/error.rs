//! Typed failures of the linear-analysis stage. Every numerical kernel reports one of these
//! instead of returning NaN or a silently wrong number.

/// Error of the linear-analysis stage.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinearError {
    /// A matrix has the wrong shape for the model.
    #[error("matrix {name} is {rows}x{cols}, expected {expected_rows}x{expected_cols}")]
    Shape {
        /// Which matrix or quantity.
        name: &'static str,
        /// Its number of rows.
        rows: usize,
        /// Its number of columns.
        cols: usize,
        /// The rows the model needs.
        expected_rows: usize,
        /// The columns the model needs.
        expected_cols: usize,
    },
    /// The model has no degree of freedom.
    #[error("the model has no degree of freedom")]
    Empty,
    /// An input matrix (or argument) contains NaN or ±∞.
    #[error("{name} has a non-finite entry at ({row}, {col})")]
    NonFinite {
        /// Which matrix or quantity.
        name: &'static str,
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
    },
    /// A matrix that must be symmetric is not, beyond the stated tolerance.
    #[error(
        "matrix {name} is not symmetric: |a[{row},{col}] - a[{col},{row}]| = {deviation:e} > {tolerance:e}"
    )]
    NotSymmetric {
        /// Which matrix or quantity.
        name: &'static str,
        /// Row of the entry (0-based).
        row: usize,
        /// Column of the entry (0-based).
        col: usize,
        /// `|a_ij − a_ji|`.
        deviation: f64,
        /// The bound it was compared with.
        tolerance: f64,
    },
    /// The mass matrix is singular, indefinite or numerically singular (a Cholesky pivot fell
    /// below the relative tolerance).
    #[error(
        "{name} matrix is not (numerically) positive definite: Cholesky pivot {pivot} is {value:e}, \
         needs > {tolerance:e}"
    )]
    SingularMass {
        /// Which matrix or quantity.
        name: &'static str,
        /// Index of the failing pivot (0-based).
        pivot: usize,
        /// The pivot's value.
        value: f64,
        /// The bound it was compared with.
        tolerance: f64,
    },
    /// The stiffness matrix has a clearly negative generalised eigenvalue.
    #[error(
        "{name} matrix is not positive semidefinite: generalised eigenvalue {eigenvalue:e} < -{tolerance:e}"
    )]
    NotSemidefinite {
        /// Which matrix or quantity.
        name: &'static str,
        /// The offending eigenvalue.
        eigenvalue: f64,
        /// The bound it was compared with.
        tolerance: f64,
    },
    /// An iterative decomposition did not converge within its iteration limit.
    #[error("{what} of a {dim}x{dim} matrix did not converge within {max_iter} iterations")]
    DecompositionFailed {
        /// Which decomposition or quantity.
        what: &'static str,
        /// Dimension of the matrix.
        dim: usize,
        /// The iteration limit.
        max_iter: usize,
    },
    /// A matrix that must be invertible for the chosen method was singular.
    #[error("{what} is singular")]
    Singular {
        /// Which matrix.
        what: &'static str,
    },
    /// An input or output index is out of range.
    #[error("{what} index {index} out of range (model has {len})")]
    IndexOutOfRange {
        /// Which kind of index (input, output).
        what: &'static str,
        /// The index given (0-based).
        index: usize,
        /// How many there are.
        len: usize,
    },
    /// A set of roots is not closed under complex conjugation (so no real polynomial exists).
    #[error("root {index} ({re} {im:+}i) has no exact complex-conjugate partner")]
    NotConjugateClosed {
        /// Index of the root.
        index: usize,
        /// Its real part.
        re: f64,
        /// Its imaginary part.
        im: f64,
    },
    /// A computed result overflowed or became non-finite (e.g. polynomial coefficients of a
    /// very high degree).
    #[error("{what} is not finite (overflow): {detail}")]
    NonFiniteResult {
        /// Which quantity.
        what: &'static str,
        /// What overflowed, and where.
        detail: String,
    },
    /// The frequency-response matrix `-ω²M + iωD + K` is singular at this frequency (the
    /// frequency is a pole, e.g. ω = 0 with a rigid-body mode).
    #[error("frequency response is singular at omega = {omega:e} rad/s (a pole on the axis)")]
    SingularFrequency {
        /// The frequency (rad/s).
        omega: f64,
    },
    /// Bad frequency grid.
    #[error("invalid frequency grid: {reason}")]
    InvalidGrid {
        /// What is wrong with it.
        reason: &'static str,
    },
    /// A checked decomposition refused its input or broke down.
    #[error(transparent)]
    Decomposition(#[from] crate::linalg::DecompError),
}

/// Map a checked decomposition's breakdown (not positive definite, singular, not converged)
/// to the stage's own error `old`, and pass its input checks (empty, non-finite,
/// asymmetric) through as [`LinearError::Decomposition`].
pub(crate) fn breakdown(
    old: LinearError,
) -> impl FnOnce(crate::linalg::DecompError) -> LinearError {
    use crate::linalg::DecompError as E;
    move |e| match e {
        E::NotPositiveDefinite { .. } | E::Singular { .. } | E::NoConvergence { .. } => old,
        other => LinearError::Decomposition(other),
    }
}
