//! Check stage output: the resolved model — names bound, values in SI, the chain as a list.

use crate::ast::{self, Span};
use crate::units::Dim;

/// A value of a field: its SI number, and the expression (in the parameters) it came from,
/// which the symbolic stage reads.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// The value in SI units.
    pub value: f64,
    /// The expression as written, in terms of the parameters.
    pub expr: ast::Expr,
    /// Where the value is written.
    pub span: Span,
}

/// A `param` of the file, resolved: its SI value and dimension.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// The parameter's name.
    pub name: String,
    /// SI value.
    pub value: f64,
    /// `None` for a plain number, which is accepted wherever a value is (it is SI).
    pub dim: Option<Dim>,
    /// The defining expression as written.
    pub expr: ast::Expr,
    /// Indices of the parameters its expression reads.
    pub deps: Vec<usize>,
    /// Where the `param` statement is written.
    pub span: Span,
}

/// Where the fictitious joints of a `lumped` link sit along it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Layout {
    /// The seed's: the joints of N are the midpoints of the N parts of the N−1 layout.
    Midpoints,
    /// N+1 equal parts.
    Uniform,
    /// Explicit positions, `joints at [...]`.
    Explicit,
}

/// How the spring constants of a `lumped` link's fictitious joints are set from EI.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StiffnessRule {
    /// k = N·EI/l for every joint.
    Seed,
    /// k_i = EI / (distance between the centres of the parts joint i joins).
    Local,
}

/// How a flexible link is made finite (`discretize = ...`).
#[derive(Clone, Debug, PartialEq)]
pub enum Discretization {
    /// `rigid`: no flexible coordinates, only the rotation of the whole link.
    Rigid,
    /// `lumped(...)`: rigid parts joined by N fictitious elastic joints (the seed's model).
    Lumped {
        /// Number of fictitious joints N.
        joints: usize,
        /// Where the joints sit.
        layout: Layout,
        /// Joint positions from the root, for `Layout::Explicit`.
        positions: Vec<Quantity>,
        /// How the joint spring constants are set.
        stiffness: StiffnessRule,
        /// Include each rigid part's own rotational inertia m·L²/12 (the seed neglects it).
        rotary_inertia: bool,
    },
    /// `modes(N)`: N assumed modes, the exact eigenfunctions of the hub–beam–payload system.
    Modes(usize),
    /// `ritz(degree = D[, moment_free_tip = true])`: polynomials of degree ≤ D with
    /// w(0) = w'(0) = 0 (D − 1 shapes); with `moment_free_tip`, also w''(l) = 0 (D − 2
    /// shapes, the seed's chapter V basis).
    RitzDegree {
        /// Highest polynomial degree D.
        degree: usize,
        /// Also impose w''(l) = 0 (zero bending moment at the tip).
        moment_free_tip: bool,
    },
    /// User shape functions of `x`.
    RitzShapes(Vec<ast::Expr>),
    /// `elements(N)`: N cubic Hermite beam finite elements (two coordinates per node).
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
    /// Whether the link is continuous (`modes`, `ritz`, `elements`): neither lumped nor rigid.
    pub fn is_continuous(&self) -> bool {
        !matches!(self, Discretization::Rigid | Discretization::Lumped { .. })
    }
    /// The names of a continuous link's elastic coordinates, in their order: `LINK.q1, …`
    /// (ritz), `LINK.w1, LINK.s1, …` (elements: deflection and slope at each node),
    /// `LINK.mode1, …` (modes in a chain); none for lumped and rigid links.
    pub fn elastic_names(&self, link: &str) -> Vec<String> {
        match self {
            Discretization::Rigid | Discretization::Lumped { .. } => Vec::new(),
            Discretization::Modes(n) => (1..=*n).map(|k| format!("{link}.mode{k}")).collect(),
            Discretization::Elements(n) => (1..=*n)
                .flat_map(|node| [format!("{link}.w{node}"), format!("{link}.s{node}")])
                .collect(),
            Discretization::RitzDegree { .. } | Discretization::RitzShapes(_) => (1..=self
                .flexible())
                .map(|k| format!("{link}.q{k}"))
                .collect(),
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

/// How a link's mass is given.
#[derive(Clone, Debug, PartialEq)]
pub enum MassSpec {
    /// `mass`: total mass, kg.
    Total(Quantity),
    /// `density`: mass per unit length of a uniform link, kg/m.
    PerLength(Quantity),
}

/// A `link`: a uniform Euler–Bernoulli beam of the chain, values in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Link {
    /// The link's name.
    pub name: String,
    /// Length of the neutral axis, m.
    pub length: Quantity,
    /// Total mass or mass per unit length.
    pub mass: MassSpec,
    /// Absent for rigid links.
    pub ei: Option<Quantity>,
    /// How the link is made finite.
    pub method: Discretization,
    /// Viscous coefficient of every fictitious joint, N·m·s/rad (lumped only).
    pub joint_damping: Option<Quantity>,
    /// Damping ratios, one per flexible mode (modes, ritz, elements).
    pub modal_damping: Vec<Quantity>,
    /// About the centre of mass; rigid links only (default m·l²/12).
    pub inertia: Option<Quantity>,
    /// Where the `link` statement is written.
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

/// An `actuator`: a motor driving the next link of the chain, values in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Actuator {
    /// The actuator's name.
    pub name: String,
    /// Rotor inertia, kg·m² (motor side when `gear` is given).
    pub inertia: Quantity,
    /// Viscous friction on the rotor, N·m·s/rad.
    pub viscous: Option<Quantity>,
    /// Dry (Coulomb) friction level on the rotor, N·m.
    pub coulomb: Option<Quantity>,
    /// Reduction ratio n (rotor angle = n × output angle), dimensionless.
    pub gear: Option<Quantity>,
    /// Internal elasticity Ke of the reducer at the output, N·m/rad; `None`: rigid.
    pub stiffness: Option<Quantity>,
    /// Mass of the motor housing at the joint, kg.
    pub mass: Option<Quantity>,
    /// Where the `actuator` statement is written.
    pub span: Span,
}

impl Actuator {
    /// With internal elasticity the rotor has its own coordinate θr.
    pub fn has_rotor_coordinate(&self) -> bool {
        self.stiffness.is_some()
    }
    /// Reduction ratio n, 1 when no `gear` is given.
    pub fn gear_ratio(&self) -> f64 {
        self.gear.as_ref().map_or(1.0, |q| q.value)
    }
}

/// A `payload`: a point mass with optional rotational inertia at its place in the chain, values in SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Payload {
    /// The payload's name.
    pub name: String,
    /// Mass, kg.
    pub mass: Quantity,
    /// Rotational inertia about its own centre, kg·m².
    pub inertia: Option<Quantity>,
    /// Where the `payload` statement is written.
    pub span: Span,
}

/// One element of the serial chain, base first (the ground is implicit before the first).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChainItem {
    /// Index into `Model::actuators`.
    Actuator(usize),
    /// Index into `Model::links`.
    Link(usize),
    /// Index into `Model::payloads`.
    Payload(usize),
}

/// A quantity of the chain that an `output` or `initial` names, resolved to component indices.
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

/// An `input`: the motor torque Tm of one actuator, N·m.
#[derive(Clone, Debug, PartialEq)]
pub struct Input {
    /// The input's name.
    pub name: String,
    /// Index into `Model::actuators` of the actuator it drives.
    pub actuator: usize,
    /// Where the `input` statement is written.
    pub span: Span,
}

/// An `output`: a measured signal of the chain or its rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// The output's name.
    pub name: String,
    /// The quantity it measures.
    pub signal: Signal,
    /// `.rate`: the time derivative.
    pub rate: bool,
    /// The path as written in the file, `blade.tip.position`.
    pub path: String,
    /// Where the `output` statement is written.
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

/// An `initial` line of an experiment: the starting value of a signal or its rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    /// The quantity whose initial value is set.
    pub signal: Signal,
    /// Whether it sets the rate (`.rate`) rather than the value.
    pub rate: bool,
    /// The initial value in SI units (per second for a rate).
    pub value: Quantity,
    /// The path as written in the file.
    pub path: String,
    /// Where the `initial` line is written.
    pub span: Span,
}

/// An `experiment`: a simulation run with its input laws and initial conditions.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The experiment's name.
    pub name: String,
    /// Simulated time span from t = 0, s.
    pub duration: Quantity,
    /// Output interval, s.
    pub sample: Quantity,
    /// One expression per input, in the order of `Model::inputs`: a function of `t`, or a
    /// feedback law that also reads the outputs and other inputs by name (closed loop;
    /// compile with [`crate::eval::InputLaws`]).
    pub inputs: Vec<ast::Expr>,
    /// The `initial` lines in file order.
    pub initial: Vec<Initial>,
    /// Where the `experiment` statement is written.
    pub span: Span,
}

impl Experiment {
    /// Number of output samples, 0 to `duration` inclusive.
    pub fn samples(&self) -> usize {
        (self.duration.value / self.sample.value + 1e-9).floor() as usize + 1
    }
}

/// A whole checked .flex model: the input of the symbolic stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The `model` name.
    pub name: String,
    /// The parameters in file order; other indices into parameters refer to this list.
    pub params: Vec<Param>,
    /// Parameter indices in an order where each comes after those it reads.
    pub param_order: Vec<usize>,
    /// The links in file order.
    pub links: Vec<Link>,
    /// The actuators in file order.
    pub actuators: Vec<Actuator>,
    /// The payloads in file order.
    pub payloads: Vec<Payload>,
    /// The serial chain, base first.
    pub chain: Vec<ChainItem>,
    /// Gravitational acceleration, m/s²; `None` without a `gravity` statement.
    pub gravity: Option<Quantity>,
    /// The inputs in file order; generated `u` vectors follow it.
    pub inputs: Vec<Input>,
    /// The outputs in file order; generated `y` vectors follow it.
    pub outputs: Vec<Output>,
    /// The experiments in file order.
    pub experiments: Vec<Experiment>,
    /// Where the `model` statement is written: the place for findings about the model as a
    /// whole (no input to analyse, no experiment to simulate).
    pub span: Span,
}

impl Model {
    /// Index of the parameter with this name, if any.
    pub fn param_index(&self, name: &str) -> Option<usize> {
        self.params.iter().position(|p| p.name == name)
    }
    /// The SI values of all parameters, in the order of `params`.
    pub fn param_values(&self) -> Vec<f64> {
        self.params.iter().map(|p| p.value).collect()
    }
    /// Gravitational acceleration in m/s², 0 without a `gravity` statement.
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
    /// Whether the chain has several links and a continuous one among them: the floating-frame
    /// chain of the facade's `chain` module, not the symbolic derivation of `derive`.
    pub fn is_continuous_chain(&self) -> bool {
        let links = self
            .chain
            .iter()
            .filter(|c| matches!(c, ChainItem::Link(_)))
            .count();
        links > 1 && self.links.iter().any(|l| l.method.is_continuous())
    }
    /// The coordinates of a chain with continuous links, in the order of q: an actuator with
    /// internal elasticity adds `ACTUATOR.rotor`; a continuous link `LINK.angle` (its root
    /// tangent's absolute angle) and its [`Discretization::elastic_names`]; a lumped or rigid
    /// link the absolute angle of each rigid part, named as [`crate::derive`] names them
    /// (`ACTUATOR.angle` for the first part from the ground, `LINK.angle` for a one-part
    /// link, `LINK.partK` otherwise).
    pub fn chain_coordinates(&self) -> Vec<String> {
        let mut coords = Vec::new();
        let mut pending: Option<&Actuator> = None;
        for item in &self.chain {
            match *item {
                ChainItem::Actuator(a) => {
                    let act = &self.actuators[a];
                    if act.has_rotor_coordinate() {
                        coords.push(format!("{}.rotor", act.name));
                    }
                    pending = Some(act);
                }
                ChainItem::Link(li) => {
                    let link = &self.links[li];
                    let from_ground = coords.is_empty();
                    let driver = pending.take();
                    if link.method.is_continuous() {
                        coords.push(format!("{}.angle", link.name));
                        coords.extend(link.method.elastic_names(&link.name));
                        continue;
                    }
                    let parts = link.method.dof();
                    for k in 0..parts {
                        coords.push(match driver {
                            Some(act) if k == 0 && from_ground => format!("{}.angle", act.name),
                            _ if parts == 1 => format!("{}.angle", link.name),
                            _ => format!("{}.part{}", link.name, k + 1),
                        });
                    }
                }
                ChainItem::Payload(_) => {}
            }
        }
        coords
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
    /// The experiment with this name, if any.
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
