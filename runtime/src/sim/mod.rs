//! Simulation stage of the flexdyn pipeline: time runs of evaluated models, sampled on a
//! uniform grid.
//!
//! * [`linear`]: `M q̈ + D q̇ + K q = B u` advanced *exactly* for piecewise-constant input and
//!   to a stated tolerance for smooth input, with the matrix exponential of the modal,
//!   frequency-scaled first-order form ([`expm`]); every input discontinuity is a step
//!   boundary.
//! * [`nonlinear`]: the full equations `M(q) q̈ + h(q, q̇) + D q̇ + K q + g(q) = B u + f_dry`
//!   with Coulomb friction and real stiction as a switched system, integrated by an
//!   error-controlled stiff solver behind our own [`ode::Stepper`] trait, with event location.
//!
//! The inputs reach this stage as an [`Inputs`] implementation (the facade evaluates the
//! experiment's expressions); the runtime never parses text.

pub mod adapter;
mod dense;
pub mod experiment;
pub mod expm;
pub mod linear;
// The nonlinear integrator is being rewritten on another branch; its factorisations move to
// crate::linalg there.
#[allow(clippy::disallowed_methods)]
pub mod nonlinear;
pub mod ode;
// SDIRK4 factors its iteration matrix with nalgebra's LU directly: it checks finiteness of
// every stage itself and must not pay for the checked wrapper's copies inside Newton.
#[allow(clippy::disallowed_methods)]
pub mod sdirk;
pub mod singular;

#[cfg(test)]
mod tests;

/// Typed failures of a simulation; every one says when it happened.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The integrator's step size fell below what the arithmetic can resolve.
    #[error("the step size became too small at t = {time} s (the integrator cannot proceed)")]
    StepSizeTooSmall {
        /// Simulated time, s.
        time: f64,
    },
    /// The state or an output became NaN or infinite.
    #[error("the state is no longer finite at t = {time} s")]
    NonFiniteState {
        /// Simulated time, s.
        time: f64,
    },
    /// The integrator gave up for another reason.
    #[error("the integrator failed at t = {time} s: {reason}")]
    IntegratorFailed {
        /// Simulated time, s.
        time: f64,
        /// What went wrong, in words.
        reason: String,
    },
    /// The input could not be approximated to the tolerance even by tiny steps: it jumps or
    /// kinks there and the switch scan did not locate it (it switches more often than the
    /// scan resolves).
    #[error(
        "the input cannot be followed to the tolerance near t = {time} s: it jumps or kinks \
         there and the switch scan, which tells apart switches more than {resolution:.3e} s \
         apart over this run, did not locate it; an input that switches or kinks more often \
         (abs(sin(2*pi*f*t)) with f above {frequency:.3e} Hz) needs a shorter experiment \
         (the scan's resolution is the duration / {scan}) or a smooth form"
    )]
    InputTooRough {
        /// Simulated time, s.
        time: f64,
        /// Spacing of the switch scan over the run, s.
        resolution: f64,
        /// The frequency of `abs(sin(2πft))` whose kinks are that far apart, Hz.
        frequency: f64,
        /// Scan points per run ([`singular::SCAN`]).
        scan: usize,
    },
    /// An input is not finite, or has a pole, near this time ([`singular::check_inputs`]).
    #[error("input {input} is not finite near t = {time} s (a pole or a value out of range)")]
    InputPole {
        /// Index of the input (in the model's order).
        input: usize,
        /// Simulated time, s.
        time: f64,
    },
    /// An input value is NaN or infinite.
    #[error("input {input} is not finite at t = {time} s")]
    NonFiniteInput {
        /// Index of the input (in the model's order).
        input: usize,
        /// Simulated time, s.
        time: f64,
    },
    /// The mode logic of dry friction found no consistent state.
    #[error("dry friction: {reason} at t = {time} s")]
    Friction {
        /// Simulated time, s.
        time: f64,
        /// What went wrong, in words.
        reason: String,
    },
    /// More events than the limit (a Zeno-like accumulation of stick–slip switches).
    #[error("more than {limit} friction events by t = {time} s")]
    TooManyEvents {
        /// Simulated time, s.
        time: f64,
        /// The limit on friction events.
        limit: usize,
    },
    /// A nonlinear run that stopped before its end: a budget spent or an integrator that
    /// cannot proceed; says how far it got.
    #[error("stopped after {steps} steps at t = {time} s of {end} s: {reason}")]
    Stopped {
        /// Accepted and rejected steps taken.
        steps: usize,
        /// Simulated time, s.
        time: f64,
        /// The run's end time, s.
        end: f64,
        /// What went wrong, in words.
        reason: String,
    },
    /// The linear model could not be transformed (its modal analysis failed).
    #[error("linear model: {0}")]
    Linear(#[from] crate::linear::LinearError),
    /// A checked decomposition refused its input or broke down.
    #[error(transparent)]
    Decomposition(#[from] crate::linalg::DecompError),
    /// Sizes of arguments disagree.
    #[error("{what}: expected {expected} values, found {found}")]
    Shape {
        /// The quantity concerned.
        what: &'static str,
        /// Number of values expected.
        expected: usize,
        /// Number of values given.
        found: usize,
    },
    /// The linear propagator was given a feedback law that is not affine in the outputs
    /// (close affine loops with `LinearSim::with_feedback`; others need the nonlinear
    /// integrator).
    #[error(
        "the exact linear propagation needs an affine feedback law u = u0(t) + F y; this law is integrated by the nonlinear integrator instead"
    )]
    NotAffine,
    /// A singular matrix where an invertible one is needed.
    #[error("{what} is singular at t = {time} s")]
    Singular {
        /// The quantity concerned.
        what: &'static str,
        /// Simulated time, s.
        time: f64,
    },
}

/// Result of this stage.
pub type Result<T> = std::result::Result<T, SimError>;

/// The inputs of a run: `m` functions of time, smooth between their switch times.
pub trait Inputs {
    /// Number of inputs `m`.
    fn count(&self) -> usize;
    /// `u(t)` into `out` (length `m`).
    fn eval(&self, t: f64, out: &mut [f64]);
    /// Every time in the open interval `(t0, t1)` where some input may be discontinuous or
    /// not smooth, ascending.
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64>;
    /// Whether every input is constant on the open interval between the switches around
    /// `t` (`t` itself is not a switch).
    fn constant_near(&self, t: f64) -> bool;
    /// Whether every input is known to be finite, without poles, for finite `t` (an
    /// expression built only from operations that cannot produce ∞ or NaN): the run then
    /// skips the scan for input poles ([`singular::check_inputs`]). The default, false, is
    /// always safe.
    fn pole_free(&self) -> bool {
        false
    }
    /// Whether the inputs read the model's outputs: a feedback law `u = f(t, y)`, evaluated
    /// continuously by [`Inputs::eval_closed`]. Open-loop inputs (the default) do not.
    fn reads_outputs(&self) -> bool {
        false
    }
    /// `u(t, y)` into `out`: the law at time `t` and outputs `y`. Open-loop inputs ignore `y`
    /// (the default calls [`Inputs::eval`]).
    fn eval_closed(&self, t: f64, y: &[f64], out: &mut [f64]) {
        let _ = y;
        self.eval(t, out);
    }
}

/// A feedback law written as a Rust closure, `u = f(t, y)`: the inputs of a closed-loop
/// run of the nonlinear integrator (no switch times are known, so the law should be
/// continuous in `t`; the integrator's error control follows what it is).
pub struct Feedback<F: Fn(f64, &[f64], &mut [f64])> {
    inputs: usize,
    law: F,
}

impl<F: Fn(f64, &[f64], &mut [f64])> Feedback<F> {
    /// A law for `inputs` inputs: `law(t, y, u)` writes u (length `inputs`) from the outputs y.
    pub fn new(inputs: usize, law: F) -> Self {
        Feedback { inputs, law }
    }
}

impl<F: Fn(f64, &[f64], &mut [f64])> std::fmt::Debug for Feedback<F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Feedback")
            .field("inputs", &self.inputs)
            .finish()
    }
}

impl<F: Fn(f64, &[f64], &mut [f64])> Inputs for Feedback<F> {
    fn count(&self) -> usize {
        self.inputs
    }
    /// Without outputs the law is evaluated at y = 0 (only for the open-loop paths, which
    /// [`Inputs::reads_outputs`] keeps it out of).
    fn eval(&self, t: f64, out: &mut [f64]) {
        (self.law)(t, &[], out);
    }
    fn switches(&self, _t0: f64, _t1: f64) -> Vec<f64> {
        Vec::new()
    }
    fn constant_near(&self, _t: f64) -> bool {
        false
    }
    fn reads_outputs(&self) -> bool {
        true
    }
    fn eval_closed(&self, t: f64, y: &[f64], out: &mut [f64]) {
        (self.law)(t, y, out);
    }
}

/// The sample times `t_k = k·dt`, `k = 0 … count − 1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Sample interval in s (> 0).
    pub dt: f64,
    /// Number of samples (≥ 1).
    pub count: usize,
}

impl Grid {
    /// Time of sample `k` (a product, not a running sum, so no drift).
    pub fn time(&self, k: usize) -> f64 {
        k as f64 * self.dt
    }
    /// The last sample time.
    pub fn end(&self) -> f64 {
        self.time(self.count.saturating_sub(1))
    }
}

/// What a run produces: outputs and inputs at every sample time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Record {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// `y[i][k]`: output `i` at sample `k`.
    pub y: Vec<Vec<f64>>,
    /// `u[j][k]`: input `j` at sample `k`.
    pub u: Vec<Vec<f64>>,
    /// Work done, for reports and benchmarks.
    pub stats: Stats,
}

/// Counters of a run.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Steps taken (linear: propagator applications; nonlinear: accepted integrator steps).
    pub steps: usize,
    /// Rejected integrator steps (nonlinear).
    pub rejected: usize,
    /// Distinct matrix exponentials computed (linear).
    pub exponentials: usize,
    /// Input switch times stepped onto.
    pub switches: usize,
    /// Friction mode changes (nonlinear).
    pub events: usize,
    /// Right-hand-side evaluations (nonlinear).
    pub evaluations: usize,
}

/// A callback told the fraction of the run done (0 … 1), for progress bars.
pub type Progress<'a> = &'a mut dyn FnMut(f64);

/// A callback given `(t, q, q̇)` at every sample, for tests and energy checks.
pub type Observer<'a> = &'a mut dyn FnMut(f64, &[f64], &[f64]);

pub(crate) fn check_inputs(u: &[f64], time: f64) -> Result<()> {
    match u.iter().position(|x| !x.is_finite()) {
        Some(input) => Err(SimError::NonFiniteInput { input, time }),
        None => Ok(()),
    }
}
