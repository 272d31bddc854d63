//! Identification stage, solver: a bounded convex quadratic program through Clarabel.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::DMatrix;

use super::FitError;

/// min ½ xᵀPx + qᵀx subject to lo ≤ x ≤ hi (P symmetric positive semidefinite).
///
/// The variables are scaled to unit diagonal of P first (x = S x̃, S = diag(1/√Pᵢᵢ)): the
/// columns of damping ratios (~0.01) and frequencies (~100 rad/s) differ by 10⁴, which an
/// interior-point method should not see. Clarabel takes the upper triangle of P, and the
/// bounds as [I; −I] x̃ + s = [hi; −lo], s ≥ 0. Its status must be `Solved`.
pub(crate) fn bounded_quadratic(
    P: &DMatrix<f64>,
    q: &[f64],
    lo: &[f64],
    hi: &[f64],
    stage: &'static str,
) -> Result<Vec<f64>, FitError> {
    let n = q.len();
    if P.nrows() != n || P.ncols() != n || lo.len() != n || hi.len() != n {
        return Err(FitError::Dimension(format!(
            "quadratic program of {n} variables with P {}×{}",
            P.nrows(),
            P.ncols()
        )));
    }
    if P.iter().chain(q).any(|x| !x.is_finite()) {
        return Err(FitError::NonFinite("the quadratic program"));
    }
    let s: Vec<f64> = (0..n)
        .map(|i| {
            let d = P[(i, i)];
            if d > 0.0 { 1.0 / d.sqrt() } else { 1.0 }
        })
        .collect();
    // Upper triangle, column by column.
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for j in 0..n {
        for i in 0..=j {
            let v = 0.5 * (P[(i, j)] + P[(j, i)]) * s[i] * s[j];
            if v != 0.0 {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let p = CscMatrix::new(n, n, colptr, rowval, nzval);
    let qs: Vec<f64> = (0..n).map(|i| q[i] * s[i]).collect();
    // A = [I; −I]: column j has +1 at row j and −1 at row n + j.
    let a = CscMatrix::new(
        2 * n,
        n,
        (0..=n).map(|j| 2 * j).collect(),
        (0..n).flat_map(|j| [j, n + j]).collect(),
        (0..n).flat_map(|_| [1.0, -1.0]).collect(),
    );
    let b: Vec<f64> = (0..n)
        .map(|i| hi[i] / s[i])
        .chain((0..n).map(|i| -lo[i] / s[i]))
        .collect();
    let cones = [NonnegativeConeT(2 * n)];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(100)
        .build()
        .map_err(|e| FitError::Solver {
            stage,
            status: format!("settings refused: {e:?}"),
        })?;
    let mut solver =
        DefaultSolver::new(&p, &qs, &a, &b, &cones, settings).map_err(|e| FitError::Solver {
            stage,
            status: format!("problem refused: {e:?}"),
        })?;
    solver.solve();
    let status = solver.solution.status;
    if status != SolverStatus::Solved {
        return Err(FitError::Solver {
            stage,
            status: format!("{status:?}"),
        });
    }
    let x: Vec<f64> = (0..n).map(|i| solver.solution.x[i] * s[i]).collect();
    if x.iter().any(|v| !v.is_finite()) {
        return Err(FitError::NonFinite("the solver's solution"));
    }
    Ok(x)
}
