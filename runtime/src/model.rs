//! Runtime stage, model interface: what a mechanical model offers the numerics, whether it
//! was generated at compile time (`flexdyn::model!`) or is evaluated some other way.
//!
//! The equations are M(q) q̈ + h(q, q̇) + D q̇ + K q + g(q) = B u, with outputs y(q, q̇)
//! linearised about rest as y = Cq q + Cv q̇. From these the trait provides the
//! accelerations (for simulation), the state-space linearisation and its poles.

#![allow(non_snake_case)] // A, B, C, D, M, K are the mathematics' names.

use nalgebra::{Complex, DMatrix, DVector, SMatrix, SVector};
use thiserror::Error;

pub use crate::linear::StateSpace;
use crate::linear::{Analysis, LinearError, SecondOrder};
use crate::modal::{BeamParams, ModalError, ModalOutput, assumed_modes, modal_damping};
use crate::sim::nonlinear::Dry;

/// Why a model could not be evaluated, linearised or analysed.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum ModelError {
    /// A vector or matrix the model returned has the wrong size.
    #[error("{what} has {found} entries, expected {expected}")]
    Length {
        /// Which quantity.
        what: &'static str,
        /// The size the model declares.
        expected: usize,
        /// The size returned.
        found: usize,
    },
    /// M(q) is not positive definite.
    #[error("the mass matrix is not positive definite (it cannot be inverted)")]
    SingularMass,
    /// Gravity acts at q = 0, so there is no linearisation about rest.
    #[error(
        "rest (q = 0) is not an equilibrium: gravity exerts a generalised force of {force} there; \
         linearisation about rest needs an equilibrium"
    )]
    NotAnEquilibrium {
        /// The largest generalised gravity force at rest (N·m or N).
        force: f64,
    },
    /// An eigenvalue iteration stopped at its limit.
    #[error("the eigenvalue iteration did not converge")]
    NoConvergence,
    /// A matrix of the model has a NaN or infinite entry.
    #[error("a matrix has non-finite entries")]
    NotFinite,
    /// The modal tools failed: assumed modes at invalid parameters, or modal damping of a
    /// mass matrix that is not positive definite.
    #[error(transparent)]
    Modal(#[from] ModalError),
    /// The linear analysis of the linearisation failed.
    #[error(transparent)]
    Linear(#[from] LinearError),
    /// A model assembled numerically at run time (generated code for a chain with continuous
    /// links) cannot be assembled at these parameters: a field breaks a rule of the language
    /// (a negative length, a damping ratio ≥ 1), or the assembly failed.
    #[error("the model cannot be assembled at these parameters: {0}")]
    Assembly(String),
}

/// Generalised forces at rest below this (N·m or N) count as an equilibrium; the same bound
/// the command line uses.
const EQUILIBRIUM: f64 = 1e-12;

/// [`StateSpace`] with sizes known at compile time (what generated code returns).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedStateSpace<const NX: usize, const NU: usize, const NY: usize> {
    /// State matrix, x' = A x + B u.
    pub A: SMatrix<f64, NX, NX>,
    /// Input matrix.
    pub B: SMatrix<f64, NX, NU>,
    /// Output matrix, y = C x + D u.
    pub C: SMatrix<f64, NY, NX>,
    /// Feedthrough matrix.
    pub D: SMatrix<f64, NY, NU>,
}

impl<const NX: usize, const NU: usize, const NY: usize> FixedStateSpace<NX, NU, NY> {
    /// The same model with dynamically sized matrices.
    pub fn to_dynamic(&self) -> StateSpace {
        fn dy<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
            DMatrix::from_column_slice(R, C, m.as_slice())
        }
        StateSpace {
            a: dy(&self.A),
            b: dy(&self.B),
            c: dy(&self.C),
            d: dy(&self.D),
        }
    }
}

/// A planar mechanism's equations of motion. Slices of the wrong length are not a panic:
/// the required methods read missing entries as NaN (so the result shows it), the provided
/// ones return [`ModelError::Length`].
pub trait MechanicalModel {
    /// The model's name in its file.
    fn name(&self) -> &str;
    /// Degrees of freedom n.
    fn dof(&self) -> usize;
    /// Names of the n coordinates.
    fn coordinates(&self) -> &[&str];
    /// Names of the inputs (the columns of B).
    fn inputs(&self) -> &[&str];
    /// Names of the outputs (the rows of Cq, Cv).
    fn outputs(&self) -> &[&str];
    /// M(q), n×n.
    fn mass(&self, q: &[f64]) -> DMatrix<f64>;
    /// h(q, q̇): Coriolis and centrifugal terms.
    fn velocity_terms(&self, q: &[f64], qd: &[f64]) -> DVector<f64>;
    /// g(q) = ∂V_g/∂q.
    fn gravity(&self, q: &[f64]) -> DVector<f64>;
    /// K (springs), n×n.
    fn stiffness(&self) -> DMatrix<f64>;
    /// ∂²V_g/∂q² at rest: gravity's part of the linearised stiffness.
    fn gravity_stiffness(&self) -> DMatrix<f64>;
    /// D, n×n.
    fn damping(&self) -> DMatrix<f64>;
    /// B, n×(inputs).
    fn input(&self) -> DMatrix<f64>;
    /// Cq, (outputs)×n.
    fn output_position(&self) -> DMatrix<f64>;
    /// Cv, (outputs)×n.
    fn output_rate(&self) -> DMatrix<f64>;
    /// y(q, q̇), nonlinear.
    fn output(&self, q: &[f64], qd: &[f64]) -> DVector<f64>;

    /// q̈ = M(q)⁻¹ (B u − h(q, q̇) − D q̇ − K q − g(q)).
    fn acceleration(&self, q: &[f64], qd: &[f64], u: &[f64]) -> Result<DVector<f64>, ModelError> {
        let n = self.dof();
        length("q", q, n)?;
        length("qd", qd, n)?;
        length("u", u, self.inputs().len())?;
        let (qv, qdv, uv) = (
            DVector::from_column_slice(q),
            DVector::from_column_slice(qd),
            DVector::from_column_slice(u),
        );
        let rhs = self.input() * uv
            - self.velocity_terms(q, qd)
            - self.damping() * &qdv
            - self.stiffness() * qv
            - self.gravity(q);
        let chol =
            crate::linalg::cholesky("mass matrix M(q)", self.mass(q)).map_err(|e| match e {
                crate::linalg::DecompError::NonFinite { .. } => ModelError::NotFinite,
                _ => ModelError::SingularMass,
            })?;
        Ok(chol.solve(&rhs))
    }

    /// ẋ for the state x = [q, q̇]: what an ODE solver integrates.
    fn state_derivative(&self, x: &[f64], u: &[f64]) -> Result<DVector<f64>, ModelError> {
        let n = self.dof();
        length("x", x, 2 * n)?;
        let (q, qd) = x.split_at(n);
        let qdd = self.acceleration(q, qd, u)?;
        Ok(DVector::from_iterator(
            2 * n,
            qd.iter().copied().chain(qdd.iter().copied()),
        ))
    }

    /// The dry-friction elements of the model (one per actuator with `coulomb`): what the
    /// nonlinear integrator switches on. None by default.
    fn dry_friction(&self) -> Vec<Dry> {
        Vec::new()
    }

    /// The tangents of the nonlinear terms at `(q, q̇)` with the acceleration `a`:
    /// `(∂(M(q) a + h(q, q̇) + g(q))/∂q, ∂h/∂q̇)`, n × n each, if the model has them in
    /// closed form (the generated module of a lumped chain differentiates them
    /// symbolically). The stiff integrator's Newton matrix is built from them plus K and D;
    /// `None` (the default) has it difference M, h and g instead.
    fn nonlinear_tangent(
        &self,
        _q: &[f64],
        _qd: &[f64],
        _a: &[f64],
    ) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        None
    }

    /// What the nonlinear integrator's step-size control measures for this model: the state
    /// by default; the positions for a chain with continuous links, as on the command line
    /// (see [`crate::sim::sdirk::ErrorNorm`]).
    fn error_norm(&self) -> crate::sim::sdirk::ErrorNorm {
        crate::sim::sdirk::ErrorNorm::State
    }

    /// The linearisation about rest ([`linearize`]) as a state space:
    /// A = [[0, I], [−M⁻¹K, −M⁻¹D]], B = [0; M⁻¹B], C = [Cq, Cv], D = 0.
    fn state_space(&self) -> Result<StateSpace, ModelError> {
        Ok(linearize(self)?.state_space()?)
    }

    /// The poles of the linearisation about rest, by the runtime's linear analysis (the
    /// same as for a model read at run time), canonically sorted.
    fn poles(&self) -> Result<Vec<Complex<f64>>, ModelError> {
        Ok(Analysis::new(linearize(self)?)?.poles().to_vec())
    }
}

/// The linearisation of a model about rest, M(0) q̈ + D q̇ + (K + K_g) q = B u,
/// y = Cq q + Cv q̇, as the second-order system every linear analysis and the exact
/// linear propagation take (no M⁻¹ is formed). Rest must be an equilibrium: the gravity
/// force there must vanish.
pub fn linearize<T: MechanicalModel + ?Sized>(model: &T) -> Result<SecondOrder, ModelError> {
    let n = model.dof();
    let q0 = vec![0.0; n];
    check_equilibrium(model.gravity(&q0).iter())?;
    let m = model.mass(&q0);
    if m.iter().any(|x| !x.is_finite()) {
        return Err(ModelError::NotFinite);
    }
    Ok(SecondOrder::new(
        m,
        model.damping(),
        model.stiffness() + model.gravity_stiffness(),
        model.input(),
        model.output_position(),
        model.output_rate(),
    )?)
}

fn length(what: &'static str, x: &[f64], expected: usize) -> Result<(), ModelError> {
    if x.len() == expected {
        Ok(())
    } else {
        Err(ModelError::Length {
            what,
            expected,
            found: x.len(),
        })
    }
}

fn check_equilibrium<'a>(g: impl Iterator<Item = &'a f64>) -> Result<(), ModelError> {
    // NaN is not an equilibrium either.
    match g.copied().find(|f| f.is_nan() || f.abs() > EQUILIBRIUM) {
        Some(force) if force.is_finite() => Err(ModelError::NotAnEquilibrium { force }),
        Some(_) => Err(ModelError::NotFinite),
        None => Ok(()),
    }
}

/// The linearisation about rest of M q̈ + D q̇ + K q = B u, y = Cq q + Cv q̇:
/// A = [[0, I], [−M⁻¹K, −M⁻¹D]], B = [0; M⁻¹B], C = [Cq, Cv], D = 0.
/// `g0` is the gravity force at rest, which must vanish; `NX` must be 2·`N`.
#[allow(clippy::too_many_arguments)]
pub fn fixed_state_space<const N: usize, const NX: usize, const NU: usize, const NY: usize>(
    m: &SMatrix<f64, N, N>,
    d: &SMatrix<f64, N, N>,
    k: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, NU>,
    cq: &SMatrix<f64, NY, N>,
    cv: &SMatrix<f64, NY, N>,
    g0: &SVector<f64, N>,
) -> Result<FixedStateSpace<NX, NU, NY>, ModelError> {
    if NX != 2 * N {
        return Err(ModelError::Length {
            what: "the state",
            expected: 2 * N,
            found: NX,
        });
    }
    check_equilibrium(g0.iter())?;
    if m.iter().any(|x| !x.is_finite()) {
        return Err(ModelError::NotFinite);
    }
    // Fixed size N ≥ 1 and finite (checked above): none of the checked wrapper's cases.
    #[allow(clippy::disallowed_methods)]
    let minv = m
        .cholesky()
        .map(|c| c.inverse())
        .ok_or(ModelError::SingularMass)?;
    let (mk, md, mb) = (-(minv * k), -(minv * d), minv * b);
    // Block assembly entry by entry: the block sizes are generic, NX = 2N only at run time.
    let A = SMatrix::<f64, NX, NX>::from_fn(|i, j| match (i < N, j < N) {
        (true, true) => 0.0,
        (true, false) => f64::from(u8::from(j - N == i)),
        (false, true) => mk[(i - N, j)],
        (false, false) => md[(i - N, j - N)],
    });
    let B = SMatrix::<f64, NX, NU>::from_fn(|i, j| if i < N { 0.0 } else { mb[(i - N, j)] });
    let C = SMatrix::<f64, NY, NX>::from_fn(|i, j| if j < N { cq[(i, j)] } else { cv[(i, j - N)] });
    Ok(FixedStateSpace {
        A,
        B,
        C,
        D: SMatrix::zeros(),
    })
}

/// The linear equations M q̈ + D q̇ + K q + g = B u, y = Cq q + Cv q̇ with sizes known at
/// compile time: what generated code of a continuous link (`modes`, `ritz`, `elements`)
/// assembles. `g` is the generalised gravity force, constant in a linear model (zero without
/// gravity; rest is an equilibrium only when it vanishes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FixedLinearModel<const N: usize, const NU: usize, const NY: usize> {
    /// Mass matrix.
    pub M: SMatrix<f64, N, N>,
    /// Damping matrix.
    pub D: SMatrix<f64, N, N>,
    /// Stiffness matrix.
    pub K: SMatrix<f64, N, N>,
    /// Input matrix (generalised force per unit input).
    pub B: SMatrix<f64, N, NU>,
    /// Output rows on the coordinates.
    pub Cq: SMatrix<f64, NY, N>,
    /// Output rows on the rates.
    pub Cv: SMatrix<f64, NY, N>,
    /// Generalised gravity force (constant).
    pub g: SVector<f64, N>,
}

impl<const N: usize, const NU: usize, const NY: usize> FixedLinearModel<N, NU, NY> {
    /// The state space about rest ([`fixed_state_space`]); `NX` must be 2·`N`.
    pub fn state_space<const NX: usize>(&self) -> Result<FixedStateSpace<NX, NU, NY>, ModelError> {
        fixed_state_space(
            &self.M, &self.D, &self.K, &self.B, &self.Cq, &self.Cv, &self.g,
        )
    }
}

fn dynamic<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_column_slice(R, C, m.as_slice())
}

fn fixed<const R: usize, const C: usize>(
    what: &'static str,
    m: &DMatrix<f64>,
) -> Result<SMatrix<f64, R, C>, ModelError> {
    if m.shape() != (R, C) {
        return Err(ModelError::Length {
            what,
            expected: R * C,
            found: m.len(),
        });
    }
    Ok(SMatrix::from_fn(|i, j| m[(i, j)]))
}

/// D + M Φ diag(2ζₖωₖ) Φᵀ M over the flexible modes of (K, M), with fixed sizes: see
/// [`crate::modal::modal_damping`] (symmetric eigen-decompositions, O(N³); the ratios as
/// there, the last one repeated).
pub fn fixed_modal_damping<const N: usize>(
    m: &SMatrix<f64, N, N>,
    k: &SMatrix<f64, N, N>,
    d: &SMatrix<f64, N, N>,
    ratios: &[f64],
) -> Result<SMatrix<f64, N, N>, ModelError> {
    let out = modal_damping(&dynamic(m), &dynamic(k), &dynamic(d), ratios)?;
    fixed("the damping matrix", &out)
}

/// The assumed-modes model `modes(N − 1)` of a single link at `p`, with fixed sizes:
/// M, K, D, B and the output rows of [`crate::modal::assumed_modes`] (every input drives the
/// one actuator: each column of B is n θₖ), modal damping `ratios` added as
/// [`fixed_modal_damping`] does, and gravity `gravity` (m/s², along −y).
///
/// Gravity, formula: with V_g = g(∫ρ y + mc y(l)) and y = Σ ηₖ yₖ, the generalised force is
/// g(ρl²/2 + mc l) on the rigid mode y₀ = x and g(ρ∫yₖ + mc yₖ(l)) = −g·EI·yₖ‴(0)/ωₖ² on
/// flexible mode k (integrate EI yₖ⁗ = ρωₖ²yₖ over [0, l] and use the tip's shear
/// condition EI yₖ‴(l) = −mc ωₖ² yₖ(l)).
///
/// Cost: the transcendental roots of N − 1 modes and the modal damping, about 10 µs for
/// N = 4 and 30 µs for N = 11 (release build, one core).
pub fn fixed_assumed_modes<const N: usize, const NU: usize, const NY: usize>(
    p: &BeamParams,
    gravity: f64,
    outputs: &[(ModalOutput, bool); NY],
    ratios: &[f64],
) -> Result<FixedLinearModel<N, NU, NY>, ModelError> {
    if N == 0 {
        return Err(ModelError::Length {
            what: "the assumed-modes coordinates (rigid mode and flexible modes)",
            expected: 1,
            found: 0,
        });
    }
    let am = assumed_modes(p, N - 1)?;
    let d = modal_damping(&am.mass, &am.stiffness, &am.damping, ratios)?;
    let (cq, cv) = am.output_matrices(outputs);
    let mut g = SVector::<f64, N>::zeros();
    if gravity != 0.0 {
        for (k, mode) in am.modes.iter().enumerate().take(N) {
            g[k] = if k == 0 {
                gravity * (p.rho * p.l * p.l / 2.0 + p.mc * p.l)
            } else {
                let third = mode.derivatives(0.0).map_err(ModalError::from)?[3];
                -gravity * p.ei * third / (mode.omega * mode.omega)
            };
        }
        if g.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NotFinite);
        }
    }
    let b: SMatrix<f64, N, 1> = fixed("the input matrix", &am.input)?;
    Ok(FixedLinearModel {
        M: fixed("the mass matrix", &am.mass)?,
        D: fixed("the damping matrix", &d)?,
        K: fixed("the stiffness matrix", &am.stiffness)?,
        B: SMatrix::from_fn(|i, _| b[i]),
        Cq: fixed("the output matrix", &cq)?,
        Cv: fixed("the output matrix", &cv)?,
        g,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two masses on springs (m1 = 1, m2 = 2; k1 = 3 to ground, k2 = 4 between): the
    /// undamped poles are ±iω with ω² the roots of det(K − ω²M) = (7 − ω²)(4 − 2ω²) − 16 = 2ω⁴ − 18ω² + 12 = 0.
    struct TwoMass;

    impl MechanicalModel for TwoMass {
        fn name(&self) -> &str {
            "two_mass"
        }
        fn dof(&self) -> usize {
            2
        }
        fn coordinates(&self) -> &[&str] {
            &["x1", "x2"]
        }
        fn inputs(&self) -> &[&str] {
            &["f"]
        }
        fn outputs(&self) -> &[&str] {
            &["x2"]
        }
        fn mass(&self, _q: &[f64]) -> DMatrix<f64> {
            DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0])
        }
        fn velocity_terms(&self, _q: &[f64], _qd: &[f64]) -> DVector<f64> {
            DVector::zeros(2)
        }
        fn gravity(&self, _q: &[f64]) -> DVector<f64> {
            DVector::zeros(2)
        }
        fn stiffness(&self) -> DMatrix<f64> {
            DMatrix::from_row_slice(2, 2, &[7.0, -4.0, -4.0, 4.0])
        }
        fn gravity_stiffness(&self) -> DMatrix<f64> {
            DMatrix::zeros(2, 2)
        }
        fn damping(&self) -> DMatrix<f64> {
            DMatrix::zeros(2, 2)
        }
        fn input(&self) -> DMatrix<f64> {
            DMatrix::from_row_slice(2, 1, &[1.0, 0.0])
        }
        fn output_position(&self) -> DMatrix<f64> {
            DMatrix::from_row_slice(1, 2, &[0.0, 1.0])
        }
        fn output_rate(&self) -> DMatrix<f64> {
            DMatrix::zeros(1, 2)
        }
        fn output(&self, q: &[f64], _qd: &[f64]) -> DVector<f64> {
            DVector::from_element(1, q.get(1).copied().unwrap_or(f64::NAN))
        }
    }

    fn close(a: &[f64], b: &[f64]) {
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{a:?} vs {b:?}");
        }
    }

    #[test]
    fn poles_of_two_masses() {
        let mut p = TwoMass.poles().unwrap();
        p.sort_by(|x, y| x.im.total_cmp(&y.im));
        let disc = (18.0f64 * 18.0 - 4.0 * 2.0 * 12.0).sqrt();
        let mut w: Vec<f64> = [(18.0 - disc) / 4.0, (18.0 + disc) / 4.0]
            .iter()
            .map(|x: &f64| x.sqrt())
            .collect();
        w.sort_by(f64::total_cmp);
        let expected = [-w[1], -w[0], w[0], w[1]];
        for (p, e) in p.iter().zip(expected) {
            assert!(p.re.abs() < 1e-12, "{p}");
            assert!((p.im - e).abs() < 1e-12, "{p} vs {e}");
        }
    }

    #[test]
    fn acceleration_is_newton() {
        // q = (1, 0): spring forces −7, +4; u = 2 adds 2 to the first.
        let a = TwoMass
            .acceleration(&[1.0, 0.0], &[0.0, 0.0], &[2.0])
            .unwrap();
        close(a.as_slice(), &[-5.0, 2.0]);
        let x = TwoMass
            .state_derivative(&[1.0, 0.0, 0.5, 0.25], &[2.0])
            .unwrap();
        close(x.as_slice(), &[0.5, 0.25, -5.0, 2.0]);
    }

    #[test]
    fn wrong_lengths_are_errors() {
        assert_eq!(
            TwoMass.acceleration(&[1.0], &[0.0, 0.0], &[0.0]),
            Err(ModelError::Length {
                what: "q",
                expected: 2,
                found: 1
            })
        );
        assert!(TwoMass.state_derivative(&[0.0; 3], &[0.0]).is_err());
    }

    #[test]
    fn fixed_and_dynamic_state_space_agree() {
        let ss = TwoMass.state_space().unwrap();
        let m = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, 2.0);
        let k = SMatrix::<f64, 2, 2>::new(7.0, -4.0, -4.0, 4.0);
        let fixed = fixed_state_space::<2, 4, 1, 1>(
            &m,
            &SMatrix::zeros(),
            &k,
            &SMatrix::<f64, 2, 1>::new(1.0, 0.0),
            &SMatrix::<f64, 1, 2>::new(0.0, 1.0),
            &SMatrix::zeros(),
            &SVector::zeros(),
        )
        .unwrap();
        let dynamic = fixed.to_dynamic();
        for (x, y) in [
            (&dynamic.a, &ss.a),
            (&dynamic.b, &ss.b),
            (&dynamic.c, &ss.c),
        ] {
            close(x.as_slice(), y.as_slice());
        }
        // Lower-left block −M⁻¹K = [[−7, 4], [2, −2]], upper-right identity.
        close(
            ss.a.as_slice(),
            &[
                0.0, 0.0, -7.0, 2.0, 0.0, 0.0, 4.0, -2.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0,
            ],
        );
        close(ss.b.as_slice(), &[0.0, 0.0, 1.0, 0.0]);
    }

    #[test]
    fn rest_out_of_equilibrium_and_bad_sizes_are_refused() {
        let z2 = SMatrix::<f64, 2, 2>::identity();
        let g0 = SVector::<f64, 2>::new(0.0, 9.81);
        let r = fixed_state_space::<2, 4, 0, 0>(
            &z2,
            &z2,
            &z2,
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &g0,
        );
        assert_eq!(r, Err(ModelError::NotAnEquilibrium { force: 9.81 }));
        let r = fixed_state_space::<2, 3, 0, 0>(
            &z2,
            &z2,
            &z2,
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &SVector::zeros(),
        );
        assert!(matches!(r, Err(ModelError::Length { .. })));
        let singular = SMatrix::<f64, 2, 2>::zeros();
        let r = fixed_state_space::<2, 4, 0, 0>(
            &singular,
            &z2,
            &z2,
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &SMatrix::zeros(),
            &SVector::zeros(),
        );
        assert_eq!(r, Err(ModelError::SingularMass));
    }

    /// The seed's arm (reference-values.md) as a single beam.
    fn seed_beam() -> BeamParams {
        BeamParams {
            ir: 0.37568,
            cr: 2.56,
            rho: 2700.0 * 0.1 * 0.005,
            l: 1.61,
            ei: 77.0,
            mc: 6.1,
            jc: 0.01,
            gear: 1.0,
        }
    }

    /// The gravity force on each mode against g(ρ∫yₖ + mc yₖ(l)) by composite Simpson over
    /// the mode shapes; the matrices against `assumed_modes` and `modal_damping` exactly.
    #[test]
    fn fixed_assumed_modes_match_the_modal_tools_and_gravity_integrates_the_shapes() {
        let p = seed_beam();
        let outputs = [
            (ModalOutput::TipPosition, false),
            (ModalOutput::RotorAngle, true),
        ];
        let f = fixed_assumed_modes::<4, 2, 2>(&p, 9.81, &outputs, &[0.02]).unwrap();
        let am = assumed_modes(&p, 3).unwrap();
        let d = modal_damping(&am.mass, &am.stiffness, &am.damping, &[0.02]).unwrap();
        assert_eq!(dynamic(&f.M), am.mass);
        assert_eq!(dynamic(&f.K), am.stiffness);
        assert_eq!(dynamic(&f.D), d);
        let (cq, cv) = am.output_matrices(&outputs);
        assert_eq!((dynamic(&f.Cq), dynamic(&f.Cv)), (cq, cv));
        for j in 0..2 {
            assert_eq!(f.B.column(j).as_slice(), am.input.as_slice());
        }
        let panels = 2000;
        let h = p.l / panels as f64;
        for (k, mode) in am.modes.iter().enumerate() {
            let y = |x: f64| mode.displacement(x).unwrap();
            let simpson: f64 = (0..panels)
                .map(|i| {
                    let a = i as f64 * h;
                    h / 6.0 * (y(a) + 4.0 * y(a + h / 2.0) + y(a + h))
                })
                .sum();
            let want = 9.81 * (p.rho * simpson + p.mc * y(p.l));
            assert!(
                (f.g[k] - want).abs() <= 1e-9 * want.abs().max(1.0),
                "mode {k}: {} vs {want}",
                f.g[k]
            );
        }
        // Without gravity, nothing; invalid parameters are errors, not NaN.
        let none = fixed_assumed_modes::<4, 1, 0>(&p, 0.0, &[], &[]).unwrap();
        assert!(none.g.iter().all(|x| *x == 0.0));
        let bad = BeamParams { ei: -1.0, ..p };
        assert!(matches!(
            fixed_assumed_modes::<4, 1, 0>(&bad, 0.0, &[], &[]),
            Err(ModelError::Modal(_))
        ));
        assert!(fixed_assumed_modes::<0, 1, 0>(&p, 0.0, &[], &[]).is_err());
    }

    #[test]
    fn fixed_modal_damping_is_the_modal_tool() {
        let m = SMatrix::<f64, 2, 2>::new(1.0, 0.0, 0.0, 2.0);
        let k = SMatrix::<f64, 2, 2>::new(7.0, -4.0, -4.0, 4.0);
        let d = fixed_modal_damping(&m, &k, &SMatrix::zeros(), &[0.05]).unwrap();
        let want =
            modal_damping(&dynamic(&m), &dynamic(&k), &DMatrix::zeros(2, 2), &[0.05]).unwrap();
        assert_eq!(dynamic(&d), want);
        assert!(matches!(
            fixed_modal_damping(&SMatrix::<f64, 2, 2>::zeros(), &k, &m, &[0.05]),
            Err(ModelError::Modal(ModalError::MassNotPositiveDefinite))
        ));
    }
}
