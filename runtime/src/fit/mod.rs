//! Identification stage: modal damping ratios of a linear model fitted to measured data — a
//! frequency response or a time record of one input/output pair. Numbers in, numbers out:
//! the runtime never parses the data.
//!
//! # The model
//! The caller supplies M, D₀, K, b, c_q, c_v ([`FitModel`]): D₀ is the *physical* damping
//! (rotor viscous friction, joint dampers), without modal damping. With the mass-normalised
//! undamped modes Φ of (K, M) (`ΦᵀMΦ = I`, `ΦᵀKΦ = Λ = diag(ωₖ²)`, rigid modes ω = 0) the
//! fitted model is the one the file's `modal_damping` builds
//! ([`crate::modal::modal_damping`]): D = D₀ + MΦ diag(2ζₖωₖ) ΦᵀM, i.e. in modal coordinates
//!   Z(ω) = Λ − ω² I + iω (D̃₀ + diag(2ζₖωₖ)),   H(iω) = (γ_q + iω γ_v)ᵀ Z(ω)⁻¹ β,
//! with D̃₀ = ΦᵀD₀Φ (full, not assumed diagonal), β = Φᵀb, γ = Φᵀc. D̃₀ is written as
//! U diag(σ) Uᵀ over its nonzero eigenvalues (the rotor's friction alone is rank one), so a
//! solve costs O(n r² + r³) per frequency (Woodbury), not O(n³).
//!
//! # The unknowns and the problem
//! One damping ratio per flexible mode whose frequency lies inside the measured band (and,
//! with [`FitOptions::refine_frequencies`], its frequency). Modes outside keep the ratio of
//! [`FitOptions::prior`] and are reported as not fitted.
//!
//! * Frequency response ([`fit_frequency_response`]): the output error
//!   r(θ) = Σᵢ ℓᵢ |H(iωᵢ; θ) − Hᵢ|² / |Hᵢ|², relative (each point counts by its relative
//!   misfit, so a 40 dB difference in level between decades does not matter) and weighted by
//!   ℓᵢ = the share of ln ω around ωᵢ (each decade counts the same, whether the data are
//!   linearly or logarithmically spaced).
//!   Start: the equation-error problem, convex, in which the ratios enter linearly — for
//!   each mode k, with the rest of the response B_k taken from the current estimate,
//!   (Hᵢ − B_k)(ωₖ² − ωᵢ² + iωᵢ d̃ₖₖ + 2iωᵢωₖζₖ) = γₖ(ωᵢ)βₖ, weighted by ℓᵢ/(|Hᵢ|·|Zₖₖ|) of
//!   the previous pass (Sanathanan–Koerner), bounds 0 ≤ ζₖ ≤ 1; three passes.
//!   Then Gauss–Newton on r(θ) with a Levenberg–Marquardt term: each step is the convex
//!   bounded least-squares problem min ½|e + Jδ|² + ½μ|diag(JᵀJ)^{½}δ|², lb ≤ θ + δ ≤ ub.
//! * Time record ([`fit_time_record`]): fitted in time, not through an estimated frequency
//!   response: a transient record (a bang-bang run that has not died out by its end) is
//!   exactly what windowed spectral estimators (H1 with Hann windows and averaging) bias,
//!   while the model's response to the recorded input is exact. The model starts at rest;
//!   the input is held constant over each sample interval (zero-order hold, exact for the
//!   piecewise-constant inputs of `simulate`'s experiments sampled at their switch times);
//!   states and their sensitivities ∂x/∂θ advance together by one exact exponential of the
//!   augmented matrix (Van Loan). The error is r(θ) = Σᵢ (y(tᵢ; θ) − yᵢ)² / Σᵢ yᵢ²; the
//!   start is the best of a log grid of ratios per mode (coordinate-wise), then the same
//!   Gauss–Newton steps.
//!
//! Every convex step is solved by Clarabel (an interior-point conic solver); its status is
//! checked before its solution is read ([`FitError::Solver`] otherwise).
//!
//! # Uncertainty and identifiability
//! σ(θₖ) = s·√((JᵀJ)⁻¹)ₖₖ with s² = r/(m − p) (m real residuals, p unknowns), at the
//! solution: the residual's size and the problem's conditioning. A ratio is *identified*
//! only if σ(ζ) ≤ [`IDENTIFIED_REL_SIGMA`]·ζ, ζ is off its bounds, and the relative residual
//! is at most [`RESIDUAL_LIMIT`] (data the model cannot explain — pure noise — identify
//! nothing). Otherwise [`FittedMode::warning`] says why; the number is kept for inspection
//! but must not be used as a result.

#![allow(non_snake_case)] // M, D, K, Φ, Λ are the mathematics' names.

mod freq;
mod qp;
#[cfg(test)]
mod tests;
mod time;

pub use freq::fit_frequency_response;
pub use time::fit_time_record;

use nalgebra::{DMatrix, DVector, SMatrix};
use thiserror::Error;

use crate::linear::{LinearError, SecondOrder, modal_analysis};
use crate::model::{FixedLinearModel, MechanicalModel};

/// A ratio counts as identified when its standard deviation is at most this fraction of it.
pub const IDENTIFIED_REL_SIGMA: f64 = 0.2;
/// Relative RMS residual above which the model is taken not to explain the data at all.
pub const RESIDUAL_LIMIT: f64 = 0.5;
/// The fewest data points accepted (per unknown, three complex points or six samples).
pub const MIN_POINTS_PER_UNKNOWN: usize = 3;
/// Largest number of data points (frequency points or samples) accepted.
pub const MAX_POINTS: usize = 2_000_000;

/// Why a fit could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// Sizes of the matrices or data disagree.
    #[error("{0}")]
    Dimension(String),
    /// A NaN or infinite entry in the model or the data.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// Too few data points for the unknowns.
    #[error("{found} data points for {unknowns} unknowns; at least {needed} are needed")]
    TooFewPoints {
        /// Data points given.
        found: usize,
        /// Unknown damping ratios.
        unknowns: usize,
        /// Data points needed.
        needed: usize,
    },
    /// Frequencies or times must increase strictly; frequencies must be positive.
    #[error("{0}")]
    BadGrid(String),
    /// The model has no flexible mode at all.
    #[error("the model has no flexible mode to fit")]
    NoFlexibleMode,
    /// No flexible mode lies inside the measured band.
    #[error(
        "no flexible mode lies inside the measured band {lo:.4} … {hi:.4} rad/s (modes at {modes})"
    )]
    NoModeInBand {
        /// Lowest measured frequency (rad/s).
        lo: f64,
        /// Highest measured frequency (rad/s).
        hi: f64,
        /// The model's flexible frequencies, listed.
        modes: String,
    },
    /// The model's linear algebra failed (mass not positive definite, …).
    #[error("linear model: {0}")]
    Linear(#[from] LinearError),
    /// A checked decomposition refused its input or broke down.
    #[error(transparent)]
    Decomposition(#[from] crate::linalg::DecompError),
    /// The matrix exponential of the time fit failed.
    #[error("time response: {0}")]
    Sim(#[from] crate::sim::SimError),
    /// The convex solver did not reach `Solved`.
    #[error("the convex solver (Clarabel) stopped with status {status} in {stage}")]
    Solver {
        /// Which step of the fit.
        stage: &'static str,
        /// The solver's status.
        status: String,
    },
    /// The model's response is singular at a data frequency (an undamped pole there).
    #[error("the model's response is singular at ω = {omega} rad/s")]
    Singular {
        /// The frequency (rad/s).
        omega: f64,
    },
}

/// One input/output pair of a linear model: M q̈ + D₀ q̇ + K q = b u, y = c_qᵀ q + c_vᵀ q̇,
/// D₀ without modal damping (module docs). Plain matrices, so a model loaded at run time
/// and one generated by `flexdyn::model!` supply it alike.
#[derive(Debug, Clone, PartialEq)]
pub struct FitModel {
    /// Mass matrix M.
    pub M: DMatrix<f64>,
    /// Damping D₀ without modal damping.
    pub D: DMatrix<f64>,
    /// Stiffness matrix K.
    pub K: DMatrix<f64>,
    /// Input column b.
    pub b: DVector<f64>,
    /// Output row on the coordinates.
    pub cq: DVector<f64>,
    /// Output row on the rates.
    pub cv: DVector<f64>,
}

impl FitModel {
    /// The pair (`input`, `output`) of a [`MechanicalModel`] linearised about rest. Its
    /// `damping()` must not contain modal damping: true of lumped and rigid chains; for
    /// continuous links use [`FitModel::from_fixed`] with the structural damping.
    pub fn from_mechanical(
        model: &dyn MechanicalModel,
        input: usize,
        output: usize,
    ) -> Result<Self, FitError> {
        let n = model.dof();
        let (ni, no) = (model.inputs().len(), model.outputs().len());
        if input >= ni || output >= no {
            return Err(FitError::Dimension(format!(
                "pair ({input}, {output}) of a model with {ni} inputs and {no} outputs"
            )));
        }
        let q0 = vec![0.0; n];
        Ok(FitModel {
            M: model.mass(&q0),
            D: model.damping(),
            K: model.stiffness() + model.gravity_stiffness(),
            b: model.input().column(input).into_owned(),
            cq: model.output_position().row(output).transpose(),
            cv: model.output_rate().row(output).transpose(),
        })
    }

    /// The pair (`input`, `output`) of a generated continuous link's `linear_model(&p)`,
    /// with `structural_damping` (its `structural_damping_matrix(&p)`, or the rotor
    /// friction) in place of the model's D, which includes modal damping.
    pub fn from_fixed<const N: usize, const NU: usize, const NY: usize>(
        lm: &FixedLinearModel<N, NU, NY>,
        structural_damping: &SMatrix<f64, N, N>,
        input: usize,
        output: usize,
    ) -> Result<Self, FitError> {
        if input >= NU || output >= NY {
            return Err(FitError::Dimension(format!(
                "pair ({input}, {output}) of a model with {NU} inputs and {NY} outputs"
            )));
        }
        let dy = |m: &SMatrix<f64, N, N>| DMatrix::from_column_slice(N, N, m.as_slice());
        Ok(FitModel {
            M: dy(&lm.M),
            D: dy(structural_damping),
            K: dy(&lm.K),
            b: DVector::from_iterator(N, lm.B.column(input).iter().copied()),
            cq: DVector::from_iterator(N, lm.Cq.row(output).iter().copied()),
            cv: DVector::from_iterator(N, lm.Cv.row(output).iter().copied()),
        })
    }
}

/// A measured frequency response: Hᵢ = output/input at ωᵢ (rad/s, increasing, > 0).
#[derive(Debug, Clone, PartialEq)]
pub struct FrequencyData {
    /// The frequencies ωᵢ (rad/s).
    pub omega: Vec<f64>,
    /// The measured responses Hᵢ.
    pub h: Vec<nalgebra::Complex<f64>>,
}

/// A measured time record sampled every `dt` from t = 0: input u and output y.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeData {
    /// Sample interval (s).
    pub dt: f64,
    /// The input at each sample.
    pub u: Vec<f64>,
    /// The output at each sample.
    pub y: Vec<f64>,
}

/// Settings of a fit; defaults in brackets.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// Ratios of the flexible modes, lowest first, the last repeated (as `modal_damping`):
    /// kept for the modes that are not fitted, and the starting point of the others
    /// (a value below 1e-3 starts at 0.02 instead). Default: empty (0).
    pub prior: Vec<f64>,
    /// Also fit each fitted mode's frequency, within ±[`FitOptions::frequency_range`]. Default: false.
    pub refine_frequencies: bool,
    /// Relative range of a refined frequency around the model's. Default: 0.2.
    pub frequency_range: f64,
    /// Largest number of Gauss–Newton steps. Default: 60.
    pub max_iterations: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            prior: Vec::new(),
            refine_frequencies: false,
            frequency_range: 0.2,
            max_iterations: 60,
        }
    }
}

/// One flexible mode of the model in a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FittedMode {
    /// 1-based index among the flexible modes, lowest frequency first.
    pub index: usize,
    /// Undamped natural frequency of the model (rad/s).
    pub model_frequency: f64,
    /// The frequency used: the model's, or the refined one.
    pub frequency: f64,
    /// The ratio: fitted, or the prior when not fitted.
    pub ratio: f64,
    /// Standard deviation of the fitted ratio (NaN when not fitted).
    pub sigma: f64,
    /// Standard deviation of the refined frequency (NaN when not refined).
    pub frequency_sigma: f64,
    /// Inside the measured band, and so fitted.
    pub fitted: bool,
    /// Fitted and identified (module docs): the ratio may be used.
    pub identified: bool,
    /// Why not identified, or why not fitted; `None` for an identified mode.
    pub warning: Option<String>,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// Every flexible mode of the model, lowest first.
    pub modes: Vec<FittedMode>,
    /// Relative RMS residual: √(r / Σ weights) (module docs), e.g. 0.01 for 1 % misfit.
    pub residual: f64,
    /// Relative RMS residual of the starting point.
    pub initial_residual: f64,
    /// Gauss–Newton steps taken.
    pub iterations: usize,
    /// The fitted model's response at the data's frequencies (frequency fits; empty
    /// otherwise), for plots.
    pub fitted_response: Vec<nalgebra::Complex<f64>>,
    /// The fitted model's output at the data's samples (time fits; empty otherwise).
    pub fitted_output: Vec<f64>,
}

impl Fit {
    /// The ratio of every flexible mode, lowest first (fitted or prior): what
    /// `modal_damping` should hold. Unidentified fitted modes give their prior.
    pub fn ratios(&self, prior: &[f64]) -> Vec<f64> {
        self.modes
            .iter()
            .map(|m| {
                if m.identified {
                    m.ratio
                } else {
                    prior_ratio(prior, m.index - 1)
                }
            })
            .collect()
    }
}

pub(crate) fn prior_ratio(prior: &[f64], k: usize) -> f64 {
    prior.get(k).or(prior.last()).copied().unwrap_or(0.0)
}

/// The model in its modal coordinates (module docs).
#[derive(Debug, Clone)]
pub(crate) struct Modal {
    /// ω of every mode, rigid first (0).
    pub omega: Vec<f64>,
    pub rigid: usize,
    /// β = Φᵀb, γ_q = Φᵀc_q, γ_v = Φᵀc_v.
    pub beta: Vec<f64>,
    pub gq: Vec<f64>,
    pub gv: Vec<f64>,
    /// D̃₀ = U diag(σ) Uᵀ: columns of U, and σ.
    pub u: DMatrix<f64>,
    pub sigma: Vec<f64>,
    /// diag(D̃₀).
    pub d0: Vec<f64>,
    /// D̃₀ itself.
    pub d0m: DMatrix<f64>,
}

/// Relative size below which an eigenvalue of D̃₀ is dropped from its factorisation.
const DAMPING_RANK_TOL: f64 = 1e-13;

impl Modal {
    pub fn new(m: &FitModel) -> Result<Self, FitError> {
        let n = m.M.nrows();
        for (name, v) in [("b", &m.b), ("c_q", &m.cq), ("c_v", &m.cv)] {
            if v.len() != n {
                return Err(FitError::Dimension(format!(
                    "{name} has {} entries, expected {n}",
                    v.len()
                )));
            }
        }
        let sys = SecondOrder::new(
            m.M.clone(),
            m.D.clone(),
            m.K.clone(),
            DMatrix::from_column_slice(n, 1, m.b.as_slice()),
            DMatrix::from_row_slice(1, n, m.cq.as_slice()),
            DMatrix::from_row_slice(1, n, m.cv.as_slice()),
        )?;
        let modal = modal_analysis(&sys)?;
        let phi = &modal.shapes;
        let d0 = phi.transpose() * sys.d() * phi;
        let d0 = (&d0 + d0.transpose()) * 0.5;
        let eig = crate::linalg::symmetric_eigen("modal damping ΦᵀDΦ", d0.clone())?;
        let top = eig.eigenvalues.amax();
        let keep: Vec<usize> = (0..n)
            .filter(|&i| eig.eigenvalues[i].abs() > DAMPING_RANK_TOL * top && top > 0.0)
            .collect();
        let u = DMatrix::from_fn(n, keep.len(), |i, j| eig.eigenvectors[(i, keep[j])]);
        let sigma = keep.iter().map(|&i| eig.eigenvalues[i]).collect();
        let vec = |v: DVector<f64>| v.iter().copied().collect::<Vec<f64>>();
        Ok(Modal {
            omega: modal.frequencies.iter().copied().collect(),
            rigid: modal.rigid_modes,
            beta: vec(phi.transpose() * &m.b),
            gq: vec(phi.transpose() * &m.cq),
            gv: vec(phi.transpose() * &m.cv),
            u,
            sigma,
            d0: (0..n).map(|i| d0[(i, i)]).collect(),
            d0m: d0,
        })
    }

    pub fn dof(&self) -> usize {
        self.omega.len()
    }

    pub fn flexible(&self) -> usize {
        self.dof() - self.rigid
    }
}

/// The unknowns: which modes are fitted, and the current (ζ, ω) of every mode.
#[derive(Debug, Clone)]
pub(crate) struct Params {
    /// Modal indices (into `Modal::omega`) of the fitted modes.
    pub fitted: Vec<usize>,
    pub refine: bool,
    /// ζ and ω of every mode (rigid: 0, 0).
    pub zeta: Vec<f64>,
    pub omega: Vec<f64>,
}

impl Params {
    pub fn count(&self) -> usize {
        self.fitted.len() * if self.refine { 2 } else { 1 }
    }
    /// θ = [ζ of the fitted modes, then their ω when refined].
    pub fn theta(&self) -> Vec<f64> {
        let mut t: Vec<f64> = self.fitted.iter().map(|&k| self.zeta[k]).collect();
        if self.refine {
            t.extend(self.fitted.iter().map(|&k| self.omega[k]));
        }
        t
    }
    pub fn set_theta(&mut self, t: &[f64]) {
        let nf = self.fitted.len();
        for (j, &k) in self.fitted.iter().enumerate() {
            self.zeta[k] = t[j];
            if self.refine {
                self.omega[k] = t[nf + j];
            }
        }
    }
}

/// Set up the fit: modes in the band `[lo, hi]` are fitted.
pub(crate) fn setup(
    modal: &Modal,
    opts: &FitOptions,
    lo: f64,
    hi: f64,
) -> Result<(Params, Vec<FittedMode>), FitError> {
    if modal.flexible() == 0 {
        return Err(FitError::NoFlexibleMode);
    }
    let n = modal.dof();
    let mut zeta = vec![0.0; n];
    let mut fitted = Vec::new();
    let mut modes = Vec::new();
    for k in modal.rigid..n {
        let j = k - modal.rigid;
        let w = modal.omega[k];
        let prior = prior_ratio(&opts.prior, j);
        let inside = w >= lo && w <= hi;
        zeta[k] = if inside && prior < 1e-3 { 0.02 } else { prior };
        if inside {
            fitted.push(k);
        }
        modes.push(FittedMode {
            index: j + 1,
            model_frequency: w,
            frequency: w,
            ratio: prior,
            sigma: f64::NAN,
            frequency_sigma: f64::NAN,
            fitted: inside,
            identified: false,
            warning: (!inside).then(|| {
                format!(
                    "mode {} ({w:.4} rad/s) lies outside the measured band {lo:.4} … {hi:.4} rad/s: \
                     not fitted, its ratio stays {prior}",
                    j + 1
                )
            }),
        });
    }
    if fitted.is_empty() {
        let list: Vec<String> = modal.omega[modal.rigid..]
            .iter()
            .map(|w| format!("{w:.4}"))
            .collect();
        return Err(FitError::NoModeInBand {
            lo,
            hi,
            modes: list.join(", "),
        });
    }
    Ok((
        Params {
            fitted,
            refine: opts.refine_frequencies,
            zeta,
            omega: modal.omega.clone(),
        },
        modes,
    ))
}

/// Bounds of θ: 0 ≤ ζ ≤ 1, ω within the relative range of the model's.
pub(crate) fn bounds(modal: &Modal, p: &Params, range: f64) -> (Vec<f64>, Vec<f64>) {
    let mut lb = vec![0.0; p.fitted.len()];
    let mut ub = vec![1.0; p.fitted.len()];
    if p.refine {
        for &k in &p.fitted {
            lb.push(modal.omega[k] * (1.0 - range));
            ub.push(modal.omega[k] * (1.0 + range));
        }
    }
    (lb, ub)
}

/// A residual function for Gauss–Newton: the real residuals e(θ) and, when asked, J = ∂e/∂θ
/// (rows of e, one column per unknown).
pub(crate) trait Residual {
    fn eval(&mut self, p: &Params, jac: bool)
    -> Result<(Vec<f64>, Option<DMatrix<f64>>), FitError>;
}

fn cost(e: &[f64]) -> f64 {
    e.iter().map(|x| x * x).sum()
}

/// Gauss–Newton with a Levenberg–Marquardt term; each step a bounded convex QP (Clarabel).
/// Returns the steps taken and the Jacobian at the solution.
pub(crate) fn gauss_newton(
    res: &mut dyn Residual,
    p: &mut Params,
    lb: &[f64],
    ub: &[f64],
    max_iter: usize,
) -> Result<(usize, Vec<f64>, DMatrix<f64>), FitError> {
    let (mut e, j) = res.eval(p, true)?;
    let mut j = j.ok_or(FitError::Dimension("no Jacobian".into()))?;
    let mut c = cost(&e);
    let mut mu = 1e-3;
    let mut steps = 0;
    for _ in 0..max_iter {
        let jtj = j.transpose() * &j;
        let jte = j.transpose() * DVector::from_column_slice(&e);
        let theta = p.theta();
        let np = theta.len();
        let mut improved = false;
        for _ in 0..12 {
            let mut P = jtj.clone();
            for i in 0..np {
                P[(i, i)] += mu * jtj[(i, i)].max(f64::MIN_POSITIVE);
            }
            let lo: Vec<f64> = (0..np).map(|i| lb[i] - theta[i]).collect();
            let hi: Vec<f64> = (0..np).map(|i| ub[i] - theta[i]).collect();
            let delta = qp::bounded_quadratic(&P, jte.as_slice(), &lo, &hi, "a Gauss–Newton step")?;
            let trial: Vec<f64> = (0..np)
                .map(|i| (theta[i] + delta[i]).clamp(lb[i], ub[i]))
                .collect();
            let mut q = p.clone();
            q.set_theta(&trial);
            let (e2, _) = res.eval(&q, false)?;
            let c2 = cost(&e2);
            if c2.is_finite() && c2 < c {
                let gain = (c - c2) / c.max(f64::MIN_POSITIVE);
                *p = q;
                let (e3, j3) = res.eval(p, true)?;
                e = e3;
                j = j3.ok_or(FitError::Dimension("no Jacobian".into()))?;
                c = c2;
                mu = (mu * 0.3).max(1e-9);
                improved = gain > 1e-12;
                steps += 1;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Ok((steps, e, j))
}

/// σ of each unknown from the residual and J at the solution (module docs); NaN where JᵀJ is
/// singular.
pub(crate) fn uncertainties(e: &[f64], j: &DMatrix<f64>) -> Vec<f64> {
    let (m, np) = (e.len(), j.ncols());
    let s2 = cost(e) / (m.saturating_sub(np).max(1)) as f64;
    let jtj = j.transpose() * j;
    // Scaled to unit diagonal before inverting: the columns of ζ and ω differ by 10⁴.
    let d: Vec<f64> = (0..np).map(|i| jtj[(i, i)].sqrt()).collect();
    if d.iter().any(|x| !(x.is_finite() && *x > 0.0)) {
        return vec![f64::NAN; np];
    }
    let scaled = DMatrix::from_fn(np, np, |a, b| jtj[(a, b)] / (d[a] * d[b]));
    match crate::linalg::inverse("scaled normal matrix JᵀJ", scaled) {
        Ok(inv) => (0..np)
            .map(|i| {
                let v = inv[(i, i)];
                if v > 0.0 {
                    (s2 * v).sqrt() / d[i]
                } else {
                    f64::NAN
                }
            })
            .collect(),
        Err(_) => vec![f64::NAN; np],
    }
}

/// Fill the fitted modes' ratios, uncertainties and verdicts.
pub(crate) fn conclude(
    modes: &mut [FittedMode],
    modal: &Modal,
    p: &Params,
    sigma: &[f64],
    residual: f64,
) {
    let nf = p.fitted.len();
    for (j, &k) in p.fitted.iter().enumerate() {
        let m = &mut modes[k - modal.rigid];
        m.ratio = p.zeta[k];
        m.frequency = p.omega[k];
        m.sigma = sigma[j];
        if p.refine {
            m.frequency_sigma = sigma[nf + j];
        }
        let (z, s) = (m.ratio, m.sigma);
        let why = if residual > RESIDUAL_LIMIT {
            Some(format!(
                "the model does not explain the data (relative residual {residual:.3} > {RESIDUAL_LIMIT})"
            ))
        } else if z >= 0.999 {
            Some("the fit ran to the bound ζ = 1".to_string())
        } else if z <= 1e-6 {
            Some("the fit ran to the bound ζ = 0".to_string())
        } else if !(s.is_finite() && s <= IDENTIFIED_REL_SIGMA * z) {
            Some(format!(
                "its uncertainty ±{s:.2e} exceeds {:.0} % of the estimate",
                IDENTIFIED_REL_SIGMA * 100.0
            ))
        } else {
            None
        };
        m.identified = why.is_none();
        m.warning = why.map(|w| {
            format!(
                "mode {} ({:.4} rad/s): the data do not identify its damping ratio: {w}; \
                 estimate {z:.4} ± {s:.2e} not used",
                m.index, m.frequency
            )
        });
    }
}

/// Shortest decimal with `digits` significant digits, for reports and written files.
pub fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let mag = x.abs().log10().floor() as i32;
    let decimals = (digits as i32 - 1 - mag).max(0) as usize;
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}
