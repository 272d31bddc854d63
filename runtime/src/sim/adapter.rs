//! Simulation stage, model adapters: a [`MechanicalModel`] (what `flexdyn::model!`
//! generates) and a linear [`SecondOrder`] system as the nonlinear integrator's
//! [`Mechanics`], so that generated models and feedback laws run on the same integrator as
//! a model read at run time.

use nalgebra::{DMatrix, DVector};

use super::nonlinear::Mechanics;
use crate::linear::SecondOrder;
use crate::model::MechanicalModel;

/// The full nonlinear equations of a [`MechanicalModel`]:
/// `f = B u − h(q, q̇) − D q̇ − K q − g(q)`, outputs `y(q, q̇)` as the model computes them.
/// K, D and B are read once (they are constant in the model).
#[derive(Debug)]
pub struct ModelMechanics<'a, T: ?Sized> {
    model: &'a T,
    k: DMatrix<f64>,
    d: DMatrix<f64>,
    b: DMatrix<f64>,
}

impl<'a, T: MechanicalModel + ?Sized> ModelMechanics<'a, T> {
    /// Wrap a model.
    pub fn new(model: &'a T) -> Self {
        ModelMechanics {
            model,
            k: model.stiffness(),
            d: model.damping(),
            b: model.input(),
        }
    }
}

impl<T: MechanicalModel + ?Sized> Mechanics for ModelMechanics<'_, T> {
    fn dof(&self) -> usize {
        self.model.dof()
    }
    fn outputs(&self) -> usize {
        self.model.outputs().len()
    }
    fn mass(&self, q: &[f64], m: &mut DMatrix<f64>) {
        m.copy_from(&self.model.mass(q));
    }
    fn forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        let h = self.model.velocity_terms(q, qd);
        let g = self.model.gravity(q);
        let (qv, qdv) = (
            DVector::from_column_slice(q),
            DVector::from_column_slice(qd),
        );
        let r = &self.b * DVector::from_column_slice(u) - h - g - &self.d * qdv - &self.k * qv;
        f.copy_from_slice(r.as_slice());
    }
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        y.copy_from_slice(self.model.output(q, qd).as_slice());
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
        // r = M a + h + g + K q + D q̇ − B u: the model's tangents plus K and D.
        let n = self.model.dof();
        match self.model.nonlinear_tangent(q, qd, a) {
            Some((kq, kv)) if kq.shape() == (n, n) && kv.shape() == (n, n) => {
                kt.copy_from(&(kq + &self.k));
                c.copy_from(&(kv + &self.d));
                true
            }
            _ => false,
        }
    }
    fn linear_terms(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        Some((&self.k, &self.d))
    }
}

/// A linear model `M q̈ + D q̇ + K q = B u`, `y = Cq q + Cv q̇` for the nonlinear integrator:
/// what a linear run with a feedback law that is not affine (a saturation) integrates, to
/// the integrator's tolerance.
#[derive(Debug)]
pub struct LinearMechanics<'a> {
    sys: &'a SecondOrder,
}

impl<'a> LinearMechanics<'a> {
    /// Wrap a linear system.
    pub fn new(sys: &'a SecondOrder) -> Self {
        LinearMechanics { sys }
    }
}

impl Mechanics for LinearMechanics<'_> {
    fn dof(&self) -> usize {
        self.sys.dof()
    }
    fn outputs(&self) -> usize {
        self.sys.outputs()
    }
    fn mass(&self, _q: &[f64], m: &mut DMatrix<f64>) {
        m.copy_from(self.sys.m());
    }
    fn forces(&self, q: &[f64], qd: &[f64], u: &[f64], f: &mut [f64]) {
        let (qv, qdv) = (
            DVector::from_column_slice(q),
            DVector::from_column_slice(qd),
        );
        let r =
            self.sys.b() * DVector::from_column_slice(u) - self.sys.d() * qdv - self.sys.k() * qv;
        f.copy_from_slice(r.as_slice());
    }
    fn output(&self, q: &[f64], qd: &[f64], y: &mut [f64]) {
        let (qv, qdv) = (
            DVector::from_column_slice(q),
            DVector::from_column_slice(qd),
        );
        let r = self.sys.cq() * qv + self.sys.cv() * qdv;
        y.copy_from_slice(r.as_slice());
    }
    fn linear_terms(&self) -> Option<(&DMatrix<f64>, &DMatrix<f64>)> {
        Some((self.sys.k(), self.sys.d()))
    }
}
