//! Simulation stage, the stiff integrator of mechanical systems `M(t, q) q̈ = f(t, q, q̇)`:
//! an L-stable, stiffly accurate singly diagonally implicit Runge–Kutta method (Hairer &
//! Wanner's SDIRK4: 5 stages, order 4, embedded order 3, γ = 1/4; *Solving ODEs II*,
//! §IV.6, Table 6.5) whose Newton iterations use the second-order structure.
//!
//! **Why SDIRK and why this form.** Every stage of an SDIRK method solves one implicit
//! equation with the same γ, so the stages share one iteration matrix, and for the state
//! `y = (q, v)` that equation reduces to n unknowns: with `Q = q̂ + hγ V` the stage is
//! `R(V) = M(Q) (V − v̂) − hγ f(Q, V) = 0`, whose Newton matrix is
//! `G = M + hγ C + (hγ)² K_t`, `C = −∂f/∂q̇`, `K_t = ∂(M(q) a − f)/∂q` (a held fixed).
//! `G` is factored once per step size by nalgebra's LU at size n (not 2n), no mass matrix is
//! inverted inside the iteration, and `C`, `K_t` are refreshed only when the iteration
//! converges slowly (a simplified Newton method: the Jacobian only steers convergence, the
//! result is the collocation of the true equations). Radau IIA (order 5) would take fewer,
//! costlier steps and needs a complex factorization; the 5 real stages here reuse one real
//! one.
//!
//! **Error control**: the embedded order-3 difference, filtered by `(I − hγJ)⁻¹` (through
//! the same factorization, as RADAU5 does) so that stiff components do not inflate it;
//! weighted RMS norm with `atol + rtol·|y|` per component (local tolerances).
//!
//! **Dense output**: quintic Hermite for q (q, q̇, q̈ at both ends of the step) and cubic for
//! q̇, used for sampling and for the event search.

#![allow(non_snake_case)]

use nalgebra::{DMatrix, DVector};

use super::dense::{DenseCholesky, DenseLu};
use super::ode::{Stepper, Tolerances};
use super::{Result, SimError};

/// A mechanical system in (possibly reduced) coordinates: `M(t, q) q̈ = f(t, q, q̇)`.
pub trait MassForce {
    /// Number of coordinates n (the state has 2n components, q then q̇).
    fn dof(&self) -> usize;
    /// `M(t, q)` (symmetric positive definite) and `f(t, q, q̇)` at once; false if they cannot
    /// be evaluated (a non-finite state).
    fn mass_force(&self, t: f64, q: &[f64], v: &[f64], m: &mut DMatrix<f64>, f: &mut [f64])
    -> bool;
    /// `f(t, q, q̇)` alone.
    fn force(&self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> bool;
    /// The tangent matrices `K_t = ∂(M(q) a − f)/∂q` and `C = −∂f/∂q̇` at `(t, q, q̇)` with the
    /// acceleration `a`, if the system knows them; false to have them by finite differences.
    fn tangent(
        &self,
        _t: f64,
        _q: &[f64],
        _v: &[f64],
        _a: &[f64],
        _kt: &mut DMatrix<f64>,
        _c: &mut DMatrix<f64>,
    ) -> bool {
        false
    }
}

/// What the step-size control measures the embedded error on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum ErrorNorm {
    /// Every state component, positions and rates, each against its own `atol + rtol·|y|`.
    #[default]
    State,
    /// The positions, and each rate's error times the step size (what it moves the position
    /// by within the step), both against the position's tolerance. Why: an undamped model
    /// with stiff modes (beam elements) has rates whose fast ringing is large while the
    /// positions it moves are tiny; the state norm then resolves those modes (steps of
    /// 5e-6 s on issue 17's elements(8) swing, which never finished in 60 s), the position
    /// norm steps over them with the L-stable method's damping of what it cannot follow
    /// (1.3 s, joint angles within 2e-6 rad of Radau5 at rtol 1e-8). Undamped lumped chains
    /// fare the same (the 10-joint-per-link swing without joint damping spends the
    /// 200,000-step budget under the state norm), but the rates are then controlled only
    /// through the positions; the facade's `simulate` chooses this norm for chains with
    /// continuous links and for lumped chains with a mode damped below ζ = 1e-3.
    Positions,
}

const GAMMA: f64 = 0.25;
const C: [f64; 5] = [0.25, 0.75, 11.0 / 20.0, 0.5, 1.0];
/// Lower triangle of A without the diagonal (γ).
const A: [[f64; 4]; 5] = [
    [0.0, 0.0, 0.0, 0.0],
    [0.5, 0.0, 0.0, 0.0],
    [17.0 / 50.0, -1.0 / 25.0, 0.0, 0.0],
    [371.0 / 1360.0, -137.0 / 2720.0, 15.0 / 544.0, 0.0],
    [25.0 / 24.0, -49.0 / 48.0, 125.0 / 16.0, -85.0 / 12.0],
];
/// b − b̂ (b is A's last row with γ: the method is stiffly accurate).
const D: [f64; 5] = [
    25.0 / 24.0 - 59.0 / 48.0,
    -49.0 / 48.0 + 17.0 / 96.0,
    125.0 / 16.0 - 225.0 / 32.0,
    0.0,
    0.25,
];

/// The Butcher tableau (c, full A, b, b̂), for the order-condition tests.
#[cfg(test)]
pub(crate) fn tableau() -> ([f64; 5], [[f64; 5]; 5], [f64; 5], [f64; 5]) {
    let mut a = [[0.0; 5]; 5];
    for i in 0..5 {
        a[i][..4].copy_from_slice(&A[i]);
        a[i][i] = GAMMA;
    }
    let b = a[4];
    let mut bh = [0.0; 5];
    for i in 0..5 {
        bh[i] = b[i] - D[i];
    }
    (C, a, b, bh)
}

/// Newton iterations per stage before the step is retried.
const MAX_NEWTON: usize = 7;
/// A step whose Newton iterations contracted more slowly than this has the Jacobian
/// refreshed before the next one: a refresh costs 2n evaluations, an iteration one, and at
/// this rate a stale matrix costs some three extra iterations per stage.
const REFRESH_RATE: f64 = 0.1;

/// Newton's stopping test: the estimated remaining error below this fraction κ of the local
/// tolerance, `κ = max(10ε/rtol, min(0.03, √rtol))` (Hairer's SDIRK4 and RADAU5).
///
/// Why not a fixed 0.03: the stage derivatives are recovered as `(V − v̂)/(hγ)` and the
/// solution combines them with weights up to |a₅ⱼ|/γ ≈ 31, so a Newton error δ in V
/// reaches the new state as some 30 δ: at κ = 0.03 the iteration error, not the truncation
/// error, set the global error (≈ 350 rtol on the test pendulum, against ≈ rtol at √rtol).
fn newton_tol(rtol: f64) -> f64 {
    (10.0 * f64::EPSILON / rtol).max(0.03f64.min(rtol.sqrt()))
}

/// The SDIRK4 stepper over a [`MassForce`] system.
pub struct Sdirk<'a, S: MassForce> {
    sys: &'a S,
    n: usize,
    tol: Tolerances,
    t: f64,
    t_prev: f64,
    h: f64,
    /// State (q, v) at `t` and the acceleration there.
    y: Vec<f64>,
    a: Vec<f64>,
    /// The same at `t_prev`, for the dense output.
    y_prev: Vec<f64>,
    a_prev: Vec<f64>,
    /// Jacobian pieces at the last refresh, and whether they were computed at this step.
    mj: DMatrix<f64>,
    kt: DMatrix<f64>,
    cj: DMatrix<f64>,
    jac_fresh: bool,
    have_jac: bool,
    /// Newton's contraction rate estimate carried between stages and steps (for the first
    /// iteration's stopping test) and the worst one of the last attempt.
    eta: f64,
    worst_rate: f64,
    /// Newton's stopping fraction κ of the tolerance ([`newton_tol`]), and its iterations
    /// per stage ([`MAX_NEWTON`]).
    kappa: f64,
    max_newton: usize,
    /// What the error control measures ([`ErrorNorm`]).
    norm: ErrorNorm,
    /// LU of G for the step size `lu_h`, and the one before it (same Jacobian) with its
    /// step size. Why two: a step cut short to land on a sample time needs its own G, and
    /// the next step returns to the size before; keeping that one saves a factorization per
    /// sample (a third of them on the 25-joint friction run, sampled every 1 ms).
    lu: Option<DenseLu>,
    lu_h: f64,
    lu_spare: Option<(f64, DenseLu)>,
    /// Step-size growth cap (1 right after a rejection).
    facmax: f64,
    accepted: usize,
    rejected: usize,
    evals: usize,
    jacobians: usize,
    factorizations: usize,
    // Scratch.
    m: DMatrix<f64>,
    f: Vec<f64>,
    vs: Vec<Vec<f64>>,
    as_: Vec<Vec<f64>>,
}

impl<S: MassForce> std::fmt::Debug for Sdirk<'_, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sdirk")
            .field("n", &self.n)
            .field("t", &self.t)
            .field("h", &self.h)
            .finish()
    }
}

/// SDIRK4 from `(t0, y0 = (q0, v0))`; `h0` is a first step-size hint (0: estimated).
pub fn sdirk4<'a, S: MassForce>(
    sys: &'a S,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    tol: Tolerances,
    h0: f64,
) -> Result<Sdirk<'a, S>> {
    let n = sys.dof();
    if y0.len() != 2 * n {
        return Err(SimError::Shape {
            what: "integrator state",
            expected: 2 * n,
            found: y0.len(),
        });
    }
    if y0.iter().any(|x| !x.is_finite()) {
        return Err(SimError::NonFiniteState { time: t0 });
    }
    let mut s = Sdirk {
        sys,
        n,
        tol,
        norm: ErrorNorm::State,
        t: t0,
        t_prev: t0,
        h: 0.0,
        y: y0.to_vec(),
        a: vec![0.0; n],
        y_prev: y0.to_vec(),
        a_prev: vec![0.0; n],
        mj: DMatrix::zeros(n, n),
        kt: DMatrix::zeros(n, n),
        cj: DMatrix::zeros(n, n),
        jac_fresh: false,
        have_jac: false,
        eta: 1.0,
        worst_rate: 0.0,
        kappa: newton_tol(tol.rtol),
        max_newton: MAX_NEWTON,
        lu: None,
        lu_h: 0.0,
        lu_spare: None,
        facmax: 5.0,
        accepted: 0,
        rejected: 0,
        evals: 0,
        jacobians: 0,
        factorizations: 0,
        m: DMatrix::zeros(n, n),
        f: vec![0.0; n],
        vs: vec![vec![0.0; n]; 5],
        as_: vec![vec![0.0; n]; 5],
    };
    let (q, v) = y0.split_at(n);
    let mut a = vec![0.0; n];
    if !s.acceleration(t0, q, v, &mut a) {
        return Err(SimError::NonFiniteState { time: t0 });
    }
    s.a.copy_from_slice(&a);
    s.a_prev.copy_from_slice(&a);
    let span = t_end - t0;
    s.h = if h0 > 0.0 {
        h0.min(span)
    } else {
        // ‖y‖/‖y'‖ in the error norm, as Hairer's starting-step heuristic.
        let (mut d0, mut d1) = (0.0, 0.0);
        for i in 0..n {
            let sq = tol.atol + tol.rtol * y0[i].abs();
            let sv = tol.atol + tol.rtol * y0[n + i].abs();
            d0 += (y0[i] / sq).powi(2) + (y0[n + i] / sv).powi(2);
            d1 += (y0[n + i] / sq).powi(2) + (a[i] / sv).powi(2);
        }
        let (d0, d1) = ((d0 / (2 * n) as f64).sqrt(), (d1 / (2 * n) as f64).sqrt());
        let h = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h.min(span).max(1e-12 * span.abs().max(1e-300))
    };
    Ok(s)
}

impl<S: MassForce> Sdirk<'_, S> {
    /// The same stepper with error norm `norm` (default [`ErrorNorm::State`]).
    pub fn with_norm(mut self, norm: ErrorNorm) -> Self {
        self.norm = norm;
        self
    }

    /// q̈ = M⁻¹ f at a point.
    fn acceleration(&mut self, t: f64, q: &[f64], v: &[f64], out: &mut [f64]) -> bool {
        self.evals += 1;
        if !self.sys.mass_force(t, q, v, &mut self.m, &mut self.f) {
            return false;
        }
        let Some(ch) = DenseCholesky::new(&self.m) else {
            return false;
        };
        out.copy_from_slice(&self.f);
        ch.solve(out);
        out.iter().all(|x| x.is_finite())
    }

    /// (Jacobian refreshes, LU factorizations) so far.
    pub fn linear_algebra_counts(&self) -> (usize, usize) {
        (self.jacobians, self.factorizations)
    }

    /// Refresh M, K_t, C at the current point (finite differences unless the system
    /// knows them).
    fn refresh_jacobian(&mut self) -> bool {
        let n = self.n;
        let (t, q, v) = (self.t, self.y[..n].to_vec(), self.y[n..].to_vec());
        // Both factorizations go first: a refresh that fails half-way has overwritten M, K_t
        // or C, and neither may then pass for G of the new matrices.
        self.lu = None;
        self.lu_spare = None;
        self.jacobians += 1;
        self.evals += 1;
        if !self.sys.mass_force(t, &q, &v, &mut self.mj, &mut self.f) {
            return false;
        }
        let a = self.a.clone();
        if !self.sys.tangent(t, &q, &v, &a, &mut self.kt, &mut self.cj) {
            // Forward differences of r(q, v) = M(q) a − f(q, v): one-sided, step √ε·scale
            // (the Jacobian only steers Newton's convergence).
            let f0 = self.f.clone();
            let r0: Vec<f64> = (0..n)
                .map(|i| (0..n).map(|j| self.mj[(i, j)] * a[j]).sum::<f64>() - f0[i])
                .collect();
            let mut qp = q.clone();
            let mut m1 = DMatrix::zeros(n, n);
            let mut f1 = vec![0.0; n];
            for c in 0..n {
                let d = f64::EPSILON.sqrt() * q[c].abs().max(1e-2);
                qp[c] = q[c] + d;
                self.evals += 1;
                if !self.sys.mass_force(t, &qp, &v, &mut m1, &mut f1) {
                    return false;
                }
                qp[c] = q[c];
                for i in 0..n {
                    let r1 = (0..n).map(|j| m1[(i, j)] * a[j]).sum::<f64>() - f1[i];
                    self.kt[(i, c)] = (r1 - r0[i]) / d;
                }
            }
            let mut vp = v.clone();
            for c in 0..n {
                let d = f64::EPSILON.sqrt() * v[c].abs().max(1e-2);
                vp[c] = v[c] + d;
                self.evals += 1;
                if !self.sys.force(t, &q, &vp, &mut f1) {
                    return false;
                }
                vp[c] = v[c];
                for i in 0..n {
                    self.cj[(i, c)] = -(f1[i] - f0[i]) / d;
                }
            }
        }
        self.have_jac = true;
        self.jac_fresh = true;
        self.eta = 1.0;
        true
    }

    /// Factor G = M + hγ C + (hγ)² K_t for step size h.
    fn factor(&mut self, h: f64) -> bool {
        // The spare serves if its step size is h's (the same 0.1 % as `step`'s test); the
        // current factorization, if any, becomes the spare.
        let previous = self.lu.take().map(|lu| (self.lu_h, lu));
        match self.lu_spare.take() {
            Some((hs, lu)) if (h - hs).abs() <= 1e-3 * h => {
                self.lu_spare = previous;
                self.lu = Some(lu);
                self.lu_h = hs;
                return true;
            }
            other => self.lu_spare = previous.or(other),
        }
        let hg = h * GAMMA;
        let g = &self.mj + &self.cj * hg + &self.kt * (hg * hg);
        self.factorizations += 1;
        self.lu = DenseLu::new(&g);
        self.lu_h = h;
        self.lu.is_some()
    }

    fn solve_g(&self, r: &mut DVector<f64>) -> bool {
        match &self.lu {
            Some(lu) => {
                lu.solve(r.as_mut_slice());
                true
            }
            None => false,
        }
    }

    /// Weight of component i of the state (0 ≤ i < 2n).
    fn scale(&self, i: usize, y_new: &[f64]) -> f64 {
        self.tol.atol + self.tol.rtol * self.y[i].abs().max(y_new[i].abs())
    }

    /// One attempt at a step of size h: `Ok(Some(err))` with the new state in `y_new`,
    /// `a_new`, or `Ok(None)` if Newton failed to converge.
    fn attempt(&mut self, h: f64, y_new: &mut [f64], a_new: &mut [f64]) -> Option<f64> {
        let n = self.n;
        let hg = h * GAMMA;
        let (q0, v0) = (self.y[..n].to_vec(), self.y[n..].to_vec());
        let mut qh = vec![0.0; n];
        let mut vh = vec![0.0; n];
        let mut qs = vec![0.0; n];
        let mut vcur = vec![0.0; n];
        let mut r = DVector::zeros(n);
        let mut dv = DVector::zeros(n);
        let mut m = DMatrix::zeros(n, n);
        let mut f = vec![0.0; n];
        self.worst_rate = 0.0;
        for st in 0..5 {
            qh.copy_from_slice(&q0);
            vh.copy_from_slice(&v0);
            for j in 0..st {
                let w = h * A[st][j];
                if w != 0.0 {
                    for i in 0..n {
                        qh[i] += w * self.vs[j][i];
                        vh[i] += w * self.as_[j][i];
                    }
                }
            }
            // Newton starts from the acceleration extrapolated linearly to the stage time:
            // through (0, a₀) and the previous stage, or for the first stage through the
            // previous step's ends (an O(h²) guess, where a₀ alone is O(h)).
            let (tb, ab) = if st == 0 {
                (self.t_prev - self.t, &self.a_prev)
            } else {
                (C[st - 1] * h, &self.as_[st - 1])
            };
            let w = if tb != 0.0 { C[st] * h / tb } else { 0.0 };
            for i in 0..n {
                let a_guess = self.a[i] + w * (ab[i] - self.a[i]);
                vcur[i] = vh[i] + hg * a_guess;
            }
            let ts = self.t + C[st] * h;
            let (kappa, max_newton) = (self.kappa, self.max_newton);
            let mut prev_norm = f64::INFINITY;
            let mut rate: f64 = 0.5;
            let mut converged = false;
            for it in 0..max_newton {
                for i in 0..n {
                    qs[i] = qh[i] + hg * vcur[i];
                }
                self.evals += 1;
                if !self.sys.mass_force(ts, &qs, &vcur, &mut m, &mut f) {
                    return None;
                }
                // r = hγ f − M (V − V_h), M by one matrix-vector product (the indexed double
                // loop checked bounds on every entry): column by column on the contiguous
                // storage, with the products and the order of sums of nalgebra's
                // `gemv(-1, M, δV, 0)` (the same bits), whose strided loop did not vectorise.
                for i in 0..n {
                    dv[i] = vcur[i] - vh[i];
                }
                let rs = r.as_mut_slice();
                for (j, col) in m.as_slice().chunks_exact(n.max(1)).enumerate() {
                    let x = dv[j];
                    if j == 0 {
                        for (ri, mij) in rs.iter_mut().zip(col) {
                            *ri = -mij * x;
                        }
                    } else {
                        for (ri, mij) in rs.iter_mut().zip(col) {
                            *ri += -mij * x;
                        }
                    }
                }
                for i in 0..n {
                    r[i] += hg * f[i];
                }
                if !self.solve_g(&mut r) {
                    return None;
                }
                let mut norm = 0.0;
                for i in 0..n {
                    vcur[i] += r[i];
                    // δV moves Q by hγ δV too.
                    let sq = self.tol.atol + self.tol.rtol * qs[i].abs();
                    let sv = self.tol.atol + self.tol.rtol * vcur[i].abs();
                    norm += (hg * r[i] / sq).powi(2) + (r[i] / sv).powi(2);
                }
                let norm = (norm / (2 * n) as f64).sqrt();
                if !norm.is_finite() {
                    return None;
                }
                if it > 0 {
                    rate = norm / prev_norm;
                    self.worst_rate = self.worst_rate.max(rate);
                    if rate >= 0.99 {
                        return None;
                    }
                    self.eta = rate / (1.0 - rate);
                }
                // The first iteration is judged by the last known contraction (Hairer's
                // η = max(η_old, ·)^0.8), later ones by this stage's. The floor is 1e-3, not
                // ε: an iteration that reached rounding measures a rate of 0, which would
                // let every later first iterate pass unchecked.
                let eta = if it == 0 {
                    self.eta.max(1e-3).powf(0.8)
                } else {
                    self.eta
                };
                if eta * norm <= kappa {
                    converged = true;
                    break;
                }
                // Too slow to converge within the iterations left.
                if it > 0 && rate.powi((max_newton - 1 - it) as i32) / (1.0 - rate) * norm > kappa {
                    return None;
                }
                prev_norm = norm;
            }
            if !converged {
                return None;
            }
            for i in 0..n {
                self.vs[st][i] = vcur[i];
                self.as_[st][i] = (vcur[i] - vh[i]) / hg;
            }
        }
        // Stiffly accurate: the last stage is the new state.
        for i in 0..n {
            y_new[i] = qh[i] + hg * self.vs[4][i];
            y_new[n + i] = self.vs[4][i];
            a_new[i] = self.as_[4][i];
        }
        // Embedded error, filtered by (I − hγJ)⁻¹: G ẽ_v = M e_v − hγ K_t e_q, ẽ_q = e_q + hγ ẽ_v.
        let mut eq = vec![0.0; n];
        let mut ev = vec![0.0; n];
        for st in 0..5 {
            if D[st] != 0.0 {
                for i in 0..n {
                    eq[i] += h * D[st] * self.vs[st][i];
                    ev[i] += h * D[st] * self.as_[st][i];
                }
            }
        }
        let eqv = DVector::from_column_slice(&eq);
        let evv = DVector::from_column_slice(&ev);
        let mut rhs = &self.mj * &evv - (&self.kt * &eqv) * hg;
        if !self.solve_g(&mut rhs) {
            return None;
        }
        let mut err = 0.0;
        for i in 0..n {
            let e_q = eq[i] + hg * rhs[i];
            let e_v = match self.norm {
                ErrorNorm::State => rhs[i] / self.scale(n + i, y_new),
                ErrorNorm::Positions => h * rhs[i] / self.scale(i, y_new),
            };
            err += (e_q / self.scale(i, y_new)).powi(2) + e_v.powi(2);
        }
        let err = (err / (2 * n) as f64).sqrt();
        if !err.is_finite() || y_new.iter().any(|x| !x.is_finite()) {
            return None;
        }
        Some(err)
    }
}

impl<S: MassForce> Stepper for Sdirk<'_, S> {
    fn t(&self) -> f64 {
        self.t
    }
    fn t_prev(&self) -> f64 {
        self.t_prev
    }
    fn h(&self) -> f64 {
        self.h
    }
    fn y(&self) -> &[f64] {
        &self.y
    }
    fn step(&mut self, t_end: f64) -> Result<()> {
        let n = self.n;
        let mut y_new = vec![0.0; 2 * n];
        let mut a_new = vec![0.0; n];
        let mut fails = 0usize;
        loop {
            let remaining = t_end - self.t;
            if remaining <= 4.0 * f64::EPSILON * self.t.abs() {
                // Within rounding of the end: nothing to integrate.
                self.t_prev = self.t;
                self.y_prev.copy_from_slice(&self.y);
                self.a_prev.copy_from_slice(&self.a);
                self.t = t_end;
                return Ok(());
            }
            // Stretch the step onto t_end rather than leave a sliver.
            let mut h = self.h.min(remaining);
            if h > 0.9 * remaining {
                h = remaining;
            }
            if h <= 4.0 * f64::EPSILON * self.t.abs().max(f64::MIN_POSITIVE) || fails > 60 {
                return Err(SimError::StepSizeTooSmall { time: self.t });
            }
            if !self.have_jac && !self.refresh_jacobian() {
                return Err(SimError::NonFiniteState { time: self.t });
            }
            // Refactor G unless h is within 0.1 % of the factored one (same matrix, to rounding
            // of the step-size choice, which the error control does not need).
            if self.lu.is_none() || (h - self.lu_h).abs() > 1e-3 * h {
                // (Within 0.1 % the factored matrix serves: it only steers Newton; the step
                // itself is taken with h, so a step never passes t_end.)
                if !self.factor(h) {
                    if !self.jac_fresh && self.refresh_jacobian() && self.factor(h) {
                        // fine: a fresh Jacobian was invertible
                    } else {
                        self.h *= 0.5;
                        fails += 1;
                        self.rejected += 1;
                        continue;
                    }
                }
            }
            match self.attempt(h, &mut y_new, &mut a_new) {
                None => {
                    // Newton did not converge: a fresh Jacobian first, then a smaller step.
                    fails += 1;
                    self.rejected += 1;
                    if !self.jac_fresh {
                        if !self.refresh_jacobian() {
                            return Err(SimError::NonFiniteState { time: self.t });
                        }
                    } else {
                        self.h = 0.5 * h;
                    }
                    self.facmax = 1.0;
                }
                Some(err) => {
                    let fac = 0.9 * err.max(1e-10).powf(-0.25);
                    if err <= 1.0 {
                        self.t_prev = self.t;
                        self.t = if h == remaining { t_end } else { self.t + h };
                        std::mem::swap(&mut self.y_prev, &mut self.y);
                        std::mem::swap(&mut self.a_prev, &mut self.a);
                        self.y.copy_from_slice(&y_new);
                        self.a.copy_from_slice(&a_new);
                        self.accepted += 1;
                        self.jac_fresh = false;
                        if self.worst_rate > REFRESH_RATE {
                            // Slow contraction: the matrix is stale for where the motion is.
                            self.have_jac = false;
                        }
                        let grow = fac.clamp(0.2, self.facmax);
                        let truncated = h < self.h;
                        if truncated {
                            // A step cut short to land on t_end says little about growth.
                            if grow < 1.0 {
                                self.h = h * grow;
                            }
                        } else if !(1.0..=1.2).contains(&grow) {
                            self.h = h * grow;
                        } else {
                            // Keep h (and the factorization) for small changes.
                            self.h = h;
                        }
                        self.facmax = 5.0;
                        return Ok(());
                    }
                    fails += 1;
                    self.rejected += 1;
                    self.h = h * fac.clamp(0.2, 1.0);
                    self.facmax = 1.0;
                }
            }
        }
    }
    fn interpolate(&mut self, t: f64, out: &mut [f64]) -> Result<()> {
        let n = self.n;
        let h = self.t - self.t_prev;
        if h <= 0.0 {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let s = ((t - self.t_prev) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let (s4, s5) = (s3 * s, s3 * s2);
        let h0 = 1.0 - 10.0 * s3 + 15.0 * s4 - 6.0 * s5;
        let h1 = s - 6.0 * s3 + 8.0 * s4 - 3.0 * s5;
        let h2 = 0.5 * s2 - 1.5 * s3 + 1.5 * s4 - 0.5 * s5;
        let h3 = 10.0 * s3 - 15.0 * s4 + 6.0 * s5;
        let h4 = -4.0 * s3 + 7.0 * s4 - 3.0 * s5;
        let h5 = 0.5 * s3 - s4 + 0.5 * s5;
        let c00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let c10 = s3 - 2.0 * s2 + s;
        let c01 = -2.0 * s3 + 3.0 * s2;
        let c11 = s3 - s2;
        let (y0, y1, a0, a1) = (&self.y_prev, &self.y, &self.a_prev, &self.a);
        for i in 0..n {
            out[i] = h0 * y0[i]
                + h * h1 * y0[n + i]
                + h * h * h2 * a0[i]
                + h3 * y1[i]
                + h * h4 * y1[n + i]
                + h * h * h5 * a1[i];
            out[n + i] = c00 * y0[n + i] + h * c10 * a0[i] + c01 * y1[n + i] + h * c11 * a1[i];
        }
        Ok(())
    }
    fn counts(&self) -> (usize, usize, usize) {
        (self.accepted, self.rejected, self.evals)
    }
}

#[cfg(test)]
mod tests {

    use super::*;

    #[test]
    fn tableau_satisfies_the_order_conditions() {
        // Order 4 for b (8 conditions), order 3 for b̂ (4), c = A·1.
        let (c, a, b, bh) = tableau();
        for i in 0..5 {
            let s: f64 = a[i].iter().sum();
            assert!((s - c[i]).abs() < 1e-14, "row {i}");
        }
        let dot = |x: &[f64; 5], y: &[f64; 5]| (0..5).map(|i| x[i] * y[i]).sum::<f64>();
        let mv = |y: &[f64; 5]| {
            let mut r = [0.0; 5];
            for i in 0..5 {
                r[i] = (0..5).map(|j| a[i][j] * y[j]).sum();
            }
            r
        };
        let sq = |y: &[f64; 5]| y.map(|x| x * x);
        let cc = sq(&c);
        let ac = mv(&c);
        for (w, order) in [(&b, 4), (&bh, 3)] {
            let one = [1.0; 5];
            let mut conds = vec![
                (dot(w, &one), 1.0),
                (dot(w, &c), 0.5),
                (dot(w, &cc), 1.0 / 3.0),
                (dot(w, &ac), 1.0 / 6.0),
            ];
            if order == 4 {
                let ccc = c.map(|x| x * x * x);
                let cac: [f64; 5] = std::array::from_fn(|i| c[i] * ac[i]);
                conds.extend([
                    (dot(w, &ccc), 0.25),
                    (dot(w, &cac), 0.125),
                    (dot(w, &mv(&cc)), 1.0 / 12.0),
                    (dot(w, &mv(&ac)), 1.0 / 24.0),
                ]);
            }
            for (k, (got, want)) in conds.into_iter().enumerate() {
                assert!((got - want).abs() < 1e-13, "order {order}, condition {k}");
            }
        }
        // b̂ is of order exactly 3 (else the error estimate would vanish).
        let ccc = c.map(|x| x * x * x);
        assert!((dot(&bh, &ccc) - 0.25).abs() > 1e-6);
    }

    /// `M(q) q̈ = −½ M'(q) q̇² − V'(q)` with M = 1 + ½ cos q, V = −(g/l) cos q... a pendulum
    /// with a configuration-dependent inertia; energy E = ½ M q̇² + V is conserved.
    struct Pendulum;
    impl Pendulum {
        fn energy(y: &[f64]) -> f64 {
            0.5 * (1.0 + 0.5 * y[0].cos()) * y[1] * y[1] - 9.81 * y[0].cos()
        }
    }
    impl MassForce for Pendulum {
        fn dof(&self) -> usize {
            1
        }
        fn mass_force(
            &self,
            t: f64,
            q: &[f64],
            v: &[f64],
            m: &mut DMatrix<f64>,
            f: &mut [f64],
        ) -> bool {
            m[(0, 0)] = 1.0 + 0.5 * q[0].cos();
            self.force(t, q, v, f)
        }
        fn force(&self, _t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> bool {
            // M' = −½ sin q.
            f[0] = 0.25 * q[0].sin() * v[0] * v[0] - 9.81 * q[0].sin();
            true
        }
    }

    fn integrate<S: MassForce>(sys: &S, y0: &[f64], t_end: f64, tol: Tolerances) -> Vec<f64> {
        let mut s = sdirk4(sys, 0.0, y0, t_end, tol, 0.0).expect("start");
        while s.t() < t_end {
            s.step(t_end).expect("step");
        }
        s.y().to_vec()
    }

    #[test]
    fn undamped_pendulum_conserves_energy() {
        let y0 = [2.5, 0.0]; // a large swing, 143°
        let tol = Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
        };
        let y = integrate(&Pendulum, &y0, 10.0, tol);
        let (e0, e1) = (Pendulum::energy(&y0), Pendulum::energy(&y));
        assert!((e1 - e0).abs() < 1e-7 * e0.abs(), "energy {e0} → {e1}");
    }

    #[test]
    fn agrees_with_a_run_at_100x_tighter_tolerance() {
        let y0 = [2.5, 0.0];
        let loose = Tolerances {
            rtol: 1e-8,
            atol: 1e-10,
        };
        let tight = Tolerances {
            rtol: 1e-10,
            atol: 1e-12,
        };
        let a = integrate(&Pendulum, &y0, 5.0, loose);
        let b = integrate(&Pendulum, &y0, 5.0, tight);
        // The global error within 2·rtol (measured: 1.0e-9 rad, 2.7e-9 rad/s; with Newton
        // stopped at 0.03 of the tolerance it was 3.5e-6 rad).
        assert!((a[0] - b[0]).abs() < 2e-8, "{} vs {}", a[0], b[0]);
        assert!((a[1] - b[1]).abs() < 2e-8, "{} vs {}", a[1], b[1]);
    }

    /// A stiff damped oscillator `q̈ + c q̇ + k q = 0`, k = 1e8, c = 2e4 (critically damped,
    /// λ = −1e4 double) plus a slow unit one: closed forms.
    struct Stiff;
    impl MassForce for Stiff {
        fn dof(&self) -> usize {
            2
        }
        fn mass_force(
            &self,
            t: f64,
            q: &[f64],
            v: &[f64],
            m: &mut DMatrix<f64>,
            f: &mut [f64],
        ) -> bool {
            m.fill_with_identity();
            self.force(t, q, v, f)
        }
        fn force(&self, _t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> bool {
            f[0] = -1e8 * q[0] - 2e4 * v[0];
            f[1] = -q[1];
            true
        }
    }

    #[test]
    fn stiff_components_do_not_limit_the_step() {
        let tol = Tolerances {
            rtol: 1e-8,
            atol: 1e-10,
        };
        let mut s = sdirk4(&Stiff, 0.0, &[1e-3, 1.0, 0.0, 0.0], 10.0, tol, 0.0).expect("start");
        while s.t() < 10.0 {
            s.step(10.0).expect("step");
        }
        let y = s.y();
        assert!((y[1] - 10f64.cos()).abs() < 1e-6, "slow: {}", y[1]);
        assert!((y[3] + 10f64.sin()).abs() < 1e-6, "slow rate: {}", y[3]);
        assert!(y[0].abs() < 1e-12, "stiff part decayed: {}", y[0]);
        let (acc, rej, _) = s.counts();
        // The stiff mode's time scale is 1e-4 s: an explicit method would need ≥ 1e5 steps.
        assert!(acc + rej < 3000, "{acc} accepted, {rej} rejected");
    }

    #[test]
    fn dense_output_is_exact_for_a_quintic_in_q() {
        // Hermite data from q(t) = t⁵ + t (v = 5t⁴ + 1, a = 20t³) on [0.2, 0.7].
        let tol = Tolerances::default();
        let mut s = sdirk4(&Pendulum, 0.0, &[0.0, 0.0], 1.0, tol, 0.0).expect("start");
        let p = |t: f64| [t.powi(5) + t, 5.0 * t.powi(4) + 1.0, 20.0 * t.powi(3)];
        let (a, b) = (0.2, 0.7);
        s.t_prev = a;
        s.t = b;
        s.y_prev = vec![p(a)[0], p(a)[1]];
        s.a_prev = vec![p(a)[2]];
        s.y = vec![p(b)[0], p(b)[1]];
        s.a = vec![p(b)[2]];
        let mut out = [0.0; 2];
        for k in 0..=10 {
            let t = a + (b - a) * k as f64 / 10.0;
            s.interpolate(t, &mut out).expect("interpolate");
            assert!((out[0] - p(t)[0]).abs() < 1e-14, "q at {t}");
            // Cubic Hermite for v: error ≤ h⁴/384·max|v⁗| = 0.5⁴/384·120.
            assert!((out[1] - p(t)[1]).abs() < 0.5f64.powi(4) / 384.0 * 120.0 + 1e-14);
        }
    }

    /// A manufactured solution `q*(t) = sin 2t + t²/2` of a nonlinear, time-dependent system:
    /// `M(q) = 2 + cos q`, `f(t, q, v) = M(q) q̈*(t) − 4 (q − q*) − (v − v*)`, so that q*
    /// solves it exactly from consistent initial values.
    struct Manufactured;
    impl Manufactured {
        fn exact(t: f64) -> [f64; 3] {
            let (s, c) = (2.0 * t).sin_cos();
            [s + 0.5 * t * t, 2.0 * c + t, 1.0 - 4.0 * s]
        }
    }
    impl MassForce for Manufactured {
        fn dof(&self) -> usize {
            1
        }
        fn mass_force(
            &self,
            t: f64,
            q: &[f64],
            v: &[f64],
            m: &mut DMatrix<f64>,
            f: &mut [f64],
        ) -> bool {
            m[(0, 0)] = 2.0 + q[0].cos();
            self.force(t, q, v, f)
        }
        fn force(&self, t: f64, q: &[f64], v: &[f64], f: &mut [f64]) -> bool {
            let [qs, vs, acc] = Self::exact(t);
            f[0] = (2.0 + q[0].cos()) * acc - 4.0 * (q[0] - qs) - (v[0] - vs);
            true
        }
    }

    /// `steps` steps of fixed size to `t_end` (fresh Jacobian and factorization each step,
    /// no error control), with the largest error estimate met.
    fn fixed_steps<S: MassForce>(sys: &S, y0: &[f64], t_end: f64, steps: usize) -> (Vec<f64>, f64) {
        // The tolerance here only sets Newton's stopping test (κ·1e-9 ≈ 3e-14).
        let tol = Tolerances {
            rtol: 1e-9,
            atol: 1e-9,
        };
        let mut s = sdirk4(sys, 0.0, y0, t_end, tol, 0.0).expect("start");
        // Newton to convergence, however many iterations the coarse steps need.
        s.max_newton = 50;
        let h = t_end / steps as f64;
        let n = sys.dof();
        let (mut y_new, mut a_new) = (vec![0.0; 2 * n], vec![0.0; n]);
        let mut est: f64 = 0.0;
        for k in 0..steps {
            assert!(s.refresh_jacobian() && s.factor(h));
            est = est.max(
                s.attempt(h, &mut y_new, &mut a_new)
                    .expect("Newton converges"),
            );
            s.t = (k + 1) as f64 * h;
            s.y.copy_from_slice(&y_new);
            s.a.copy_from_slice(&a_new);
        }
        (s.y.clone(), est)
    }

    #[test]
    fn global_error_falls_as_h_to_the_fourth() {
        // Fixed steps h = 1/8, 1/16, 1/32 over [0, 2] against the closed form: the observed
        // order log2(e(h)/e(h/2)) must be 4 ± 0.4 (an order-3 or wrongly weighted tableau
        // gives ≤ 3; the stage times c enter through f's time dependence).
        let [q0, v0, _] = Manufactured::exact(0.0);
        let [q2, v2, _] = Manufactured::exact(2.0);
        let errs: Vec<f64> = [16, 32, 64]
            .iter()
            .map(|&k| {
                let (y, _) = fixed_steps(&Manufactured, &[q0, v0], 2.0, k);
                (y[0] - q2).abs().max((y[1] - v2).abs())
            })
            .collect();
        for w in errs.windows(2) {
            let p = (w[0] / w[1]).log2();
            assert!(
                (p - 4.0).abs() < 0.4,
                "observed order {p:.2} from errors {errs:?}"
            );
        }
        // And the embedded estimate (an order-3 solution's error, local: h⁴) falls by ≈ 16
        // per halving as well.
        let e1 = fixed_steps(&Manufactured, &[q0, v0], 2.0, 16).1;
        let e2 = fixed_steps(&Manufactured, &[q0, v0], 2.0, 32).1;
        let p = (e1 / e2).log2();
        assert!(
            (p - 4.0).abs() < 0.6,
            "estimate's order {p:.2} ({e1:e} → {e2:e})"
        );
    }
}
