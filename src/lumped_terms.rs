//! Simulation stage, lumped and rigid chains: the nonlinear terms M(q), h(q, q̇) and ∂V_g/∂q
//! evaluated from their structure instead of expression by expression.
//!
//! In the absolute angles of the rigid parts, `flexdyn_dsl::derive` builds
//! M_ij = C_ij cos(q_i − q_j) + J_ij, h_i = Σ_{j≠i} C_ij sin(q_i − q_j) q̇_j² and, from
//! V_g = g Σ_masses m Σ_i a_i sin q_i, ∂V_g/∂q_i = G_i cos q_i, with C (the chain inertia),
//! J (rotors, rotary inertia) and G constants of the parameters (rotor coordinates have
//! rows of zeros in C and G). With c = cos q and s = sin q, one `sin_cos` per coordinate:
//!
//! ```text
//!   M_ij = C_ij (c_i c_j + s_i s_j) + J_ij          (i ≠ j;  M_ii = C_ii + J_ii)
//!   h_i  = s_i Σ_j C_ij c_j q̇_j² − c_i Σ_j C_ij s_j q̇_j²   (C with its diagonal removed)
//!   g_i  = G_i c_i
//! ```
//!
//! That is O(n²) multiply-adds and nothing transcendental beyond the n `sin_cos`, where the
//! bound expression programs it replaces (`flexdyn_dsl::sym::Program`) had 1,551 instructions
//! for M and 3,433 for h and g at 22 coordinates (issue 17's swing), about 2 ns each, and were
//! 80 % of a nonlinear run. The expressions stay the reference: tests compare these terms with
//! the derivation's own `mass_matrix`, `velocity_terms` and `gravity_forces`.

use flexdyn_dsl::derive::Derived;
use nalgebra::DMatrix;

use crate::pipeline::{Failure, eval_matrix};

/// C, J and G of a lumped or rigid chain at the parameter values (module docs).
#[derive(Clone, Debug)]
pub(crate) struct LumpedTerms {
    n: usize,
    /// C with its diagonal removed, column-major (symmetric).
    c: DMatrix<f64>,
    /// J + diag(C): the constant part of M.
    j: DMatrix<f64>,
    /// G: ∂V_g/∂q_i = G_i cos q_i.
    g: Vec<f64>,
}

impl LumpedTerms {
    /// The constants of `d` at the parameter values `p`.
    pub(crate) fn new(d: &Derived, p: &[f64]) -> Result<LumpedTerms, Failure> {
        let n = d.dof();
        let mut c = eval_matrix(&d.chain_inertia, p, n, n)?;
        let mut j = eval_matrix(&d.rotary_inertia, p, n, n)?;
        for i in 0..n {
            j[(i, i)] += c[(i, i)];
            c[(i, i)] = 0.0;
        }
        // At q = 0 every cos q_i is 1: the gravity forces there are G itself.
        let g = eval_matrix(
            &d.gravity_at_rest()
                .into_iter()
                .map(|e| vec![e])
                .collect::<Vec<_>>(),
            p,
            n,
            1,
        )?;
        Ok(LumpedTerms {
            n,
            c,
            j,
            g: g.iter().copied().collect(),
        })
    }

    /// cos q_i and sin q_i of every coordinate into `cos`, `sin`.
    fn trig(q: &[f64], cos: &mut [f64], sin: &mut [f64]) {
        for ((x, c), s) in q.iter().zip(cos.iter_mut()).zip(sin.iter_mut()) {
            (*s, *c) = x.sin_cos();
        }
    }

    fn mass_with(&self, cos: &[f64], sin: &[f64], m: &mut DMatrix<f64>) {
        // Column by column on the contiguous storage (vectorises; indexing checked bounds).
        let n = self.n;
        let out = m.as_mut_slice();
        let (c, j) = (self.c.as_slice(), self.j.as_slice());
        for jj in 0..n {
            let (cj, sj) = (cos[jj], sin[jj]);
            let col = jj * n..(jj + 1) * n;
            for ((((o, &cij), &jij), &ci), &si) in out[col.clone()]
                .iter_mut()
                .zip(&c[col.clone()])
                .zip(&j[col])
                .zip(cos)
                .zip(sin)
            {
                *o = cij * (ci * cj + si * sj) + jij;
            }
        }
    }

    /// h(q, q̇) + ∂V_g/∂q into `out`.
    fn bias_with(&self, cos: &[f64], sin: &[f64], qd: &[f64], out: &mut [f64]) {
        let n = self.n;
        with_buffers(n, &mut |a, b| self.bias_into(cos, sin, qd, a, b, out));
    }

    fn bias_into(
        &self,
        cos: &[f64],
        sin: &[f64],
        qd: &[f64],
        a: &mut [f64],
        b: &mut [f64],
        out: &mut [f64],
    ) {
        let n = self.n;
        // Column by column (C is symmetric and column-major): Σ_j C_ij c_j q̇_j² and
        // Σ_j C_ij s_j q̇_j² together.
        a.fill(0.0);
        b.fill(0.0);
        for jj in 0..n {
            let w = qd[jj] * qd[jj];
            if w == 0.0 {
                continue;
            }
            let (wc, ws) = (w * cos[jj], w * sin[jj]);
            let col = &self.c.as_slice()[jj * n..(jj + 1) * n];
            for ((ai, bi), &cij) in a.iter_mut().zip(b.iter_mut()).zip(col) {
                *ai += cij * wc;
                *bi += cij * ws;
            }
        }
        for i in 0..n {
            out[i] = sin[i] * a[i] - cos[i] * b[i] + self.g[i] * cos[i];
        }
    }

    /// M(q) into `m`.
    pub(crate) fn mass(&self, q: &[f64], m: &mut DMatrix<f64>) {
        with_buffers(self.n, &mut |cos, sin| {
            Self::trig(q, cos, sin);
            self.mass_with(cos, sin, m);
        });
    }

    /// h(q, q̇) + ∂V_g/∂q into `out`.
    pub(crate) fn bias(&self, q: &[f64], qd: &[f64], out: &mut [f64]) {
        with_buffers(self.n, &mut |cos, sin| {
            Self::trig(q, cos, sin);
            self.bias_with(cos, sin, qd, out);
        });
    }

    /// M(q) and h(q, q̇) + ∂V_g/∂q from one `sin_cos` per coordinate.
    pub(crate) fn mass_bias(&self, q: &[f64], qd: &[f64], m: &mut DMatrix<f64>, out: &mut [f64]) {
        with_buffers(self.n, &mut |cos, sin| {
            Self::trig(q, cos, sin);
            self.mass_with(cos, sin, m);
            self.bias_with(cos, sin, qd, out);
        });
    }
}

impl LumpedTerms {
    /// The tangents of M(q) a + h(q, q̇) + ∂V_g/∂q at fixed a: `kt` = ∂/∂q, `c` = ∂/∂q̇.
    /// With S_ij = C_ij sin(q_i − q_j) and Co_ij = C_ij cos(q_i − q_j) (C without its
    /// diagonal; S antisymmetric, Co symmetric) and w = q̇²:
    /// ∂(M a)/∂q = S diag(a) − diag(S a), ∂h/∂q = diag(Co w) − Co diag(w),
    /// ∂g/∂q = −diag(G ∘ sin q), ∂h/∂q̇ = 2 S diag(q̇).
    pub(crate) fn tangent(
        &self,
        q: &[f64],
        qd: &[f64],
        a: &[f64],
        kt: &mut DMatrix<f64>,
        c: &mut DMatrix<f64>,
    ) {
        let n = self.n;
        with_buffers(n, &mut |cos, sin| {
            Self::trig(q, cos, sin);
            with_buffers(n, &mut |row_s, row_co| {
                row_s.fill(0.0);
                row_co.fill(0.0);
                let cm = self.c.as_slice();
                let (kts, cs) = (kt.as_mut_slice(), c.as_mut_slice());
                for jj in 0..n {
                    let (cj, sj, aj, vj) = (cos[jj], sin[jj], a[jj], qd[jj]);
                    let wj = vj * vj;
                    let col = jj * n..(jj + 1) * n;
                    for (i, ((k, cc), &cij)) in kts[col.clone()]
                        .iter_mut()
                        .zip(cs[col.clone()].iter_mut())
                        .zip(&cm[col])
                        .enumerate()
                    {
                        let sij = cij * (sin[i] * cj - cos[i] * sj);
                        let coij = cij * (cos[i] * cj + sin[i] * sj);
                        *k = sij * aj - coij * wj;
                        *cc = 2.0 * sij * vj;
                        row_s[i] += sij * aj;
                        row_co[i] += coij * wj;
                    }
                }
                for i in 0..n {
                    kts[i * n + i] += -row_s[i] + row_co[i] - self.g[i] * sin[i];
                }
            });
        });
    }
}

/// Two scratch vectors of length n: on the stack up to [`STACK`] coordinates (these terms
/// are evaluated ~10⁵ times a run; heap scratch was 6 % of it), else on the heap.
fn with_buffers(n: usize, f: &mut dyn FnMut(&mut [f64], &mut [f64])) {
    // Arrays of the next size up, not one of the largest: zeroing two 128-entry arrays at
    // every call was 2 % of a 22-coordinate swing.
    match n {
        0..=16 => on_stack::<16>(n, f),
        17..=32 => on_stack::<32>(n, f),
        33..=64 => on_stack::<64>(n, f),
        65..=STACK => on_stack::<STACK>(n, f),
        _ => {
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            f(&mut a, &mut b);
        }
    }
}

fn on_stack<const N: usize>(n: usize, f: &mut dyn FnMut(&mut [f64], &mut [f64])) {
    let (mut a, mut b) = ([0.0; N], [0.0; N]);
    f(&mut a[..n], &mut b[..n]);
}

/// Coordinates up to which [`with_buffers`] stays on the stack.
const STACK: usize = 128;

#[cfg(test)]
mod tests {
    use super::*;
    use flexdyn_dsl::sym::Env;
    use nalgebra::DVector;

    /// Against the derivation's own expressions (`mass_matrix`, `velocity_terms`,
    /// `gravity_forces`, evaluated by the expression interpreter) at random (q, q̇), for
    /// chains with a gear and an elastic reducer (rotor coordinates), several links, a
    /// payload and gravity: 1e-13 of each term's largest entry.
    #[test]
    fn structured_terms_equal_the_derivation() {
        let root = env!("CARGO_MANIFEST_DIR");
        for file in [
            "examples/seed_arm.flex",
            "examples/two_link.flex",
            "examples/harmonic_drive.flex",
            "examples/uniform10.flex",
            "tests/models/hanging.flex",
        ] {
            let text = std::fs::read_to_string(format!("{root}/{file}")).expect("model");
            let model = flexdyn_dsl::load_str(file, &text).expect("loads").model;
            let d = flexdyn_dsl::derive::derive(&model).expect("derives");
            let p = model.param_values();
            let t = LumpedTerms::new(&d, &p).expect("terms");
            let n = d.dof();
            let (mm, h, g) = (d.mass_matrix(), d.velocity_terms(), d.gravity_forces());
            let mut state = 0x9e37_79b9_7f4a_7c15_u64;
            let mut unit = || {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            };
            for _ in 0..5 {
                let q: Vec<f64> = (0..n).map(|_| 3.0 * unit()).collect();
                let qd: Vec<f64> = (0..n).map(|_| 5.0 * unit()).collect();
                let env = Env {
                    params: &p,
                    q: &q,
                    qd: &qd,
                    t: 0.0,
                };
                let want_m = DMatrix::from_fn(n, n, |i, j| mm[i][j].eval(&env));
                let want_b: Vec<f64> = (0..n).map(|i| h[i].eval(&env) + g[i].eval(&env)).collect();
                let mut got_m = DMatrix::zeros(n, n);
                let mut got_b = vec![0.0; n];
                t.mass_bias(&q, &qd, &mut got_m, &mut got_b);
                let scale = want_m.amax();
                assert!(
                    (&got_m - &want_m).amax() <= 1e-13 * scale,
                    "{file}: M {got_m} vs {want_m}"
                );
                let scale = want_b.iter().fold(1e-300f64, |a, x| a.max(x.abs()));
                for i in 0..n {
                    assert!(
                        (got_b[i] - want_b[i]).abs() <= 1e-13 * scale,
                        "{file}: h + g [{i}] {} vs {}",
                        got_b[i],
                        want_b[i]
                    );
                }
                let mut alone = vec![0.0; n];
                t.bias(&q, &qd, &mut alone);
                assert_eq!(alone, got_b);
                let mut m = DMatrix::zeros(n, n);
                t.mass(&q, &mut m);
                assert_eq!(m, got_m);
                tangent_by_differences(file, &t, &q, &qd);
            }
        }
    }

    /// The analytic tangents against central differences of r = M(q) a + h + g (step 1e-6:
    /// truncation ~1e-12 and rounding ~1e-10 relative), to 1e-7 of their largest entry.
    fn tangent_by_differences(file: &str, t: &LumpedTerms, q: &[f64], qd: &[f64]) {
        let n = q.len();
        let a: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() * 4.0).collect();
        let r = |q: &[f64], qd: &[f64]| {
            let mut m = DMatrix::zeros(n, n);
            let mut b = vec![0.0; n];
            t.mass_bias(q, qd, &mut m, &mut b);
            m * DVector::from_column_slice(&a) + DVector::from_column_slice(&b)
        };
        let (mut kt, mut c) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        t.tangent(q, qd, &a, &mut kt, &mut c);
        let step = 1e-6;
        let (mut kd, mut cd) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        for j in 0..n {
            let (mut up, mut down) = (q.to_vec(), q.to_vec());
            up[j] += step;
            down[j] -= step;
            kd.set_column(j, &((r(&up, qd) - r(&down, qd)) / (2.0 * step)));
            let (mut up, mut down) = (qd.to_vec(), qd.to_vec());
            up[j] += step;
            down[j] -= step;
            cd.set_column(j, &((r(q, &up) - r(q, &down)) / (2.0 * step)));
        }
        for (name, got, want) in [("K_t", &kt, &kd), ("C", &c, &cd)] {
            let scale = want.amax().max(1e-300);
            assert!(
                (got - want).amax() <= 1e-7 * scale,
                "{file}: {name} {got} vs differences {want}"
            );
        }
    }
}
