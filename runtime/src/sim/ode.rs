//! Simulation stage, integrators: our own one-step interface ([`Stepper`]) over an
//! ODE `y' = f(t, y)` ([`System`]), so that the simulator does not depend on a solver
//! crate's API (differential-equations is 0.x with one main author).
//!
//! [`radau5`] wraps the 3-stage Radau IIA method of order 5 of `differential-equations`
//! (Hairer & Wanner's RADAU5: L-stable, stiffly accurate, simplified Newton with a
//! finite-difference Jacobian, embedded error estimate, collocation dense output). Its
//! tolerances follow RADAU5's convention: given `rtol`, it controls the local error to
//! `0.1·rtol^(2/3)`, which makes the *global* error roughly `rtol` (relative, with `atol`
//! the absolute floor per component). [`Frozen`] steps a state of dimension 0 (every
//! coordinate held by stiction) through time.

use differential_equations::error::Error as DeError;
use differential_equations::interpolate::Interpolation;
use differential_equations::linalg::Matrix;
use differential_equations::methods::{ImplicitRungeKutta, Ordinary};
use differential_equations::ode::{ODE, OrdinaryNumericalMethod};
use differential_equations::status::Status;
use differential_equations::traits::State;

use super::{Result, SimError};

/// An ODE `y' = f(t, y)` of fixed dimension.
pub trait System {
    /// Dimension of y.
    fn dim(&self) -> usize;
    /// `f(t, y)` into `dy` (both of length [`System::dim`]).
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);
    /// An approximation of ∂f/∂y into `j` (column-major, dim × dim), or false to have it
    /// computed by forward differences. It only steers the Newton iterations of an
    /// implicit method (their convergence, not the accuracy of the result).
    fn jacobian(&self, _t: f64, _y: &[f64], _j: &mut [f64]) -> bool {
        false
    }
}

/// One-step integrator with dense output over the last step.
pub trait Stepper {
    /// Time of the last accepted step.
    fn t(&self) -> f64;
    /// Time of the step before it (start of the interpolation interval).
    fn t_prev(&self) -> f64;
    /// Step size proposed for the next step.
    fn h(&self) -> f64;
    /// State at [`Stepper::t`].
    fn y(&self) -> &[f64];
    /// Take one accepted step, never past `t_end`.
    fn step(&mut self, t_end: f64) -> Result<()>;
    /// The state at `t ∈ [t_prev, t]` into `out`.
    fn interpolate(&mut self, t: f64, out: &mut [f64]) -> Result<()>;
    /// (accepted steps, rejected steps, right-hand-side evaluations).
    fn counts(&self) -> (usize, usize, usize);
}

/// Tolerances of the error-controlled integrators.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance on the global error (RADAU5 convention, see the module docs).
    pub rtol: f64,
    /// Absolute tolerance per state component (rad, rad/s).
    pub atol: f64,
}

impl Tolerances {
    /// The relative tolerances [`Tolerances::relative`] accepts. Why these bounds: below
    /// 1e-12 the steps' own rounding is larger than the tolerance; above 1e-2 the step-size
    /// control and the Newton stopping test no longer mean anything.
    pub const RTOL_RANGE: std::ops::RangeInclusive<f64> = 1e-12..=1e-2;

    /// rtol with atol = rtol/100 (the ratio of the nonlinear default, so that a coordinate
    /// at rest is held to what a unit-sized one is); `None` outside [`Self::RTOL_RANGE`]
    /// (NaN included). What `flexdyn simulate --rtol` sets.
    pub fn relative(rtol: f64) -> Option<Tolerances> {
        Self::RTOL_RANGE.contains(&rtol).then_some(Tolerances {
            rtol,
            atol: rtol * 1e-2,
        })
    }
}

impl Default for Tolerances {
    /// rtol = 1e-8, atol = 1e-10.
    fn default() -> Self {
        Tolerances {
            rtol: 1e-8,
            atol: 1e-10,
        }
    }
}

thread_local! {
    /// Length of the [`DynState`]s the next solver is built with (see there).
    static DIM: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// A dynamically sized state vector for `differential-equations`.
///
/// Why not `Vec<f64>`: the crate's Radau5 builds its error-scale vector with `State::zeros()`
/// (empty for a `Vec`) and never resizes it, so every `Vec` state of dimension > 0 fails a
/// length assertion inside the crate. `DynState::zeros()` instead has the dimension of the
/// solver in use (a thread-local set by [`radau5`] before the construction and before
/// every step).
#[derive(Clone, Debug, PartialEq)]
pub struct DynState(Vec<f64>);

impl State<f64> for DynState {
    fn len(&self) -> usize {
        self.0.len()
    }
    fn get_component(&self, index: usize) -> f64 {
        self.0[index]
    }
    fn set_component(&mut self, index: usize, value: f64) {
        self.0[index] = value;
    }
    fn map_components_mut<F>(&mut self, mut f: F)
    where
        F: FnMut(usize, &mut f64),
    {
        for (i, v) in self.0.iter_mut().enumerate() {
            f(i, v);
        }
    }
    fn zeros_like(&self) -> Self {
        DynState(vec![0.0; self.0.len()])
    }
    fn zeros() -> Self {
        DynState(vec![0.0; DIM.with(|d| d.get())])
    }
    fn mul_add_assign(&mut self, alpha: f64, other: &Self) {
        for (s, o) in self.0.iter_mut().zip(&other.0) {
            *s += alpha * o;
        }
    }
    fn scale_mut(&mut self, alpha: f64) {
        for s in self.0.iter_mut() {
            *s *= alpha;
        }
    }
}

struct Adapter<'a, S: System> {
    sys: &'a S,
    evals: std::cell::Cell<usize>,
}

impl<S: System> ODE<f64, DynState> for Adapter<'_, S> {
    fn diff(&self, t: f64, y: &DynState, dydt: &mut DynState) {
        self.evals.set(self.evals.get() + 1);
        dydt.0.resize(y.0.len(), 0.0);
        self.sys.rhs(t, &y.0, &mut dydt.0);
    }

    fn jacobian(&self, t: f64, y: &DynState, j: &mut Matrix<f64>) {
        let n = y.0.len();
        let mut buf = vec![0.0; n * n];
        if self.sys.jacobian(t, &y.0, &mut buf) {
            for c in 0..n {
                for r in 0..n {
                    j[(r, c)] = buf[c * n + r];
                }
            }
            return;
        }
        // Forward differences, as the crate's default (which an override replaces).
        let mut f0 = vec![0.0; n];
        let mut f1 = vec![0.0; n];
        self.sys.rhs(t, &y.0, &mut f0);
        let mut yp = y.0.clone();
        for c in 0..n {
            let h = f64::EPSILON.sqrt() * y.0[c].abs().max(1.0);
            yp[c] = y.0[c] + h;
            self.sys.rhs(t, &yp, &mut f1);
            yp[c] = y.0[c];
            for r in 0..n {
                j[(r, c)] = (f1[r] - f0[r]) / h;
            }
        }
        self.evals.set(self.evals.get() + n + 1);
    }
}

/// The error-controlled integrator behind [`Stepper`] (the solver's concrete type is
/// private to its crate, so it is held generically).
struct Driver<'a, S: System, M> {
    ode: Adapter<'a, S>,
    solver: M,
    dim: usize,
    accepted: usize,
    rejected: usize,
}

fn map_error(e: DeError<f64, DynState>, t: f64) -> SimError {
    match e {
        DeError::StepSize { t, .. } => SimError::StepSizeTooSmall { time: t },
        DeError::MaxSteps { t, .. } => SimError::IntegratorFailed {
            time: t,
            reason: "the step limit was reached".into(),
        },
        DeError::Stiffness { t, .. } => SimError::IntegratorFailed {
            time: t,
            reason: "stiffness".into(),
        },
        DeError::LinearAlgebra { t, msg, .. } => SimError::IntegratorFailed {
            time: t,
            reason: msg,
        },
        DeError::BadInput { msg } => SimError::IntegratorFailed {
            time: t,
            reason: msg,
        },
        _ => SimError::IntegratorFailed {
            time: t,
            reason: "interpolation outside the last step".into(),
        },
    }
}

/// Radau IIA (order 5) starting at `(t0, y0)`, heading for `t_end > t0`; `h0` is a first
/// step size hint (0: RADAU5's own estimate).
pub fn radau5<'a, S: System>(
    sys: &'a S,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    tol: Tolerances,
    h0: f64,
) -> Result<Box<dyn Stepper + 'a>> {
    if y0.iter().any(|x| !x.is_finite()) {
        return Err(SimError::NonFiniteState { time: t0 });
    }
    let ode = Adapter {
        sys,
        evals: std::cell::Cell::new(0),
    };
    DIM.with(|d| d.set(y0.len()));
    let mut solver = ImplicitRungeKutta::<
        Ordinary,
        differential_equations::methods::Radau,
        f64,
        DynState,
        5,
        3,
        3,
    >::radau5()
    .rtol(tol.rtol)
    .atol(tol.atol)
    .max_steps(usize::MAX / 4)
    .max_rejects(50);
    if h0 > 0.0 && h0 < t_end - t0 {
        solver = solver.h0(h0);
    }
    solver
        .init(&ode, t0, t_end, &DynState(y0.to_vec()))
        .map_err(|e| map_error(e, t0))?;
    Ok(Box::new(Driver {
        ode,
        solver,
        dim: y0.len(),
        accepted: 0,
        rejected: 0,
    }))
}

impl<S, M> Stepper for Driver<'_, S, M>
where
    S: System,
    M: OrdinaryNumericalMethod<f64, DynState> + Interpolation<f64, DynState>,
{
    fn t(&self) -> f64 {
        self.solver.t()
    }
    fn t_prev(&self) -> f64 {
        self.solver.t_prev()
    }
    fn h(&self) -> f64 {
        self.solver.h()
    }
    fn y(&self) -> &[f64] {
        &self.solver.y().0
    }
    fn step(&mut self, t_end: f64) -> Result<()> {
        loop {
            let t = self.solver.t();
            if t + self.solver.h() > t_end {
                self.solver.set_h(t_end - t);
            }
            // The crate also builds states with `zeros()` inside a step (see DynState).
            DIM.with(|d| d.set(self.dim));
            self.solver.step(&self.ode).map_err(|e| map_error(e, t))?;
            if matches!(self.solver.status(), Status::RejectedStep) {
                self.rejected += 1;
                if self.rejected > 1_000_000 {
                    return Err(SimError::StepSizeTooSmall { time: t });
                }
                continue;
            }
            self.accepted += 1;
            if self.solver.y().0.iter().any(|x| !x.is_finite()) {
                return Err(SimError::NonFiniteState {
                    time: self.solver.t(),
                });
            }
            return Ok(());
        }
    }
    fn interpolate(&mut self, t: f64, out: &mut [f64]) -> Result<()> {
        let t = t.clamp(self.solver.t_prev(), self.solver.t());
        let y = self.solver.interpolate(t).map_err(|e| map_error(e, t))?;
        out.copy_from_slice(&y.0);
        Ok(())
    }
    fn counts(&self) -> (usize, usize, usize) {
        (self.accepted, self.rejected, self.ode.evals.get())
    }
}

/// A state of dimension 0: time advances in steps of at most `chunk`.
#[derive(Clone, Debug)]
pub struct Frozen {
    t: f64,
    t_prev: f64,
    chunk: f64,
    steps: usize,
}

impl Frozen {
    /// Time at `t0`, advanced in steps of at most `chunk` seconds.
    pub fn new(t0: f64, chunk: f64) -> Self {
        Frozen {
            t: t0,
            t_prev: t0,
            chunk,
            steps: 0,
        }
    }
}

impl Stepper for Frozen {
    fn t(&self) -> f64 {
        self.t
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.chunk
    }
    fn y(&self) -> &[f64] {
        &[]
    }
    fn step(&mut self, t_end: f64) -> Result<()> {
        self.t_prev = self.t;
        self.t = (self.t + self.chunk).min(t_end);
        self.steps += 1;
        Ok(())
    }
    fn interpolate(&mut self, _t: f64, _out: &mut [f64]) -> Result<()> {
        Ok(())
    }
    fn counts(&self) -> (usize, usize, usize) {
        (self.steps, 0, 0)
    }
}
