//! Numerical stage, modal tools: the assumed-modes model `modes(N)` built from the exact
//! eigenfunctions, natural frequencies of (K, M), and modal damping added to any linear
//! model (modes, ritz, elements).
//!
//! # Assumed modes
//! With y(x, t) = Σₖ ηₖ(t) yₖ(x) over the rigid mode y₀ = x and the first N exact flexible
//! modes of [`crate::exact::ExactBeam::modes`], normalised to
//!   Ir θₖθⱼ + ∫ρ yₖyⱼ + mc yₖ(l)yⱼ(l) + Jc yₖ'(l)yⱼ'(l) = I_T δₖⱼ,   ∫EI yₖ''yⱼ'' = I_T ωₖ² δₖⱼ
//! (θₖ = yₖ'(0) the hub slope), the Lagrangian of the hub–beam–payload system gives exactly
//!   M = I_T·I,  K = diag(I_T ωₖ²) (0 for the rigid mode),  D = cr θθᵀ,  B = n θ,
//! and the outputs rotor angle = Σ θₖηₖ, tip position = Σ yₖ(l)ηₖ, tip slope = Σ yₖ'(l)ηₖ.
//! (n is the gear ratio, Ir and cr already multiplied by n².)
//!
//! # Modal damping
//! [`modal_damping`] returns D + M Φ diag(2ζₖωₖ) Φᵀ M with Φ the mass-normalised flexible
//! modes of (K, M): ΦᵀMΦ = I, ΦᵀKΦ = diag(ωₖ²). Then Φᵀ(added)Φ = diag(2ζₖωₖ), so without other
//! damping each flexible mode obeys η̈ + 2ζω η̇ + ω²η = 0 and its poles have damping ratio
//! exactly ζ. Rigid-body motions get none.

use nalgebra::DMatrix;
use thiserror::Error;

use crate::exact::{ExactBeam, ExactError, Mode};
use crate::linalg;

/// Errors of the modal tools. No function returns NaN instead.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModalError {
    /// The exact eigenfunctions (assumed modes) could not be computed.
    #[error(transparent)]
    Exact(#[from] ExactError),
    /// Matrices of different or non-square sizes.
    #[error("matrix sizes do not match: {0}")]
    Dimension(String),
    /// A matrix has a NaN or an infinite entry.
    #[error("non-finite entry in the {0} matrix")]
    NonFinite(&'static str),
    /// M (or the mass seen by the flexible coordinates) is not symmetric positive definite.
    #[error("the mass matrix is not positive definite")]
    MassNotPositiveDefinite,
    /// K has a clearly negative eigenvalue: some mode has no real frequency.
    #[error("the stiffness matrix is not positive semidefinite (ω² = {0:.6e})")]
    StiffnessIndefinite(f64),
    /// A damping ratio that is negative or not finite.
    #[error("invalid damping ratio {0}")]
    InvalidRatio(f64),
    /// Modal damping asked for, but (K, M) has no flexible mode (every stiffness entry is
    /// zero, e.g. underflowed at extreme parameter values).
    #[error(
        "modal damping is given but the model has no flexible mode: the stiffness matrix is zero (underflow at these parameter values?)"
    )]
    NoFlexibleMode,
    /// A flexible mode's ω² is below the smallest normal double (2.2e-308 rad²/s²): it has
    /// lost its precision, and so would every pole and zero computed from it.
    #[error(
        "a natural frequency underflows (ω² = {0:e} rad²/s², below the range of double precision): the stiffness is too small for the inertia at these parameter values"
    )]
    FrequencyUnderflow(f64),
    /// A checked decomposition refused its input or broke down.
    #[error(transparent)]
    Decomposition(#[from] crate::linalg::DecompError),
}

/// The physical numbers of a single link on a rotor, SI (see [`AssumedModes`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BeamParams {
    /// Rotor inertia seen by the link angle (n²·Ir).
    pub ir: f64,
    /// Rotor viscous friction seen by the link angle (n²·cr).
    pub cr: f64,
    /// Mass per unit length.
    pub rho: f64,
    /// Link length (m).
    pub l: f64,
    /// Bending stiffness EI (N·m²).
    pub ei: f64,
    /// Payload mass.
    pub mc: f64,
    /// Payload rotary inertia.
    pub jc: f64,
    /// Generalised force on the link angle per unit input torque (the gear ratio n).
    pub gear: f64,
}

/// What an output row measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModalOutput {
    /// The rotor (hub) angle (rad).
    RotorAngle,
    /// The tip's transverse position (m).
    TipPosition,
    /// The tip's slope (rad).
    TipSlope,
}

/// The assumed-modes model: coordinates η₀ (rigid) … η_N, all matrices numeric.
#[derive(Debug, Clone, PartialEq)]
pub struct AssumedModes {
    /// The rigid mode and the N flexible modes used.
    pub modes: Vec<Mode>,
    /// I_T (kg·m²), the modal mass of every mode.
    pub total_inertia: f64,
    /// M = I_T·I.
    pub mass: DMatrix<f64>,
    /// K = diag(I_T ωₖ²), 0 for the rigid mode.
    pub stiffness: DMatrix<f64>,
    /// Rotor viscous friction in modal coordinates, cr θⱼθₖ.
    pub damping: DMatrix<f64>,
    /// (N+1)×1: n θₖ.
    pub input: DMatrix<f64>,
    /// 1×(N+1): Σ θₖ, the rotor angle row.
    pub rotor_angle: DMatrix<f64>,
    /// 1×(N+1): Σ yₖ(l), the tip position row.
    pub tip_position: DMatrix<f64>,
    /// 1×(N+1): Σ yₖ'(l), the tip slope row.
    pub tip_slope: DMatrix<f64>,
}

impl AssumedModes {
    /// The output row of a signal.
    pub fn output_row(&self, o: ModalOutput) -> &DMatrix<f64> {
        match o {
            ModalOutput::RotorAngle => &self.rotor_angle,
            ModalOutput::TipPosition => &self.tip_position,
            ModalOutput::TipSlope => &self.tip_slope,
        }
    }

    /// Cq and Cv for a list of outputs (`true` = `.rate`): y = Cq η + Cv η̇.
    pub fn output_matrices(&self, outputs: &[(ModalOutput, bool)]) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = self.mass.nrows();
        let mut cq = DMatrix::zeros(outputs.len(), n);
        let mut cv = DMatrix::zeros(outputs.len(), n);
        for (i, (o, rate)) in outputs.iter().enumerate() {
            let target = if *rate { &mut cv } else { &mut cq };
            target.row_mut(i).copy_from(self.output_row(*o));
        }
        (cq, cv)
    }
}

/// The assumed-modes model with `n` flexible modes (module docs for the formulas).
///
/// Tolerance: the matrices are the exact diagonal forms; the mode data (hub slopes, tip
/// values) carry the ~1e-13 relative accuracy of [`ExactBeam::modes`].
pub fn assumed_modes(p: &BeamParams, n: usize) -> Result<AssumedModes, ModalError> {
    for (name, v) in [("cr", p.cr), ("gear", p.gear)] {
        if !v.is_finite() {
            return Err(ExactError::InvalidParameter { name, value: v }.into());
        }
    }
    let beam = ExactBeam::new(p.ir, p.rho, p.l, p.ei, p.mc)?.with_payload_inertia(p.jc)?;
    let it = beam.total_inertia()?;
    let modes = beam.modes(n)?;
    let k = modes.len();
    let theta: Vec<f64> = modes.iter().map(|m| m.hub_slope).collect();
    let row = |f: &dyn Fn(&Mode) -> f64| DMatrix::from_iterator(1, k, modes.iter().map(f));
    Ok(AssumedModes {
        total_inertia: it,
        mass: DMatrix::identity(k, k) * it,
        stiffness: DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
            k,
            modes.iter().map(|m| it * m.omega * m.omega),
        )),
        damping: DMatrix::from_fn(k, k, |i, j| p.cr * theta[i] * theta[j]),
        input: DMatrix::from_iterator(k, 1, theta.iter().map(|t| p.gear * t)),
        rotor_angle: row(&|m| m.hub_slope),
        tip_position: row(&|m| m.tip_displacement),
        tip_slope: row(&|m| m.tip_slope),
        modes,
    })
}

fn check_square(name: &'static str, a: &DMatrix<f64>, n: usize) -> Result<(), ModalError> {
    if a.nrows() != n || a.ncols() != n {
        return Err(ModalError::Dimension(format!(
            "{name} is {}×{}, expected {n}×{n}",
            a.nrows(),
            a.ncols()
        )));
    }
    if a.iter().any(|v| !v.is_finite()) {
        return Err(ModalError::NonFinite(name));
    }
    Ok(())
}

/// Coordinates whose row and column of K are exactly zero: the structural rigid-body
/// coordinates (θ of ritz and elements, η₀ of assumed modes).
fn free_coordinates(k: &DMatrix<f64>) -> Vec<usize> {
    (0..k.nrows())
        .filter(|&i| k.row(i).iter().all(|v| *v == 0.0) && k.column(i).iter().all(|v| *v == 0.0))
        .collect()
}

/// The flexible part of (K, M): for each mode ω² and M̃z (z the M̃-normalised mode shape
/// on the elastic coordinates), ascending in ω.
struct Flexible {
    /// Indices of the elastic coordinates F (the rest, R, are structurally free).
    elastic: Vec<usize>,
    /// How many of the lowest modes are rigid-body modes over F ([`rigid_modes`]); their
    /// ω² is exactly 0.
    null: usize,
    omega2: Vec<f64>,
    /// Column k: M̃ zₖ.
    mz: DMatrix<f64>,
}

/// Rounding of a symmetric eigenproblem, per degree of freedom: its eigenvalues carry an
/// absolute error ≈ n·ε·max|λ|; `RIGID_MODE_REL_TOL · n · max|λ|` bounds it (the reduced
/// pencil's ω² in [`crate::linear::modal_analysis`], a negative ω² beyond it is an error).
pub const RIGID_MODE_REL_TOL: f64 = 16.0 * f64::EPSILON;

/// The rigid-mode rule's threshold: an eigenvalue μ̂ of the equilibrated stiffness (see
/// [`rigid_modes`]) with `|μ̂| ≤ RIGID_STIFFNESS_REL_TOL · max|μ̂|` is a rigid-body
/// direction. Not ε-sized: K is assembled (integrals of products of shape polynomials,
/// element sums), and a null vector that is exact in exact arithmetic keeps the assembly's
/// rounding — the seed's chapter V basis (φ₂'' = −φ₄'' − φ₅'') gives its rigid mode a
/// frequency of 1.4e-6 rad/s against 157 rad/s. A flexible mode's share of the equilibrated
/// stiffness is far above it: ≥ π²/(4N²) ≈ 1e-5 for an N = 500 joint chain, 2.5e-11 for a
/// shoulder spring of 1e-10 of the joint stiffness (the module's test).
pub const RIGID_STIFFNESS_REL_TOL: f64 = 1e-12;

/// The rigid-body modes of a stiffness matrix: the one rule that both this module and
/// [`crate::linear`] use to tell a rigid-body mode from a slow flexible one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RigidModes {
    /// Coordinates whose row and column of K are exactly zero (structurally free: θ of ritz
    /// and elements, η₀ of assumed modes), ascending.
    pub free_coordinates: Vec<usize>,
    /// Null directions of K over the other coordinates (a chain of absolute angles on a free
    /// rotor has one, along (1, 1, …, 1)).
    pub null_directions: usize,
}

impl RigidModes {
    /// How many rigid-body modes the model has.
    pub fn count(&self) -> usize {
        self.free_coordinates.len() + self.null_directions
    }
}

/// The rigid-body modes of K (M plays no part: a rigid-body motion stores no elastic energy,
/// whatever its inertia).
///
/// Rule: the structurally free coordinates R (zero row and column, or a row and column of
/// rounding size [`RIGID_MODE_REL_TOL`]`·n·max|K|` with a diagonal ≤ 0), plus, over the rest F,
/// the eigenvalues μ̂ of the diagonally equilibrated K̂ = Δ^{-½} K_FF Δ^{-½}
/// (Δ = diag K_FF) with `|μ̂| ≤` [`RIGID_STIFFNESS_REL_TOL`]` · max|μ̂|`.
///
/// Why equilibrated: K̂ does not change when a coordinate changes unit (K → SKS for
/// diagonal S gives the same K̂), so the rule does not depend on metres vs millimetres,
/// radians vs arc lengths, kilograms vs grams; K's own eigenvalues do (a coordinate in a
/// unit 10⁵ times too large shrinks its stiffness by 10¹⁰ and a slow flexible mode with
/// it), and so do (K, M)'s (a relative threshold on ω² cannot separate the rigid mode from
/// a genuine low one when ω_max/ω₁ is 10⁷). max|μ̂| is between 1 and |F|.
pub fn rigid_modes(k: &DMatrix<f64>) -> Result<RigidModes, ModalError> {
    let n = k.nrows();
    check_square("stiffness", k, n)?;
    let mut free_coordinates = free_coordinates(k);
    // A coordinate whose diagonal is not positive: K is indefinite, unless its whole row is
    // rounding of K's largest entry (then it is free, like an exactly zero row).
    let rounding = RIGID_MODE_REL_TOL * n as f64 * k.amax();
    for i in 0..n {
        if !free_coordinates.contains(&i) && k[(i, i)] <= 0.0 {
            if k.row(i).amax() <= rounding && k.column(i).amax() <= rounding {
                free_coordinates.push(i);
            } else {
                return Err(ModalError::StiffnessIndefinite(k[(i, i)]));
            }
        }
    }
    free_coordinates.sort_unstable();
    let elastic: Vec<usize> = (0..n).filter(|i| !free_coordinates.contains(i)).collect();
    let nf = elastic.len();
    if nf == 0 {
        return Ok(RigidModes {
            free_coordinates,
            null_directions: 0,
        });
    }
    let diag: Vec<f64> = elastic.iter().map(|&i| k[(i, i)]).collect();
    let scale: Vec<f64> = diag.iter().map(|d| 1.0 / d.sqrt()).collect();
    let k_hat = DMatrix::from_fn(nf, nf, |i, j| {
        let v = 0.5 * (k[(elastic[i], elastic[j])] + k[(elastic[j], elastic[i])]);
        v * scale[i] * scale[j]
    });
    let eig = linalg::symmetric_eigen("equilibrated stiffness", k_hat)?;
    let top = eig.eigenvalues.amax();
    let tol = RIGID_STIFFNESS_REL_TOL * top;
    Ok(RigidModes {
        free_coordinates,
        null_directions: eig.eigenvalues.iter().filter(|mu| mu.abs() <= tol).count(),
    })
}

fn sorted_eigen(
    what: &'static str,
    a: DMatrix<f64>,
    ascending: bool,
) -> Result<(Vec<f64>, DMatrix<f64>), ModalError> {
    let a = (&a + a.transpose()) * 0.5;
    let eig = linalg::symmetric_eigen(what, a)?;
    let n = eig.eigenvalues.len();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| {
        let o = eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j]);
        if ascending { o } else { o.reverse() }
    });
    let values = order.iter().map(|&i| eig.eigenvalues[i]).collect();
    let vectors = DMatrix::from_fn(n, n, |r, c| eig.eigenvectors[(r, order[c])]);
    Ok((values, vectors))
}

/// The flexible modes of (K, M).
///
/// Formula: R = coordinates with zero K row and column, F = the rest. The modes of (K, M)
/// are e_R (ω = 0) and Φ_F = [−M_RR⁻¹M_RF; I] Z with K_FF Z = M̃ Z Λ,
/// M̃ = M_FF − M_FR M_RR⁻¹ M_RF (the mass the elastic coordinates see when the rigid-body
/// motion is free). This needs no threshold to tell the rigid mode from a low flexible one
/// (which a relative threshold cannot do when ω_max/ω₁ is 10⁷, as for 2000 elements).
/// K's null directions over F ([`rigid_modes`]) are the lowest modes, with ω² = 0.
///
/// Both sides are solved, on the diagonally equilibrated pair S M̃ S, S K_FF S
/// (S = diag(1/√M̃ᵢᵢ); eigenvalues unchanged):
/// * mass side: M' = LLᵀ, L⁻¹K'L⁻ᵀ = V diag(ω²) Vᵀ, M̃z = S⁻¹LV;
/// * stiffness side (when K_FF is positive definite): K' = RRᵀ, R⁻¹M'R⁻ᵀ = U diag(1/ω²) Uᵀ,
///   M̃z = S⁻¹RU diag(1/ω).
///
/// Tolerance: a symmetric eigensolver gets every eigenvalue to ~1e-16 of the largest, so the
/// mass side loses ω_max²/ω² in relative accuracy on the low modes and the stiffness side
/// ω²/ω₁² on the high ones. Each mode is taken from the side where it is the larger
/// eigenvalue (ω² above or below √(ω₁²ω_max²)): ~1e-15 relative for all of them (ritz(30):
/// 1e-9 from the mass side alone on ω₁, 2e-15 this way).
fn flexible(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Flexible, ModalError> {
    let n = m.nrows();
    check_square("mass", m, n)?;
    check_square("stiffness", k, n)?;
    let rigid_modes = rigid_modes(k)?;
    let rigid = rigid_modes.free_coordinates;
    let elastic: Vec<usize> = (0..n).filter(|i| !rigid.contains(i)).collect();
    let nf = elastic.len();
    let sub = |a: &DMatrix<f64>, r: &[usize], c: &[usize]| {
        DMatrix::from_fn(r.len(), c.len(), |i, j| a[(r[i], c[j])])
    };
    let sym = |a: DMatrix<f64>| (&a + a.transpose()) * 0.5;
    let m_ff = sub(m, &elastic, &elastic);
    let reduced = if rigid.is_empty() {
        m_ff
    } else {
        let m_rr = sym(sub(m, &rigid, &rigid));
        let m_rf = sub(m, &rigid, &elastic);
        let c = linalg::cholesky("rigid-body mass M_RR", m_rr)
            .map_err(|_| ModalError::MassNotPositiveDefinite)?;
        let x = c.solve(&m_rf);
        m_ff - m_rf.transpose() * x
    };
    let reduced = sym(reduced);
    if reduced.diagonal().iter().any(|d| d.is_nan() || *d <= 0.0) {
        return Err(ModalError::MassNotPositiveDefinite);
    }
    let scale: Vec<f64> = reduced.diagonal().iter().map(|d| 1.0 / d.sqrt()).collect();
    let equil = |a: &DMatrix<f64>| {
        DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] * scale[i] * scale[j])
    };
    let unscale =
        |a: DMatrix<f64>| DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| a[(i, j)] / scale[i]);
    let m_eq = equil(&reduced);
    let k_eq = equil(&sym(sub(k, &elastic, &elastic)));

    // Mass side. A = L⁻¹ K L⁻ᵀ = L⁻¹ (L⁻¹ K)ᵀ for symmetric K.
    if nf == 0 {
        // Every coordinate is free (K = 0, or underflowed to 0): no flexible mode.
        return Ok(Flexible {
            elastic,
            null: 0,
            omega2: Vec::new(),
            mz: DMatrix::zeros(0, 0),
        });
    }
    let l = linalg::cholesky("reduced mass", m_eq.clone())
        .map_err(|_| ModalError::MassNotPositiveDefinite)?
        .l();
    let a = l
        .solve_lower_triangular(&k_eq)
        .and_then(|y| l.solve_lower_triangular(&y.transpose()))
        .ok_or(ModalError::MassNotPositiveDefinite)?;
    let (mut omega2, v) = sorted_eigen("mass-side reduced stiffness L⁻¹KL⁻ᵀ", a, true)?;
    let null = rigid_modes.null_directions.min(nf);
    let top = omega2.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    // The `null` lowest are K's null directions (ω² = 0 up to rounding, of either sign);
    // a negative ω² among the others beyond the eigensolver's rounding is indefiniteness.
    let rounding = RIGID_MODE_REL_TOL * nf as f64 * top;
    if let Some(&neg) = omega2[null..].iter().find(|&&w| w < -rounding) {
        return Err(ModalError::StiffnessIndefinite(neg));
    }
    for w in &mut omega2[..null] {
        *w = 0.0;
    }
    if let Some(&w) = omega2[null..].iter().find(|w| **w < f64::MIN_POSITIVE) {
        return Err(ModalError::FrequencyUnderflow(w));
    }
    let mut mz = unscale(&l * v);

    // Stiffness side, for the modes below the geometric middle of the spectrum.
    if let Some(chol) = linalg::cholesky("elastic stiffness", k_eq)
        .ok()
        .filter(|_| nf > 1)
    {
        let r = chol.l();
        let b = r
            .solve_lower_triangular(&m_eq)
            .and_then(|y| r.solve_lower_triangular(&y.transpose()));
        // An accuracy refinement only: skipped when R⁻¹MR⁻ᵀ overflows (a stiffness that has
        // underflowed to subnormal numbers), the mass side's values then stand.
        if let Some(b) = b.filter(|b| b.iter().all(|x| x.is_finite())) {
            let (mu, u) = sorted_eigen("stiffness-side reduced mass R⁻¹MR⁻ᵀ", b, false)?;
            let low = omega2[0].max(0.0);
            let middle = (low * top).sqrt();
            let ru = unscale(&r * u);
            for j in null..nf {
                if omega2[j] < middle && mu[j] > 0.0 {
                    omega2[j] = 1.0 / mu[j];
                    mz.set_column(j, &(ru.column(j) * mu[j].sqrt()));
                }
            }
        }
    }
    Ok(Flexible {
        elastic,
        null,
        omega2,
        mz,
    })
}

/// Natural frequencies ω (rad/s) of K φ = ω² M φ, ascending, rigid-body modes as 0.
///
/// Formula and tolerance: those of the flexible-mode reduction above (Cholesky, symmetric
/// eigensolvers on the mass and stiffness sides): ~1e-15 relative on every mode for
/// well-scaled bases; a badly conditioned basis of shapes loses cond(basis)·1e-16.
pub fn natural_frequencies(m: &DMatrix<f64>, k: &DMatrix<f64>) -> Result<Vec<f64>, ModalError> {
    let f = flexible(m, k)?;
    let mut w: Vec<f64> = vec![0.0; m.nrows() - f.elastic.len()];
    w.extend(f.omega2.iter().map(|&x| x.max(0.0).sqrt()));
    Ok(w)
}

/// D + M Φ diag(2ζₖωₖ) Φᵀ M over the flexible modes (module docs).
///
/// `ratios` are the ζ of the flexible modes from the lowest frequency up; when there are
/// fewer than modes the last repeats, none adds nothing. Rigid-body modes (ω = 0) are
/// skipped. Formula: with the reduction of [`natural_frequencies`], M Φ_F = [0; M̃ Z], so
/// the added damping is Σₖ 2ζₖωₖ (M̃zₖ)(M̃zₖ)ᵀ on the elastic block.
/// Tolerance: rounding of the eigensolvers, ~1e-14 relative in the modal damping ratios.
pub fn modal_damping(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
    d: &DMatrix<f64>,
    ratios: &[f64],
) -> Result<DMatrix<f64>, ModalError> {
    let n = m.nrows();
    check_square("damping", d, n)?;
    if let Some(&z) = ratios.iter().find(|z| !(z.is_finite() && **z >= 0.0)) {
        return Err(ModalError::InvalidRatio(z));
    }
    let mut out = d.clone();
    if ratios.is_empty() {
        check_square("mass", m, n)?;
        check_square("stiffness", k, n)?;
        return Ok(out);
    }
    let f = flexible(m, k)?;
    let mut coeff = vec![0.0; f.omega2.len()];
    let mut flex = 0;
    for (c, &w2) in coeff.iter_mut().zip(&f.omega2).skip(f.null) {
        if w2 > 0.0 {
            let z = ratios.get(flex).or(ratios.last()).copied().unwrap_or(0.0);
            *c = 2.0 * z * w2.sqrt();
            flex += 1;
        }
    }
    if flex == 0 {
        return Err(ModalError::NoFlexibleMode);
    }
    let added =
        &f.mz * DMatrix::from_diagonal(&nalgebra::DVector::from_vec(coeff)) * f.mz.transpose();
    for (i, &gi) in f.elastic.iter().enumerate() {
        for (j, &gj) in f.elastic.iter().enumerate() {
            out[(gi, gj)] += 0.5 * (added[(i, j)] + added[(j, i)]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests;
