//! Undamped modes: the symmetric-definite generalised eigenproblem `K φ = ω² M φ`.

use nalgebra::{DMatrix, DVector};

use crate::linalg;

use super::error::breakdown;
use super::{LinearError, Result, SecondOrder};

use crate::modal::RIGID_MODE_REL_TOL;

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
    /// Rounding bound `RIGID_MODE_REL_TOL · n · max λ` of the reduced eigenproblem: a `λ`
    /// below its negative is a [`LinearError::NotSemidefinite`] error.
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
    let eig = linalg::symmetric_eigen("reduced stiffness L⁻¹KL⁻ᵀ", kt).map_err(breakdown(
        LinearError::DecompositionFailed {
            what: "symmetric eigen of L⁻¹KL⁻ᵀ",
            dim: n,
            max_iter: linalg::max_iterations(n),
        },
    ))?;
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let lmax = eig.eigenvalues.amax();
    let tolerance = RIGID_MODE_REL_TOL * n as f64 * lmax;
    // How many rigid-body modes there are is a property of K alone (its null space, by the
    // equilibrated rule of crate::modal::rigid_modes); the reduced pencil cannot tell: its absolute
    // error n·ε·λ_max swamps a genuine low mode of a stiff chain (a 200-joint chain's
    // 17.5 rad/s mode, a 100-joint chain's 2.9 rad/s colocated zero).
    let rigid_count = stiffness_null_dimension(k)?;
    let mut eigenvalues = DVector::zeros(n);
    let mut v = DMatrix::zeros(n, n);
    let mut rigid_modes = 0;
    for (dst, &src) in order.iter().enumerate() {
        let mut lam = eig.eigenvalues[src];
        if dst < rigid_count {
            lam = 0.0;
            rigid_modes += 1;
        } else if lam < -tolerance {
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
    refine_low_modes(m, k, &mut eigenvalues, &mut shapes, rigid_modes, tolerance)?;
    refine_eigenvalues(m, k, &mut eigenvalues, &shapes);
    // A flexible ω² below the smallest normal double has lost its precision (K tiny against
    // M: l = 1e6 m with EI = 1e-300); every pole built on it would be noise.
    if let Some(&lam) = eigenvalues
        .iter()
        .skip(rigid_modes)
        .find(|l| **l < f64::MIN_POSITIVE)
    {
        return Err(LinearError::NonFiniteResult {
            what: "natural frequencies",
            detail: format!(
                "ω² = {lam:e} rad²/s² underflows (below the range of double precision): the stiffness is too small for the inertia"
            ),
        });
    }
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

/// dim null(K) by the one rigid-mode rule, [`crate::modal::rigid_modes`] (structurally free
/// coordinates plus the null directions of the equilibrated K).
fn stiffness_null_dimension(k: &DMatrix<f64>) -> Result<usize> {
    use crate::modal::ModalError;
    match crate::modal::rigid_modes(k) {
        Ok(r) => Ok(r.count()),
        Err(ModalError::Decomposition(e)) => Err(LinearError::Decomposition(e)),
        Err(ModalError::StiffnessIndefinite(d)) => Err(LinearError::NotSemidefinite {
            name: "stiffness",
            eigenvalue: d,
            tolerance: 0.0,
        }),
        Err(other) => Err(LinearError::NonFiniteResult {
            what: "rigid-mode count",
            detail: other.to_string(),
        }),
    }
}

/// Subspace iteration for the flexible modes the dense reduction cannot resolve (λ within
/// 1e6 of its absolute error n·ε·λ_max): Y = (K + σM)⁻¹ M X, M-orthogonal to the rigid
/// modes, then Rayleigh–Ritz on (YᵀKY, YᵀMY); 12 sweeps. σ > 0 keeps K + σM definite;
/// σ = the error scale, far below the modes sought, so they converge as (λ_i+σ)/(λ_p+σ).
/// Tolerance: the Ritz values are limited by the cancellation in xᵀKx, ≈ ε·n² relative.
fn refine_low_modes(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
    eigenvalues: &mut DVector<f64>,
    shapes: &mut DMatrix<f64>,
    rigid: usize,
    tolerance: f64,
) -> Result<()> {
    let n = eigenvalues.len();
    let suspect = (rigid..n)
        .take_while(|&i| eigenvalues[i] < 1e6 * tolerance)
        .count();
    if suspect == 0 || tolerance <= 0.0 {
        return Ok(());
    }
    // A few extra vectors beyond the suspects speed convergence of the last of them.
    let p = (suspect + 2).min(n - rigid);
    let sigma = tolerance.max(f64::MIN_POSITIVE);
    let shifted = k + m * sigma;
    let chol = linalg::cholesky("K + σM in the low-mode refinement", shifted).map_err(
        breakdown(LinearError::Singular {
            what: "K + σM in the low-mode refinement",
        }),
    )?;
    let phi_r = shapes.columns(0, rigid).into_owned();
    let mut x = shapes.columns(rigid, p).into_owned();
    let mut ritz = DVector::zeros(p);
    for _ in 0..12 {
        let mut y = chol.solve(&(m * &x));
        if rigid > 0 {
            let c = phi_r.transpose() * m * &y;
            y -= &phi_r * c;
        }
        let a = y.transpose() * k * &y;
        let b = y.transpose() * m * &y;
        let lb = linalg::cholesky("Ritz basis mass in the low-mode refinement", b).map_err(
            breakdown(LinearError::Singular {
                what: "Ritz basis in the low-mode refinement",
            }),
        )?;
        let l = lb.l();
        let t = l.solve_lower_triangular(&a).ok_or(LinearError::Singular {
            what: "Ritz basis in the low-mode refinement",
        })?;
        let mut at = l
            .solve_lower_triangular(&t.transpose())
            .ok_or(LinearError::Singular {
                what: "Ritz basis in the low-mode refinement",
            })?;
        at = (&at + at.transpose()) * 0.5;
        let e = linalg::symmetric_eigen("Rayleigh–Ritz eigenproblem", at).map_err(breakdown(
            LinearError::DecompositionFailed {
                what: "Rayleigh–Ritz eigenproblem",
                dim: p,
                max_iter: linalg::max_iterations(p),
            },
        ))?;
        let mut idx: Vec<usize> = (0..p).collect();
        idx.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
        let w = l
            .tr_solve_lower_triangular(&e.eigenvectors)
            .ok_or(LinearError::Singular {
                what: "Ritz basis in the low-mode refinement",
            })?;
        let z = &y * w;
        for (dst, &src) in idx.iter().enumerate() {
            x.set_column(dst, &z.column(src));
            ritz[dst] = e.eigenvalues[src].max(0.0);
        }
    }
    for j in 0..suspect {
        let mut col = x.column(j).into_owned();
        let imax = col.iamax();
        if col[imax] < 0.0 {
            col.neg_mut();
        }
        shapes.set_column(rigid + j, &col);
        eigenvalues[rigid + j] = ritz[j];
    }
    super::model::check_result_finite("low mode shapes", shapes)?;
    Ok(())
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
        let Ok(x) = linalg::lu("K − λM in the eigenvalue refinement", shifted)
            .and_then(|lu| lu.solve_vector(&rhs))
        else {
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
