//! Wiring stage: resolved model → symbolic derivation → numeric linear model at the file's
//! parameter values, ready for the runtime's analysis.

use flexdyn_dsl::derive::{self, Linear};
use flexdyn_dsl::model::{Discretization, Model};
use flexdyn_dsl::sym::{Env, Expr};
use flexdyn_dsl::{Diagnostic, Diagnostics};
use nalgebra::DMatrix;
use std::fmt;

/// A failure of the pipeline: either the model is invalid for what was asked (exit 2, with
/// a located diagnostic) or the numerics failed (exit 1, said plainly).
#[derive(Debug)]
pub enum Failure {
    Model(Diagnostics),
    Numeric(String),
    /// An output file or folder that cannot be written: the user's argument (exit 2).
    Io(String),
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Model(d) => write!(f, "{} model error(s)", d.len()),
            Failure::Numeric(s) | Failure::Io(s) => f.write_str(s),
        }
    }
}

impl From<Diagnostic> for Failure {
    fn from(d: Diagnostic) -> Self {
        Failure::Model(Diagnostics(vec![d]))
    }
}

impl From<flexdyn_runtime::linear::LinearError> for Failure {
    fn from(e: flexdyn_runtime::linear::LinearError) -> Self {
        Failure::Numeric(e.to_string())
    }
}

/// The linearised model at the parameter values: M q̈ + D q̇ + K q = B u, y = Cq q + Cv q̇.
#[derive(Clone, Debug)]
pub struct NumericModel {
    pub coords: Vec<String>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
    pub m: DMatrix<f64>,
    pub d: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub cq: DMatrix<f64>,
    pub cv: DMatrix<f64>,
}

/// Parse a `--method` value: `lumped:N`, `modes:N`, `ritz:D`, `elements:N` (`exact` is
/// handled by the caller). The same bounds as in the file apply.
pub fn parse_method(s: &str) -> Result<Discretization, String> {
    use flexdyn_dsl::check::limits;
    let (name, n) = s
        .split_once(':')
        .ok_or_else(|| format!("`{s}`: expected lumped:N, modes:N, ritz:D, elements:N or exact"))?;
    let n: usize = n
        .parse()
        .map_err(|_| format!("`{s}`: `{n}` is not a whole number"))?;
    let bound = |min: usize, max: usize, what: &str| {
        if (min..=max).contains(&n) {
            Ok(n)
        } else {
            Err(format!("`{s}`: {what} must be between {min} and {max}"))
        }
    };
    Ok(match name {
        "lumped" => Discretization::Lumped {
            joints: bound(1, limits::MAX_JOINTS, "the number of joints")?,
            layout: flexdyn_dsl::model::Layout::Midpoints,
            positions: Vec::new(),
            stiffness: flexdyn_dsl::model::StiffnessRule::Seed,
            rotary_inertia: false,
        },
        "modes" => Discretization::Modes(bound(1, limits::MAX_MODES, "the number of modes")?),
        // The basis on the geometric conditions only; the file's `moment_free_tip = true`
        // has no command-line spelling.
        "ritz" => Discretization::RitzDegree {
            degree: bound(2, limits::MAX_RITZ_DEGREE, "the degree")?,
            moment_free_tip: false,
        },
        "elements" => {
            Discretization::Elements(bound(1, limits::MAX_ELEMENTS, "the number of elements")?)
        }
        "exact" => {
            return Err(format!(
                "`{s}`: the exact solution takes no order; write `--method exact --modes K`"
            ));
        }
        _ => {
            return Err(format!(
                "`{s}`: unknown method `{name}`; expected lumped, modes, ritz, elements or exact"
            ));
        }
    })
}

/// The method label of a model: that of its first flexible link (`rigid` if none).
pub fn method_label(model: &Model) -> String {
    model
        .links
        .iter()
        .find(|l| l.method != Discretization::Rigid)
        .map_or_else(|| "rigid".to_string(), |l| l.method.label())
}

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
