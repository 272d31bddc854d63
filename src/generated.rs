//! Library stage, the run-time side of generated code for chains with continuous links: what
//! the functions of a `flexdyn::model!` module call when the model is a chain of several
//! links with a continuous one (the floating-frame chain of [`crate::chain`]).
//!
//! **What is done when.** While the user's crate compiles, the macro parses and checks the
//! file (its errors are compile errors at `file:line:col`), fixes the sizes (`DOF`, `NU`,
//! `NY`, the coordinate names) and generates the typed module: `Params`, the functions with
//! the signatures of every generated module, the experiments and the `MechanicalModel`
//! impl. The numbers come from here: the module embeds the checked file, and [`assembled`]
//! builds the chain at the values of `Params` (every field re-evaluated and checked by the
//! language's rules, each continuous link's mass invariants assembled) and evaluates it at a
//! pose with the command line's own [`Chain::at`].
//!
//! **Why not straight-line code, as for lumped chains.** M(q), h(q, q̇) and ∂V_g/∂q of a
//! floating-frame chain are sums over the bodies of each link's mass invariants rotated to
//! the pose, with the outboard bodies at the foreshortened tip; the command line evaluates
//! them numerically too (there is no symbolic form to compile), and the invariants of a
//! `modes(N)` link are transcendental roots. Sharing the assembly makes the generated model
//! the command line's to rounding, which `tests/codegen.rs` checks.
//!
//! **Cost and caching.** Building the chain (parsing the embedded file, the links'
//! invariants) costs milliseconds; it is done once per parameter values and thread: the
//! last few are kept in a thread-local cache keyed by the bit pattern of every value.
//! `mass`, `gravity` and `velocity_terms` use the nonlinear integrator's allocation-free
//! assembly (`Chain::equations`, M and h + ∂V_g/∂q), whose last two results are kept by the
//! bits of (q, q̇): `mass` and `gravity` at q̇ = 0, `velocity_terms` the difference of q̇ and
//! rest, so one evaluation of the equations costs two assemblies. The outputs come from a
//! snapshot ([`Chain::at`]), the last two kept likewise. Nothing is shared between threads;
//! errors are not cached.

use std::cell::{OnceCell, RefCell};
use std::rc::Rc;

use nalgebra::{DMatrix, SMatrix};

use crate::chain::{Chain, Snapshot};
use crate::error::Error;
use crate::pipeline::NumericModel;
use flexdyn_dsl::model::Model;
use flexdyn_runtime::model::ModelError;

/// How many parameter sets [`assembled`] keeps per thread.
const CACHED: usize = 4;

/// A chain with continuous links, assembled at one set of parameter values.
#[derive(Debug)]
pub struct Assembled {
    model: Model,
    chain: Chain,
    /// The linear model at rest: M(0), and the constant K, D, B, Cq, Cv.
    rest: NumericModel,
    /// ∂²V_g/∂q² at rest, computed when first asked for.
    gravity_stiffness: OnceCell<Result<DMatrix<f64>, ModelError>>,
    /// The last two snapshots, by the bits of the (q, q̇) they were taken at (outputs).
    last: RefCell<Recent<Vec<u64>, Snapshot>>,
    /// The integrator's assembly ([`Chain::equations`]): its storage and its last two
    /// results (M, h + ∂V_g/∂q) with the bits of their (q, q̇).
    fast: RefCell<Fast>,
}

#[derive(Debug)]
struct Fast {
    work: crate::chain::Work,
    last: Recent<Vec<u64>, Equations>,
}

/// The last `cap` values computed, each with its key; the oldest goes first.
#[derive(Debug)]
struct Recent<K, T> {
    cap: usize,
    items: Vec<(K, Rc<T>)>,
}

impl<K: PartialEq, T> Recent<K, T> {
    const fn new(cap: usize) -> Self {
        Recent {
            cap,
            items: Vec::new(),
        }
    }

    fn get(&self, key: &K) -> Option<Rc<T>> {
        self.items
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| Rc::clone(v))
    }

    fn put(&mut self, key: K, value: &Rc<T>) {
        if self.items.len() == self.cap {
            self.items.remove(0);
        }
        self.items.push((key, Rc::clone(value)));
    }
}

/// M (column-major) and h + ∂V_g/∂q at one (q, q̇).
#[derive(Debug)]
struct Equations {
    m: Vec<f64>,
    hg: Vec<f64>,
}

fn assembly(e: Error) -> ModelError {
    ModelError::Assembly(match e {
        Error::Model(d) => {
            d.0.iter()
                .map(|d| d.message.clone())
                .collect::<Vec<_>>()
                .join("; ")
        }
        other => other.to_string(),
    })
}

impl Assembled {
    /// The chain of the file `source` (named `name` in messages) with every parameter at
    /// `params` (all of them, derived ones included, in the file's order).
    pub fn new(name: &str, source: &str, params: &[f64]) -> Result<Assembled, ModelError> {
        let loaded =
            flexdyn_dsl::load_str(name, source).map_err(|e| ModelError::Assembly(e.render()))?;
        let model =
            crate::sweep::model_with_params(&loaded.model, params).map_err(ModelError::Assembly)?;
        if !model.is_continuous_chain() {
            return Err(ModelError::Assembly(format!(
                "`{name}` is not a chain of several links with a continuous one"
            )));
        }
        let chain = Chain::new(&model).map_err(assembly)?;
        let zero = vec![0.0; chain.dof()];
        let rest = chain.at(&model, &zero, &zero).map_err(assembly)?.linear;
        Ok(Assembled {
            model,
            chain,
            rest,
            gravity_stiffness: OnceCell::new(),
            last: RefCell::new(Recent::new(2)),
            fast: RefCell::new(Fast {
                work: crate::chain::Work::default(),
                last: Recent::new(2),
            }),
        })
    }

    /// Number of coordinates.
    pub fn dof(&self) -> usize {
        self.chain.dof()
    }

    /// The bits of (q, q̇), the key of the caches; an error if a length is not n.
    fn state_key(&self, q: &[f64], qd: &[f64]) -> Result<Vec<u64>, ModelError> {
        let n = self.dof();
        for (what, x) in [("q", q), ("qd", qd)] {
            if x.len() != n {
                return Err(ModelError::Length {
                    what,
                    expected: n,
                    found: x.len(),
                });
            }
        }
        Ok(q.iter().chain(qd).map(|v| v.to_bits()).collect())
    }

    /// The equations at (q, q̇) (module docs: the last two are kept).
    pub fn snapshot(&self, q: &[f64], qd: &[f64]) -> Result<Rc<Snapshot>, ModelError> {
        let key = self.state_key(q, qd)?;
        if let Some(s) = self.last.borrow().get(&key) {
            return Ok(s);
        }
        let s = Rc::new(self.chain.at(&self.model, q, qd).map_err(assembly)?);
        self.last.borrow_mut().put(key, &s);
        Ok(s)
    }

    /// M(q) and h(q, q̇) + ∂V_g/∂q by the integrator's allocation-free assembly
    /// ([`Chain::equations`], the command line's `ChainMechanics`), the last two kept.
    fn equations(&self, q: &[f64], qd: &[f64]) -> Result<Rc<Equations>, ModelError> {
        let key = self.state_key(q, qd)?;
        let mut fast = self.fast.borrow_mut();
        if let Some(e) = fast.last.get(&key) {
            return Ok(e);
        }
        let n = self.dof();
        let (mut m, mut hg) = (vec![0.0; n * n], vec![0.0; n]);
        self.chain
            .equations(&self.model, q, Some(qd), &mut fast.work, &mut m, &mut hg);
        let e = Rc::new(Equations { m, hg });
        fast.last.put(key, &e);
        Ok(e)
    }

    /// M(q).
    pub fn mass(&self, q: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        let zero = vec![0.0; q.len()];
        let e = self.equations(q, &zero)?;
        Ok(DMatrix::from_column_slice(q.len(), q.len(), &e.m))
    }

    /// h(q, q̇), one column: h + ∂V_g/∂q at q̇ less its value at rest (h is quadratic in q̇).
    pub fn velocity_terms(&self, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        let zero = vec![0.0; q.len()];
        let (moving, still) = (self.equations(q, qd)?, self.equations(q, &zero)?);
        let h: Vec<f64> = moving
            .hg
            .iter()
            .zip(&still.hg)
            .map(|(a, b)| a - b)
            .collect();
        Ok(column(&h))
    }

    /// ∂V_g/∂q at q, one column.
    pub fn gravity(&self, q: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        let zero = vec![0.0; q.len()];
        Ok(column(&self.equations(q, &zero)?.hg))
    }

    /// y(q, q̇), one column.
    pub fn outputs(&self, q: &[f64], qd: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        Ok(column(self.snapshot(q, qd)?.y.as_slice()))
    }

    /// The linear model at rest: M(0) and the constant K, D (modal damping included), B and
    /// the outputs' Jacobians at rest.
    pub fn rest(&self) -> &NumericModel {
        &self.rest
    }

    /// ∂²V_g/∂q² at rest, by central differences of the exact gradient (step 1e-6, as the
    /// equilibrium of `crate::pose` takes it); zero without gravity.
    pub fn gravity_stiffness(&self) -> Result<DMatrix<f64>, ModelError> {
        self.gravity_stiffness
            .get_or_init(|| {
                let n = self.dof();
                let mut h = DMatrix::zeros(n, n);
                if self.model.gravity_value() == 0.0 {
                    return Ok(h);
                }
                let zero = vec![0.0; n];
                for j in 0..n {
                    let step = 1e-6;
                    let (mut up, mut down) = (zero.clone(), zero.clone());
                    up[j] = step;
                    down[j] = -step;
                    let g = |q: &[f64]| {
                        self.chain
                            .at(&self.model, q, &zero)
                            .map(|s| s.gravity)
                            .map_err(assembly)
                    };
                    h.set_column(j, &((g(&up)? - g(&down)?) / (2.0 * step)));
                }
                Ok(h)
            })
            .clone()
    }
}

fn column(x: &[f64]) -> DMatrix<f64> {
    DMatrix::from_column_slice(x.len(), 1, x)
}

thread_local! {
    /// By (the embedded file's address, the bits of the parameter values).
    static CACHE: RefCell<Recent<(usize, Vec<u64>), Assembled>> =
        const { RefCell::new(Recent::new(CACHED)) };
}

/// The chain of the embedded file `source` at `params` (module docs), from this thread's
/// cache when it was assembled at the same values.
pub fn assembled(
    name: &'static str,
    source: &'static str,
    params: &[f64],
) -> Result<Rc<Assembled>, ModelError> {
    let key = (
        source.as_ptr() as usize,
        params.iter().map(|v| v.to_bits()).collect::<Vec<u64>>(),
    );
    if let Some(a) = CACHE.try_with(|c| c.borrow().get(&key)).ok().flatten() {
        return Ok(a);
    }
    let a = Rc::new(Assembled::new(name, source, params)?);
    // During thread teardown the cache is gone: the chain is just not kept.
    let _ = CACHE.try_with(|c| c.borrow_mut().put(key, &a));
    Ok(a)
}

/// A matrix of fixed size from an assembled one; NaN everywhere when the assembly failed or
/// the size differs, so that a failure shows in the result instead of panicking (the
/// generated `state_space` returns the error itself).
pub fn fixed<const R: usize, const C: usize>(
    m: Result<DMatrix<f64>, ModelError>,
) -> SMatrix<f64, R, C> {
    match m {
        Ok(m) if m.shape() == (R, C) => SMatrix::from_fn(|i, j| m[(i, j)]),
        _ => SMatrix::from_element(f64::NAN),
    }
}
