//! Wiring stage: resolved model → symbolic derivation → numeric linear model at the file's
//! parameter values, ready for the runtime's analysis.

use flexdyn_dsl::derive::{self, Linear};
use flexdyn_dsl::model::{Discretization, Model};
use flexdyn_dsl::sym::{Env, Expr};
use nalgebra::DMatrix;

/// The library's error type under its older name (kept for the pipeline's callers).
pub use crate::error::Error as Failure;

/// The linearised model at the parameter values: M q̈ + D q̇ + K q = B u, y = Cq q + Cv q̇.
#[derive(Clone, Debug)]
pub struct NumericModel {
    /// Coordinate names, in the order of q.
    pub coords: Vec<String>,
    /// Input names (columns of B).
    pub inputs: Vec<String>,
    /// Output names (rows of Cq, Cv).
    pub outputs: Vec<String>,
    /// Mass matrix M.
    pub m: DMatrix<f64>,
    /// Damping matrix D (modal damping included).
    pub d: DMatrix<f64>,
    /// Stiffness matrix K.
    pub k: DMatrix<f64>,
    /// Input matrix B.
    pub b: DMatrix<f64>,
    /// Output matrix of positions Cq.
    pub cq: DMatrix<f64>,
    /// Output matrix of rates Cv.
    pub cv: DMatrix<f64>,
}

/// The modes of K φ = ω² M φ (M symmetric positive definite, K symmetric): ω² ascending is
/// not promised; the eigenvalues λ and mass-normalised modes Φ (ΦᵀMΦ = I) as columns, by
/// Cholesky M = LLᵀ and the symmetric eigenproblem of L⁻¹KL⁻ᵀ. Eigenvalue signs are those of
/// K (Sylvester), and their sizes are frequencies², which a threshold can be relative to.
pub(crate) fn mass_normalised_modes(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<(nalgebra::DVector<f64>, DMatrix<f64>), Failure> {
    use flexdyn_runtime::linalg;
    let numeric = |e: linalg::DecompError| Failure::Numeric(e.to_string());
    let l = linalg::cholesky("the mass matrix", m.clone())
        .map_err(numeric)?
        .l();
    let li = linalg::inverse("the mass matrix's Cholesky factor", l).map_err(numeric)?;
    let a = &li * k * li.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let eig = linalg::symmetric_eigen("K in the mass metric", a).map_err(numeric)?;
    let phi = li.transpose() * &eig.eigenvectors;
    Ok((eig.eigenvalues, phi))
}

/// The method label of a model: its flexible links' labels in the file's order, one per link when
/// they differ (`lumped:3 + lumped:2`), once when they agree, `rigid` if there are none.
pub fn method_label(model: &Model) -> String {
    let labels: Vec<String> = model
        .links
        .iter()
        .filter(|l| l.method != Discretization::Rigid)
        .map(|l| l.method.label())
        .collect();
    match labels.first() {
        None => "rigid".to_string(),
        Some(first) if labels.iter().all(|l| l == first) => first.clone(),
        Some(_) => labels.join(" + "),
    }
}

/// Evaluate a matrix of symbolic entries at parameter values; a non-finite entry is a numerical failure that names it.
pub fn eval_matrix(
    e: &[Vec<Expr>],
    params: &[f64],
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, Failure> {
    let env = Env {
        params,
        q: &[],
        qd: &[],
        t: 0.0,
    };
    let mut m = DMatrix::zeros(rows, cols);
    for (i, row) in e.iter().enumerate() {
        for (j, x) in row.iter().enumerate() {
            let v = x.eval(&env);
            if !v.is_finite() {
                return Err(Failure::Numeric(format!(
                    "matrix entry ({}, {}) is not finite at the file's parameter values",
                    i + 1,
                    j + 1
                )));
            }
            m[(i, j)] = v;
        }
    }
    Ok(m)
}

/// Evaluate a symbolic linearisation at the model's parameter values.
pub fn numeric(model: &Model, coords: Vec<String>, lin: &Linear) -> Result<NumericModel, Failure> {
    let p = model.param_values();
    if let Some(bad) = model.params.iter().find(|p| !p.value.is_finite()) {
        return Err(Failure::Numeric(format!(
            "parameter `{}` is not finite",
            bad.name
        )));
    }
    let n = coords.len();
    let (ni, no) = (model.inputs.len(), model.outputs.len());
    Ok(NumericModel {
        inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
        outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
        m: eval_matrix(&lin.mass, &p, n, n)?,
        d: eval_matrix(&lin.damping, &p, n, n)?,
        k: eval_matrix(&lin.stiffness, &p, n, n)?,
        b: eval_matrix(&lin.input, &p, n, ni)?,
        cq: eval_matrix(&lin.cq, &p, no, n)?,
        cv: eval_matrix(&lin.cv, &p, no, n)?,
        coords,
    })
}

fn modal(e: flexdyn_runtime::modal::ModalError) -> Failure {
    Failure::Numeric(e.to_string())
}

/// Derive and linearise a model about rest, and evaluate it. Lumped and rigid chains go
/// through the symbolic Lagrangian derivation; `ritz` and `elements` links through the
/// symbolic mass and stiffness integrals; `modes(N)` through the exact eigenfunctions at the
/// file's values. Modal damping ratios are applied in the modal basis.
pub fn linear_model(model: &Model) -> Result<NumericModel, Failure> {
    use flexdyn_dsl::continuous;
    if crate::chain::applies(model) {
        if model.gravity_value() != 0.0 {
            return Err(not_an_equilibrium());
        }
        return crate::chain::linear_model(model, None);
    }
    let method = model
        .links
        .iter()
        .map(|l| &l.method)
        .find(|m| !matches!(m, Discretization::Rigid | Discretization::Lumped { .. }));
    if method.is_some() && model.gravity_value() != 0.0 {
        // A horizontal link under gravity is not at rest (the same rule as for lumped chains).
        return Err(not_an_equilibrium());
    }
    match method {
        None => lumped_model(model),
        Some(Discretization::Modes(n)) => {
            let bv = continuous::beam_values(model)?;
            let am = flexdyn_runtime::modal::assumed_modes(
                &flexdyn_runtime::modal::BeamParams {
                    ir: bv.ir,
                    cr: bv.cr,
                    rho: bv.rho,
                    l: bv.length,
                    ei: bv.ei,
                    mc: bv.mc,
                    jc: bv.jc,
                    gear: bv.gear,
                },
                *n,
            )
            .map_err(modal)?;
            use flexdyn_runtime::modal::ModalOutput;
            let outputs: Vec<(ModalOutput, bool)> = bv
                .outputs
                .iter()
                .map(|(s, rate)| {
                    let o = match s {
                        continuous::BeamSignal::RotorAngle => ModalOutput::RotorAngle,
                        continuous::BeamSignal::TipPosition => ModalOutput::TipPosition,
                        continuous::BeamSignal::TipSlope => ModalOutput::TipSlope,
                    };
                    (o, *rate)
                })
                .collect();
            let (cq, cv) = am.output_matrices(&outputs);
            let d = flexdyn_runtime::modal::modal_damping(
                &am.mass,
                &am.stiffness,
                &am.damping,
                &bv.modal_damping,
            )
            .map_err(modal)?;
            let mut coords = vec![format!("{}.rigid", bv.link)];
            coords.extend((1..=*n).map(|k| format!("{}.mode{k}", bv.link)));
            Ok(NumericModel {
                coords,
                inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
                outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
                m: am.mass,
                d,
                k: am.stiffness,
                b: am.input,
                cq,
                cv,
            })
        }
        Some(_) => {
            let c = continuous::linear_continuous(model)?;
            let mut nm = numeric(model, c.coords.clone(), &c.linear)?;
            nm.d = flexdyn_runtime::modal::modal_damping(&nm.m, &nm.k, &nm.d, &c.modal_damping)
                .map_err(modal)?;
            Ok(nm)
        }
    }
}

fn not_an_equilibrium() -> Failure {
    Failure::Numeric(
        "with gravity, q = 0 is not an equilibrium (the arm is horizontal and gravity pulls it \
         down); linear analysis about rest needs an equilibrium"
            .into(),
    )
}

fn lumped_model(model: &Model) -> Result<NumericModel, Failure> {
    let d = derive::derive(model)?;
    if !d.gravity_potential.is_zero() {
        let p = model.param_values();
        let g0 = eval_matrix(&[d.gravity_at_rest()], &p, 1, d.dof())?;
        if g0.iter().any(|x| x.abs() > 1e-12) {
            return Err(not_an_equilibrium());
        }
    }
    let lin = d.linearize();
    numeric(model, d.coords.clone(), &lin)
}
