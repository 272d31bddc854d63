//! Undamped modes: the symmetric-definite generalised eigenproblem `K φ = ω² M φ`.

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use super::eig::schur_max_iter;
use super::{LinearError, Result, SecondOrder};

/// Rigid-mode tolerance, per degree of freedom: an eigenvalue `λ = ω²` with
/// `|λ| ≤ RIGID_MODE_REL_TOL · n · max|λ|` is indistinguishable from zero at working
/// precision (the symmetric eigensolver's absolute error is `≈ n·ε·‖L⁻¹KL⁻ᵀ‖`) and is
/// clamped to exactly 0 (a rigid-body mode); `λ` below `−tolerance` is a
/// [`LinearError::NotSemidefinite`] error. `16ε·n` keeps a 1e-12 spread of `λ`
/// (frequencies 1…1e6 rad/s) clear of the clamp for `n` up to a few hundred.
pub const RIGID_MODE_REL_TOL: f64 = 16.0 * f64::EPSILON;

/// Undamped natural frequencies and mass-normalised mode shapes.
#[derive(Debug, Clone, PartialEq)]
pub struct Modal {
    /// `λ_i = ω_i²`, ascending, rigid modes clamped to exactly 0.
    pub eigenvalues: DVector<f64>,
    /// `ω_i = sqrt(λ_i)` in rad/s, ascending.
    pub frequencies: DVector<f64>,
    /// `Φ` (columns `φ_i`), with `ΦᵀMΦ = I` and `ΦᵀKΦ = diag(λ)`; each column's largest
    /// entry is made positive for determinism.
    pub shapes: DMatrix<f64>,
    /// Number of modes clamped to `λ = 0`.
    pub rigid_modes: usize,
    /// Absolute clamp tolerance on `λ` that was applied.
    pub tolerance: f64,
}

/// Modal analysis of the model's `(M, K)` pencil.
pub fn modal_analysis(sys: &SecondOrder) -> Result<Modal> {
    generalized_eigen(sys.m(), sys.mass_cholesky(), sys.k(), "stiffness")
}

/// Solves `K φ = λ M φ` given the Cholesky factor `L` of `M`:
/// `K̃ = L⁻¹ K L⁻ᵀ = V Λ Vᵀ` (symmetric QR iteration), `Φ = L⁻ᵀ V`, then refines each
/// flexible `λ_i` ([`refine_eigenvalues`]).
pub(crate) fn generalized_eigen(
    m: &DMatrix<f64>,
    l: &DMatrix<f64>,
    k: &DMatrix<f64>,
    name: &'static str,
) -> Result<Modal> {
    let n = l.nrows();
    let singular = LinearError::Singular {
        what: "mass Cholesky factor",
    };
    // Y = L⁻¹K; since K = Kᵀ, L⁻¹ K L⁻ᵀ = L⁻¹ Yᵀ.
    let y = l.solve_lower_triangular(k).ok_or(singular.clone())?;
    let mut kt = l
        .solve_lower_triangular(&y.transpose())
        .ok_or(singular.clone())?;
    for j in 0..n {
        for i in (j + 1)..n {
            let s = 0.5 * (kt[(i, j)] + kt[(j, i)]);
            kt[(i, j)] = s;
            kt[(j, i)] = s;
        }
    }
    super::model::check_result_finite("reduced stiffness L⁻¹KL⁻ᵀ", &kt)?;
    let max_iter = schur_max_iter(n);
    let eig = SymmetricEigen::try_new(kt, f64::EPSILON, max_iter).ok_or(
        LinearError::DecompositionFailed {
            what: "symmetric eigen of L⁻¹KL⁻ᵀ",
            dim: n,
            max_iter,
        },
    )?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let lmax = eig.eigenvalues.amax();
    let tolerance = RIGID_MODE_REL_TOL * n as f64 * lmax;
    let mut eigenvalues = DVector::zeros(n);
    let mut v = DMatrix::zeros(n, n);
    let mut rigid_modes = 0;
    for (dst, &src) in order.iter().enumerate() {
        let mut lam = eig.eigenvalues[src];
        if lam.abs() <= tolerance {
            lam = 0.0;
            rigid_modes += 1;
        } else if lam < 0.0 {
            return Err(LinearError::NotSemidefinite {
                name,
                eigenvalue: lam,
                tolerance,
            });
        }
        eigenvalues[dst] = lam;
        v.set_column(dst, &eig.eigenvectors.column(src));
    }
    let mut shapes = l.tr_solve_lower_triangular(&v).ok_or(singular)?;
    for mut col in shapes.column_iter_mut() {
        let imax = col.iamax();
        if col[imax] < 0.0 {
            col.neg_mut();
        }
    }
    refine_eigenvalues(m, k, &mut eigenvalues, &shapes);
    let frequencies = eigenvalues.map(f64::sqrt);
    super::model::check_result_finite("mode shapes", &shapes)?;
    Ok(Modal {
        eigenvalues,
        frequencies,
        shapes,
        rigid_modes,
        tolerance,
    })
}

/// Refinement of the flexible eigenvalues, one inverse-iteration step plus a Rayleigh
/// quotient on the *original* pencil: `(K − λ_i M) x = M φ_i`, `λ_i ← xᵀKx / xᵀMx`.
///
/// Why: the dense reduction `L⁻¹KL⁻ᵀ` bounds the error of every `λ_i` by `≈ n·ε·λ_max`,
/// i.e. relative `n·ε·(ω_max/ω_i)²` — 1e-7 on the lowest mode of a 101-part chain
/// (ω 17.6 … 7.6e6 rad/s). The shifted solve removes the eigenvector's error in the stiff
/// directions, and the Rayleigh quotient of `(K, M)` themselves is then limited only by
/// the cancellation in `xᵀKx` (`ε·|x|ᵀ|K||x| / xᵀKx`, about `ε·n²` for a chain), so low
/// modes gain several digits. A refined value is accepted only if it moved by less than a
/// tenth of the gap to its neighbours (no jumping to another mode), stayed positive and
/// finite; otherwise the unrefined value stands. Mode shapes are left as computed
/// (exactly `M`-orthonormal).
pub(crate) fn refine_eigenvalues(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
    eigenvalues: &mut DVector<f64>,
    shapes: &DMatrix<f64>,
) {
    let n = eigenvalues.len();
    let original = eigenvalues.clone();
    for i in 0..n {
        let lam = original[i];
        if lam <= 0.0 {
            continue;
        }
        let below = if i > 0 { lam - original[i - 1] } else { lam };
        let above = if i + 1 < n {
            original[i + 1] - lam
        } else {
            f64::INFINITY
        };
        let gap = below.min(above);
        if gap <= 0.0 {
            continue;
        }
        let shifted = k - m * lam;
        let rhs = m * shapes.column(i);
        let Some(x) = shifted.lu().solve(&rhs) else {
            continue;
        };
        let xn = x.amax();
        if !(xn.is_finite() && xn > 0.0) {
            continue;
        }
        let x = x / xn;
        let xmx = x.dot(&(m * &x));
        let xkx = x.dot(&(k * &x));
        let refined = xkx / xmx;
        if refined.is_finite() && refined > 0.0 && (refined - lam).abs() <= 0.1 * gap {
            eigenvalues[i] = refined;
        }
    }
}
