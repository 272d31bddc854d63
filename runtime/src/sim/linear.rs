//! Simulation stage, linear models: `M q̈ + D q̇ + K q = B u`, `y = Cq q + Cv q̇`, advanced
//! by exact discretisation.
//!
//! **Coordinates.** The undamped modes Φ of `(K, M)` (runtime [`crate::linear::modal_analysis`])
//! are used only as a well-conditioned change of coordinates `q = Φ η`: the transformed
//! matrices `Mm = ΦᵀMΦ`, `Km = ΦᵀKΦ`, `Dm = ΦᵀDΦ`, `Bm = ΦᵀB` are formed from the original
//! ones and kept *full* (not assumed diagonal), so the transformation is exact up to the
//! rounding of these products, whatever the accuracy of Φ. The state is frequency-scaled,
//! `z = [S η; η̇]` with `S = diag(ω_i)` (1 for rigid-body modes), so that
//!
//! ```text
//! z' = A z + B u,   A = [[0, S], [−Mm⁻¹Km S⁻¹, −Mm⁻¹Dm]],   B = [0; Mm⁻¹Bm].
//! ```
//!
//! Its entries are of size ω (not ω²), and A = (skew) − (positive semidefinite) + O(ε): the
//! flow is a contraction, ‖e^{Ah}‖₂ ≤ 1, which is what keeps the matrix exponential
//! accurate for stiff chains (a 40-joint chain has ω up to 1.4e6 rad/s). A modal closed
//! form would need the complex eigenvectors of A, which are ill-conditioned near critical
//! damping and do not exist for an undamped rigid mode (a Jordan block); the Padé
//! exponential of this A has neither problem.
//!
//! **Propagators.** For a step h and an input that is a polynomial of degree p in
//! τ = (t − t₀)/h, one exponential of the augmented matrix (Van Loan's block form)
//!
//! ```text
//! W = [[A h, B h, 0, …, 0], [0, 0, I, …, 0], …, [0, …, 0, I], [0, …, 0]],
//! e^W = [[E, G₀, G₁, …, G_p], …],   z(t₀+h) = E z(t₀) + Σ_j j!·c_j·G_j   for u = Σ_j c_j τ^j
//! ```
//!
//! gives E = e^{Ah} and the exact response to each τ^j/j!. It is computed once per distinct
//! (h, p) and cached. Accuracy: (‖W‖₁ + 2^s)·u per step, s the number of squarings (about
//! 1.5e-13 for h = 1 ms on the 40-joint chain).
//!
//! **Inputs.** Every input switch ([`super::Inputs::switches`]) inside a sample interval
//! splits the step there (a switch within 16 ulps of a sample time is taken at the sample
//! time). On a piece where every input is constant the step is the exact zero-order hold
//! (p = 0): the seed's bang-bang is reproduced exactly, to rounding. Elsewhere u is
//! interpolated at the Chebyshev points of degree [`LinearOptions::degree`] and checked at
//! the points between them; the piece is halved until the interpolation error is at most
//! `max(rtol, 64ε) · max|u|`, per input, the maximum over the run of |u| at the samples and
//! at every interpolation node and check point met so far: an error absolute against the
//! input's scale, so that a smooth input crossing zero (or whose samples all fall on its
//! zeros) is followed like any other. Since the flow is a
//! contraction, the state error is then at most that fraction of the response to the
//! input's largest value over the run's duration.

use std::collections::HashMap;

use nalgebra::{DMatrix, DVector};

use super::singular::SCAN;
use super::{Grid, Inputs, Observer, Progress, Record, Result, SimError, Stats, check_inputs};
use crate::linear::{SecondOrder, modal_analysis};

/// Settings of a linear run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearOptions {
    /// Relative tolerance of the input interpolation on pieces where an input varies
    /// (default 1e-10, relative to each input's largest magnitude over the run).
    pub rtol: f64,
    /// Polynomial degree of the interpolation of varying inputs (default 5).
    pub degree: usize,
    /// Deepest halving of a sample interval while following a varying input (default 30).
    pub max_halvings: u32,
}

impl Default for LinearOptions {
    fn default() -> Self {
        LinearOptions {
            rtol: 1e-10,
            degree: 5,
            max_halvings: 30,
        }
    }
}

/// Propagator of one step: E = e^{Ah} and the input responses G_j (scaled by j!).
#[derive(Clone, Debug)]
struct Prop {
    e: DMatrix<f64>,
    /// `g[j]` is `j!·G_j` (N × m).
    g: Vec<DMatrix<f64>>,
}

/// A linear model prepared for simulation (modal transformation done once).
#[derive(Clone, Debug)]
pub struct LinearSim {
    n: usize,
    m: usize,
    /// A of the module docs (2n × 2n).
    a: DMatrix<f64>,
    /// B of the module docs (2n × m).
    b: DMatrix<f64>,
    /// Outputs of z: y = C z.
    c: DMatrix<f64>,
    /// q = Φ S⁻¹ z₁, q̇ = Φ z₂.
    phi_s: DMatrix<f64>,
    phi: DMatrix<f64>,
    /// η = Mm⁻¹ Φᵀ M q (and likewise for rates).
    to_modal: DMatrix<f64>,
    s: DVector<f64>,
    /// The gains F of a closed loop u = u₀(t) + F y, already in `a` (`None`: open loop).
    feedback: Option<DMatrix<f64>>,
    options: LinearOptions,
}

impl LinearSim {
    /// Transform the model (see the module docs).
    pub fn new(sys: &SecondOrder, options: LinearOptions) -> Result<LinearSim> {
        let n = sys.dof();
        let m = sys.inputs();
        let modal = modal_analysis(sys)?;
        let phi = modal.shapes.clone();
        let pt = phi.transpose();
        let mm = &pt * sys.m() * &phi;
        let km = &pt * sys.k() * &phi;
        let dm = &pt * sys.d() * &phi;
        let bm = &pt * sys.b();
        let chol = crate::linalg::cholesky("modal mass matrix ΦᵀMΦ", mm.clone())?;
        let s = DVector::from_fn(n, |i, _| {
            if modal.eigenvalues[i] > 0.0 && km[(i, i)] > 0.0 {
                (km[(i, i)] / mm[(i, i)]).sqrt()
            } else {
                1.0
            }
        });
        let sinv = s.map(|x| 1.0 / x);
        let mut ks = chol.solve(&km);
        for j in 0..n {
            for i in 0..n {
                ks[(i, j)] *= sinv[j];
            }
        }
        let ds = chol.solve(&dm);
        let bs = chol.solve(&bm);
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        for i in 0..n {
            a[(i, n + i)] = s[i];
        }
        a.view_mut((n, 0), (n, n)).copy_from(&(-ks));
        a.view_mut((n, n), (n, n)).copy_from(&(-ds));
        let mut b = DMatrix::zeros(2 * n, m);
        b.view_mut((n, 0), (n, m)).copy_from(&bs);
        let mut phi_s = phi.clone();
        for j in 0..n {
            for i in 0..n {
                phi_s[(i, j)] *= sinv[j];
            }
        }
        let p = sys.outputs();
        let mut c = DMatrix::zeros(p, 2 * n);
        c.view_mut((0, 0), (p, n)).copy_from(&(sys.cq() * &phi_s));
        c.view_mut((0, n), (p, n)).copy_from(&(sys.cv() * &phi));
        let to_modal = chol.solve(&(&pt * sys.m()));
        for x in a.iter().chain(b.iter()).chain(c.iter()) {
            if !x.is_finite() {
                return Err(SimError::NonFiniteState { time: 0.0 });
            }
        }
        Ok(LinearSim {
            n,
            m,
            a,
            b,
            c,
            phi_s,
            phi,
            to_modal,
            s,
            feedback: None,
            options,
        })
    }

    /// Close the loop with the affine law `u = u₀(t) + F y` (F: inputs × outputs): the run
    /// then propagates `z' = (A + B F C) z + B u₀(t)` exactly, with [`LinearSim::run`]'s
    /// inputs as u₀ and the recorded inputs u₀ + F y. The closed loop is no longer a
    /// contraction in general (it may be unstable: the run then fails when the state is no
    /// longer finite).
    pub fn with_feedback(mut self, f: &DMatrix<f64>) -> Result<LinearSim> {
        let p = self.c.nrows();
        if f.shape() != (self.m, p) {
            return Err(SimError::Shape {
                what: "feedback gains (inputs × outputs)",
                expected: self.m * p,
                found: f.len(),
            });
        }
        if f.iter().any(|x| !x.is_finite()) {
            return Err(SimError::NonFiniteInput {
                input: 0,
                time: 0.0,
            });
        }
        self.a += &self.b * f * &self.c;
        self.feedback = Some(f.clone());
        Ok(self)
    }

    /// Degrees of freedom n (the state has 2n entries).
    pub fn dof(&self) -> usize {
        self.n
    }

    /// The scaled modal state matrix A (for tests and reports).
    pub fn state_matrix(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// The input matrix B of the scaled modal form.
    pub fn input_matrix(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// The output matrix C of the scaled modal form (y = C z).
    pub fn output_matrix(&self) -> &DMatrix<f64> {
        &self.c
    }

    fn propagator(&self, h: f64, p: usize) -> Result<Prop> {
        let nn = 2 * self.n;
        let m = self.m;
        let size = nn + (p + 1) * m;
        let mut w = DMatrix::zeros(size, size);
        w.view_mut((0, 0), (nn, nn)).copy_from(&(&self.a * h));
        w.view_mut((0, nn), (nn, m)).copy_from(&(&self.b * h));
        for j in 0..p {
            let r = nn + j * m;
            for i in 0..m {
                w[(r + i, r + m + i)] = 1.0;
            }
        }
        let e = super::expm::expm(&w)?;
        let mut g = Vec::with_capacity(p + 1);
        let mut fact = 1.0;
        for j in 0..=p {
            if j > 0 {
                fact *= j as f64;
            }
            g.push(e.view((0, nn + j * m), (nn, m)) * fact);
        }
        Ok(Prop {
            e: e.view((0, 0), (nn, nn)).into_owned(),
            g,
        })
    }

    /// Run from `(q0, q̇0)` at t = 0 over the grid. `observe` (if given) sees `(t, q, q̇)` at
    /// every sample; `progress` is told the fraction done.
    pub fn run(
        &self,
        inputs: &dyn Inputs,
        q0: &[f64],
        qd0: &[f64],
        grid: Grid,
        progress: Progress<'_>,
        mut observe: Option<Observer<'_>>,
    ) -> Result<Record> {
        let (n, m) = (self.n, self.m);
        if inputs.reads_outputs() {
            return Err(SimError::NotAffine);
        }
        if inputs.count() != m {
            return Err(SimError::Shape {
                what: "inputs",
                expected: m,
                found: inputs.count(),
            });
        }
        for (what, v) in [("initial q", q0), ("initial q̇", qd0)] {
            if v.len() != n {
                return Err(SimError::Shape {
                    what,
                    expected: n,
                    found: v.len(),
                });
            }
        }
        let count = grid.count.max(1);
        let end = grid.time(count - 1);
        // A pole of an input (1/(t − 1), log t, tan) is located before the run and refused,
        // instead of being propagated into ∞ samples or stepped over between samples.
        // (The samples themselves are checked as they are recorded.)
        super::singular::check_inputs(inputs, 0.0, end, &[])?;
        let switches = inputs.switches(0.0, end);

        let eta = &self.to_modal * DVector::from_column_slice(q0);
        let etad = &self.to_modal * DVector::from_column_slice(qd0);
        let mut z = DVector::zeros(2 * n);
        for i in 0..n {
            z[i] = self.s[i] * eta[i];
            z[n + i] = etad[i];
        }
        let mut state = Stepping {
            sim: self,
            inputs,
            cache: HashMap::new(),
            grid,
            scale: None,
            piece: None,
            stats: Stats::default(),
            tmp: DVector::zeros(2 * n),
            u: DVector::zeros(m),
        };
        let p = self.c.nrows();
        let mut rec = Record {
            t: Vec::with_capacity(count),
            y: vec![Vec::with_capacity(count); p],
            u: vec![Vec::with_capacity(count); m],
            stats: Stats::default(),
        };
        let mut q = DVector::zeros(n);
        let mut qd = DVector::zeros(n);
        let mut y = DVector::zeros(p);
        let mut record =
            |rec: &mut Record, t: f64, z: &DVector<f64>, u: &mut [f64]| -> Result<()> {
                rec.t.push(t);
                y.gemv(1.0, &self.c, z, 0.0);
                for i in 0..p {
                    rec.y[i].push(y[i]);
                }
                inputs.eval(t, u);
                if let Some(j) = u.iter().position(|x| !x.is_finite()) {
                    return Err(SimError::InputPole { input: j, time: t });
                }
                if let Some(f) = &self.feedback {
                    for j in 0..m {
                        u[j] += (0..p).map(|i| f[(j, i)] * y[i]).sum::<f64>();
                    }
                }
                for j in 0..m {
                    rec.u[j].push(u[j]);
                }
                if let Some(obs) = observe.as_mut() {
                    q.gemv(1.0, &self.phi_s, &z.rows(0, n), 0.0);
                    qd.gemv(1.0, &self.phi, &z.rows(n, n), 0.0);
                    obs(t, q.as_slice(), qd.as_slice());
                }
                Ok(())
            };
        let mut ubuf = vec![0.0; m];
        record(&mut rec, 0.0, &z, &mut ubuf)?;
        let mut next_switch = 0;
        let report_every = (count / 200).max(1);
        for k in 0..count - 1 {
            let (a, b) = (grid.time(k), grid.time(k + 1));
            let snap = 16.0 * f64::EPSILON * b.abs().max(grid.dt);
            let mut left = a;
            // A piece is the stretch between two consecutive switches, numbered by the
            // switches before it: what the inputs are on it is decided once per piece.
            while next_switch < switches.len() && switches[next_switch] < b - snap {
                let s = switches[next_switch];
                next_switch += 1;
                if s <= left + snap {
                    continue;
                }
                state.advance(&mut z, left, s, s - left, next_switch - 1)?;
                left = s;
            }
            let piece = next_switch;
            while next_switch < switches.len() && switches[next_switch] <= b + snap {
                next_switch += 1;
            }
            // The nominal interval dt (not b − a, which varies by an ulp) keeps the cache hit.
            let h = if left == a { grid.dt } else { b - left };
            state.advance(&mut z, left, b, h, piece)?;
            if z.iter().any(|x| !x.is_finite()) {
                return Err(SimError::NonFiniteState { time: b });
            }
            record(&mut rec, b, &z, &mut ubuf)?;
            if k % report_every == 0 {
                progress((k + 1) as f64 / (count - 1) as f64);
            }
        }
        progress(1.0);
        rec.stats = state.stats;
        rec.stats.switches = switches.len();
        Ok(rec)
    }
}

/// Working state of one run.
struct Stepping<'a> {
    sim: &'a LinearSim,
    inputs: &'a dyn Inputs,
    cache: HashMap<(u64, usize), Prop>,
    grid: Grid,
    /// Input scale for the interpolation tolerance, made on the first varying piece: the
    /// largest |u_j| at the samples, then at every node and check point met.
    scale: Option<Vec<f64>>,
    /// The piece the last step was on and whether the inputs are constant there (`self.u`
    /// then holds their values).
    piece: Option<(usize, bool)>,
    stats: Stats,
    tmp: DVector<f64>,
    u: DVector<f64>,
}

impl Stepping<'_> {
    fn prop(&mut self, h: f64, p: usize) -> Result<&Prop> {
        use std::collections::hash_map::Entry;
        match self.cache.entry((h.to_bits(), p)) {
            Entry::Occupied(e) => Ok(e.into_mut()),
            Entry::Vacant(e) => {
                let prop = self.sim.propagator(h, p)?;
                self.stats.exponentials += 1;
                Ok(e.insert(prop))
            }
        }
    }

    /// Advance z over [a, b] (duration h, no switch inside), on piece `piece`.
    fn advance(
        &mut self,
        z: &mut DVector<f64>,
        a: f64,
        b: f64,
        h: f64,
        piece: usize,
    ) -> Result<()> {
        let constant = match self.piece {
            Some((p, c)) if p == piece => c,
            _ => {
                let mid = 0.5 * (a + b);
                let c = self.inputs.constant_near(mid);
                if c {
                    self.inputs.eval(mid, self.u.as_mut_slice());
                    check_inputs(self.u.as_slice(), mid)?;
                }
                self.piece = Some((piece, c));
                c
            }
        };
        if !constant {
            return self.smooth(z, a, h, 0);
        }
        let u = std::mem::replace(&mut self.u, DVector::zeros(0));
        let mut tmp = std::mem::replace(&mut self.tmp, DVector::zeros(0));
        {
            let prop = self.prop(h, 0)?;
            tmp.gemv(1.0, &prop.e, z, 0.0);
            tmp.gemv(1.0, &prop.g[0], &u, 1.0);
        }
        std::mem::swap(z, &mut tmp);
        self.tmp = tmp;
        self.u = u;
        self.stats.steps += 1;
        Ok(())
    }

    /// A piece where some input varies: polynomial interpolation with error control,
    /// halving the piece until the interpolation meets the tolerance.
    fn smooth(&mut self, z: &mut DVector<f64>, a: f64, h: f64, depth: u32) -> Result<()> {
        let (m, p) = (self.sim.m, self.sim.options.degree);
        if self.scale.is_none() {
            let mut scale = vec![0.0f64; m];
            let mut u = vec![0.0; m];
            for k in 0..self.grid.count.max(1) {
                self.inputs.eval(self.grid.time(k), &mut u);
                for j in 0..m {
                    scale[j] = scale[j].max(u[j].abs());
                }
            }
            self.scale = Some(scale);
        }
        let mut scale = self.scale.take().unwrap_or_default();
        let nodes: Vec<f64> = (0..=p)
            .map(|i| {
                0.5 * (1.0
                    - ((2 * i + 1) as f64 * std::f64::consts::PI / (2 * (p + 1)) as f64).cos())
            })
            .collect();
        let mut values = vec![vec![0.0; p + 1]; m];
        let mut u = vec![0.0; m];
        for (i, tau) in nodes.iter().enumerate() {
            let t = a + tau * h;
            self.inputs.eval(t, &mut u);
            check_inputs(&u, t)?;
            for j in 0..m {
                values[j][i] = u[j];
            }
        }
        let coeffs: Vec<Vec<f64>> = values
            .iter()
            .map(|v| newton_to_monomial(&nodes, v))
            .collect();
        // Check between the nodes and between the outer nodes and the ends (not at the ends
        // themselves: a switch there already carries the next piece's value).
        let mut checks = vec![0.5 * nodes[0], 0.5 * (1.0 + nodes[p])];
        checks.extend(nodes.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        // The tolerance is absolute against the input's scale over the run: the largest
        // |u_j| met so far, at the samples and at every node and check point. The samples
        // alone can all sit on zeros of a smooth input (sin 2π·500 Hz·t sampled every
        // 1 ms), which made the scale ~1e-13 and the tolerance unreachable.
        for (j, v) in values.iter().enumerate() {
            for x in v {
                scale[j] = scale[j].max(x.abs());
            }
        }
        let mut checked = Vec::with_capacity(checks.len());
        for tau in checks {
            let t = a + tau * h;
            self.inputs.eval(t, &mut u);
            check_inputs(&u, t)?;
            for j in 0..m {
                scale[j] = scale[j].max(u[j].abs());
            }
            checked.push((tau, u.clone()));
        }
        // Not below 64ε relative: the interpolation's own rounding. Nor below what the
        // time itself resolves: u at a float t is known only to |u'|·ulp(t), so a fast input
        // late in a run (sin 2π·1 MHz·t past t = 0.125 s: |u'|·ulp(t) ≈ 2e-10) can never be
        // followed to 1e-10 however short the piece; the floor 8ε·|t|·|u'| (u' from the
        // interpolant, 8 covering the rounded nodes' Lebesgue constant) accepts it there.
        let rtol = self.sim.options.rtol.max(64.0 * f64::EPSILON);
        let mut ok = true;
        for (tau, u) in &checked {
            let t = a + tau * h;
            for j in 0..m {
                let approx = horner(&coeffs[j], *tau);
                let slope = horner_derivative(&coeffs[j], *tau).abs() / h;
                let floor = 8.0 * f64::EPSILON * t.abs() * slope;
                if (approx - u[j]).abs() > (rtol * scale[j]).max(floor) {
                    ok = false;
                }
            }
        }
        self.scale = Some(scale);
        if !ok {
            if depth >= self.sim.options.max_halvings {
                let resolution = self.grid.time(self.grid.count.max(1) - 1) / SCAN as f64;
                return Err(SimError::InputTooRough {
                    time: a,
                    resolution,
                    frequency: 0.5 / resolution,
                    scan: SCAN,
                });
            }
            self.smooth(z, a, 0.5 * h, depth + 1)?;
            return self.smooth(z, a + 0.5 * h, 0.5 * h, depth + 1);
        }
        let prop = self.prop(h, p)?;
        let mut tmp = &prop.e * &*z;
        for (jdeg, g) in prop.g.iter().enumerate() {
            let cj = DVector::from_fn(m, |j, _| coeffs[j][jdeg]);
            tmp.gemv(1.0, g, &cj, 1.0);
        }
        *z = tmp;
        self.stats.steps += 1;
        Ok(())
    }
}

/// Coefficients (ascending powers of τ) of the polynomial through `(x_i, y_i)`, via divided
/// differences.
fn newton_to_monomial(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut dd = y.to_vec();
    for k in 1..n {
        for i in (k..n).rev() {
            dd[i] = (dd[i] - dd[i - 1]) / (x[i] - x[i - k]);
        }
    }
    // Expand Σ dd_k Π_{i<k} (τ − x_i) by Horner's scheme on the Newton form.
    let mut c = vec![0.0; n];
    for k in (0..n).rev() {
        // c ← c·(τ − x_k) + dd_k
        let mut next = vec![0.0; n];
        for i in 0..n {
            if i + 1 < n {
                next[i + 1] += c[i];
            }
            next[i] -= c[i] * x[k];
        }
        next[0] += dd[k];
        c = next;
    }
    c
}

fn horner(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, ci| acc * x + ci)
}

/// d/dx of the polynomial with ascending coefficients `c`.
fn horner_derivative(c: &[f64], x: f64) -> f64 {
    c.iter()
        .enumerate()
        .skip(1)
        .rev()
        .fold(0.0, |acc, (k, ck)| acc * x + k as f64 * ck)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `sin(ω t)` on `[on, off)`, 0 elsewhere (switches at `on` and `off`).
    struct Burst {
        omega: f64,
        on: f64,
        off: f64,
    }

    impl Inputs for Burst {
        fn count(&self) -> usize {
            1
        }
        fn eval(&self, t: f64, out: &mut [f64]) {
            out[0] = if t >= self.on && t < self.off {
                (self.omega * t).sin()
            } else {
                0.0
            };
        }
        fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
            [self.on, self.off]
                .into_iter()
                .filter(|&s| s > t0 && s < t1)
                .collect()
        }
        fn constant_near(&self, t: f64) -> bool {
            !(t > self.on && t < self.off)
        }
    }

    use crate::sim::tests::Law;

    /// A free unit mass, x'' = u, output x.
    fn free_mass() -> LinearSim {
        let one = DMatrix::from_element(1, 1, 1.0);
        let zero = DMatrix::zeros(1, 1);
        let sys = SecondOrder::new(
            one.clone(),
            zero.clone(),
            zero.clone(),
            one.clone(),
            one,
            zero,
        )
        .unwrap();
        LinearSim::new(&sys, LinearOptions::default()).unwrap()
    }

    #[test]
    fn a_fast_input_late_in_a_run_is_followed_to_what_the_time_resolves() {
        // sin(100 t) over the last 10 ms before t = 1e6 s: ulp(t) = 1.2e-10 s, so u(t) is
        // defined only to 1.2e-8 and the 1e-10 tolerance alone was unreachable (the run
        // failed with InputTooRough). Reference: from rest at t₀, x(t₀ + τ) =
        // [sin ωt₀ − sin ωt + ωτ cos ωt₀]/ω²; tolerance 1e-6 of its size (the input's own
        // 1e-8 uncertainty, integrated, is ~1e-8 of it).
        let (omega, end) = (100.0, 1e6);
        let on = end - 0.01;
        let input = Burst {
            omega,
            on,
            off: 2.0 * end,
        };
        let grid = Grid { dt: end, count: 2 };
        let rec = free_mass()
            .run(&input, &[0.0], &[0.0], grid, &mut |_| {}, None)
            .unwrap();
        let tau = end - on;
        let want = ((omega * on).sin() - (omega * end).sin() + omega * tau * (omega * on).cos())
            / (omega * omega);
        let got = rec.y[0][1];
        assert!(want.abs() > 1e-6, "{want}");
        assert!((got - want).abs() <= 1e-6 * want.abs(), "{got} vs {want}");
    }

    #[test]
    fn inputs_with_poles_are_refused_with_their_time() {
        let grid = Grid {
            dt: 0.001,
            count: 2001,
        };
        let pole = |f: fn(f64) -> f64| match free_mass().run(
            &Law(f),
            &[0.0],
            &[0.0],
            grid,
            &mut |_| {},
            None,
        ) {
            Err(SimError::InputPole { input: 0, time }) => time,
            other => panic!("{other:?}"),
        };
        assert_eq!(pole(|t| 1.0 / (t - 1.0)), 1.0);
        assert_eq!(pole(f64::ln), 0.0);
        assert_eq!(pole(|t| t.powi(-2)), 0.0);
        assert!((pole(|t| (std::f64::consts::PI * t / 0.5).tan()) - 0.25).abs() < 1e-12);
        // A smooth input crossing zero at every sample (sin 2π·500 Hz·t sampled each 1 ms) is
        // neither a pole nor too rough.
        let rec = free_mass()
            .run(
                &Law(|t| (2.0 * std::f64::consts::PI * 500.0 * t).sin()),
                &[0.0],
                &[0.0],
                grid,
                &mut |_| {},
                None,
            )
            .unwrap();
        // x(t) = t/ω − sin(ωt)/ω² from rest: at t = 2 s, 2/ω to 1e-9 relative.
        let w = 2.0 * std::f64::consts::PI * 500.0;
        let want = 2.0 / w - (w * 2.0).sin() / (w * w);
        assert!(
            (rec.y[0][2000] - want).abs() <= 1e-9 * want,
            "{} vs {want}",
            rec.y[0][2000]
        );
    }

    #[test]
    fn interpolation_coefficients_reproduce_a_quintic() {
        let x: Vec<f64> = (0..6).map(|i| i as f64 / 5.0).collect();
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t.powi(3) + 3.0 * t.powi(5);
        let y: Vec<f64> = x.iter().map(|&t| f(t)).collect();
        let c = newton_to_monomial(&x, &y);
        for (got, want) in c.iter().zip([1.0, -2.0, 0.0, 0.5, 0.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{c:?}");
        }
        assert!((horner(&c, 0.37) - f(0.37)).abs() < 1e-14);
    }
}
