//! Library stage, parameter studies: the poles and every pair's zeros of the linearised model
//! as one parameter varies, with poles and zeros tracked into continuous branches (the seed's
//! chapter VI root loci), behind `flexdyn sweep`.
//!
//! The symbolic derivation is done once: its matrices are symbolic in the parameters, and are
//! compiled into one [`Tape`] evaluated at each value (in parallel). Parameters that read the
//! swept one are re-evaluated through their expressions, and every field of the model that
//! changes is checked against the rules of the check stage at each value. `modes(N)` links
//! (numeric eigenfunctions) and shape integrals by quadrature are rebuilt per value instead.
#![allow(non_snake_case)]

use crate::error::{Error, Result};
use crate::pipeline::NumericModel;
use flexdyn_dsl::continuous;
use flexdyn_dsl::lower::{Bindings, lower};
use flexdyn_dsl::model::{Discretization, MassSpec, Model, Quantity};
use flexdyn_dsl::sym::{self, Env, Expr, Tape, Var};
use flexdyn_dsl::units::Dim;
use flexdyn_runtime::linear::{Analysis, C64, LinearError, SecondOrder, SisoZeros, ZeroReuse};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::collections::BTreeSet;

/// Default number of values.
pub const DEFAULT_POINTS: usize = 101;
/// Largest number of values of one sweep (a bound on memory: poles and zeros of every value
/// are kept for tracking).
pub const MAX_POINTS: usize = 1_000_000;

/// An end of the range: a value in SI, or a multiple of the parameter's nominal value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// A value of the parameter, SI.
    Value(f64),
    /// `1x`, `1e4x`: this multiple of the file's value.
    Times(f64),
}

impl Bound {
    /// Parse `--from`/`--to`: `1e4x`, a plain number (SI) or a value with a unit
    /// (`200 [N*m/rad]`, read by the language's own unit parser), whose dimension must be that
    /// of the parameter `param` of `model`.
    pub fn parse(text: &str, flag: &str, model: &Model, param: &str) -> Result<Bound> {
        let usage = |m: String| Error::Usage(format!("{flag} `{text}`: {m}"));
        let t = text.trim();
        if let Some(k) = t.strip_suffix('x') {
            let k: f64 = k
                .trim()
                .parse()
                .map_err(|_| usage("expected a number before `x` (e.g. `1e4x`)".into()))?;
            if !k.is_finite() {
                return Err(usage("the multiple is not finite".into()));
            }
            return Ok(Bound::Times(k));
        }
        let p = model
            .params
            .iter()
            .find(|p| p.name == param)
            .ok_or_else(|| unknown_param(model, param))?;
        let want = p.dim.unwrap_or(Dim::NONE);
        crate::pose::quantity(t, Some(want), &format!("parameter `{param}`"))
            .map(Bound::Value)
            .map_err(usage)
    }

    fn resolve(self, nominal: f64) -> f64 {
        match self {
            Bound::Value(v) => v,
            Bound::Times(k) => k * nominal,
        }
    }
}

fn unknown_param(model: &Model, name: &str) -> Error {
    let names: Vec<&str> = model.params.iter().map(|p| p.name.as_str()).collect();
    Error::Usage(format!(
        "--param `{name}`: the model has no such parameter (it has {})",
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    ))
}

/// What to sweep.
#[derive(Clone, Debug)]
pub struct Spec {
    /// The parameter's name in the file.
    pub param: String,
    /// First value.
    pub from: Bound,
    /// Last value.
    pub to: Bound,
    /// Number of values, ends included (≥ 2).
    pub points: usize,
    /// Geometric spacing (both ends of one sign, non-zero).
    pub log: bool,
    /// Leave out values that make the model invalid (and say which) instead of failing.
    pub skip_invalid: bool,
    /// Linearise about this pose at every value (`--at`; with gravity, its static
    /// equilibrium); `None`: rest, or held at rest under gravity.
    pub at: Option<crate::pose::Pose>,
}

/// A value left out with `skip_invalid`.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Skipped {
    /// The parameter's value, SI.
    pub value: f64,
    /// Why the model is invalid there.
    pub reason: String,
}

/// One pole or zero followed across the values: `None` where it does not exist (a zero that
/// appears or leaves through infinity).
pub type Branch = Vec<Option<C64>>;

/// A mode: two pole branches that are complex conjugate wherever they are complex (an
/// overdamped mode is two real poles of the same pair).
#[derive(Clone, Debug)]
pub struct ModeTrack {
    /// The branch with Im ≥ 0 and its partner.
    pub branches: [usize; 2],
    /// Natural frequency √(λ₁λ₂) at each value, rad/s.
    pub frequency: Vec<Option<f64>>,
    /// Damping ratio −(λ₁+λ₂)/(2√(λ₁λ₂)) at each value (> 1 overdamped).
    pub damping_ratio: Vec<Option<f64>>,
}

/// One input/output pair's zeros across the sweep.
#[derive(Clone, Debug)]
pub struct PairTrack {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Zeros at each value, canonical order.
    pub zeros: Vec<Vec<C64>>,
    /// Zeros tracked into branches.
    pub branches: Vec<Branch>,
    /// The zeros of the nominal model.
    pub nominal: Vec<C64>,
}

/// The result of a sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The model's name.
    pub model: String,
    /// The method label.
    pub method: String,
    /// The swept parameter.
    pub param: String,
    /// Its unit (SI), as the language writes it (`kg*m^2`).
    pub unit: String,
    /// Its value in the file, SI.
    pub nominal: f64,
    /// The values, SI, in sweep order (skipped ones removed).
    pub values: Vec<f64>,
    /// Poles at each value, canonical order.
    pub poles: Vec<Vec<C64>>,
    /// Poles tracked into branches (one per pole).
    pub branches: Vec<Branch>,
    /// Pairs of branches forming modes (real branches that never pair are not in it).
    pub modes: Vec<ModeTrack>,
    /// Poles of the nominal model.
    pub nominal_poles: Vec<C64>,
    /// Zeros of every input/output pair.
    pub pairs: Vec<PairTrack>,
    /// Values left out (with `skip_invalid`).
    pub skipped: Vec<Skipped>,
    /// What the sweep could not do as asked, one line each.
    pub notes: Vec<String>,
}

/// Why one value failed.
#[derive(Clone, Debug)]
enum Failure {
    /// The model is invalid there (a rule of the file, a singular mass matrix).
    Invalid(String),
    /// A numerical failure there.
    Numeric(String),
}

/// The numbers at one value.
#[derive(Clone, Debug)]
struct Point {
    poles: Vec<C64>,
    /// Per pair (inputs outer, outputs inner).
    zeros: Vec<Vec<C64>>,
    /// Pairs whose zeros failed: (pair, why).
    failed: Vec<(usize, String)>,
}

#[derive(Clone, Copy, Debug)]
enum Rule {
    Positive,
    NonNegative,
    /// A damping ratio in [0, 1).
    Ratio,
    /// A joint position inside (previous joint, link length).
    Position,
}

/// Where a field of the model lives, so that a per-value model can be rebuilt.
#[derive(Clone, Copy, Debug)]
enum Loc {
    LinkLength(usize),
    LinkMass(usize),
    LinkEI(usize),
    JointDamping(usize),
    ModalDamping(usize, usize),
    LinkInertia(usize),
    Position(usize, usize),
    ActInertia(usize),
    Viscous(usize),
    Coulomb(usize),
    Gear(usize),
    Stiffness(usize),
    ActMass(usize),
    PayloadMass(usize),
    PayloadInertia(usize),
    Gravity,
}

fn quantity_mut(m: &mut Model, loc: Loc) -> Option<&mut Quantity> {
    use Loc::*;
    match loc {
        LinkLength(i) => Some(&mut m.links[i].length),
        LinkMass(i) => Some(match &mut m.links[i].mass {
            MassSpec::Total(q) | MassSpec::PerLength(q) => q,
        }),
        LinkEI(i) => m.links[i].ei.as_mut(),
        JointDamping(i) => m.links[i].joint_damping.as_mut(),
        ModalDamping(i, k) => m.links[i].modal_damping.get_mut(k),
        LinkInertia(i) => m.links[i].inertia.as_mut(),
        Position(i, k) => match &mut m.links[i].method {
            Discretization::Lumped { positions, .. } => positions.get_mut(k),
            _ => None,
        },
        ActInertia(a) => Some(&mut m.actuators[a].inertia),
        Viscous(a) => m.actuators[a].viscous.as_mut(),
        Coulomb(a) => m.actuators[a].coulomb.as_mut(),
        Gear(a) => m.actuators[a].gear.as_mut(),
        Stiffness(a) => m.actuators[a].stiffness.as_mut(),
        ActMass(a) => m.actuators[a].mass.as_mut(),
        PayloadMass(p) => Some(&mut m.payloads[p].mass),
        PayloadInertia(p) => m.payloads[p].inertia.as_mut(),
        Gravity => m.gravity.as_mut(),
    }
}

/// Every field of the model with its location, a description and the check stage's rule.
fn fields(m: &Model) -> Vec<(Loc, String, Rule)> {
    let mut out = Vec::new();
    for (i, l) in m.links.iter().enumerate() {
        let name = |f: &str| format!("{f} of link `{}`", l.name);
        out.push((Loc::LinkLength(i), name("length"), Rule::Positive));
        out.push((Loc::LinkMass(i), name("mass"), Rule::Positive));
        if l.ei.is_some() {
            out.push((Loc::LinkEI(i), name("EI"), Rule::Positive));
        }
        if l.joint_damping.is_some() {
            out.push((
                Loc::JointDamping(i),
                name("joint_damping"),
                Rule::NonNegative,
            ));
        }
        for k in 0..l.modal_damping.len() {
            out.push((Loc::ModalDamping(i, k), name("modal_damping"), Rule::Ratio));
        }
        if l.inertia.is_some() {
            out.push((Loc::LinkInertia(i), name("inertia"), Rule::Positive));
        }
        if let Discretization::Lumped { positions, .. } = &l.method {
            for k in 0..positions.len() {
                out.push((
                    Loc::Position(i, k),
                    name(&format!("joint position {}", k + 1)),
                    Rule::Position,
                ));
            }
        }
    }
    for (a, act) in m.actuators.iter().enumerate() {
        let name = |f: &str| format!("{f} of actuator `{}`", act.name);
        let inertia_rule = if act.stiffness.is_some() {
            Rule::Positive
        } else {
            Rule::NonNegative
        };
        out.push((Loc::ActInertia(a), name("rotor inertia"), inertia_rule));
        for (loc, q, f, r) in [
            (
                Loc::Viscous(a),
                &act.viscous,
                "viscous friction",
                Rule::NonNegative,
            ),
            (
                Loc::Coulomb(a),
                &act.coulomb,
                "coulomb friction",
                Rule::NonNegative,
            ),
            (Loc::Gear(a), &act.gear, "gear ratio", Rule::Positive),
            (
                Loc::Stiffness(a),
                &act.stiffness,
                "stiffness",
                Rule::Positive,
            ),
            (Loc::ActMass(a), &act.mass, "mass", Rule::NonNegative),
        ] {
            if q.is_some() {
                out.push((loc, name(f), r));
            }
        }
    }
    for (p, pl) in m.payloads.iter().enumerate() {
        let name = |f: &str| format!("{f} of payload `{}`", pl.name);
        out.push((Loc::PayloadMass(p), name("mass"), Rule::NonNegative));
        if pl.inertia.is_some() {
            out.push((Loc::PayloadInertia(p), name("inertia"), Rule::NonNegative));
        }
    }
    if m.gravity.is_some() {
        out.push((Loc::Gravity, "gravity".into(), Rule::NonNegative));
    }
    out
}

/// A field, its description and rule, and its expression lowered to the symbolic layer (an
/// error where it cannot be: an `if` written in the field itself).
type Lowered = (Loc, String, Rule, Result<Expr, flexdyn_dsl::Diagnostic>);

/// Every field of `model` that is present ([`fields`]), lowered.
fn lowered_fields(model: &Model) -> Vec<Lowered> {
    // One copy to reach each field through `quantity_mut`, which needs it mutable.
    let mut m = model.clone();
    let mut out = Vec::new();
    for (loc, what, rule) in fields(model) {
        let Some(q) = quantity_mut(&mut m, loc) else {
            continue;
        };
        out.push((loc, what, rule, lower(model, &q.expr, &Bindings::default())));
    }
    out
}

/// The values of `fields` at parameters `p`, each checked by the check stage's rule.
fn checked_fields(model: &Model, fields: &[Field], p: &[f64]) -> Result<Vec<f64>, Failure> {
    let env = Env {
        params: p,
        ..Env::default()
    };
    let vals: Vec<f64> = fields.iter().map(|f| f.expr.eval(&env)).collect();
    for (f, &x) in fields.iter().zip(&vals) {
        let bad = match f.rule {
            _ if !x.is_finite() => Some(format!("{} is not finite ({x})", f.what)),
            Rule::Positive if x <= 0.0 => Some(format!("{} must be positive, found {x}", f.what)),
            Rule::NonNegative if x < 0.0 => {
                Some(format!("{} cannot be negative, found {x}", f.what))
            }
            Rule::Ratio if !(0.0..1.0).contains(&x) => {
                Some(format!("{} must be in [0, 1), found {x}", f.what))
            }
            _ => None,
        };
        if let Some(b) = bad {
            return Err(Failure::Invalid(b));
        }
    }
    // Joint positions: strictly increasing inside the link, with the values at p.
    if fields
        .iter()
        .any(|f| matches!(f.loc, Loc::Position(..) | Loc::LinkLength(_)))
    {
        let m = with_fields(model, fields, p, &vals);
        for l in &m.links {
            if let Discretization::Lumped { positions, .. } = &l.method {
                let mut prev = 0.0;
                for q in positions {
                    if q.value <= prev || q.value >= l.length.value {
                        return Err(Failure::Invalid(format!(
                            "joint position {} of link `{}` is not inside the link \
                             (after {prev}, before its length {})",
                            q.value, l.name, l.length.value
                        )));
                    }
                    prev = q.value;
                }
            }
        }
    }
    Ok(vals)
}

/// `model` with the parameters at `p` and `fields` at `vals`.
fn with_fields(model: &Model, fields: &[Field], p: &[f64], vals: &[f64]) -> Model {
    let mut m = model.clone();
    for (par, v) in m.params.iter_mut().zip(p) {
        par.value = *v;
    }
    for (f, v) in fields.iter().zip(vals) {
        if let Some(q) = quantity_mut(&mut m, f.loc) {
            q.value = *v;
        }
    }
    m
}

/// `model` with every parameter at `p` (derived ones included, in the order of
/// `Model::params`: the caller evaluates them) and every field that reads a parameter
/// re-evaluated at `p` and checked by the check stage's rules. A field whose expression the
/// symbolic layer cannot read (an `if` written in the field itself) keeps its file value.
pub(crate) fn model_with_params(model: &Model, p: &[f64]) -> Result<Model, String> {
    if p.len() != model.params.len() {
        return Err(format!(
            "{} parameter values for the {} parameters of `{}`",
            p.len(),
            model.params.len(),
            model.name
        ));
    }
    if let Some((par, v)) = model.params.iter().zip(p).find(|(_, v)| !v.is_finite()) {
        return Err(format!("parameter `{}` is not finite ({v})", par.name));
    }
    let mut fields = Vec::new();
    for (loc, what, rule, expr) in lowered_fields(model) {
        let Ok(expr) = expr else {
            continue;
        };
        if expr.free_vars().iter().any(|v| matches!(v, Var::Param(_))) {
            fields.push(Field {
                loc,
                what,
                rule,
                expr,
            });
        }
    }
    let vals = checked_fields(model, &fields, p)
        .map_err(|(Failure::Invalid(e) | Failure::Numeric(e))| e)?;
    Ok(with_fields(model, &fields, p, &vals))
}

/// A field that changes with the swept parameter.
#[derive(Clone, Debug)]
struct Field {
    loc: Loc,
    what: String,
    rule: Rule,
    expr: Expr,
}

/// How the matrices are evaluated at a value.
#[derive(Debug)]
enum Kind {
    /// One tape for M, D, K, B, Cq, Cv (row-major each), and the gravity forces at rest.
    Symbolic {
        tape: Tape,
        gravity: Option<Tape>,
        /// Modal damping ratios of a continuous link (applied in its modal basis).
        modal_ratios: Option<Vec<f64>>,
    },
    /// A numeric model rebuilt per value (`modes(N)`, quadrature shape integrals).
    PerValue,
}

/// The model prepared for evaluation at any value of one parameter.
#[derive(Debug)]
pub struct Prepared {
    model: Model,
    swept: usize,
    /// Parameters that read the swept one, in evaluation order, with their expressions.
    dependents: Vec<(usize, Expr)>,
    fields: Vec<Field>,
    kind: Kind,
    n: usize,
    coords: Vec<String>,
    inputs: Vec<String>,
    outputs: Vec<String>,
    /// The pose of `Spec::at`, for the values rebuilt one by one.
    at: Option<crate::pose::Pose>,
}

impl Prepared {
    /// Derive the model once for sweeping `param` (a usage error if it has none such).
    pub fn new(model: &Model, param: &str) -> Result<Prepared> {
        Prepared::at(model, param, None)
    }

    /// [`Prepared::new`] about a pose: a pose, gravity on a lumped or rigid chain, or a chain
    /// with continuous links rebuild the model at each value (the static equilibrium moves
    /// with the parameter).
    pub fn at(model: &Model, param: &str, at: Option<crate::pose::Pose>) -> Result<Prepared> {
        let swept = model
            .param_index(param)
            .ok_or_else(|| unknown_param(model, param))?;
        if model.inputs.is_empty() || model.outputs.is_empty() {
            return Err(flexdyn_dsl::check::no_input_or_output(model, "a sweep").into());
        }
        // Parameters that read the swept one, through any chain of others.
        let mut changed = BTreeSet::from([swept]);
        let mut dependents = Vec::new();
        for &i in &model.param_order {
            if i == swept {
                continue;
            }
            let p = &model.params[i];
            if p.deps.iter().any(|d| changed.contains(d)) {
                let e = lower(model, &p.expr, &Bindings::default()).map_err(|d| {
                    Error::Usage(format!(
                        "--param {param}: parameter `{}` reads it through an expression the \
                         sweep cannot re-evaluate: {}",
                        p.name, d.message
                    ))
                })?;
                changed.insert(i);
                dependents.push((i, e));
            }
        }
        let mut fs = Vec::new();
        for (loc, what, rule, expr) in lowered_fields(model) {
            let e = expr.map_err(Error::from)?;
            let reads = e
                .free_vars()
                .iter()
                .any(|v| matches!(v, Var::Param(i) if changed.contains(&(*i as usize))));
            if reads {
                fs.push(Field {
                    loc,
                    what,
                    rule,
                    expr: e,
                });
            }
        }
        let method = model
            .links
            .iter()
            .map(|l| &l.method)
            .find(|m| !matches!(m, Discretization::Rigid | Discretization::Lumped { .. }));
        let per_value = |coords: Vec<String>| -> Result<Prepared> {
            Ok(Prepared {
                model: model.clone(),
                swept,
                dependents: dependents.clone(),
                fields: fs.clone(),
                kind: Kind::PerValue,
                n: coords.len(),
                coords,
                inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
                outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
                at: at.clone(),
            })
        };
        let lumped = method.is_none();
        if at.is_some() || crate::chain::applies(model) || (lumped && model.gravity_value() != 0.0)
        {
            let (nm, _) = crate::pose::linear_model_posed(model, at.as_ref())?;
            return per_value(nm.coords);
        }
        let (coords, lin, gravity, modal_ratios) = match method {
            None => {
                let d = flexdyn_dsl::derive::derive(model)?;
                let gravity = (!d.gravity_potential.is_zero()).then(|| d.gravity_at_rest());
                (d.coords.clone(), d.linearize(), gravity, None)
            }
            Some(Discretization::Modes(_)) => {
                let nm = crate::pipeline::linear_model(model)?;
                return per_value(nm.coords);
            }
            Some(_) => {
                let c = continuous::linear_continuous(model)?;
                let frozen = c
                    .quadrature
                    .as_ref()
                    .is_some_and(|q| q.frozen.iter().any(|i| changed.contains(i)));
                if frozen {
                    return per_value(c.coords);
                }
                if model.gravity_value() != 0.0 {
                    return Err(Error::Numeric(
                        "with gravity, q = 0 is not an equilibrium of a horizontal continuous \
                         link; linear analysis about rest needs an equilibrium"
                            .into(),
                    ));
                }
                (c.coords.clone(), c.linear, None, Some(c.modal_damping))
            }
        };
        let mut entries: Vec<Expr> = Vec::new();
        for m in [
            &lin.mass,
            &lin.damping,
            &lin.stiffness,
            &lin.input,
            &lin.cq,
            &lin.cv,
        ] {
            for row in m {
                entries.extend(row.iter().cloned());
            }
        }
        Ok(Prepared {
            model: model.clone(),
            swept,
            dependents,
            fields: fs,
            kind: Kind::Symbolic {
                tape: sym::compile(&entries),
                gravity: gravity.map(|g| sym::compile(&g)),
                modal_ratios,
            },
            n: coords.len(),
            coords,
            inputs: model.inputs.iter().map(|i| i.name.clone()).collect(),
            outputs: model.outputs.iter().map(|o| o.name.clone()).collect(),
            at: None,
        })
    }

    /// Parameter values with the swept one at `v` and those reading it re-evaluated.
    fn params_at(&self, v: f64) -> Result<Vec<f64>, Failure> {
        let mut p = self.model.param_values();
        p[self.swept] = v;
        for (i, e) in &self.dependents {
            let x = e.eval(&Env {
                params: &p,
                ..Env::default()
            });
            if !x.is_finite() {
                return Err(Failure::Invalid(format!(
                    "parameter `{}` is not finite ({x})",
                    self.model.params[*i].name
                )));
            }
            p[*i] = x;
        }
        Ok(p)
    }

    /// The check stage's rules on every field that changes.
    fn check_fields(&self, p: &[f64]) -> Result<Vec<f64>, Failure> {
        checked_fields(&self.model, &self.fields, p)
    }

    /// The model with the parameters at `p` and the changed fields at `vals`.
    fn model_at(&self, p: &[f64], vals: &[f64]) -> Model {
        with_fields(&self.model, &self.fields, p, vals)
    }

    /// The numeric linear model at value `v` of the swept parameter.
    fn numeric_at(&self, v: f64, scratch: &mut Vec<f64>) -> Result<NumericModel, Failure> {
        let p = self.params_at(v)?;
        let vals = self.check_fields(&p)?;
        let (n, ni, no) = (self.n, self.inputs.len(), self.outputs.len());
        match &self.kind {
            Kind::PerValue => {
                let m = self.model_at(&p, &vals);
                crate::pose::linear_model_posed(&m, self.at.as_ref())
                    .map(|(nm, _)| nm)
                    .map_err(|e| match e {
                        Error::Numeric(s) => Failure::Numeric(s),
                        other => Failure::Invalid(other.to_string()),
                    })
            }
            Kind::Symbolic {
                tape,
                gravity,
                modal_ratios,
            } => {
                let env = Env {
                    params: &p,
                    ..Env::default()
                };
                if let Some(g) = gravity {
                    let mut g0 = vec![0.0; n];
                    g.eval_with(&env, scratch, &mut g0);
                    if g0.iter().any(|x| x.is_nan() || x.abs() > 1e-12) {
                        return Err(Failure::Invalid(
                            "with gravity, q = 0 is not an equilibrium".into(),
                        ));
                    }
                }
                let mut out = vec![0.0; 3 * n * n + n * ni + 2 * no * n];
                tape.eval_with(&env, scratch, &mut out);
                if let Some(k) = out.iter().position(|x| !x.is_finite()) {
                    return Err(Failure::Invalid(format!(
                        "matrix entry {} of the linear model is not finite",
                        k + 1
                    )));
                }
                let mut at = 0;
                let mut take = |r: usize, c: usize| {
                    let m = DMatrix::from_row_slice(r, c, &out[at..at + r * c]);
                    at += r * c;
                    m
                };
                let (m, mut d, k) = (take(n, n), take(n, n), take(n, n));
                let (b, cq, cv) = (take(n, ni), take(no, n), take(no, n));
                if let Some(ratios) = modal_ratios {
                    let mut ratios = ratios.clone();
                    // Ratios that read the swept parameter, at this value.
                    let given: Vec<(usize, f64)> = self
                        .fields
                        .iter()
                        .zip(&vals)
                        .filter_map(|(f, v)| match f.loc {
                            Loc::ModalDamping(_, k) => Some((k, *v)),
                            _ => None,
                        })
                        .collect();
                    if !given.is_empty()
                        && let Some(link) = self
                            .model
                            .links
                            .iter()
                            .find(|l| l.method != Discretization::Rigid)
                    {
                        let mut g: Vec<f64> = link.modal_damping.iter().map(|q| q.value).collect();
                        for (k, v) in given {
                            g[k] = v;
                        }
                        ratios = continuous::expand_ratios(&g, ratios.len());
                    }
                    d = flexdyn_runtime::modal::modal_damping(&m, &k, &d, &ratios)
                        .map_err(|e| Failure::Invalid(e.to_string()))?;
                }
                Ok(NumericModel {
                    coords: Vec::new(),
                    inputs: Vec::new(),
                    outputs: Vec::new(),
                    m,
                    d,
                    k,
                    b,
                    cq,
                    cv,
                })
            }
        }
    }

    /// Poles and every pair's zeros at value `v` (`scratch`: the tape's; `reuse`: the zeros
    /// of this thread's previous value, taken again where a pair's zero dynamics did not
    /// change).
    fn point(
        &self,
        v: f64,
        scratch: &mut Vec<f64>,
        reuse: &mut ZeroReuse,
    ) -> Result<Point, Failure> {
        let nm = self.numeric_at(v, scratch)?;
        let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).map_err(linear)?;
        let an = Analysis::new(sys).map_err(linear)?;
        let mut zeros = Vec::new();
        let mut failed = Vec::new();
        for j in 0..self.inputs.len() {
            for i in 0..self.outputs.len() {
                match pair_zeros(&an, j, i, reuse) {
                    Ok(z) => zeros.push(z),
                    Err(e) => {
                        failed.push((zeros.len(), e));
                        zeros.push(Vec::new());
                    }
                }
            }
        }
        Ok(Point {
            poles: an.poles().to_vec(),
            zeros,
            failed,
        })
    }

    /// Names of the coordinates of the linear model.
    pub fn coordinates(&self) -> &[String] {
        &self.coords
    }

    /// The nominal value of the swept parameter, SI.
    pub fn nominal(&self) -> f64 {
        self.model.params[self.swept].value
    }
}

/// A model error (invalid at this value) or a numerical failure.
fn linear(e: LinearError) -> Failure {
    match e {
        LinearError::Shape { .. }
        | LinearError::Empty
        | LinearError::NonFinite { .. }
        | LinearError::NotSymmetric { .. }
        | LinearError::SingularMass { .. }
        | LinearError::NotSemidefinite { .. } => Failure::Invalid(e.to_string()),
        other => Failure::Numeric(other.to_string()),
    }
}

/// The zeros of one pair: the one place the sweep reads the runtime's zero computation.
fn pair_zeros(
    an: &Analysis,
    input: usize,
    output: usize,
    reuse: &mut ZeroReuse,
) -> Result<Vec<C64>, String> {
    match an.zeros_reusing(input, output, reuse) {
        Ok(SisoZeros::NoTransfer) => Ok(Vec::new()),
        Ok(SisoZeros::Zeros(z)) => Ok(z.zeros),
        Err(e) => Err(e.to_string()),
    }
}

/// The values of a sweep: `points` from `from` to `to`, evenly or geometrically spaced.
pub fn values(from: f64, to: f64, points: usize, log: bool) -> Result<Vec<f64>> {
    if !(2..=MAX_POINTS).contains(&points) {
        return Err(Error::Usage(format!(
            "--points {points}: between 2 and {MAX_POINTS}"
        )));
    }
    if log && (from * to).partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return Err(Error::Usage(format!(
            "--log needs both ends non-zero and of one sign (from {from} to {to})"
        )));
    }
    let last = (points - 1) as f64;
    Ok((0..points)
        .map(|k| {
            let t = k as f64 / last;
            if k + 1 == points {
                to
            } else if log {
                from * (to / from).powf(t)
            } else {
                from + (to - from) * t
            }
        })
        .collect())
}

/// Sweep a parameter: poles and every pair's zeros at each value, tracked into branches.
/// `progress` is called with the number of values done (from several threads).
pub fn sweep(model: &Model, spec: &Spec, progress: &(dyn Fn(usize) + Sync)) -> Result<Sweep> {
    let prep = Prepared::at(model, &spec.param, spec.at.clone())?;
    run(&prep, spec, progress)
}

/// [`sweep`] with the derivation already done.
pub fn run(prep: &Prepared, spec: &Spec, progress: &(dyn Fn(usize) + Sync)) -> Result<Sweep> {
    let nominal = prep.nominal();
    let (from, to) = (spec.from.resolve(nominal), spec.to.resolve(nominal));
    let vals = values(from, to, spec.points, spec.log)?;
    let done = std::sync::atomic::AtomicUsize::new(0);
    // Contiguous runs of values, four per thread: enough to balance the load (the values
    // cost about the same), few enough that the zeros a run can reuse ([`ZeroReuse`]) are
    // computed a handful of times, not once per rayon split.
    let chunk = vals.len().div_ceil(4 * rayon::current_num_threads()).max(1);
    let results: Vec<Result<Point, Failure>> = vals
        .par_chunks(chunk)
        .flat_map_iter(|values| {
            let (mut scratch, mut reuse) = (Vec::new(), ZeroReuse::default());
            let done = &done;
            values.iter().map(move |&v| {
                let r = prep.point(v, &mut scratch, &mut reuse);
                let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                if k.is_multiple_of(64) || k == spec.points {
                    progress(k);
                }
                r
            })
        })
        .collect();
    let param = &spec.param;
    let mut values = Vec::new();
    let mut points = Vec::new();
    let mut skipped = Vec::new();
    let mut notes = Vec::new();
    for (k, (v, r)) in vals.iter().zip(results).enumerate() {
        match r {
            Ok(p) => {
                for (pair, why) in &p.failed {
                    notes.push(format!(
                        "{param} = {v}: zeros of pair {} failed: {why}",
                        pair + 1
                    ));
                }
                values.push(*v);
                points.push(p);
            }
            Err(Failure::Invalid(why)) if spec.skip_invalid => skipped.push(Skipped {
                value: *v,
                reason: why,
            }),
            Err(Failure::Invalid(why)) => {
                return Err(Error::Usage(format!(
                    "--param {param} = {v} (value {} of {}) makes the model invalid: {why}; \
                     nothing was written (--skip-invalid leaves such values out)",
                    k + 1,
                    spec.points
                )));
            }
            Err(Failure::Numeric(why)) => {
                return Err(Error::Numeric(format!(
                    "--param {param} = {v} (value {} of {}): {why}; nothing was written",
                    k + 1,
                    spec.points
                )));
            }
        }
    }
    if values.is_empty() {
        return Err(Error::Usage(format!(
            "--param {param}: every value makes the model invalid (first: {})",
            skipped.first().map_or("", |s| s.reason.as_str())
        )));
    }
    let nominal_point = prep
        .point(nominal, &mut Vec::new(), &mut ZeroReuse::default())
        .map_err(|f| match f {
            Failure::Invalid(s) | Failure::Numeric(s) => Error::Numeric(s),
        })?;
    let poles: Vec<Vec<C64>> = points.iter().map(|p| p.poles.clone()).collect();
    // Each set is tracked on its own, in parallel: the poles and every pair's zeros.
    let npairs = prep.inputs.len() * prep.outputs.len();
    let zero_sets: Vec<Vec<Vec<C64>>> = (0..npairs)
        .map(|idx| points.iter().map(|p| p.zeros[idx].clone()).collect())
        .collect();
    let (branches, zero_branches) = rayon::join(
        || track(&poles),
        || zero_sets.par_iter().map(|z| track(z)).collect::<Vec<_>>(),
    );
    let modes = pair_modes(&branches);
    let mut pairs = Vec::new();
    let mut sets = zero_sets.into_iter().zip(zero_branches);
    let mut idx = 0;
    for input in &prep.inputs {
        for output in &prep.outputs {
            let Some((zeros, branches)) = sets.next() else {
                break;
            };
            pairs.push(PairTrack {
                input: input.clone(),
                output: output.clone(),
                branches,
                zeros,
                nominal: nominal_point.zeros[idx].clone(),
            });
            idx += 1;
        }
    }
    let unit = prep.model.params[prep.swept]
        .dim
        .map_or_else(String::new, |d| {
            if d.is_none() {
                String::new()
            } else {
                d.to_string()
            }
        });
    Ok(Sweep {
        model: prep.model.name.clone(),
        method: crate::pipeline::method_label(&prep.model),
        param: spec.param.clone(),
        unit,
        nominal,
        values,
        poles,
        branches,
        modes,
        nominal_poles: nominal_point.poles,
        pairs,
        skipped,
        notes,
    })
}

/// Cost of leaving a branch or a new point unmatched, in units of relative distance.
const UNMATCHED: f64 = 4.0;

/// Follow sets of complex numbers from one value to the next: each new set is matched to the
/// branches' predictions (linear extrapolation from their last two points) by the assignment
/// of least total squared relative distance, so crossing and splitting branches keep their
/// identity where a sorted list would swap them.
pub fn track(sets: &[Vec<C64>]) -> Vec<Branch> {
    let count = sets.len();
    let mut branches: Vec<Branch> = Vec::new();
    for (k, set) in sets.iter().enumerate() {
        // Scale below which distances are not told apart: a small fraction of the set's size.
        let norms: Vec<f64> = set.iter().map(|z| z.norm()).collect();
        let size = norms.iter().copied().fold(0.0f64, f64::max);
        let floor = 1e-9 * size.max(1e-300);
        let preds: Vec<Option<C64>> = branches
            .iter()
            .map(|b| {
                match (
                    k.checked_sub(1).map(|i| b[i]),
                    k.checked_sub(2).map(|i| b[i]),
                ) {
                    (Some(Some(a)), Some(Some(b0))) => Some(a * 2.0 - b0),
                    (Some(Some(a)), _) => Some(a),
                    // A branch that lost its point: its last known one.
                    _ => b[..k].iter().rev().flatten().next().copied(),
                }
            })
            .collect();
        let nb = branches.len();
        let np = set.len();
        let size_n = nb.max(np);
        let mut cost = vec![vec![UNMATCHED; size_n]; size_n];
        for (i, pred) in preds.iter().enumerate() {
            let Some(pred) = pred else { continue };
            let pn = pred.norm();
            for (j, (z, zn)) in set.iter().zip(&norms).enumerate() {
                // |pred − z|²/s², by parts scaled by s (|pred − z| ≤ 2s: no overflow).
                let s = pn.max(*zn).max(floor);
                let d = pred - z;
                let (x, y) = (d.re / s, d.im / s);
                cost[i][j] = x * x + y * y;
            }
        }
        let assign = greedy(&cost).unwrap_or_else(|| hungarian(&cost));
        let mut used = vec![false; np];
        for (i, b) in branches.iter_mut().enumerate() {
            let j = assign[i];
            if j < np && preds[i].is_some() && cost[i][j] < UNMATCHED {
                b.push(Some(set[j]));
                used[j] = true;
            } else {
                b.push(None);
            }
        }
        for (j, z) in set.iter().enumerate() {
            if !used[j] {
                let mut b: Branch = vec![None; k];
                b.reserve(count - k);
                b.push(Some(*z));
                branches.push(b);
            }
        }
    }
    branches
}

/// The assignment when it is evident: when the rows' cheapest columns are all distinct, each row
/// at its own minimum is the minimum-cost assignment. `None` otherwise.
fn greedy(cost: &[Vec<f64>]) -> Option<Vec<usize>> {
    let n = cost.len();
    let mut out = Vec::with_capacity(n);
    let mut taken = vec![false; n];
    for row in cost {
        let (mut b, mut c1) = (usize::MAX, f64::INFINITY);
        for (j, &c) in row.iter().enumerate() {
            if c < c1 {
                (c1, b) = (c, j);
            }
        }
        if b == usize::MAX || taken[b] || c1 >= UNMATCHED {
            return None;
        }
        taken[b] = true;
        out.push(b);
    }
    Some(out)
}

/// Minimum-cost assignment of a square cost matrix (rows to columns), by shortest augmenting
/// paths with potentials (the Hungarian method, O(n³)): `result[row] = column`.
fn hungarian(cost: &[Vec<f64>]) -> Vec<usize> {
    let n = cost.len();
    if n == 0 {
        return Vec::new();
    }
    // 1-based arrays, column 0 is the virtual start.
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; n + 1];
    let mut p = vec![0usize; n + 1];
    let mut way = vec![0usize; n + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; n + 1];
        let mut used = vec![false; n + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=n {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            if j1 == 0 {
                // Only non-finite costs left: cannot happen with finite costs; stop safely.
                break;
            }
            for j in 0..=n {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![usize::MAX; n];
    for j in 1..=n {
        if p[j] > 0 {
            out[p[j] - 1] = j - 1;
        }
    }
    out
}

/// Group pole branches into modes: two branches are one mode when, at a value where one is
/// complex, the other is its conjugate; pairs found at earlier values take precedence (a
/// branch that later meets another on the real axis and leaves with it keeps its first mode).
fn pair_modes(branches: &[Branch]) -> Vec<ModeTrack> {
    let mut partner: Vec<Option<usize>> = vec![None; branches.len()];
    let count = branches.first().map_or(0, Vec::len);
    let complex = |z: &C64| z.im.abs() > 1e-9 * z.norm();
    for k in 0..count {
        for i in 0..branches.len() {
            if partner[i].is_some() {
                continue;
            }
            let Some(z) = branches[i][k].filter(complex) else {
                continue;
            };
            let conj = z.conj();
            let best = (0..branches.len())
                .filter(|&j| j != i && partner[j].is_none())
                .filter_map(|j| branches[j][k].map(|w| (j, (w - conj).norm())))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((j, d)) = best
                && d <= 1e-6 * z.norm()
            {
                partner[i] = Some(j);
                partner[j] = Some(i);
            }
        }
    }
    let mut modes = Vec::new();
    for (i, p) in partner.iter().enumerate() {
        let Some(j) = *p else { continue };
        if j < i {
            continue;
        }
        // The branch with Im ≥ 0 first, where they are complex.
        let upper = branches[i]
            .iter()
            .flatten()
            .find(|z| z.im.abs() > 1e-9 * z.norm())
            .is_some_and(|z| z.im > 0.0);
        let (a, b) = if upper { (i, j) } else { (j, i) };
        // Conjugate pair: |λ| and −Re λ/|λ|; two real poles (overdamped): √(λ₁λ₂) and
        // −(λ₁+λ₂)/(2√(λ₁λ₂)); the upper branch complex with another partner (the pair broke
        // up on the real axis): that branch alone.
        let (frequency, damping_ratio) = branches[a]
            .iter()
            .zip(&branches[b])
            .map(|(x, y)| match (x, y) {
                (Some(x), Some(y)) if !complex(x) && !complex(y) => {
                    let prod = x.re * y.re;
                    if prod > 0.0 {
                        let w = prod.sqrt();
                        (Some(w), Some(-(x.re + y.re) / (2.0 * w)))
                    } else {
                        (Some(0.0), None)
                    }
                }
                (Some(x), _) if complex(x) => {
                    let w = x.norm();
                    (Some(w), Some(-x.re / w))
                }
                _ => (None, None),
            })
            .unzip();
        modes.push(ModeTrack {
            branches: [a, b],
            frequency,
            damping_ratio,
        });
    }
    // Lowest frequency first (at the first value where known).
    modes.sort_by(|x, y| {
        let f = |m: &ModeTrack| m.frequency.iter().flatten().next().copied().unwrap_or(0.0);
        f(x).total_cmp(&f(y))
    });
    modes
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hungarian_finds_the_cheapest_assignment() {
        let c = vec![
            vec![4.0, 1.0, 3.0],
            vec![2.0, 0.0, 5.0],
            vec![3.0, 2.0, 2.0],
        ];
        // Optimum 1 + 2 + 2 = 5: rows → columns 1, 0, 2.
        assert_eq!(hungarian(&c), vec![1, 0, 2]);
    }

    #[test]
    fn crossing_branches_keep_their_identity() {
        // Two poles on the real axis crossing at t = 0.5: sorting would swap them there.
        let sets: Vec<Vec<C64>> = (0..11)
            .map(|k| {
                let t = k as f64 / 10.0;
                let mut v = vec![C64::new(-1.0 - t, 0.0), C64::new(-2.0 + t, 0.0)];
                v.sort_by(|a, b| a.re.total_cmp(&b.re));
                v
            })
            .collect();
        let b = track(&sets);
        assert_eq!(b.len(), 2);
        let first = b
            .iter()
            .find(|b| b[0] == Some(C64::new(-1.0, 0.0)))
            .expect("branch");
        assert_eq!(first[10], Some(C64::new(-2.0, 0.0)));
    }

    #[test]
    fn an_overdamped_pair_stays_one_mode() {
        // s² + 2ζ s + 1 with ζ from 0.5 to 2: a complex pair that splits on the real axis.
        let sets: Vec<Vec<C64>> = (0..31)
            .map(|k| {
                let z: f64 = 0.5 + 1.5 * k as f64 / 30.0;
                let d = z * z - 1.0;
                if d < 0.0 {
                    vec![C64::new(-z, (-d).sqrt()), C64::new(-z, -(-d).sqrt())]
                } else {
                    vec![C64::new(-z - d.sqrt(), 0.0), C64::new(-z + d.sqrt(), 0.0)]
                }
            })
            .collect();
        let b = track(&sets);
        assert_eq!(b.len(), 2);
        let modes = pair_modes(&b);
        assert_eq!(modes.len(), 1);
        for (k, z) in modes[0].damping_ratio.iter().enumerate() {
            let want = 0.5 + 1.5 * k as f64 / 30.0;
            assert!((z.expect("ζ") - want).abs() < 1e-9, "{k}");
            assert!((modes[0].frequency[k].expect("ω") - 1.0).abs() < 1e-9);
        }
    }

    #[test]
    fn geometric_values_hit_both_ends() {
        let v = values(1.0, 1e4, 5, true).expect("values");
        assert_eq!(v.len(), 5);
        assert_eq!(v[4], 1e4);
        assert!((v[2] - 100.0).abs() < 1e-9);
        assert!(values(-1.0, 1.0, 5, true).is_err());
        assert!(values(1.0, 2.0, 1, false).is_err());
    }
}
