//! Simulation stage, nonlinear models with dry friction:
//! `M(q) q̈ = f(t, q, q̇) + Σ_e φ_e w_e`, `f = B u − h(q, q̇) − D q̇ − K q − ∂V_g/∂q`,
//! integrated by Radau IIA (order 5, [`super::ode::radau5`], the default) or SDIRK4 on the
//! second-order structure ([`super::sdirk`], [`Integrator::Sdirk4`]) with event location.
//!
//! **Dry friction as a switched system.** Each friction element e acts on the rate
//! `s_e = w_eᵀ q̇` (the rotor's rate relative to its stator; `w_e` is the generalised force of
//! a unit torque on the rotor) with level `a_e`. Its mode is
//! * *slipping* with direction σ = ±1: `φ_e = −a_e σ` (fixed in the mode, never `sign(s)`
//!   of the state: no chattering, no smoothing). The mode ends when `σ s_e` falls to 0
//!   (event on the rate).
//! * *stuck*: the constraint `s_e = 0` is imposed exactly by *reduced coordinates*: a pivot
//!   coordinate p_e is eliminated, `q̇_P = R q̇_F` with `R = −W_PS⁻ᵀ W_FSᵀ` (W_S the stuck
//!   columns, split into pivot rows P and free rows F), and the equations are projected,
//!   `NᵀMN ξ̈ = Nᵀf` with `q̇ = N ξ̇`, `N = [I; R]`. When `w_e` is a unit vector (a rotor
//!   coordinate) R = 0 and the stuck coordinate is *exactly* constant: no creep, no drift.
//!   The constraint torque is `λ = W_PS⁻¹ (M q̈ − f)_P`; the mode ends when `|λ_e|` reaches
//!   `a_e` (event on the torque).
//!
//! **Mode decisions** (at t = 0, at every input switch and at every event): an element at
//! rest (or arriving at rest) is tried stuck; if the holding torque it needs exceeds its
//! level it slips in the direction of the net torque, `σ = −sign(λ_e)`, and the others are
//! re-tried — one release at a time, the largest excess first (for a single element this is
//! exact; for several coupled elements it is the usual active-set heuristic, not a full
//! complementarity solve). An arriving element whose torque is insufficient to hold it
//! reverses.
//!
//! **Events** are checked at the end of every step and at [`NonlinearOptions::checks`]
//! interior points of the dense output, and located by bisection to adjacent floating-point
//! times; the integrator restarts at each event. Input switches are segment boundaries, so
//! every step sees a smooth input. A stuck element's interior checks (each a solve of the
//! dynamics) are skipped when its step ends show it far from release and the inputs are
//! straight lines over the step (a quadratic model through the last three step ends, see
//! `stuck_far_from_release`); the bracket handed to the bisection then starts at the last
//! interior point, which that test vouches for.

use std::cell::RefCell;

use nalgebra::{DMatrix, DVector};

use super::dense::DenseCholesky;
use super::ode::{Frozen, Stepper, System, Tolerances, radau5};
use super::sdirk::{ErrorNorm, MassForce, sdirk4};
use super::{Grid, Inputs, Observer, Progress, Record, Result, SimError, Stats, check_inputs};

/// The mechanics of a model, evaluated numerically.
pub trait Mechanics {
    /// Degrees of freedom n.
    fn dof(&self) -> usize;
    /// Number of outputs.
    fn outputs(&self) -> usize;
    /// `M(q)` (n × n, symmetric positive definite) into `m`.
    fn mass(&self, q: &[f64], m: &mut DMatrix<f64>);
    /// `f = B u − h(q, q̇) − D q̇ − K q − ∂V_g/∂q` into `f` (length n).
    fn forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]);
    /// `M(q)` and `f(q, q̇, u)` at once, for a model that computes them together more
    /// cheaply than apart (a numeric chain assembly); by default [`Mechanics::mass`] then
    /// [`Mechanics::forces`].
    fn mass_forces(&self, q: &[f64], qd: &[f64], u: &[f64], m: &mut DMatrix<f64>, f: &mut [f64]) {
        self.mass(q, m);
        self.forces(q, qd, u, f);
    }
    /// The outputs at `(q, q̇)` into `y`.
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]);
    /// The tangents of the residual r(q, q̇) = M(q) a − f(q, q̇, u) at fixed a and u:
    /// `kt` = ∂r/∂q and `c` = ∂r/∂q̇ = −∂f/∂q̇ (n × n each), if the model knows them from
    /// its terms; false (the default) to have them by finite differences. SDIRK4's Newton
    /// iteration matrix is M + hγ C + (hγ)² K_t.
    fn tangent(
        &self,
        _q: &[f64],
        _qd: &[f64],
        _a: &[f64],
        _u: &[f64],
        _kt: &mut DMatrix<f64>,
        _c: &mut DMatrix<f64>,
    ) -> bool {
        false
    }
    /// The constant stiffness and damping matrices (K, D), if known: they give the
    /// integrator an approximate Jacobian [[0, I], [−M⁻¹K, −M⁻¹D]] instead of finite
    /// differences (the configuration dependence of M and h is left out; it only slows
    /// the Newton iteration where it matters).
    fn linear_terms(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        None
    }
}

/// A dry-friction element: level `a` (> 0) on the rate `wᵀq̇`.
#[derive(Clone, Debug, PartialEq)]
pub struct Dry {
    /// Generalised force of a unit torque on the rotor (length n).
    pub w: Vec<f64>,
    /// Friction level a_s, N·m.
    pub level: f64,
}

/// The mode of one friction element.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contact {
    /// Stuck: the element's rate is held at zero by its constraint.
    Stuck,
    /// Slipping in direction σ = ±1 (friction −a·σ).
    Slip(f64),
}

/// Which stiff integrator a nonlinear run uses.
///
/// SDIRK4 is the default. Measured on the two-link swings of `benches/nonlinear.rs`
/// (release build) against a run at 100× tighter tolerance, largest joint-angle error. The
/// first two columns are from before the lumped chains' terms were evaluated from their
/// structure (`flexdyn`'s `lumped_terms`, with analytic tangents), when the terms were bound
/// expression programs (`flexdyn_dsl::sym::Program`) and 80 % of a run; the last is now:
///
/// | case | Radau5, rtol 1e-8 | SDIRK4, rtol 1e-6 (programs) | SDIRK4, rtol 1e-6 (structure) |
/// |---|---|---|---|
/// | 4 joints/link, 10 dof | 0.124 s, 8.2e-6 rad | 0.177 s, 9.1e-8 rad | 0.046 s, 8.9e-8 rad |
/// | 10 joints/link, 22 dof | 1.31 s, 1.6e-5 rad | 1.21 s, 2.1e-7 rad | 0.183 s, 2.1e-7 rad |
/// | 20 joints/link, 42 dof | — | 9.0 s, 1.9e-7 rad | 0.59 s, 1.9e-7 rad |
/// | 25-joint stick-slip, 26 dof | 3.98 s, 1.1e-8 rad | 3.23 s, 2.7e-9 rad | 0.54 s, 2.6e-9 rad |
///
/// The crate's Radau5 barely responds to its tolerance here (the same step count at 1e-6 and
/// 1e-8), so it cannot be asked for the accuracy that SDIRK4 delivers at a similar or lower
/// cost. Radau5 stays available. The default error norm is the state norm: the position norm
/// ([`ErrorNorm::Positions`]) is faster on these swings but controls the rates only through
/// the positions (a closed-loop rate output 9e-5 off at rtol 1e-6); chains with continuous
/// links use it, whose undamped element modes the state norm would resolve.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Integrator {
    /// The `differential-equations` crate's Radau5 on the generic 2n system (its tolerance
    /// is RADAU5's global convention).
    Radau5,
    /// Our SDIRK4 on the second-order structure ([`super::sdirk`]): Newton at size n,
    /// nalgebra LU reused while the step size holds (the default).
    #[default]
    Sdirk4,
}

/// The default tolerances of a nonlinear run: rtol 1e-6, atol 1e-8 (local, per step, in
/// SDIRK4's weighted norm). Why: on the benchmarks above they give joint angles within
/// 3e-7 rad of a 100× tighter run (the issue-17 target is 1e-6 rad), where rtol 1e-8 costs
/// 3–4× the time for accuracy no one plots.
pub const NONLINEAR_TOLERANCES: Tolerances = Tolerances {
    rtol: 1e-6,
    atol: 1e-8,
};

/// Settings of a nonlinear run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonlinearOptions {
    /// Integrator tolerances (default [`NONLINEAR_TOLERANCES`]).
    pub tol: Tolerances,
    /// Interior points of each step at which events are checked (default 4; a stuck
    /// element's are skipped where the step ends show it far from release, see the module
    /// documentation).
    pub checks: usize,
    /// Most friction events in a run (default 100 000).
    pub max_events: usize,
    /// Step budget: accepted plus rejected steps of the whole run beyond one per sample
    /// (every sample ends a step; default 200 000). The run stops with
    /// [`SimError::Stopped`] when it is spent.
    ///
    /// Why this figure: at rtol 1e-8 the issue-17 benchmarks (two-link swings of up to 42
    /// dof, a 25-joint stick-slip run) take a few thousand steps, while a run whose
    /// solution runs away (a motor driven to 1e8 rad/s, where the arm's rotating-frame
    /// modes need steps of 1e-8 s) would otherwise go on until the wall-time budget.
    pub max_steps: usize,
    /// Wall-time budget of the run (default 60 s; `None`: unbounded).
    pub max_wall: Option<std::time::Duration>,
    /// The integrator (default [`Integrator::Sdirk4`]).
    pub integrator: Integrator,
    /// What SDIRK4's step-size control measures (default [`ErrorNorm::State`]; chains with
    /// continuous links run with [`ErrorNorm::Positions`], see [`ErrorNorm`]).
    pub norm: ErrorNorm,
}

impl Default for NonlinearOptions {
    fn default() -> Self {
        NonlinearOptions {
            tol: NONLINEAR_TOLERANCES,
            checks: 4,
            max_events: 100_000,
            max_steps: 200_000,
            max_wall: Some(std::time::Duration::from_secs(60)),
            integrator: Integrator::Sdirk4,
            norm: ErrorNorm::State,
        }
    }
}

struct Scratch {
    /// Outputs, for a feedback law.
    y: Vec<f64>,
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    u: Vec<f64>,
    f: Vec<f64>,
    m: DMatrix<f64>,
    lambda: Vec<f64>,
    /// NᵀMN and the reduced accelerations, for the constraint torques.
    mr: DMatrix<f64>,
    xi: Vec<f64>,
}

/// The equations in one mode, in reduced coordinates.
struct Reduced<'a, M: Mechanics> {
    mech: &'a M,
    inputs: &'a dyn Inputs,
    dry: &'a [Dry],
    modes: Vec<Contact>,
    free: Vec<usize>,
    piv: Vec<usize>,
    /// Stuck elements, in the order of `piv`.
    stuck: Vec<usize>,
    /// q̇_P = R q̇_F (ns × nf).
    r: DMatrix<f64>,
    /// The rows of R, contiguous (the projections read them at every evaluation).
    r_rows: Vec<Vec<f64>>,
    /// The LU of W_PS (ns × ns), for the constraint torques at every event check of a stuck
    /// element (constant in the mode).
    wps_lu: nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
    /// Positions when the mode began.
    anchor: Vec<f64>,
    /// Σ over slipping elements of −a σ w.
    slip: Vec<f64>,
    /// The inputs are evaluated at times clamped into this window: the open segment
    /// between two switches, so that a step ending on a switch sees the input's limit
    /// from inside (the switch time itself already carries the next piece's value).
    window: (f64, f64),
    scratch: RefCell<Scratch>,
}

impl<'a, M: Mechanics> Reduced<'a, M> {
    #[allow(clippy::too_many_arguments)]
    /// Set up the mode at `(q, q̇)`, making the stuck rates exactly zero.
    fn new(
        mech: &'a M,
        inputs: &'a dyn Inputs,
        dry: &'a [Dry],
        modes: &[Contact],
        q: &[f64],
        qd: &mut [f64],
        time: f64,
        window: (f64, f64),
    ) -> Result<Self> {
        let n = mech.dof();
        let stuck: Vec<usize> = (0..dry.len())
            .filter(|&e| modes[e] == Contact::Stuck)
            .collect();
        // Pivots: greedy elimination on W_Sᵀ with the largest remaining entry.
        let mut rows: Vec<Vec<f64>> = stuck.iter().map(|&e| dry[e].w.clone()).collect();
        let mut piv = Vec::new();
        for k in 0..rows.len() {
            let scale = rows[k].iter().fold(0.0f64, |a, x| a.max(x.abs()));
            let (p, v) = (0..n)
                .filter(|c| !piv.contains(c))
                .map(|c| (c, rows[k][c]))
                .fold((usize::MAX, 0.0f64), |best, (c, v)| {
                    if v.abs() > best.1.abs() { (c, v) } else { best }
                });
            if p == usize::MAX || v.abs() <= 1e-12 * scale.max(f64::MIN_POSITIVE) || scale == 0.0 {
                return Err(SimError::Friction {
                    time,
                    reason: "two stuck friction elements constrain the same motion".into(),
                });
            }
            for j in k + 1..rows.len() {
                let fac = rows[j][p] / v;
                if fac != 0.0 {
                    for c in 0..n {
                        rows[j][c] -= fac * rows[k][c];
                    }
                }
            }
            piv.push(p);
        }
        let free: Vec<usize> = (0..n).filter(|c| !piv.contains(c)).collect();
        let ns = stuck.len();
        let nf = free.len();
        let wps = DMatrix::from_fn(ns, ns, |i, k| dry[stuck[k]].w[piv[i]]);
        let wfs_t = DMatrix::from_fn(ns, nf, |k, j| dry[stuck[k]].w[free[j]]);
        let r = if ns == 0 {
            DMatrix::zeros(0, nf)
        } else {
            let lu = wps.transpose().lu();
            lu.solve(&(-wfs_t)).ok_or(SimError::Singular {
                what: "stuck friction constraints",
                time,
            })?
        };
        for (k, &p) in piv.iter().enumerate() {
            qd[p] = (0..nf).map(|j| r[(k, j)] * qd[free[j]]).sum();
        }
        let mut slip = vec![0.0; n];
        for (e, d) in dry.iter().enumerate() {
            if let Contact::Slip(sigma) = modes[e] {
                for c in 0..n {
                    slip[c] -= d.level * sigma * d.w[c];
                }
            }
        }
        Ok(Reduced {
            mech,
            inputs,
            dry,
            modes: modes.to_vec(),
            free,
            piv,
            stuck,
            r_rows: (0..r.nrows())
                .map(|k| r.row(k).iter().copied().collect())
                .collect(),
            r,
            wps_lu: wps.lu(),
            anchor: q.to_vec(),
            slip,
            window,
            scratch: RefCell::new(Scratch {
                y: vec![0.0; mech.outputs()],
                q: vec![0.0; n],
                qd: vec![0.0; n],
                qdd: vec![0.0; n],
                u: vec![0.0; inputs.count()],
                f: vec![0.0; n],
                m: DMatrix::zeros(n, n),
                lambda: vec![0.0; ns],
                mr: DMatrix::zeros(nf, nf),
                xi: vec![0.0; nf],
            }),
        })
    }

    fn nf(&self) -> usize {
        self.free.len()
    }

    /// The reduced state of full coordinates.
    fn reduce(&self, q: &[f64], qd: &[f64]) -> Vec<f64> {
        let mut y: Vec<f64> = self.free.iter().map(|&c| q[c]).collect();
        y.extend(self.free.iter().map(|&c| qd[c]));
        y
    }

    /// Full coordinates of a reduced state.
    fn expand(&self, y: &[f64], q: &mut [f64], qd: &mut [f64]) {
        let nf = self.nf();
        self.expand_qv(&y[..nf], &y[nf..], q, qd);
    }

    /// Full coordinates of reduced positions and rates.
    fn expand_qv(&self, yq: &[f64], yv: &[f64], q: &mut [f64], qd: &mut [f64]) {
        for (j, &c) in self.free.iter().enumerate() {
            q[c] = yq[j];
        }
        for (row, &p) in self.r_rows.iter().zip(&self.piv) {
            let dq: f64 = row
                .iter()
                .zip(yq)
                .zip(&self.free)
                .map(|((r, y), &c)| r * (y - self.anchor[c]))
                .sum();
            q[p] = self.anchor[p] + dq;
        }
        self.expand_rates(yv, qd);
    }

    /// Full rates (or accelerations) of reduced ones, N ξ̇, into `out`.
    fn expand_rates(&self, yv: &[f64], out: &mut [f64]) {
        for (j, &c) in self.free.iter().enumerate() {
            out[c] = yv[j];
        }
        for (row, &p) in self.r_rows.iter().zip(&self.piv) {
            out[p] = row.iter().zip(yv).map(|(r, y)| r * y).sum();
        }
    }

    /// N = [I on F; R on P] (n × nf): q̇ = N ξ̇.
    fn basis(&self) -> DMatrix<f64> {
        let n = self.mech.dof();
        let mut nb = DMatrix::zeros(n, self.nf());
        for (jj, &c) in self.free.iter().enumerate() {
            nb[(c, jj)] = 1.0;
            for (kk, &p) in self.piv.iter().enumerate() {
                nb[(p, jj)] = self.r[(kk, jj)];
            }
        }
        nb
    }

    /// The inputs (closed through the outputs if the law reads them) and the full forces
    /// with the slipping elements' friction at `(t, s.q, s.q̇)`, into `s.u` and `s.f`, and
    /// the full mass matrix into `s.m` if asked (in one call of the model).
    fn forces_at(&self, t: f64, s: &mut Scratch, with_mass: bool) {
        let n = s.q.len();
        self.inputs_at(t, &s.q, &s.qd, &mut s.y, &mut s.u);
        if with_mass {
            self.mech.mass_forces(&s.q, &s.qd, &s.u, &mut s.m, &mut s.f);
        } else {
            self.mech.forces(&s.q, &s.qd, &s.u, &mut s.f);
        }
        for c in 0..n {
            s.f[c] += self.slip[c];
        }
    }

    /// The inputs at `(t, q, q̇)` into `u` (closed through the outputs, into `y`, if the law
    /// reads them), at `t` clamped into the segment's window.
    fn inputs_at(&self, t: f64, q: &[f64], qd: &[f64], y: &mut [f64], u: &mut [f64]) {
        let tc = self.input_time(t);
        if self.inputs.reads_outputs() {
            self.mech.output(q, qd, y);
            self.inputs.eval_closed(tc, y, u);
        } else {
            self.inputs.eval(tc, u);
        }
    }

    /// The time the inputs are read at for `t`: clamped into the segment's window.
    fn input_time(&self, t: f64) -> f64 {
        t.clamp(self.window.0, self.window.1)
    }

    /// Nᵀ f of the full forces in `s.f`.
    fn project_force(&self, s: &Scratch, fr: &mut [f64]) {
        for (o, &ci) in fr.iter_mut().zip(&self.free) {
            *o = s.f[ci];
        }
        for (row, &p) in self.r_rows.iter().zip(&self.piv) {
            let fp = s.f[p];
            if fp != 0.0 {
                for (o, &rki) in fr.iter_mut().zip(row) {
                    *o += rki * fp;
                }
            }
        }
    }

    /// Nᵀ M N of the full mass matrix in `s.m`.
    fn project_mass(&self, s: &Scratch, mr: &mut DMatrix<f64>) {
        if self.stuck.is_empty() {
            // A slice copy: nalgebra's `copy_from` walks the entries through its strided
            // iterator (a tenth of a run of the elements chain).
            mr.as_mut_slice().copy_from_slice(s.m.as_slice());
            return;
        }
        // Column j of NᵀMN from column j of MN (the free column of M plus the pivot columns
        // weighted by R), one at a time on the contiguous storage: this runs at every
        // evaluation while an element sticks.
        let nf = self.nf();
        let n = s.m.nrows();
        let src = s.m.as_slice();
        let dst = mr.as_mut_slice();
        let mut v = vec![0.0; n];
        for (j, &c) in self.free.iter().enumerate() {
            v.copy_from_slice(&src[c * n..(c + 1) * n]);
            for (row, &p) in self.r_rows.iter().zip(&self.piv) {
                let rkj = row[j];
                if rkj != 0.0 {
                    for (o, x) in v.iter_mut().zip(&src[p * n..(p + 1) * n]) {
                        *o += rkj * x;
                    }
                }
            }
            let out = &mut dst[j * nf..(j + 1) * nf];
            for (o, &ci) in out.iter_mut().zip(&self.free) {
                *o = v[ci];
            }
            for (row, &p) in self.r_rows.iter().zip(&self.piv) {
                let vp = v[p];
                if vp != 0.0 {
                    for (o, &rki) in out.iter_mut().zip(row) {
                        *o += rki * vp;
                    }
                }
            }
        }
    }

    /// q̈ (full) and the constraint torques λ at `(t, q, q̇)` in `s`. False if the reduced
    /// mass matrix is not positive definite (a non-finite state).
    fn dynamics(&self, t: f64, s: &mut Scratch) -> bool {
        let n = s.q.len();
        self.forces_at(t, s, true);
        let nf = self.nf();
        if self.stuck.is_empty() {
            let Some(ch) = DenseCholesky::new(&s.m) else {
                return false;
            };
            s.qdd.copy_from_slice(&s.f);
            ch.solve(&mut s.qdd);
            return true;
        }
        // N = [I on F; R on P]: NᵀMN and Nᵀf, in the scratch's buffers (this runs at every
        // event check of a stuck element).
        let mut mr = std::mem::take(&mut s.mr);
        let mut xi = std::mem::take(&mut s.xi);
        self.project_mass(s, &mut mr);
        self.project_force(s, &mut xi);
        let solved = nf == 0
            || DenseCholesky::new(&mr)
                .map(|ch| ch.solve(&mut xi))
                .is_some();
        if solved {
            for (j, &c) in self.free.iter().enumerate() {
                s.qdd[c] = xi[j];
            }
            for (row, &p) in self.r_rows.iter().zip(&self.piv) {
                s.qdd[p] = row.iter().zip(xi.iter()).map(|(r, x)| r * x).sum();
            }
        }
        (s.mr, s.xi) = (mr, xi);
        if !solved {
            return false;
        }
        // λ = W_PS⁻¹ (M q̈ − f)_P.
        let resid = DVector::from_fn(self.piv.len(), |k, _| {
            let p = self.piv[k];
            (0..n).map(|c| s.m[(p, c)] * s.qdd[c]).sum::<f64>() - s.f[p]
        });
        match self.wps_lu.solve(&resid) {
            Some(l) => s.lambda.copy_from_slice(l.as_slice()),
            None => return false,
        }
        true
    }

    /// Event functions at a reduced state: σ·s for slipping elements, a − |λ| for stuck
    /// ones; `None` if the dynamics cannot be evaluated.
    fn events(&self, t: f64, y: &[f64]) -> Option<Vec<f64>> {
        self.events_with(t, y, true)
    }

    /// [`Self::events`], with the stuck elements' functions left NaN (neither triggering nor
    /// arming) unless `stuck` is set: they need an evaluation of the dynamics and a
    /// factorization, the slipping ones only the rates.
    fn events_with(&self, t: f64, y: &[f64], stuck: bool) -> Option<Vec<f64>> {
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        self.expand(y, &mut s.q, &mut s.qd);
        let need_lambda = stuck && !self.stuck.is_empty();
        if need_lambda && !self.dynamics(t, s) {
            return None;
        }
        let mut g = Vec::with_capacity(self.dry.len());
        for (e, d) in self.dry.iter().enumerate() {
            g.push(match self.modes[e] {
                Contact::Slip(sigma) => {
                    sigma * d.w.iter().zip(&s.qd).map(|(a, b)| a * b).sum::<f64>()
                }
                Contact::Stuck if !need_lambda => f64::NAN,
                Contact::Stuck => {
                    let k = self.stuck.iter().position(|&x| x == e).unwrap_or(0);
                    d.level - s.lambda.get(k).copied().unwrap_or(0.0).abs()
                }
            });
        }
        Some(g)
    }

    /// Whether every input is a straight line in time over `[t_a, t_b]`, to rounding, at the
    /// `k − 1` interior checkpoints of the event search: constant or linear pieces (a
    /// bang-bang, a ramp), over which λ's dependence on the inputs is what its values at the
    /// step ends show. False for a law that reads the outputs (judged by the state instead,
    /// which this does not evaluate). Cheap: inputs only, no dynamics.
    fn inputs_straight(&self, t_a: f64, t_b: f64, k: usize) -> bool {
        if self.inputs.reads_outputs() {
            return false;
        }
        let m = self.inputs.count();
        if m == 0 {
            return true;
        }
        let at = |t: f64, u: &mut [f64]| self.inputs.eval(self.input_time(t), u);
        let (mut ua, mut ub, mut u) = (vec![0.0; m], vec![0.0; m], vec![0.0; m]);
        at(t_a, &mut ua);
        at(t_b, &mut ub);
        (1..k).all(|i| {
            let s = i as f64 / k as f64;
            at(t_a + (t_b - t_a) * s, &mut u);
            (0..m).all(|j| {
                let chord = ua[j] + s * (ub[j] - ua[j]);
                let size = ua[j].abs().max(ub[j].abs()).max(u[j].abs());
                (u[j] - chord).abs() <= 1e-12 * size
            })
        })
    }

    /// Constraint torques of the stuck elements at full `(q, q̇)` (already projected).
    fn lambdas(&self, t: f64, q: &[f64], qd: &[f64]) -> Option<Vec<f64>> {
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        s.q.copy_from_slice(q);
        s.qd.copy_from_slice(qd);
        self.dynamics(t, s).then(|| s.lambda.clone())
    }
}

impl<M: Mechanics> System for Reduced<'_, M> {
    fn dim(&self) -> usize {
        2 * self.nf()
    }
    fn jacobian(&self, _t: f64, y: &[f64], j: &mut [f64]) -> bool {
        let Some((k, d)) = self.mech.linear_terms() else {
            return false;
        };
        let nf = self.nf();
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        self.expand(y, &mut s.q, &mut s.qd);
        self.mech.mass(&s.q, &mut s.m);
        let nb = self.basis();
        let nt = nb.transpose();
        let Some(ch) = (&nt * &s.m * &nb).cholesky() else {
            return false;
        };
        let kr = ch.solve(&(&nt * k * &nb));
        let dr = ch.solve(&(&nt * d * &nb));
        let dim = 2 * nf;
        j.fill(0.0);
        for i in 0..nf {
            j[(nf + i) * dim + i] = 1.0;
            for c in 0..nf {
                j[c * dim + nf + i] = -kr[(i, c)];
                j[(nf + c) * dim + nf + i] = -dr[(i, c)];
            }
        }
        true
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        let nf = self.nf();
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        self.expand(y, &mut s.q, &mut s.qd);
        if !self.dynamics(t, s) {
            dy.fill(f64::NAN);
            return;
        }
        dy[..nf].copy_from_slice(&y[nf..]);
        for (j, &c) in self.free.iter().enumerate() {
            dy[nf + j] = s.qdd[c];
        }
    }
}

impl<M: Mechanics> MassForce for Reduced<'_, M> {
    fn dof(&self) -> usize {
        self.nf()
    }
    fn mass_force(
        &self,
        t: f64,
        q: &[f64],
        v: &[f64],
        m: &mut DMatrix<f64>,
        f: &mut [f64],
    ) -> bool {
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        // Over the contiguous storage without an early exit, which vectorises (nalgebra's
        // strided iterator took a quarter of a 22-dof run here).
        let finite = |x: &[f64]| x.iter().fold(true, |a, v| a & v.is_finite());
        if self.stuck.is_empty() {
            // Nothing stuck: q, q̇ are the full coordinates and the model writes M and f in
            // place (the copies through the scratch were a twentieth of a 22-dof swing).
            self.inputs_at(t, q, v, &mut s.y, &mut s.u);
            self.mech.mass_forces(q, v, &s.u, m, f);
            for (fi, si) in f.iter_mut().zip(&self.slip) {
                *fi += si;
            }
            return finite(f) && finite(m.as_slice());
        }
        self.expand_qv(q, v, &mut s.q, &mut s.qd);
        self.forces_at(t, s, true);
        self.project_force(s, f);
        self.project_mass(s, m);
        finite(f) && finite(m.as_slice())
    }
    fn force(&self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> bool {
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        self.expand_qv(q, v, &mut s.q, &mut s.qd);
        self.forces_at(t, s, false);
        self.project_force(s, f);
        f.iter().all(|x| x.is_finite())
    }
    fn tangent(
        &self,
        t: f64,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        kt: &mut DMatrix<f64>,
        c: &mut DMatrix<f64>,
    ) -> bool {
        // A feedback law makes u a function of the state, which the model's tangents do not
        // include: differences then.
        if self.inputs.reads_outputs() {
            return false;
        }
        let n = self.mech.dof();
        let mut s = self.scratch.borrow_mut();
        let s = &mut *s;
        self.expand_qv(q, v, &mut s.q, &mut s.qd);
        self.inputs_at(t, &s.q, &s.qd, &mut s.y, &mut s.u);
        // The stuck elements' coordinates move as q = anchor + N ξ with N constant, so the
        // full acceleration is N a and the reduced tangents are Nᵀ (·) N.
        let mut af = vec![0.0; n];
        self.expand_rates(a, &mut af);
        let (mut ktf, mut cf) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        if !self.mech.tangent(&s.q, &s.qd, &af, &s.u, &mut ktf, &mut cf) {
            return false;
        }
        if self.stuck.is_empty() {
            kt.copy_from(&ktf);
            c.copy_from(&cf);
        } else {
            let nb = self.basis();
            let nt = nb.transpose();
            kt.copy_from(&(&nt * &ktf * &nb));
            c.copy_from(&(&nt * &cf * &nb));
        }
        let finite = |x: &[f64]| x.iter().fold(true, |acc, v| acc & v.is_finite());
        finite(kt.as_slice()) && finite(c.as_slice())
    }
}

/// Relative slack on a friction level when an element that reached it is released.
const LIMIT_REL: f64 = 1e-10;

/// Decide the friction modes at `(t, q, q̇)`: see the module docs. `fired[e]` marks an
/// element whose event just occurred (arrived at rest, or reached its holding limit).
#[allow(clippy::too_many_arguments)]
fn decide<M: Mechanics>(
    mech: &M,
    inputs: &dyn Inputs,
    dry: &[Dry],
    prev: Option<&[Contact]>,
    fired: &[bool],
    t: f64,
    q: &[f64],
    qd: &mut [f64],
    window: (f64, f64),
) -> Result<Vec<Contact>> {
    let mut modes: Vec<Contact> = dry
        .iter()
        .enumerate()
        .map(|(e, d)| match prev {
            None => {
                let s: f64 = d.w.iter().zip(qd.iter()).map(|(a, b)| a * b).sum();
                let scale: f64 = d.w.iter().zip(qd.iter()).map(|(a, b)| (a * b).abs()).sum();
                if s.abs() <= 1e-14 * scale || s == 0.0 {
                    Contact::Stuck
                } else {
                    Contact::Slip(s.signum())
                }
            }
            Some(p) => match p[e] {
                Contact::Slip(_) if fired[e] => Contact::Stuck,
                other => other,
            },
        })
        .collect();
    for _ in 0..=dry.len() {
        let mut qd_try = qd.to_vec();
        let red = Reduced::new(mech, inputs, dry, &modes, q, &mut qd_try, t, window)?;
        let lambda = red
            .lambdas(t, q, &qd_try)
            .ok_or(SimError::NonFiniteState { time: t })?;
        // The element whose holding torque most exceeds its level (a fired element at
        // exactly its level counts: it has reached the limit).
        let mut worst: Option<(usize, f64, f64)> = None;
        for (k, &e) in red.stuck.iter().enumerate() {
            let excess = lambda[k].abs() - dry[e].level;
            // A stuck element whose event fired has reached its limit (to rounding).
            let at_limit = fired[e]
                && prev.is_some_and(|p| p[e] == Contact::Stuck)
                && excess >= -LIMIT_REL * dry[e].level;
            let over = excess > 0.0 || at_limit;
            if over && worst.is_none_or(|(_, x, _)| excess > x) {
                worst = Some((e, excess, lambda[k]));
            }
        }
        match worst {
            None => {
                qd.copy_from_slice(&qd_try);
                return Ok(modes);
            }
            Some((e, _, l)) => {
                let sigma = if l > 0.0 { -1.0 } else { 1.0 };
                modes[e] = Contact::Slip(sigma);
            }
        }
    }
    Err(SimError::Friction {
        time: t,
        reason: "no consistent stick/slip state".into(),
    })
}

/// The integrator chosen by the options, from `(t0, y0)` towards `t_end`.
fn start<'a, M: Mechanics>(
    red: &'a Reduced<'a, M>,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    options: &NonlinearOptions,
    h0: f64,
) -> Result<Box<dyn Stepper + 'a>> {
    Ok(match options.integrator {
        Integrator::Sdirk4 => {
            Box::new(sdirk4(red, t0, y0, t_end, options.tol, h0)?.with_norm(options.norm))
        }
        Integrator::Radau5 => radau5(red, t0, y0, t_end, options.tol, h0)?,
    })
}

/// How far a run got, for the message of a run that stops.
#[derive(Clone, Copy, Debug, Default)]
struct Track {
    /// Accepted and rejected steps so far.
    steps: usize,
    /// Time reached.
    t: f64,
}

/// Run the nonlinear model from `(q0, q̇0)` at t = 0 over the grid.
///
/// The run is bounded by [`NonlinearOptions::max_steps`] and [`NonlinearOptions::max_wall`];
/// when a budget is spent, or the integrator cannot proceed (the step size falls to
/// rounding, the state stops being finite), it stops with [`SimError::Stopped`], which says
/// after how many steps, at which time of the run's end, and why.
#[allow(clippy::too_many_arguments)]
pub fn run<M: Mechanics>(
    mech: &M,
    dry: &[Dry],
    inputs: &dyn Inputs,
    q0: &[f64],
    qd0: &[f64],
    grid: Grid,
    options: NonlinearOptions,
    progress: Progress<'_>,
    observe: Option<Observer<'_>>,
) -> Result<Record> {
    let mut track = Track::default();
    let end = grid.time(grid.count.max(1) - 1);
    let stopped = |track: &Track, time: f64, reason: String| SimError::Stopped {
        steps: track.steps,
        time,
        end,
        reason,
    };
    match run_inner(
        mech, dry, inputs, q0, qd0, grid, options, progress, observe, &mut track,
    ) {
        Ok(r) => Ok(r),
        Err(SimError::StepSizeTooSmall { time }) => Err(stopped(
            &track,
            time,
            "the step size became too small (the integrator cannot proceed)".into(),
        )),
        Err(SimError::NonFiniteState { time }) => Err(stopped(
            &track,
            time,
            "the state is no longer finite".into(),
        )),
        Err(SimError::IntegratorFailed { time, reason }) => Err(stopped(&track, time, reason)),
        Err(e) => Err(e),
    }
}

#[allow(clippy::too_many_arguments)]
fn run_inner<M: Mechanics>(
    mech: &M,
    dry: &[Dry],
    inputs: &dyn Inputs,
    q0: &[f64],
    qd0: &[f64],
    grid: Grid,
    options: NonlinearOptions,
    progress: Progress<'_>,
    mut observe: Option<Observer<'_>>,
    track: &mut Track,
) -> Result<Record> {
    let started = std::time::Instant::now();
    let n = mech.dof();
    for (what, v) in [("initial q", q0), ("initial q̇", qd0)] {
        if v.len() != n {
            return Err(SimError::Shape {
                what,
                expected: n,
                found: v.len(),
            });
        }
    }
    if let Some(d) = dry.iter().find(|d| d.w.len() != n) {
        return Err(SimError::Shape {
            what: "friction direction",
            expected: n,
            found: d.w.len(),
        });
    }
    let count = grid.count.max(1);
    let end = grid.time(count - 1);
    let m = inputs.count();
    let p = mech.outputs();
    let mut rec = Record {
        t: Vec::with_capacity(count),
        y: vec![Vec::with_capacity(count); p],
        u: vec![Vec::with_capacity(count); m],
        stats: Stats::default(),
    };
    let mut ybuf = vec![0.0; p];
    let mut ubuf = vec![0.0; m];
    let mut sample = |rec: &mut Record, t: f64, q: &[f64], qd: &[f64]| -> Result<()> {
        mech.output(q, qd, &mut ybuf);
        inputs.eval_closed(t, &ybuf, &mut ubuf);
        if ybuf.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NonFiniteState { time: t });
        }
        rec.t.push(t);
        for i in 0..p {
            rec.y[i].push(ybuf[i]);
        }
        for j in 0..m {
            rec.u[j].push(ubuf[j]);
        }
        if let Some(obs) = observe.as_mut() {
            obs(t, q, qd);
        }
        Ok(())
    };

    // A pole of an input (1/(t − 1), log t, tan) is located before the run and refused, as
    // for linear runs, instead of the integrator's step size collapsing towards it. (Laws
    // that read the outputs are left to the integrator's finiteness checks.)
    super::singular::check_inputs(inputs, 0.0, end, &[])?;
    let mut q = q0.to_vec();
    let mut qd = qd0.to_vec();
    let mut u0 = vec![0.0; m];
    let mut y0 = vec![0.0; p];
    mech.output(&q, &qd, &mut y0);
    inputs.eval_closed(0.0, &y0, &mut u0);
    check_inputs(&u0, 0.0)?;
    let none = vec![false; dry.len()];
    let first = inputs.switches(0.0, end).first().copied().unwrap_or(end);
    let window0 = (0.0, first.next_down().max(0.0));
    let mut modes = decide(mech, inputs, dry, None, &none, 0.0, &q, &mut qd, window0)?;
    sample(&mut rec, 0.0, &q, &qd)?;
    let mut next = 1usize;
    let mut bounds = vec![0.0];
    let sw = inputs.switches(0.0, end);
    rec.stats.switches = sw.len();
    bounds.extend(sw);
    bounds.push(end);
    let mut h_hint = 0.0;
    let near = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs());
    let mut full_q = vec![0.0; n];
    let mut full_qd = vec![0.0; n];
    let mut reported = 0.0;

    for seg in bounds.windows(2) {
        let (sa, sb) = (seg[0], seg[1]);
        if sb <= sa {
            continue;
        }
        let mut t = sa;
        let window = (
            if sa > 0.0 { sa.next_up() } else { sa },
            sb.next_down().max(sa),
        );
        if sa > 0.0 {
            modes = decide(
                mech,
                inputs,
                dry,
                Some(&modes),
                &none,
                t,
                &q,
                &mut qd,
                window,
            )?;
        }
        'mode: loop {
            if t >= sb || near(t, sb) {
                break;
            }
            let red = Reduced::new(mech, inputs, dry, &modes, &q, &mut qd, t, window)?;
            let y0 = red.reduce(&q, &qd);
            let mut stepper: Box<dyn Stepper + '_> = if red.nf() == 0 {
                Box::new(Frozen::new(t, 0.25 * grid.dt.min(sb - sa)))
            } else {
                start(&red, t, &y0, sb, &options, h_hint)?
            };
            let g0 = red
                .events(t, &y0)
                .ok_or(SimError::NonFiniteState { time: t })?;
            let mut armed: Vec<bool> = (0..dry.len())
                .map(|e| match modes[e] {
                    Contact::Slip(_) => g0[e] > 0.0,
                    Contact::Stuck => g0[e] >= 0.0,
                })
                .collect();
            let mut yb = vec![0.0; y0.len()];
            // The event functions at the last two step ends of this mode (time, values), for
            // the stuck elements' skip test ([`stuck_far_from_release`]).
            let mut g_last: (f64, Vec<f64>) = (t, g0);
            let mut g_before: Option<(f64, Vec<f64>)> = None;
            loop {
                if stepper.t() >= sb || near(stepper.t(), sb) {
                    let (a, b, r) = stepper.counts();
                    rec.stats.steps += a;
                    rec.stats.rejected += b;
                    rec.stats.evaluations += r;
                    // Carry the end state into the next segment.
                    red.expand(stepper.y(), &mut q, &mut qd);
                    h_hint = stepper.h();
                    break 'mode;
                }
                // Steps end on every sample time, so samples are step ends (the dense
                // output, of lower order, only serves the event search).
                let y_start = stepper.y().to_vec();
                let target = match (next < count).then(|| grid.time(next)) {
                    Some(ts) if ts < sb && !near(ts, sb) => ts,
                    _ => sb,
                };
                let (a, b, _) = stepper.counts();
                track.steps = rec.stats.steps + rec.stats.rejected + a + b;
                track.t = stepper.t();
                let budget = options.max_steps.saturating_add(count);
                if track.steps >= budget {
                    return Err(SimError::Stopped {
                        steps: track.steps,
                        time: track.t,
                        end,
                        reason: format!(
                            "the step budget of {budget} steps ({} beyond one per sample, \
                             NonlinearOptions::max_steps) is spent",
                            options.max_steps
                        ),
                    });
                }
                if let Some(wall) = options.max_wall
                    && started.elapsed() > wall
                {
                    return Err(SimError::Stopped {
                        steps: track.steps,
                        time: track.t,
                        end,
                        reason: format!(
                            "the wall-time budget of {} s is spent (NonlinearOptions::max_wall)",
                            wall.as_secs_f64()
                        ),
                    });
                }
                stepper.step(target)?;
                let (tp, tn) = (stepper.t_prev(), stepper.t());
                // Event search over the checkpoints of this step. The step end first: the
                // stuck elements are checked inside the step only if it, with the two step
                // ends before, does not show them far from their release.
                let k = options.checks + 1;
                let g_end = red
                    .events(tn, stepper.y())
                    .ok_or(SimError::NonFiniteState { time: tn })?;
                // (Only a mode with a stuck element has anything to skip. Not with every
                // coordinate stuck: that stepper's steps follow no dynamics,
                // only the sample spacing. Nor when the inputs bend inside the step: an input
                // on a stuck rotor enters λ directly but not the free coordinates' equations,
                // so nothing else limits the step to its time scale.)
                let inside_stuck = !red.stuck.is_empty()
                    && (red.nf() == 0
                        || !stuck_far_from_release(
                            &modes,
                            g_before.as_ref(),
                            &g_last,
                            (tn, &g_end),
                        )
                        || !red.inputs_straight(tp, tn, k));
                let mut event: Option<(f64, f64)> = None;
                let mut lo = tp;
                for i in 1..=k {
                    let tau = if i == k {
                        tn
                    } else {
                        tp + (tn - tp) * i as f64 / k as f64
                    };
                    let g = if i == k {
                        yb.copy_from_slice(stepper.y());
                        g_end.clone()
                    } else {
                        stepper.interpolate(tau, &mut yb)?;
                        red.events_with(tau, &yb, inside_stuck)
                            .ok_or(SimError::NonFiniteState { time: tau })?
                    };
                    if (0..dry.len()).any(|e| triggers(modes[e], armed[e], g[e])) {
                        event = Some((lo, tau));
                        break;
                    }
                    for e in 0..dry.len() {
                        if g[e] > 0.0 {
                            armed[e] = true;
                        }
                    }
                    lo = tau;
                }
                let mut fired = vec![false; dry.len()];
                let upto = match event {
                    Some((a, b)) => {
                        let (te, g) = locate(&red, &mut *stepper, &modes, &armed, a, b)?;
                        // Which element switched is decided on the function that located
                        // the event (the re-integrated state may sit an ulp on the other
                        // side).
                        for e in 0..dry.len() {
                            fired[e] = triggers(modes[e], armed[e], g[e]);
                        }
                        // The state at the event by a step that ends on it (as accurate as
                        // any step end), not by the dense output.
                        yb = if red.nf() == 0 {
                            Vec::new()
                        } else {
                            let mut again = start(&red, tp, &y_start, te, &options, te - tp)?;
                            while !(again.t() >= te || near(again.t(), te)) {
                                again.step(te)?;
                            }
                            let (a, b, r) = again.counts();
                            rec.stats.steps += a;
                            rec.stats.rejected += b;
                            rec.stats.evaluations += r;
                            again.y().to_vec()
                        };
                        Some(te)
                    }
                    None => {
                        yb.copy_from_slice(stepper.y());
                        g_before = Some(std::mem::replace(&mut g_last, (tn, g_end)));
                        None
                    }
                };
                let t_rec = upto.unwrap_or(tn);
                while next < count {
                    let ts = grid.time(next);
                    if ts > t_rec && !near(ts, t_rec) {
                        break;
                    }
                    if near(ts, t_rec) {
                        red.expand(&yb, &mut full_q, &mut full_qd);
                    } else {
                        let mut yi = vec![0.0; yb.len()];
                        stepper.interpolate(ts.min(tn), &mut yi)?;
                        red.expand(&yi, &mut full_q, &mut full_qd);
                    }
                    sample(&mut rec, ts, &full_q, &full_qd)?;
                    next += 1;
                }
                if t_rec - reported > 0.005 * end {
                    reported = t_rec;
                    progress(t_rec / end);
                }
                if let Some(te) = upto {
                    red.expand(&yb, &mut q, &mut qd);
                    let (a, b, r) = stepper.counts();
                    rec.stats.steps += a;
                    rec.stats.rejected += b;
                    rec.stats.evaluations += r;
                    rec.stats.events += 1;
                    if rec.stats.events > options.max_events {
                        return Err(SimError::TooManyEvents {
                            time: te,
                            limit: options.max_events,
                        });
                    }
                    h_hint = stepper.h();
                    drop(stepper);
                    modes = decide(
                        mech,
                        inputs,
                        dry,
                        Some(&modes),
                        &fired,
                        te,
                        &q,
                        &mut qd,
                        window,
                    )?;
                    t = te;
                    continue 'mode;
                }
            }
        }
    }
    // Samples at the very end that the last step reached only to rounding.
    while next < count {
        let ts = grid.time(next);
        sample(&mut rec, ts, &q, &qd)?;
        next += 1;
    }
    progress(1.0);
    Ok(rec)
}

/// Whether every stuck element stays stuck over the step `(t_a, t_b]` by a local quadratic
/// model of its event function g = level − |λ| through the step ends `a`, `b` and the step
/// end before, `p`: the model's least value on the step is at least min(g_a, g_b) − |g''| h²/8,
/// and the step counts as safe when min(g_a, g_b) exceeds twice that dip plus the change
/// |g_b − g_a|. Why: each interior check of a stuck element is an evaluation of the dynamics
/// and a factorization, and while the holding torque is far from its level (most of a
/// stick phase) they can only confirm what the ends say. Without a step before in this mode,
/// or near the level, the interior points are checked as before.
fn stuck_far_from_release(
    modes: &[Contact],
    p: Option<&(f64, Vec<f64>)>,
    a: &(f64, Vec<f64>),
    b: (f64, &[f64]),
) -> bool {
    let Some(p) = p else {
        return !modes.contains(&Contact::Stuck);
    };
    let (h0, h1) = (a.0 - p.0, b.0 - a.0);
    if !(h0 > 0.0 && h1 > 0.0) {
        return !modes.contains(&Contact::Stuck);
    }
    modes.iter().enumerate().all(|(e, &mode)| {
        if mode != Contact::Stuck {
            return true;
        }
        let (gp, ga, gb) = (p.1[e], a.1[e], b.1[e]);
        let curvature = 2.0 * ((gb - ga) / h1 - (ga - gp) / h0) / (h0 + h1);
        let dip = curvature.abs() * h1 * h1 / 8.0;
        // NaN (an unevaluated value) fails the comparison: checked.
        ga.min(gb) > 2.0 * (dip + (gb - ga).abs())
    })
}

/// Whether an element's event function says its mode ends: a slipping element whose rate
/// has fallen to zero (after being positive) or turned against its direction, a stuck one
/// whose holding torque has reached its level.
fn triggers(mode: Contact, armed: bool, g: f64) -> bool {
    match mode {
        Contact::Slip(_) => g < 0.0 || (armed && g <= 0.0),
        Contact::Stuck => armed && g <= 0.0,
    }
}

/// Bisection for the first time in (a, b] where an event triggers; returns the time and
/// the event functions there.
fn locate<M: Mechanics>(
    red: &Reduced<'_, M>,
    stepper: &mut dyn Stepper,
    modes: &[Contact],
    armed: &[bool],
    mut a: f64,
    mut b: f64,
) -> Result<(f64, Vec<f64>)> {
    let mut y = vec![0.0; stepper.y().len()];
    let at = |stepper: &mut dyn Stepper, y: &mut Vec<f64>, t: f64| -> Result<Vec<f64>> {
        stepper.interpolate(t, y)?;
        red.events(t, y).ok_or(SimError::NonFiniteState { time: t })
    };
    let mut gb = at(stepper, &mut y, b)?;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let g = at(stepper, &mut y, m)?;
        if (0..g.len()).any(|e| triggers(modes[e], armed[e], g[e])) {
            b = m;
            gb = g;
        } else {
            a = m;
        }
    }
    Ok((b, gb))
}

#[cfg(test)]
mod tests {
    use super::super::tests::Law;
    use super::*;

    /// g sampled at 0, 1, 2 (the step is (1, 2]).
    fn far(g: impl Fn(f64) -> f64) -> bool {
        let modes = [Contact::Stuck];
        let p = (0.0, vec![g(0.0)]);
        let a = (1.0, vec![g(1.0)]);
        stuck_far_from_release(&modes, Some(&p), &a, (2.0, &[g(2.0)]))
    }

    #[test]
    fn interior_checks_are_skipped_only_far_from_the_release() {
        // Far and slowly varying: skipped.
        assert!(far(|t| 10.0 + 0.1 * t));
        assert!(far(|t| 10.0 - 0.5 * (t - 1.5).powi(2)));
        // Both ends positive, the quadratic through the three dips below zero inside.
        assert!(!far(|t| (t - 1.5).powi(2) - 0.01));
        // Positive but close to the level relative to the change over the step.
        assert!(!far(|t| 1.0 - 0.4 * t));
        // An unevaluated (NaN) or already released value: checked.
        assert!(!far(|_| f64::NAN));
        assert!(!far(|t| 1.0 - t));
        // No step before in this mode: checked; nothing stuck: nothing to check.
        let a = (1.0, vec![5.0]);
        assert!(!stuck_far_from_release(
            &[Contact::Stuck],
            None,
            &a,
            (2.0, &[5.0])
        ));
        assert!(stuck_far_from_release(
            &[Contact::Slip(1.0)],
            None,
            &a,
            (2.0, &[5.0])
        ));
    }

    /// A rotor J θ̈ = c t + k (x − θ) − λ holding a spring-mass m ẍ = −k (x − θ) that
    /// oscillates from x(0) = A: while stuck, x = A cos ωt and the holding torque is
    /// λ = c t + k A cos ωt, which swings towards the level a for many steps before it
    /// reaches it.
    struct Held;
    const J: f64 = 0.5;
    const K: f64 = 40.0;
    const MASS: f64 = 0.1;
    const C: f64 = 2.0;
    const A0: f64 = 0.01;
    const LEVEL: f64 = 1.0;

    impl Mechanics for Held {
        fn dof(&self) -> usize {
            2
        }
        fn outputs(&self) -> usize {
            2
        }
        fn mass(&self, _q: &[f64], m: &mut DMatrix<f64>) {
            m.fill(0.0);
            m[(0, 0)] = J;
            m[(1, 1)] = MASS;
        }
        fn forces(&self, q: &[f64], _qd: &[f64], u: &[f64], f: &mut [f64]) {
            let spring = K * (q[1] - q[0]);
            f[0] = u[0] + spring;
            f[1] = -spring;
        }
        fn output(&self, q: &[f64], _qd: &[f64], y: &mut [f64]) {
            y.copy_from_slice(q);
        }
    }

    /// The ramp u = c t.
    const RAMP: Law = Law(|t| C * t);

    /// u = 0.5 + exp(−((t − 30.5 ms)/0.15 ms)²/2): a pulse between two 1 ms samples, above
    /// the level for 0.35 ms (wider than the 0.2 ms between event checkpoints) and invisible
    /// at the samples (4e-3 there).
    const PULSE: Law = Law(|t| 0.5 + (-0.5 * ((t - 0.0305) / 1.5e-4).powi(2)).exp());

    /// `Held` from `(θ, x) = (0, x0)` at rest under `inputs`, the rotor's friction at `LEVEL`.
    fn run_held(inputs: &Law, x0: f64, grid: Grid, options: NonlinearOptions) -> Record {
        let dry = [Dry {
            w: vec![1.0, 0.0],
            level: LEVEL,
        }];
        run(
            &Held,
            &dry,
            inputs,
            &[0.0, x0],
            &[0.0, 0.0],
            grid,
            options,
            &mut |_| {},
            None,
        )
        .expect("runs")
    }

    #[test]
    fn an_input_that_bends_within_a_step_is_checked_inside_it() {
        // The oscillator at rest: while stuck λ = u(t), which the free coordinate's equation
        // never sees, so SDIRK's steps follow the 1 ms samples and the three step ends say
        // "far from release" just before the pulse. The release is where u first reaches
        // the level, 30.5 ms − 0.15 ms·√(2 ln 2).
        let release = 0.0305 - 1.5e-4 * (2.0 * 2f64.ln()).sqrt();
        let dt = 1e-3;
        let rec = run_held(
            &PULSE,
            0.0,
            Grid { dt, count: 41 },
            NonlinearOptions::default(),
        );
        assert!(rec.stats.events >= 1, "no release found");
        // Exactly still before the release, moved at the first sample after it.
        let first = rec.y[0].iter().position(|&x| x != 0.0).expect("it moves");
        assert!(
            rec.t[first] > release && rec.t[first] < release + dt,
            "first motion at {}, release {release}",
            rec.t[first]
        );
    }

    #[test]
    fn a_release_after_a_long_stick_is_located_where_the_holding_torque_reaches_the_level() {
        let omega = (K / MASS).sqrt();
        let lambda = |t: f64| C * t + K * A0 * (omega * t).cos();
        // The release: the first root of λ(t) = a, bracketed on a fine grid, then bisected.
        let mut t0 = 0.0;
        while lambda(t0 + 1e-4) < LEVEL {
            t0 += 1e-4;
        }
        let (mut lo, mut hi) = (t0, t0 + 1e-4);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if lambda(mid) < LEVEL {
                lo = mid
            } else {
                hi = mid
            }
        }
        let release = hi;
        assert!(release > 0.3, "many steps stuck first ({release})");
        // The slip after it by RK4 at 1e-6 s from the closed-form state at the release.
        let rhs = |t: f64, y: [f64; 4]| {
            let spring = K * (y[1] - y[0]);
            [y[2], y[3], (C * t + spring - LEVEL) / J, -spring / MASS]
        };
        let end = release + 0.05;
        let mut y = [
            0.0,
            A0 * (omega * release).cos(),
            0.0,
            -A0 * omega * (omega * release).sin(),
        ];
        let rk4 = |t: f64, y: [f64; 4], h: f64| -> [f64; 4] {
            let add = |y: [f64; 4], k: [f64; 4], s: f64| std::array::from_fn(|i| y[i] + s * k[i]);
            let k1 = rhs(t, y);
            let k2 = rhs(t + h / 2.0, add(y, k1, h / 2.0));
            let k3 = rhs(t + h / 2.0, add(y, k2, h / 2.0));
            let k4 = rhs(t + h, add(y, k3, h));
            std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
        };
        let mut t = release;
        let mut reference = Vec::new();
        let dt = 1e-3;
        let mut next = (release / dt).ceil() * dt;
        let h = 1e-6;
        while next <= end {
            while t + h < next {
                y = rk4(t, y, h);
                t += h;
            }
            // The last partial step onto the sample.
            y = rk4(t, y, next - t);
            t = next;
            reference.push((t, y[0]));
            next += dt;
        }
        let count = (end / dt).floor() as usize + 1;
        let options = NonlinearOptions {
            tol: Tolerances {
                rtol: 1e-10,
                atol: 1e-12,
            },
            ..NonlinearOptions::default()
        };
        let rec = run_held(&RAMP, A0, Grid { dt, count }, options);
        // Stuck exactly until the release.
        for (k, &ts) in rec.t.iter().enumerate() {
            if ts < release {
                assert_eq!(rec.y[0][k], 0.0, "stuck at {ts}");
            }
        }
        // Then θ as the reference: θ ≈ λ̇ (t − t*)³/(6J) after the release t*, so one found
        // Δt late leaves θ off by about λ̇ (t − t*)² Δt/(2J), 1e-8 rad already at Δt = 1e-6 s.
        for &(ts, theta) in &reference {
            let k = (ts / dt).round() as usize;
            assert!((rec.t[k] - ts).abs() < 1e-12);
            assert!(
                (rec.y[0][k] - theta).abs() < 1e-11,
                "t = {ts}: θ = {:e}, reference {theta:e}",
                rec.y[0][k]
            );
        }
        assert!(rec.y[0][count - 1] > 1e-6, "it slipped");
    }
}
