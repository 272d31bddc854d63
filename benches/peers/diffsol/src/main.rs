//! Peer benchmark (issue 17), outside the workspace: diffsol's stiff integrators (BDF,
//! ESDIRK34, TR-BDF2) on the two-link swing of `benches/nonlinear.rs`, against flexdyn's
//! SDIRK4 in the same build.
//!
//! diffsol takes `M y' = F(t, y)` with a constant mass matrix, so the configuration-dependent
//! M(q) goes inside the right-hand side: y = (q, v), y' = (v, M(q)⁻¹ f(q, v, u)), by a
//! Cholesky solve. Its Jacobian is exact, from flexdyn's tangents at the acceleration
//! a = M⁻¹ f: J = [[0, I], [−M⁻¹ K_t, −M⁻¹ C]] (K_t = ∂(M a − f)/∂q, C = −∂f/∂q̇), handed over
//! as the Jacobian-vector product diffsol's closure API asks for. diffsol assembles its dense
//! Newton matrix from 2n such products at one state, so the tangents and the two solves are
//! computed once per state and the products reuse them.
//!
//! `cargo run --release -j 1 [-- RUNS [JOINTS,...]]` (default 5 runs, 4,10,20 joints/link).

use std::cell::{Cell, RefCell};
use std::time::Instant;

use diffsol::{
    FaerLU, FaerMat, NalgebraLU, NalgebraMat, OdeBuilder, OdeEquations, OdeSolverMethod,
    OdeSolverStopReason, Vector, ode_solver::OdeSolverStatistics,
};
use nalgebra::{DMatrix, DVector};

use flexdyn::runtime::sim::{
    Grid, Inputs, Record,
    nonlinear::{Integrator, Mechanics, NonlinearOptions},
    ode::Tolerances,
};
use flexdyn::simulate::{ExperimentInputs, TapeMechanics};

const SWING: &str = include_str!("../../../models/two_link_swing.flex");

/// The timed runs' tolerances (flexdyn's default, the targets) and the reference's.
const RTOL: f64 = 1e-6;
const ATOL: f64 = 1e-8;
const REF_RTOL: f64 = 1e-8;
/// diffsol's step limit per solve (its default, 5000, is too few for these swings).
const MAX_STEPS: usize = 2_000_000;

/// The first-order form of M(q) q̈ = f(q, q̇, u) at fixed inputs u, with the factorization of
/// M and the Jacobian blocks of the last state asked about.
struct FirstOrder<'a> {
    mech: &'a TapeMechanics,
    n: usize,
    u: Vec<f64>,
    cache: RefCell<Cache>,
    /// Evaluations of M and f (each with a Cholesky factorization).
    evaluations: Cell<usize>,
    /// Evaluations of the tangents (one per Jacobian diffsol forms).
    tangents: Cell<usize>,
}

struct Cache {
    /// The state (q, v) the rest belongs to; empty before the first call.
    x: Vec<f64>,
    m: DMatrix<f64>,
    f: Vec<f64>,
    chol: Option<nalgebra::Cholesky<f64, nalgebra::Dyn>>,
    /// a = M⁻¹ f.
    a: DVector<f64>,
    /// Whether `ja`, `jb` belong to `x`.
    jac: bool,
    kt: DMatrix<f64>,
    c: DMatrix<f64>,
    /// −M⁻¹ K_t and −M⁻¹ C: the lower blocks of J.
    ja: DMatrix<f64>,
    jb: DMatrix<f64>,
}

impl<'a> FirstOrder<'a> {
    fn new(mech: &'a TapeMechanics, u: Vec<f64>) -> Self {
        let n = mech.dof();
        FirstOrder {
            mech,
            n,
            u,
            cache: RefCell::new(Cache {
                x: Vec::new(),
                m: DMatrix::zeros(n, n),
                f: vec![0.0; n],
                chol: None,
                a: DVector::zeros(n),
                jac: false,
                kt: DMatrix::zeros(n, n),
                c: DMatrix::zeros(n, n),
                ja: DMatrix::zeros(n, n),
                jb: DMatrix::zeros(n, n),
            }),
            evaluations: Cell::new(0),
            tangents: Cell::new(0),
        }
    }

    /// M, f, the factorization and a at `x`, unless they are there already.
    fn at(&self, c: &mut Cache, x: &[f64]) {
        if c.x == x {
            return;
        }
        let n = self.n;
        let (q, v) = x.split_at(n);
        self.mech.mass_forces(q, v, &self.u, &mut c.m, &mut c.f);
        self.evaluations.set(self.evaluations.get() + 1);
        // Unchecked, as in flexdyn's own integrator (runtime/src/sim/dense.rs): the peer's RHS
        // should not pay for the symmetry and finiteness checks of flexdyn_runtime::linalg.
        #[allow(clippy::disallowed_methods)]
        let chol = nalgebra::Cholesky::new(c.m.clone()).expect("M(q) positive definite");
        c.a.copy_from_slice(&c.f);
        chol.solve_mut(&mut c.a);
        c.chol = Some(chol);
        c.x.clear();
        c.x.extend_from_slice(x);
        c.jac = false;
    }

    fn rhs(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        let mut c = self.cache.borrow_mut();
        self.at(&mut c, x);
        y[..n].copy_from_slice(&x[n..]);
        y[n..].copy_from_slice(c.a.as_slice());
    }

    /// y = J(x) w.
    fn jvp(&self, x: &[f64], w: &[f64], y: &mut [f64]) {
        let n = self.n;
        let mut c = self.cache.borrow_mut();
        self.at(&mut c, x);
        if !c.jac {
            let c = &mut *c;
            let (q, v) = x.split_at(n);
            let exact = self
                .mech
                .tangent(q, v, c.a.as_slice(), &self.u, &mut c.kt, &mut c.c);
            assert!(exact, "TapeMechanics has analytic tangents");
            self.tangents.set(self.tangents.get() + 1);
            let chol = c.chol.as_ref().expect("factorized");
            c.ja.copy_from(&c.kt);
            chol.solve_mut(&mut c.ja);
            c.ja.neg_mut();
            c.jb.copy_from(&c.c);
            chol.solve_mut(&mut c.jb);
            c.jb.neg_mut();
            c.jac = true;
        }
        y[..n].copy_from_slice(&w[n..]);
        let (wq, wv) = w.split_at(n);
        for (i, yi) in y[n..].iter_mut().enumerate() {
            let mut s = 0.0;
            for j in 0..n {
                s += c.ja[(i, j)] * wq[j] + c.jb[(i, j)] * wv[j];
            }
            *yi = s;
        }
    }
}

/// Which diffsol method, on which linear-algebra backend.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Method {
    Bdf,
    Esdirk34,
    TrBdf2,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Backend {
    Nalgebra,
    Faer,
}

#[derive(Clone, Debug, Default)]
struct Work {
    steps: usize,
    error_test_failures: usize,
    newton_iterations: usize,
    lu_setups: usize,
    evaluations: usize,
    tangents: usize,
}

struct Case {
    mech: TapeMechanics,
    inputs: ExperimentInputs,
    grid: Grid,
    n: usize,
}

impl Case {
    fn new(src: &str) -> Self {
        let m = match flexdyn::dsl::load_str("bench.flex", src) {
            Ok(l) => l.model,
            Err(e) => panic!("{}", e.render()),
        };
        let exp = &m.experiments[0];
        let mech = TapeMechanics::new(&m).expect("tapes");
        let n = mech.dof();
        Case {
            inputs: ExperimentInputs::new(&m, exp).expect("inputs"),
            grid: Grid {
                dt: exp.sample.value,
                count: exp.samples(),
            },
            mech,
            n,
        }
    }

    /// flexdyn's own run (as benches/nonlinear.rs does it).
    fn flexdyn(&self, rtol: f64) -> Record {
        let options = NonlinearOptions {
            tol: Tolerances {
                rtol,
                atol: rtol * 1e-2,
            },
            integrator: Integrator::Sdirk4,
            max_wall: None,
            // The 42-dof reference at rtol 1e-10 needs more than the default budget.
            max_steps: MAX_STEPS,
            ..NonlinearOptions::default()
        };
        let z = vec![0.0; self.n];
        flexdyn::runtime::sim::nonlinear::run(
            &self.mech,
            self.mech.dry(),
            &self.inputs,
            &z,
            &z,
            self.grid,
            options,
            &mut |_| {},
            None,
        )
        .expect("flexdyn run")
    }

    /// The segments between input switches, each with its (constant) inputs.
    fn segments(&self) -> Vec<(f64, f64, Vec<f64>)> {
        let end = self.grid.end();
        let mut cuts = vec![0.0];
        cuts.extend(self.inputs.switches(0.0, end));
        cuts.push(end);
        cuts.windows(2)
            .map(|w| {
                let mid = 0.5 * (w[0] + w[1]);
                // The experiment's torques are piecewise constant, so one evaluation per
                // segment is exact; anything else would need u(t) inside the closures.
                assert!(
                    self.inputs.constant_near(mid),
                    "inputs constant between switches"
                );
                let mut u = vec![0.0; self.inputs.count()];
                self.inputs.eval(mid, &mut u);
                (w[0], w[1], u)
            })
            .collect()
    }

    /// A diffsol run: outputs at every sample, restarting at each input switch.
    fn diffsol(
        &self,
        method: Method,
        backend: Backend,
        rtol: f64,
        atol: f64,
    ) -> Result<(Record, Work), String> {
        let n = self.n;
        let outs = self.mech.outputs();
        let mut rec = Record {
            t: (0..self.grid.count).map(|k| self.grid.time(k)).collect(),
            y: vec![Vec::with_capacity(self.grid.count); outs],
            ..Record::default()
        };
        let mut work = Work::default();
        let mut x0 = vec![0.0; 2 * n];
        let mut yk = vec![0.0; outs];
        let mut record = |x: &[f64], rec: &mut Record| {
            self.mech.output(&x[..n], &x[n..], &mut yk);
            for (col, &v) in rec.y.iter_mut().zip(&yk) {
                col.push(v);
            }
        };
        record(&x0, &mut rec);
        let mut k = 1;
        let segments = self.segments();
        let last = segments.len() - 1;
        for (s, (t0, t1, u)) in segments.into_iter().enumerate() {
            let sys = FirstOrder::new(&self.mech, u);
            // The samples this segment owns: up to its end (the last one: all that are left).
            let mut times = Vec::new();
            while k < self.grid.count
                && (s == last || self.grid.time(k) <= t1 + 1e-12 * t1.max(1.0))
            {
                times.push(self.grid.time(k));
                k += 1;
            }
            macro_rules! solve {
                ($mat:ty, $lu:ty) => {{
                    let init = x0.clone();
                    let mut problem = OdeBuilder::<$mat>::new()
                        .t0(t0)
                        .rtol(rtol)
                        .atol([atol])
                        .rhs_implicit(
                            |x, _p, _t, y| sys.rhs(x, y),
                            |x, _p, _t, w, y| sys.jvp(x, w, y),
                        )
                        .init(move |_p, _t, y| y.copy_from_slice(&init), 2 * n)
                        .build()
                        .map_err(|e| format!("build: {e}"))?;
                    // The default (5000 per solve) stops every method before 0.6 s here.
                    problem.ode_options.max_number_timesteps = MAX_STEPS;
                    let err = |e: diffsol::DiffsolError| format!("solver: {e}");
                    match method {
                        Method::Bdf => drive(problem.bdf::<$lu>().map_err(err)?, t1, &times),
                        Method::Esdirk34 => {
                            drive(problem.esdirk34::<$lu>().map_err(err)?, t1, &times)
                        }
                        Method::TrBdf2 => drive(problem.tr_bdf2::<$lu>().map_err(err)?, t1, &times),
                    }?
                }};
            }
            let (states, end, st) = match backend {
                Backend::Nalgebra => solve!(NalgebraMat<f64>, NalgebraLU<f64>),
                Backend::Faer => solve!(FaerMat<f64>, FaerLU<f64>),
            };
            for x in &states {
                record(x, &mut rec);
            }
            x0 = end;
            work.steps += st.number_of_steps;
            work.error_test_failures += st.number_of_error_test_failures;
            work.newton_iterations += st.number_of_nonlinear_solver_iterations;
            work.lu_setups += st.number_of_linear_solver_setups;
            work.evaluations += sys.evaluations.get();
            work.tangents += sys.tangents.get();
        }
        assert_eq!(k, self.grid.count, "every sample recorded");
        Ok((rec, work))
    }

    /// What one piece of diffsol's work costs here: an evaluation (M, f, Cholesky), a
    /// Jacobian (tangents, two solves), a dense LU of the 2n × 2n Newton matrix.
    fn costs(&self) {
        let n = self.n;
        let mut u = vec![0.0; self.inputs.count()];
        self.inputs.eval(0.3, &mut u);
        let sys = FirstOrder::new(&self.mech, u);
        let x: Vec<f64> = (0..2 * n).map(|i| 0.1 * (i as f64).sin()).collect();
        let mut y = vec![0.0; 2 * n];
        let reps = 2000;
        let t = Instant::now();
        for r in 0..reps {
            let mut xr = x.clone();
            xr[0] += r as f64 * 1e-9;
            sys.rhs(&xr, &mut y);
        }
        let eval = t.elapsed().as_secs_f64() / reps as f64;
        let w = vec![0.0; 2 * n];
        let t = Instant::now();
        for r in 0..reps / 10 {
            let mut xr = x.clone();
            xr[0] += r as f64 * 1e-9;
            sys.jvp(&xr, &w, &mut y);
        }
        let jac = t.elapsed().as_secs_f64() / (reps / 10) as f64 - eval;
        let a = DMatrix::<f64>::from_fn(2 * n, 2 * n, |i, j| {
            if i == j {
                4.0 * n as f64
            } else {
                ((i * 7 + j * 3) % 11) as f64
            }
        });
        let t = Instant::now();
        for _ in 0..reps / 10 {
            // The factorization diffsol's NalgebraLU performs, unchecked.
            #[allow(clippy::disallowed_methods)]
            std::hint::black_box(a.clone().lu());
        }
        let lu = t.elapsed().as_secs_f64() / (reps / 10) as f64;
        eprintln!(
            "{n} dof: one evaluation (M, f, Cholesky) {:.1} µs; one Jacobian (tangents, 2 solves) {:.1} µs; one nalgebra LU of 2n x 2n {:.1} µs",
            eval * 1e6,
            jac * 1e6,
            lu * 1e6
        );
    }

    /// Largest relative difference between the exact Jacobian-vector product and a central
    /// difference of the right-hand side, over random states and directions: evidence that
    /// the Jacobian handed to diffsol is the right one.
    fn check_jacobian(&self) -> f64 {
        let n = self.n;
        let mut u = vec![0.0; self.inputs.count()];
        self.inputs.eval(0.3, &mut u);
        let sys = FirstOrder::new(&self.mech, u);
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut worst: f64 = 0.0;
        for _ in 0..4 {
            let x: Vec<f64> = (0..2 * n).map(|_| 2.0 * rnd()).collect();
            let w: Vec<f64> = (0..2 * n).map(|_| rnd()).collect();
            let mut jw = vec![0.0; 2 * n];
            sys.jvp(&x, &w, &mut jw);
            let h = 1e-6;
            let (mut fp, mut fm) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
            let xp: Vec<f64> = x.iter().zip(&w).map(|(a, b)| a + h * b).collect();
            let xm: Vec<f64> = x.iter().zip(&w).map(|(a, b)| a - h * b).collect();
            sys.rhs(&xp, &mut fp);
            sys.rhs(&xm, &mut fm);
            let scale = jw.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..2 * n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                worst = worst.max((fd - jw[i]).abs() / scale);
            }
        }
        worst
    }
}

/// A segment's interpolated states, its end state and diffsol's counters.
type Segment = (Vec<Vec<f64>>, Vec<f64>, OdeSolverStatistics);

/// Steps `solver` to `t1`, interpolating the state at `times` (ascending, within the
/// segment; one a rounding past `t1` gets the end state): the states, the end state, the work.
fn drive<'a, Eqn, S>(mut solver: S, t1: f64, times: &[f64]) -> Result<Segment, String>
where
    Eqn: OdeEquations<T = f64> + 'a,
    S: OdeSolverMethod<'a, Eqn>,
{
    solver
        .set_stop_time(t1)
        .map_err(|e| format!("stop time: {e}"))?;
    let mut states = Vec::with_capacity(times.len());
    loop {
        let reason = solver
            .step()
            .map_err(|e| format!("step at t = {}: {e}", solver.state().t))?;
        let t = solver.state().t;
        while states.len() < times.len() && times[states.len()] <= t {
            let x = solver
                .interpolate(times[states.len()])
                .map_err(|e| format!("interpolate: {e}"))?;
            states.push(x.clone_as_vec());
        }
        if matches!(reason, OdeSolverStopReason::TstopReached) {
            break;
        }
    }
    let end = solver.state().y.clone_as_vec();
    while states.len() < times.len() {
        states.push(end.clone());
    }
    Ok((states, end, solver.get_statistics().clone()))
}

/// Largest difference over the first `angles` outputs and every sample.
fn max_diff(a: &Record, b: &Record, angles: usize) -> f64 {
    (0..angles)
        .flat_map(|i| a.y[i].iter().zip(&b.y[i]).map(|(x, y)| (x - y).abs()))
        .fold(0.0, f64::max)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

/// Median wall time of `runs` calls of `f`, and the last result (or the first error).
fn timed<T>(runs: usize, mut f: impl FnMut() -> Result<T, String>) -> Result<(f64, T), String> {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        let r = f()?;
        times.push(t.elapsed().as_secs_f64());
        last = Some(r);
    }
    Ok((median(times), last.expect("runs >= 1")))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let runs: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    let list = |i: usize| -> Option<Vec<f64>> {
        args.get(i)
            .map(|s| s.split(',').filter_map(|x| x.trim().parse().ok()).collect())
    };
    let joints: Vec<usize> = list(2)
        .map(|v| v.into_iter().map(|x| x as usize).collect())
        .unwrap_or_else(|| vec![4, 10, 20]);
    // Further tolerances (atol = rtol/100) for a work-precision comparison.
    let extra: Vec<f64> = list(3).unwrap_or_default();
    let backends: Vec<Backend> = match std::env::var("PEER_BACKEND").as_deref() {
        Ok("faer") => vec![Backend::Faer],
        Ok("both") => vec![Backend::Nalgebra, Backend::Faer],
        _ => vec![Backend::Nalgebra],
    };
    let methods: Vec<Method> = match std::env::var("PEER_METHODS") {
        Ok(s) => s
            .split(',')
            .filter_map(|m| match m.trim() {
                "bdf" => Some(Method::Bdf),
                "esdirk34" => Some(Method::Esdirk34),
                "trbdf2" => Some(Method::TrBdf2),
                _ => None,
            })
            .collect(),
        Err(_) => vec![Method::Bdf, Method::Esdirk34, Method::TrBdf2],
    };
    let mut tols = vec![(RTOL, ATOL)];
    tols.extend(extra.iter().map(|&r| (r, r * 1e-2)));
    let ref_rtol = tols.iter().fold(REF_RTOL, |a, &(r, _)| a.min(r * 1e-2));
    // Outputs q1, q2 (rad).
    let angles = 2;
    println!(
        "two-link swing; accuracy: max |Δ(q1, q2)| over {} samples from flexdyn SDIRK4 at rtol {ref_rtol:e}, atol {:e}; wall: median of {runs} runs",
        Case::new(SWING).grid.count,
        ref_rtol * 1e-2
    );
    println!(
        "| dof | solver | rtol | wall (median) | steps | rejected | Newton its | LU setups | f evals | tangents | accuracy (rad) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for &j in &joints {
        let c = Case::new(&SWING.replace("joints = 4", &format!("joints = {j}")));
        eprintln!(
            "{} dof: exact Jacobian-vector product vs central differences of the RHS: max rel. diff {:.1e}",
            c.n,
            c.check_jacobian()
        );
        if std::env::var_os("PEER_COSTS").is_some() {
            c.costs();
        }
        let reference = c.flexdyn(ref_rtol);
        if std::env::var_os("PEER_CROSS").is_some() {
            // diffsol at a tight tolerance: a second code's answer beside the reference.
            match c.diffsol(Method::Bdf, Backend::Nalgebra, 1e-10, 1e-12) {
                Ok((r, w)) => eprintln!(
                    "{} dof: diffsol BDF at rtol 1e-10 vs the reference: {:.2e} rad ({} steps)",
                    c.n,
                    max_diff(&r, &reference, angles),
                    w.steps
                ),
                Err(e) => eprintln!("{} dof: diffsol BDF at rtol 1e-10 failed: {e}", c.n),
            }
        }
        for &(rtol, atol) in &tols {
            let (wall, r) = timed(runs, || Ok(c.flexdyn(rtol))).expect("flexdyn runs");
            println!(
                "| {} | flexdyn SDIRK4 | {rtol:.0e} | {:.1} ms | {} | {} | — | — | {} | — | {:.1e} |",
                c.n,
                wall * 1e3,
                r.stats.steps,
                r.stats.rejected,
                r.stats.evaluations,
                max_diff(&r, &reference, angles)
            );
            for &b in &backends {
                for &m in &methods {
                    let name = format!("diffsol {m:?} ({b:?})");
                    match timed(runs, || c.diffsol(m, b, rtol, atol)) {
                        Err(e) => println!("| {} | {name} | {rtol:.0e} | failed: {e} |", c.n),
                        Ok((wall, (r, w))) => println!(
                            "| {} | {name} | {rtol:.0e} | {:.1} ms | {} | {} | {} | {} | {} | {} | {:.1e} |",
                            c.n,
                            wall * 1e3,
                            w.steps,
                            w.error_test_failures,
                            w.newton_iterations,
                            w.lu_setups,
                            w.evaluations,
                            w.tangents,
                            max_diff(&r, &reference, angles)
                        ),
                    }
                }
            }
        }
    }
}
