//! Simulation stage of the library: resolved model + experiment → evaluated inputs, linear
//! or nonlinear mechanics → the runtime's simulator → a [`Run`] of sampled outputs.
//!
//! Mode. `linear` integrates the linearisation about rest exactly (runtime
//! [`flexdyn_runtime::sim::linear`]); `nonlinear` integrates the full equations
//! `M(q) q̈ + h(q, q̇) + D q̇ + K q + ∂V_g/∂q = B u` with Coulomb friction and stiction on the
//! rotors (runtime [`flexdyn_runtime::sim::nonlinear`]). Without `--linear`/`--nonlinear`
//! the run is linear when the model is: no actuator has `coulomb`, there is no `gravity`,
//! and the chain has a single actuator (its only nonlinearity is then the kinematics of the
//! small elastic angles, which the seed linearises too); otherwise nonlinear.
//!
//! Initial values (`initial PATH = v` in the experiment) are imposed through the
//! linearisation at rest (exact for angles, slopes and deflections, which are linear in q;
//! first order for tip positions): unspecified actuator angles (rates) are 0 — the motors
//! hold their position — and among the states meeting the values the one of least
//! strain energy ½qᵀKq (least ½q̇ᵀKq̇ for rates: a rigid spin, if it can) is taken, the
//! static deflection shape.

use flexdyn_dsl::ast::Span;
use flexdyn_dsl::derive::{self, Derived};
use flexdyn_dsl::eval::{InputLaws, TimeFn};
use flexdyn_dsl::model::{Experiment, Input, Model, Output, Signal};
use flexdyn_dsl::sym::{Env, Expr, Program, compile};
use flexdyn_dsl::{Diagnostic, Diagnostics};
use flexdyn_runtime::linear::SecondOrder;
use flexdyn_runtime::model::{MechanicalModel, linearize};
use flexdyn_runtime::sim::adapter::{LinearMechanics, ModelMechanics};
use flexdyn_runtime::sim::experiment::{Experiment as GeneratedExperiment, Laws};
use flexdyn_runtime::sim::{
    self, Grid, Record,
    linear::{LinearOptions, LinearSim},
    nonlinear::{Dry, Mechanics, NonlinearOptions},
};
use nalgebra::{DMatrix, DVector};

use crate::pipeline::{self, Failure};

/// Which equations to integrate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// The linearisation about rest, propagated exactly.
    Linear,
    /// The full equations, with dry friction.
    Nonlinear,
}

impl Mode {
    /// `linear` or `nonlinear`.
    pub fn label(self) -> &'static str {
        match self {
            Mode::Linear => "linear",
            Mode::Nonlinear => "nonlinear",
        }
    }
}

/// What to run.
#[derive(Clone, Debug, Default)]
pub struct Settings {
    /// Experiment name (default: the first of the file).
    pub experiment: Option<String>,
    /// Forced mode (default: see the module docs).
    pub mode: Option<Mode>,
    /// Nonlinear integrator tolerances (default
    /// [`flexdyn_runtime::sim::nonlinear::NONLINEAR_TOLERANCES`]).
    pub tolerances: Option<sim::ode::Tolerances>,
    /// Start from the static equilibrium at this pose (`--at`): the run begins at q*
    /// (plus the experiment's `initial` deviations), the experiment's inputs are added to
    /// the holding torques, and a linear run is about q* (its outputs and inputs are
    /// reported as totals, y* + δy and u* + δu).
    pub at: Option<crate::pose::Pose>,
}

/// A finished run.
#[derive(Clone, Debug)]
pub struct Run {
    /// The model's name.
    pub model: String,
    /// The experiment run.
    pub experiment: String,
    /// Which equations were integrated.
    pub mode: Mode,
    /// The method label of the model.
    pub method: String,
    /// Output names, in the order of the record's `y`.
    pub outputs: Vec<String>,
    /// Input names, in the order of the record's `u`.
    pub inputs: Vec<String>,
    /// For each output: the output-side dry-friction level n·a_s when the output is the
    /// reducer torque of an actuator with `coulomb` (drawn on its plot).
    pub friction_levels: Vec<Option<f64>>,
    /// Remarks for the user (dropped friction in a linear run, …).
    pub notes: Vec<String>,
    /// The samples.
    pub record: Record,
}

/// The experiment's input laws, compiled: functions of time, or feedback laws of the
/// outputs (and of other inputs), evaluated continuously.
#[derive(Clone, Debug)]
pub struct ExperimentInputs(InputLaws);

impl ExperimentInputs {
    /// Compile an experiment's input laws at the model's parameter values.
    pub fn new(model: &Model, e: &Experiment) -> Result<Self, Failure> {
        InputLaws::compile(model, e)
            .map(ExperimentInputs)
            .map_err(|err| {
                let span = e.inputs.first().map_or(e.span, |x| x.span);
                Failure::from(Diagnostic::error(span, err.to_string(), "here"))
            })
    }

    /// The compiled laws.
    pub fn laws(&self) -> &InputLaws {
        &self.0
    }
}

impl sim::Inputs for ExperimentInputs {
    fn count(&self) -> usize {
        self.0.count()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        self.0.eval(t, &[], out);
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        self.0.switches(t0, t1)
    }
    fn constant_near(&self, t: f64) -> bool {
        self.0.constant_near(t)
    }
    fn pole_free(&self) -> bool {
        self.0.pole_free()
    }
    fn reads_outputs(&self) -> bool {
        self.0.reads_outputs()
    }
    fn eval_closed(&self, t: f64, y: &[f64], out: &mut [f64]) {
        self.0.eval(t, y, out);
    }
}

/// Where and how a nonlinear run starts: the experiment's initial state, moved to the held
/// pose's q* when there is one.
struct Start<'a> {
    model: &'a Model,
    exp: &'a Experiment,
    held: Option<&'a crate::pose::OperatingPoint>,
    options: NonlinearOptions,
}

impl Start<'_> {
    /// Run `mech` with dry friction `dry`; `m0`, `k0` (M and K at rest) shape the initial
    /// deflections.
    #[allow(clippy::too_many_arguments)]
    fn integrate<M: Mechanics>(
        &self,
        mech: &M,
        dry: &[Dry],
        m0: &DMatrix<f64>,
        k0: &DMatrix<f64>,
        inputs: &dyn sim::Inputs,
        grid: Grid,
        progress: sim::Progress<'_>,
        observe: Option<sim::Observer<'_>>,
    ) -> Result<Record, Failure> {
        let (mut q0, qd0) = initial_state(self.model, self.exp, m0, k0)?;
        if let Some(op) = self.held {
            for (q, s) in q0.iter_mut().zip(&op.q) {
                *q += s;
            }
        }
        sim::nonlinear::run(
            mech,
            dry,
            inputs,
            &q0,
            &qd0,
            grid,
            self.options,
            progress,
            observe,
        )
        .map_err(named(self.model))
    }
}

/// Inputs plus constant holding torques: an experiment run from a held pose.
struct Held<'a> {
    inner: &'a dyn sim::Inputs,
    add: &'a [f64],
}

impl sim::Inputs for Held<'_> {
    fn count(&self) -> usize {
        self.inner.count()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        self.inner.eval(t, out);
        out.iter_mut().zip(self.add).for_each(|(u, a)| *u += a);
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        self.inner.switches(t0, t1)
    }
    fn constant_near(&self, t: f64) -> bool {
        self.inner.constant_near(t)
    }
    fn pole_free(&self) -> bool {
        self.inner.pole_free()
    }
    fn reads_outputs(&self) -> bool {
        self.inner.reads_outputs()
    }
    fn eval_closed(&self, t: f64, y: &[f64], out: &mut [f64]) {
        self.inner.eval_closed(t, y, out);
        out.iter_mut().zip(self.add).for_each(|(u, a)| *u += a);
    }
}

/// The open-loop part u₀(t) of an affine feedback law, as inputs of the exact propagator.
struct OpenLoop(Vec<TimeFn>);

impl sim::Inputs for OpenLoop {
    fn count(&self) -> usize {
        self.0.len()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        for (o, f) in out.iter_mut().zip(&self.0) {
            *o = f.eval(t);
        }
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        let mut all: Vec<f64> = self.0.iter().flat_map(|f| f.switches(t0, t1)).collect();
        all.sort_by(f64::total_cmp);
        all.dedup();
        all
    }
    fn constant_near(&self, t: f64) -> bool {
        self.0.iter().all(|f| f.constant_near(t))
    }
    fn pole_free(&self) -> bool {
        self.0.iter().all(TimeFn::pole_free)
    }
}

/// The nonlinear integrator's settings with the caller's tolerances (default
/// [`NONLINEAR_TOLERANCES`](flexdyn_runtime::sim::nonlinear::NONLINEAR_TOLERANCES)).
fn nonlinear_options(tolerances: Option<sim::ode::Tolerances>) -> NonlinearOptions {
    let mut options = NonlinearOptions::default();
    if let Some(t) = tolerances {
        options.tol = t;
    }
    options
}

/// The default mode of a model (module docs).
pub fn default_mode(model: &Model) -> Mode {
    if model.linear_by_default() {
        Mode::Linear
    } else {
        Mode::Nonlinear
    }
}

/// A simulation failure with the model's input names where the runtime knows only indices
/// ("input `torque`", not "input 0").
fn named(model: &Model) -> impl Fn(sim::SimError) -> Failure + '_ {
    move |e| {
        let name = |j: usize| {
            model
                .inputs
                .get(j)
                .map_or_else(|| format!("{j}"), |i| format!("`{}`", i.name))
        };
        match e {
            sim::SimError::InputPole { input, time } => Failure::Numeric(format!(
                "simulation failed: input {} is not finite near t = {time} s (a pole or a \
                 value out of range)",
                name(input)
            )),
            sim::SimError::NonFiniteInput { input, time } => Failure::Numeric(format!(
                "simulation failed: input {} is not finite at t = {time} s",
                name(input)
            )),
            other => Failure::from(other),
        }
    }
}

/// Run an experiment of a model.
pub fn run(
    model: &Model,
    settings: &Settings,
    progress: sim::Progress<'_>,
    observe: Option<sim::Observer<'_>>,
) -> Result<Run, Failure> {
    let exp = match &settings.experiment {
        Some(name) => model.experiment(name).ok_or_else(|| {
            let known: Vec<&str> = model.experiments.iter().map(|e| e.name.as_str()).collect();
            Failure::Usage(format!(
                "--experiment {name}: no such experiment (the model has: {})",
                if known.is_empty() {
                    "none".to_string()
                } else {
                    known.join(", ")
                }
            ))
        })?,
        None => model.experiments.first().ok_or_else(|| {
            Failure::from(
                Diagnostic::error(
                    model.span,
                    format!("model `{}` has no experiment to simulate", model.name),
                    "this model has no `experiment` block",
                )
                .with_help(
                    "add e.g. `experiment step { duration = 1 [s]; sample = 0.001 [s]; torque = 1 }`",
                ),
            )
        })?,
    };
    let mut notes = Vec::new();
    let mode = settings.mode.unwrap_or_else(|| default_mode(model));
    let inputs = ExperimentInputs::new(model, exp)?;
    let grid = Grid {
        dt: exp.sample.value,
        count: exp.samples(),
    };
    let (posed, held) = match &settings.at {
        Some(p) => {
            // An unstable pose (an arm held up) can be run nonlinearly, not analysed.
            let (nm, op) = if mode == Mode::Nonlinear {
                crate::pose::equilibrium(model, p)?
            } else {
                crate::pose::linear_model_at(model, p)?
            };
            (Some(nm), Some(op))
        }
        None => (None, None),
    };
    let held = held.as_ref();

    if held.is_some() && mode == Mode::Linear && inputs.0.reads_outputs() {
        // The linear run is of deviations, the law reads total outputs.
        return Err(Failure::Usage(
            "--at with a feedback law runs the nonlinear equations (drop --linear)".into(),
        ));
    }
    let holding: Vec<f64> = held.map_or_else(
        || vec![0.0; model.inputs.len()],
        |op| op.holding.iter().map(|(_, t)| *t).collect(),
    );
    let offset = Held {
        inner: &inputs,
        add: &holding,
    };
    let inputs_at: &dyn sim::Inputs = if held.is_some() { &offset } else { &inputs };
    let mut record = match mode {
        Mode::Linear => {
            for a in &model.actuators {
                if let Some(c) = &a.coulomb {
                    notes.push(format!(
                        "the linear model has no dry friction: `{}.coulomb` = {} N·m is left out",
                        a.name, c.value
                    ));
                }
            }
            let nm = match posed {
                Some(nm) => nm,
                None => pipeline::linear_model(model)?,
            };
            let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
                .map_err(|e| Failure::Numeric(e.to_string()))?;
            let (q0, qd0) = initial_state(model, exp, sys.m(), sys.k())?;
            let lin = LinearSim::new(&sys, LinearOptions::default())?;
            if !inputs.0.reads_outputs() {
                lin.run(&inputs, &q0, &qd0, grid, progress, observe)
                    .map_err(named(model))?
            } else if let Some(affine) = inputs.0.affine() {
                // u = u₀(t) + F y: the closed loop is linear, and propagated exactly.
                let f = DMatrix::from_fn(affine.f.len(), model.outputs.len(), |j, i| {
                    affine.f[j].get(i).copied().unwrap_or(0.0)
                });
                notes.push(
                    "the feedback law is affine in the outputs: the closed loop is propagated \
                     exactly"
                        .into(),
                );
                lin.with_feedback(&f)?
                    .run(&OpenLoop(affine.u0), &q0, &qd0, grid, progress, observe)
                    .map_err(named(model))?
            } else {
                let options = nonlinear_options(settings.tolerances);
                notes.push(format!(
                    "the feedback law is not affine in the outputs: the linear model is \
                     integrated to rtol {:e}, atol {:e}",
                    options.tol.rtol, options.tol.atol
                ));
                let mech = LinearMechanics::new(&sys);
                sim::nonlinear::run(
                    &mech,
                    &[],
                    &inputs,
                    &q0,
                    &qd0,
                    grid,
                    options,
                    progress,
                    observe,
                )
                .map_err(named(model))?
            }
        }
        Mode::Nonlinear => {
            let mut start = Start {
                model,
                exp,
                held,
                options: nonlinear_options(settings.tolerances),
            };
            if crate::chain::applies(model) {
                // Several links with continuous ones: the floating-frame chain's full
                // equations, by SDIRK4 with the position error norm: the state norm would
                // resolve the undamped beams' top element modes (issue 17's elements(8)
                // swing did not finish in 60 s; 1.3 s with this one).
                start.options.norm = sim::sdirk::ErrorNorm::Positions;
                let nm = crate::chain::linear_model(model, None)?;
                let mech = crate::chain::ChainMechanics::new(model)?;
                let dry = continuous_dry(model)?;
                start.integrate(
                    &mech, &dry, &nm.m, &nm.k, inputs_at, grid, progress, observe,
                )?
            } else if has_continuous_link(model) {
                // A continuous link is linear about rest: between the friction switches the
                // equations are linear, and the stiff integrator runs them with the stiction
                // events (`sim::nonlinear`).
                let nm = pipeline::linear_model(model)?;
                let dry = continuous_dry(model)?;
                let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
                    .map_err(|e| Failure::Numeric(e.to_string()))?;
                let mech = LinearMechanics::new(&sys);
                start.integrate(
                    &mech,
                    &dry,
                    sys.m(),
                    sys.k(),
                    inputs_at,
                    grid,
                    progress,
                    observe,
                )?
            } else {
                let mech = TapeMechanics::new(model)?;
                if let Some((omega, zeta)) = lightly_damped_mode(&mech.m0, &mech.k, &mech.d)? {
                    // Its ringing would hold the state norm's steps at a fraction of its
                    // period for as long as it lasts (1/(ζω)): issue 17's undamped swing spent
                    // the 200,000-step budget. The position norm steps over it.
                    start.options.norm = sim::sdirk::ErrorNorm::Positions;
                    notes.push(format!(
                        "a mode at {omega:.4e} rad/s has damping ratio {zeta:.1e} (below \
                         {LIGHT_DAMPING:e}): the integrator controls its error on the positions \
                         (the rates through them)"
                    ));
                }
                start.integrate(
                    &mech, &mech.dry, &mech.m0, &mech.k, inputs_at, grid, progress, observe,
                )?
            }
        }
    };
    if let Some(op) = held {
        if mode == Mode::Linear {
            // The linear run is of the deviations from the operating point.
            for (y, y0) in record.y.iter_mut().zip(&op.outputs) {
                y.iter_mut().for_each(|v| *v += y0);
            }
            for (u, u0) in record.u.iter_mut().zip(&holding) {
                u.iter_mut().for_each(|v| *v += u0);
            }
        }
        notes.push(format!(
            "started from the static equilibrium at the pose; the experiment's inputs are added \
             to the holding torques ({})",
            op.holding
                .iter()
                .map(|(n, t)| format!("{n} = {t:.6e} N·m"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let friction_levels = model
        .outputs
        .iter()
        .map(|o| match o.signal {
            Signal::OutputTorque(a) if !o.rate => {
                let act = &model.actuators[a];
                act.coulomb.as_ref().map(|c| c.value * act.gear_ratio())
            }
            _ => None,
        })
        .collect();
    Ok(Run {
        model: model.name.clone(),
        experiment: exp.name.clone(),
        mode,
        method: pipeline::method_label(model),
        outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
        inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
        friction_levels,
        notes,
        record,
    })
}

/// Damping ratio below which a mode counts as lightly damped for the choice of error norm
/// (`lightly_damped_mode`). Issue 17's swing: with joint damping every mode has ζ ≥ 0.026;
/// without, the top modes of the 10-joint links have ζ from 6e-6 to 7e-3.
pub const LIGHT_DAMPING: f64 = 1e-3;

/// The elastic mode of (K, M) at rest with the smallest damping ratio ζ = φᵀDφ / (2ω)
/// (mass-normalised φ; D's coupling of modes is ignored, this is an indicator), as (ω, ζ),
/// if that ζ is below [`LIGHT_DAMPING`]. Modes with ω² ≤ 1e-9 of the largest are rigid.
fn lightly_damped_mode(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
    d: &DMatrix<f64>,
) -> Result<Option<(f64, f64)>, Failure> {
    let (w2s, phi) = pipeline::mass_normalised_modes(m, k)?;
    let top = w2s.amax();
    let mut worst: Option<(f64, f64)> = None;
    for (j, &w2) in w2s.iter().enumerate() {
        if w2 <= 1e-9 * top {
            continue;
        }
        let p = phi.column(j);
        let zeta = (p.transpose() * d * p)[(0, 0)] / (2.0 * w2.sqrt());
        if worst.is_none_or(|(_, z)| zeta < z) {
            worst = Some((w2.sqrt(), zeta));
        }
    }
    Ok(worst.filter(|&(_, z)| z < LIGHT_DAMPING))
}

/// The nonzero entries of `a`, row and column with the value.
pub(crate) fn nonzeros(a: &DMatrix<f64>) -> Vec<(usize, usize, f64)> {
    let mut nz = Vec::new();
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            if a[(i, j)] != 0.0 {
                nz.push((i, j, a[(i, j)]));
            }
        }
    }
    nz
}

fn eval_params(
    e: &[Vec<Expr>],
    p: &[f64],
    rows: usize,
    cols: usize,
) -> Result<DMatrix<f64>, Failure> {
    pipeline::eval_matrix(e, p, rows, cols)
}

/// The nonlinear equations of a lumped or rigid chain: M(q), h(q, q̇) and ∂V_g/∂q from their
/// structure (`crate::lumped_terms`), the outputs from a program bound to the parameters.
pub struct TapeMechanics {
    n: usize,
    params: Vec<f64>,
    terms: crate::lumped_terms::LumpedTerms,
    outputs: Program,
    p: usize,
    k: DMatrix<f64>,
    d: DMatrix<f64>,
    /// The nonzero entries (i, j, value) of K, D and B: fictitious-joint stiffness is
    /// banded and D mostly diagonal, so `forces` need not sweep the dense n × n arrays.
    k_nz: Vec<(usize, usize, f64)>,
    d_nz: Vec<(usize, usize, f64)>,
    b_nz: Vec<(usize, usize, f64)>,
    /// M at rest (for the initial-value problem).
    m0: DMatrix<f64>,
    dry: Vec<Dry>,
}

impl std::fmt::Debug for TapeMechanics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TapeMechanics")
            .field("dof", &self.n)
            .finish()
    }
}

impl TapeMechanics {
    /// Derive the model (with one extra input column per dry-friction actuator, whose
    /// generalised force is the friction direction w) and compile its terms.
    pub fn new(model: &Model) -> Result<Self, Failure> {
        let (aug, dry_acts) = with_friction_inputs(model);
        let d: Derived = derive::derive(&aug)?;
        let n = d.dof();
        let params = model.param_values();
        let b_all = eval_params(&d.input, &params, n, aug.inputs.len())?;
        let dry = dry_elements(model, &dry_acts, &b_all);
        let m_in = model.inputs.len();
        let lin = d.linearize();
        let k = eval_params(&d.stiffness, &params, n, n)?;
        let damping = eval_params(&d.damping, &params, n, n)?;
        let b = b_all.columns(0, m_in).into_owned();
        Ok(TapeMechanics {
            n,
            terms: crate::lumped_terms::LumpedTerms::new(&d, &params)?,
            outputs: Program::bind(&compile(&d.outputs), &params),
            p: d.outputs.len(),
            k_nz: nonzeros(&k),
            d_nz: nonzeros(&damping),
            b_nz: nonzeros(&b),
            k,
            d: damping,
            m0: eval_params(&lin.mass, &params, n, n)?,
            params,
            dry,
        })
    }

    /// The dry-friction elements (one per actuator with `coulomb`).
    pub fn dry(&self) -> &[Dry] {
        &self.dry
    }

    fn env<'a>(&'a self, q: &'a [f64], qd: &'a [f64]) -> Env<'a> {
        Env {
            params: &self.params,
            q,
            qd,
            t: 0.0,
        }
    }

    /// K, the springs of the fictitious joints and reducers.
    pub fn stiffness(&self) -> &DMatrix<f64> {
        &self.k
    }
}

impl Mechanics for TapeMechanics {
    fn dof(&self) -> usize {
        self.n
    }
    fn outputs(&self) -> usize {
        self.p
    }
    fn mass(&self, q: &[f64], m: &mut DMatrix<f64>) {
        self.terms.mass(q, m);
    }
    fn forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        self.terms.bias(q, qd, f);
        self.linear_forces(q, qd, u, f);
    }
    fn mass_forces(&self, q: &[f64], qd: &[f64], u: &[f64], m: &mut DMatrix<f64>, f: &mut [f64]) {
        self.terms.mass_bias(q, qd, m, f);
        self.linear_forces(q, qd, u, f);
    }
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        self.outputs.eval(&self.env(q, qd), y);
    }
    fn tangent(
        &self,
        q: &[f64],
        qd: &[f64],
        a: &[f64],
        _u: &[f64],
        kt: &mut DMatrix<f64>,
        c: &mut DMatrix<f64>,
    ) -> bool {
        // r = M a + h + g + K q + D q̇ − B u: the structure's tangents plus K and D.
        self.terms.tangent(q, qd, a, kt, c);
        *kt += &self.k;
        *c += &self.d;
        true
    }
    fn linear_terms(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        Some((&self.k, &self.d))
    }
}

impl TapeMechanics {
    /// `f = B u − (h + g) − K q − D q̇` from `f = h + g` in place.
    fn linear_forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        for x in f[..self.n].iter_mut() {
            *x = -*x;
        }
        for &(i, j, k) in &self.k_nz {
            f[i] -= k * q[j];
        }
        for &(i, j, d) in &self.d_nz {
            f[i] -= d * qd[j];
        }
        for &(i, j, b) in &self.b_nz {
            f[i] += b * u[j];
        }
    }
}

/// Initial (q, q̇) from the experiment's `initial` values (module docs).
/// Whether some link is discretised by `modes`, `ritz` or `elements` (a single-link chain,
/// linear about rest).
fn has_continuous_link(model: &Model) -> bool {
    model.links.iter().any(|l| {
        !matches!(
            l.method,
            flexdyn_dsl::model::Discretization::Rigid
                | flexdyn_dsl::model::Discretization::Lumped { .. }
        )
    })
}

/// The dry-friction elements of a continuous-link model: for each actuator with `coulomb`,
/// the generalised force of a unit torque on its rotor (an extra input column of the linear
/// model) and the level a_s.
fn continuous_dry(model: &Model) -> Result<Vec<Dry>, Failure> {
    let (aug, acts) = with_friction_inputs(model);
    if acts.is_empty() {
        return Ok(Vec::new());
    }
    let b = if crate::chain::applies(model) {
        crate::chain::linear_model(&aug, None)?.b
    } else {
        pipeline::linear_model(&aug)?.b
    };
    Ok(dry_elements(model, &acts, &b))
}

/// `model` with one more input per actuator with `coulomb` (`#dryA`): its column of B is the
/// friction element's direction w (the generalised force of a unit torque on the rotor).
/// Returns the model and those actuators.
fn with_friction_inputs(model: &Model) -> (Model, Vec<usize>) {
    let acts: Vec<usize> = (0..model.actuators.len())
        .filter(|&a| model.actuators[a].coulomb.is_some())
        .collect();
    let mut aug = model.clone();
    for &a in &acts {
        aug.inputs.push(Input {
            name: format!("#dry{a}"),
            actuator: a,
            span: Span::default(),
        });
    }
    (aug, acts)
}

/// The dry-friction elements of `acts` from the B of [`with_friction_inputs`]' model (its
/// columns past the model's own inputs).
fn dry_elements(model: &Model, acts: &[usize], b: &DMatrix<f64>) -> Vec<Dry> {
    let m_in = model.inputs.len();
    acts.iter()
        .enumerate()
        .map(|(k, &a)| Dry {
            w: b.column(m_in + k).iter().copied().collect(),
            level: model.actuators[a].coulomb.as_ref().map_or(0.0, |c| c.value),
        })
        .collect()
}

fn initial_state(
    model: &Model,
    exp: &Experiment,
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
) -> Result<(Vec<f64>, Vec<f64>), Failure> {
    let n = m.nrows();
    if exp.initial.is_empty() {
        return Ok((vec![0.0; n], vec![0.0; n]));
    }
    // The constraint rows: every named signal, then the angles of the actuators not named.
    let mut aug = model.clone();
    aug.outputs.clear();
    let mut values_q = Vec::new();
    let mut values_v = Vec::new();
    for (i, init) in exp.initial.iter().enumerate() {
        aug.outputs.push(Output {
            name: format!("#init{i}"),
            signal: init.signal.clone(),
            rate: false,
            path: init.path.clone(),
            span: init.span,
        });
        if init.rate {
            values_v.push((i, init.value.value));
        } else {
            values_q.push((i, init.value.value));
        }
    }
    let first_extra = aug.outputs.len();
    for a in 0..model.actuators.len() {
        aug.outputs.push(Output {
            name: format!("#act{a}"),
            signal: Signal::ActuatorAngle(a),
            rate: false,
            path: String::new(),
            span: Span::default(),
        });
    }
    // Continuous links have no symbolic chain derivation: their linear model gives the rows.
    let rows = if crate::chain::applies(model) {
        crate::chain::linear_model(&aug, None)?.cq
    } else if has_continuous_link(model) {
        pipeline::linear_model(&aug)?.cq
    } else {
        let lin = derive::derive(&aug)?.linearize();
        eval_params(&lin.cq, &model.param_values(), aug.outputs.len(), n)?
    };
    let solve = |given: &[(usize, f64)],
                 named: &dyn Fn(usize) -> bool|
     -> Result<Vec<f64>, Failure> {
        let mut cons: Vec<(usize, f64)> = given.to_vec();
        for a in 0..model.actuators.len() {
            let path_given = exp.initial.iter().enumerate().any(|(i, init)| {
                named(i) && matches!(init.signal, Signal::ActuatorAngle(x) if x == a)
            });
            if !path_given {
                cons.push((first_extra + a, 0.0));
            }
        }
        if cons.iter().all(|(_, v)| *v == 0.0) {
            return Ok(vec![0.0; n]);
        }
        // min ½xᵀHx s.t. Cx = v, H = K + δM (δ breaks ties in the rigid directions).
        let c = DMatrix::from_fn(cons.len(), n, |r, j| rows[(cons[r].0, j)]);
        let delta = 1e-9 * k.amax().max(1e-300) / m.amax().max(1e-300);
        let h = k + m * delta;
        let nc = cons.len();
        let mut kkt = DMatrix::zeros(n + nc, n + nc);
        kkt.view_mut((0, 0), (n, n)).copy_from(&h);
        kkt.view_mut((0, n), (n, nc)).copy_from(&c.transpose());
        kkt.view_mut((n, 0), (nc, n)).copy_from(&c);
        let mut rhs = DVector::zeros(n + nc);
        for (r, (_, v)) in cons.iter().enumerate() {
            rhs[n + r] = *v;
        }
        let x = flexdyn_runtime::linalg::lu("initial-value system", kkt)
            .and_then(|lu| lu.solve_vector(&rhs))
            .ok();
        let bad = || {
            Failure::Model(Diagnostics(vec![
                Diagnostic::error(
                    exp.span,
                    format!(
                        "the initial values of experiment `{}` contradict each other or fix the same motion twice",
                        exp.name
                    ),
                    "in this experiment",
                )
                .with_help("unnamed actuator angles and rates are held at 0"),
            ]))
        };
        let x = x.ok_or_else(bad)?;
        let q: Vec<f64> = x.rows(0, n).iter().copied().collect();
        let resid = (&c * DVector::from_column_slice(&q)) - rhs.rows(n, nc);
        let scale = cons.iter().map(|(_, v)| v.abs()).fold(0.0, f64::max);
        if resid.amax() > 1e-9 * scale {
            return Err(bad());
        }
        Ok(q)
    };
    let rate_named = |i: usize| exp.initial[i].rate;
    let pos_named = |i: usize| !exp.initial[i].rate;
    let q0 = solve(&values_q, &pos_named)?;
    let qd0 = solve(&values_v, &rate_named)?;
    Ok((q0, qd0))
}

// ---------------------------------------------------------------------------------------
// Renderings.

/// The samples of a run as CSV, the data file of `flexdyn simulate --csv`: a header `t`,
/// then the outputs, then the inputs, by name; one line per sample, each number in Rust's
/// shortest round-trip form, the times after [`clean_time`] (`0.7`, not `0.7000000000000001`).
pub fn write_csv(
    w: &mut dyn std::io::Write,
    outputs: &[impl AsRef<str>],
    inputs: &[impl AsRef<str>],
    r: &Record,
) -> std::io::Result<()> {
    let mut header = vec!["t"];
    header.extend(outputs.iter().map(AsRef::as_ref));
    header.extend(inputs.iter().map(AsRef::as_ref));
    let mut text = header.join(",");
    text.push('\n');
    // Shortest round-trip digits (zmij, already serde_json's formatter) into one buffer:
    // `write!` per number spent more in the formatting machinery than in the digits, a
    // quarter of a 10-joint `simulate --csv`.
    let columns = 1 + r.y.len() + r.u.len();
    text.reserve(r.t.len() * columns * 24);
    let mut digits = zmij::Buffer::new();
    // Whole numbers as `8`, not `8.0`, as before and as `{}` prints them.
    let mut put = |text: &mut String, x: f64| {
        let s = digits.format(x);
        text.push_str(s.strip_suffix(".0").unwrap_or(s));
    };
    for k in 0..r.t.len() {
        put(&mut text, clean_time(r.t[k]));
        for v in r.y.iter().chain(&r.u) {
            text.push(',');
            put(&mut text, v[k]);
        }
        text.push('\n');
    }
    w.write_all(text.as_bytes())
}

/// A sample time as the CSV prints it: rounded to 12 significant digits, then in the
/// shortest form that reads back as that value. Times are k·dt, whose binary product carries
/// the step's representation error (7 × 0.1 = 0.7000000000000001). 12 digits drop that
/// error (about 1e-16 relative) and keep consecutive samples apart on any grid flexdyn
/// accepts (at most 10⁷ samples); the change is below 5e-13 relative.
pub fn clean_time(t: f64) -> f64 {
    if !t.is_finite() || t == 0.0 {
        return t;
    }
    // Powers of ten up to 1e22 are exact doubles, so for |t| below 1e11 the rounded value
    // is the correctly rounded quotient of two exact numbers: the double nearest to the
    // 12-digit decimal, as parsing that decimal would give, without a string.
    const POW10: [f64; 23] = [
        1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
        1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
    ];
    let k = 11 - t.abs().log10().floor() as i64;
    match usize::try_from(k).ok().and_then(|k| POW10.get(k)) {
        Some(&e) => (t * e).round() / e,
        None => format!("{t:.11e}").parse().unwrap_or(t),
    }
}

/// Run a model given through the runtime's [`MechanicalModel`] trait — what
/// `flexdyn::model!` generates — with any inputs: the time laws of a generated experiment
/// ([`Laws`]), or a feedback law written in Rust ([`flexdyn_runtime::sim::Feedback`]).
///
/// * `Mode::Linear`: the linearisation about rest ([`linearize`]), propagated exactly when
///   the inputs are laws of time (as `flexdyn simulate` does); a feedback law is integrated
///   with the linear model by the stiff integrator, to `tolerances` (default rtol 1e-6,
///   atol 1e-8).
/// * `Mode::Nonlinear`: the full equations with the model's dry friction, by the same
///   integrator as a model read from a file.
#[allow(clippy::too_many_arguments)]
pub fn run_mechanical<M: MechanicalModel + ?Sized>(
    model: &M,
    inputs: &dyn sim::Inputs,
    grid: Grid,
    mode: Mode,
    tolerances: Option<sim::ode::Tolerances>,
    q0: Option<(&[f64], &[f64])>,
    progress: sim::Progress<'_>,
    observe: Option<sim::Observer<'_>>,
) -> Result<Record, Failure> {
    let n = model.dof();
    let rest = vec![0.0; n];
    let (q0, qd0) = q0.unwrap_or((&rest, &rest));
    let options = nonlinear_options(tolerances);
    match mode {
        Mode::Linear => {
            let sys = linearize(model)?;
            if inputs.reads_outputs() {
                let mech = LinearMechanics::new(&sys);
                Ok(sim::nonlinear::run(
                    &mech,
                    &[],
                    inputs,
                    q0,
                    qd0,
                    grid,
                    options,
                    progress,
                    observe,
                )?)
            } else {
                let lin = LinearSim::new(&sys, LinearOptions::default())?;
                Ok(lin.run(inputs, q0, qd0, grid, progress, observe)?)
            }
        }
        Mode::Nonlinear => {
            let mech = ModelMechanics::new(model);
            let dry = model.dry_friction();
            let options = sim::nonlinear::NonlinearOptions {
                norm: model.error_norm(),
                ..options
            };
            Ok(sim::nonlinear::run(
                &mech, &dry, inputs, q0, qd0, grid, options, progress, observe,
            )?)
        }
    }
}

/// Run a generated experiment (`NAME::experiments::…` of a `flexdyn::model!` module) of a
/// generated model from rest, on the experiment's own sample grid. The mode is the
/// caller's: the one `flexdyn simulate` takes by default for the file is the module's
/// `LINEAR_BY_DEFAULT`.
pub fn run_generated<M: MechanicalModel + ?Sized, E: GeneratedExperiment + ?Sized>(
    model: &M,
    experiment: &E,
    mode: Mode,
) -> Result<Record, Failure> {
    run_mechanical(
        model,
        &Laws(experiment),
        experiment.grid(),
        mode,
        None,
        None,
        &mut |_| {},
        None,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every number of the CSV reads back as the same double (shortest round-trip digits),
    /// whole numbers print without `.0`, and the time column is k·dt rounded to 12
    /// significant digits, compared with rounding through the decimal string.
    #[test]
    fn csv_numbers_read_back_exactly() {
        let values = [
            0.0,
            -0.0,
            8.0,
            -8.0,
            1e-300,
            -2.5e-7,
            1.0563339629234569e-5,
            123456.789,
            1e22,
            -1.7976931348623157e308,
            5e-324,
            0.1 + 0.2,
        ];
        let dt = 0.001;
        let r = Record {
            t: (0..values.len()).map(|k| k as f64 * dt).collect(),
            y: vec![values.to_vec()],
            u: vec![values.iter().map(|v| -v).collect()],
            stats: sim::Stats::default(),
        };
        let mut out = Vec::new();
        write_csv(&mut out, &["y"], &["u"], &r).expect("write");
        let text = String::from_utf8(out).expect("utf-8");
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("t,y,u"));
        for (k, line) in lines.enumerate() {
            let cols: Vec<&str> = line.split(',').collect();
            assert_eq!(cols.len(), 3, "{line}");
            let back: Vec<f64> = cols.iter().map(|c| c.parse().expect("number")).collect();
            assert_eq!(back[1].to_bits(), values[k].to_bits(), "{line}");
            assert_eq!(back[2].to_bits(), (-values[k]).to_bits(), "{line}");
            assert!(!cols[1].ends_with(".0"), "{line}");
        }
        assert!(text.contains("\n0.009,"), "{text}");
        for dt in [1e-3, 0.1, 1.0 / 3.0, 2.5e-5, 7.0, 1e-9] {
            for k in [1usize, 7, 9, 10, 999, 1000, 12345, 99_999_999] {
                let t = k as f64 * dt;
                let by_string: f64 = format!("{t:.11e}").parse().expect("decimal");
                assert_eq!(clean_time(t), by_string, "k = {k}, dt = {dt}");
            }
        }
    }
}
