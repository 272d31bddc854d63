//! Check stage output: the resolved model — names bound, values in SI, the chain as a list.

use crate::ast::{self, Span};
use crate::units::Dim;

/// A value of a field: its SI number, and the expression (in the parameters) it came from,
/// which the symbolic stage reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    pub value: f64,
    pub expr: ast::Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    pub name: String,
    /// SI value.
    pub value: f64,
    /// `None` for a plain number, which is accepted wherever a value is (it is SI).
    pub dim: Option<Dim>,
    pub expr: ast::Expr,
    /// Indices of the parameters its expression reads.
    pub deps: Vec<usize>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// The seed's: the joints of N are the midpoints of the N parts of the N−1 layout.
    Midpoints,
    /// N+1 equal parts.
    Uniform,
    /// Explicit positions, `joints at [...]`.
    Explicit,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StiffnessRule {
    /// k = N·EI/l for every joint.
    Seed,
    /// k_i = EI / (distance between the centres of the parts joint i joins).
    Local,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Discretization {
    Rigid,
    Lumped {
        joints: usize,
        layout: Layout,
        /// Joint positions from the root, for `Layout::Explicit`.
        positions: Vec<Quantity>,
        stiffness: StiffnessRule,
        /// Include each rigid part's own rotational inertia m·L²/12 (the seed neglects it).
        rotary_inertia: bool,
    },
    Modes(usize),
    /// `ritz(degree = D[, moment_free_tip = true])`: polynomials of degree ≤ D with
    /// w(0) = w'(0) = 0 (D − 1 shapes); with `moment_free_tip`, also w''(l) = 0 (D − 2
    /// shapes, the seed's chapter V basis).
    RitzDegree {
        degree: usize,
        moment_free_tip: bool,
    },
    /// User shape functions of `x`.
    RitzShapes(Vec<ast::Expr>),
    Elements(usize),
}

impl Discretization {
    /// Generalised coordinates the link contributes: its rigid rotation plus the flexible ones.
    pub fn dof(&self) -> usize {
        match self {
            Discretization::Rigid => 1,
            Discretization::Lumped { joints, .. } => joints + 1,
            Discretization::Modes(n) => 1 + n,
            Discretization::RitzDegree {
                degree,
                moment_free_tip,
            } => 1 + degree.saturating_sub(if *moment_free_tip { 2 } else { 1 }),
            Discretization::RitzShapes(s) => 1 + s.len(),
            Discretization::Elements(n) => 1 + 2 * n,
        }
    }
    /// Number of flexible modes (the length `modal_damping` describes).
    pub fn flexible(&self) -> usize {
        self.dof() - 1
    }
    /// The command-line spelling: `lumped:3`, `modes:2`, `ritz:5`, `elements:4`, `rigid`;
    /// `ritz:5 (moment-free tip)` for `ritz(degree = 5, moment_free_tip = true)`, which has no
    /// command-line spelling.
    pub fn label(&self) -> String {
        match self {
            Discretization::Rigid => "rigid".into(),
            Discretization::Lumped { joints, .. } => format!("lumped:{joints}"),
            Discretization::Modes(n) => format!("modes:{n}"),
            Discretization::RitzDegree {
                degree,
                moment_free_tip: false,
            } => format!("ritz:{degree}"),
            Discretization::RitzDegree {
                degree,
                moment_free_tip: true,
            } => format!("ritz:{degree} (moment-free tip)"),
            Discretization::RitzShapes(s) => format!("ritz:shapes({})", s.len()),
            Discretization::Elements(n) => format!("elements:{n}"),
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum MassSpec {
    Total(Quantity),
    PerLength(Quantity),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    pub name: String,
    pub length: Quantity,
    pub mass: MassSpec,
    /// Absent for rigid links.
    pub ei: Option<Quantity>,
    pub method: Discretization,
    pub joint_damping: Option<Quantity>,
    pub modal_damping: Vec<Quantity>,
    /// About the centre of mass; rigid links only (default m·l²/12).
    pub inertia: Option<Quantity>,
    pub span: Span,
}

impl Link {
    /// Total mass in kg.
    pub fn total_mass(&self) -> f64 {
        match &self.mass {
            MassSpec::Total(q) => q.value,
            MassSpec::PerLength(q) => q.value * self.length.value,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    pub name: String,
    pub inertia: Quantity,
    pub viscous: Option<Quantity>,
    pub coulomb: Option<Quantity>,
    pub gear: Option<Quantity>,
    pub stiffness: Option<Quantity>,
    pub mass: Option<Quantity>,
    pub span: Span,
}

impl Actuator {
    /// With internal elasticity the rotor has its own coordinate θr.
    pub fn has_rotor_coordinate(&self) -> bool {
        self.stiffness.is_some()
    }
    pub fn gear_ratio(&self) -> f64 {
        self.gear.as_ref().map_or(1.0, |q| q.value)
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Payload {
    pub name: String,
    pub mass: Quantity,
    pub inertia: Option<Quantity>,
    pub span: Span,
}

/// One element of the serial chain, base first (the ground is implicit before the first).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainItem {
    Actuator(usize),
    Link(usize),
    Payload(usize),
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Signal {
    /// Rotor angle seen at the output side (θ1, or θr/n with internal elasticity).
    ActuatorAngle(usize),
    /// Reducer output torque Ts (actuators with `stiffness`).
    OutputTorque(usize),
    /// y(l, t) = l·θ + w(l, t).
    TipPosition(usize),
    /// Absolute angle of the tip tangent.
    TipSlope(usize),
    /// Relative angle of fictitious joint `i` (0-based here; 1-based in the file).
    JointDeflection(usize, usize),
}

impl Signal {
    /// Dimension of the signal's value (angles are dimensionless, rad).
    pub fn dim(&self) -> Dim {
        match self {
            Signal::TipPosition(_) => Dim::LENGTH,
            Signal::OutputTorque(_) => Dim::TORQUE,
            Signal::ActuatorAngle(_) | Signal::TipSlope(_) | Signal::JointDeflection(..) => {
                Dim::NONE
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    pub name: String,
    pub actuator: usize,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    pub name: String,
    pub signal: Signal,
    /// `.rate`: the time derivative.
    pub rate: bool,
    pub path: String,
    pub span: Span,
}

impl Output {
    /// Dimension of the output: its signal's, per second with `.rate`.
    pub fn dim(&self) -> Dim {
        let d = self.signal.dim();
        if self.rate { d.per(Dim::TIME) } else { d }
    }

    /// Whether the output depends on the inputs directly, without dynamics in between (a
    /// non-zero row of D in y = C·x + D·u). An experiment input that reads such an output
    /// and is read back by it closes an algebraic loop. No output has it: angles, positions,
    /// slopes, deflections and the reducer torque Ke·(θr/n − θ1) are functions of the
    /// coordinates, and their rates of the coordinates and rates — all states.
    pub fn feedthrough(&self) -> bool {
        match self.signal {
            Signal::ActuatorAngle(_)
            | Signal::OutputTorque(_)
            | Signal::TipPosition(_)
            | Signal::TipSlope(_)
            | Signal::JointDeflection(..) => false,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    pub signal: Signal,
    pub rate: bool,
    pub value: Quantity,
    pub path: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    pub name: String,
    pub duration: Quantity,
    pub sample: Quantity,
    /// One expression per input, in the order of `Model::inputs`: a function of `t`, or a
    /// feedback law that also reads the outputs and other inputs by name (closed loop;
    /// compile with [`crate::eval::InputLaws`]).
    pub inputs: Vec<ast::Expr>,
    pub initial: Vec<Initial>,
    pub span: Span,
}

impl Experiment {
    /// Number of output samples, 0 to `duration` inclusive.
    pub fn samples(&self) -> usize {
        (self.duration.value / self.sample.value + 1e-9).floor() as usize + 1
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: String,
    pub params: Vec<Param>,
    /// Parameter indices in an order where each comes after those it reads.
    pub param_order: Vec<usize>,
    pub links: Vec<Link>,
    pub actuators: Vec<Actuator>,
    pub payloads: Vec<Payload>,
    pub chain: Vec<ChainItem>,
    pub gravity: Option<Quantity>,
    pub inputs: Vec<Input>,
    pub outputs: Vec<Output>,
    pub experiments: Vec<Experiment>,
}

impl Model {
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }
    pub fn gravity_value(&self) -> f64 {
        self.gravity.as_ref().map_or(0.0, |q| q.value)
    }
    /// Generalised coordinates of the whole chain.
    pub fn dof(&self) -> usize {
        self.links.iter().map(|l| l.method.dof()).sum::<usize>()
            + self
                .actuators
                .iter()
                .filter(|a| a.has_rotor_coordinate())
                .count()
    }
    /// Replace the discretisation of every flexible link (`--method` on the command line).
    pub fn with_method(mut self, method: &Discretization) -> Self {
        for l in &mut self.links {
            if l.method != Discretization::Rigid {
                l.method = method.clone();
            }
        }
        self
    }
    pub fn experiment(&self, name: &str) -> Option<&Experiment> {
        self.experiments.iter().find(|e| e.name == name)
    }

    /// Whether `flexdyn simulate` runs the model linearised by default: no actuator has
    /// `coulomb`, there is no gravity, and the chain has a single actuator (its only
    /// nonlinearity is then the kinematics of small elastic angles, which the seed
    /// linearises too). Generated code states the same as `LINEAR_BY_DEFAULT`.
    pub fn linear_by_default(&self) -> bool {
        let friction = self.actuators.iter().any(|a| a.coulomb.is_some());
        let actuators = self
            .chain
            .iter()
            .filter(|c| matches!(c, ChainItem::Actuator(_)))
            .count();
        !friction && self.gravity_value() == 0.0 && actuators <= 1
    }
}
