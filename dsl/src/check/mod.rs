//! Check stage: AST to resolved model — names, units and dimensions, physical sense, the chain.
//!
//! Every problem found is collected; the model is returned only when there is no error.
//! This file holds the checker's state and the order of the checks (`Checker::run`); each
//! section is its own file: `params`, `expr` (values and dimensions), `blocks` (links,
//! actuators, payloads), `methods` (`discretize = …`), `chain`, `signals` (inputs and
//! outputs), `experiments`.

mod blocks;
mod chain;
mod experiments;
mod expr;
mod methods;
mod params;
mod signals;

use params::collect_names;

use crate::ast::{self, BinOp, ExpItem, ExprKind, Field, Ident, Span, StmtKind, UnOp, Value};
use crate::diag::{Category, Diagnostic, Diagnostics, did_you_mean};
use crate::model::*;
use crate::units::{self, Dim};
use std::collections::HashMap;

/// Resource bounds, each enforced with an error that names it.
///
/// The size bounds sit where a run stops being useful, measured with `analyze` (release
/// build, one core of a 2-core machine, every pair's zeros): the zeros' refinement grows
/// like n⁴ per input/output pair. The seed's arm (2 pairs): 100 joints 1.5 s, 150 joints
/// 7.4 s, 200 joints 30 s; elements(50) 2.8 s; modes(100) 2.7 s. The two-link example
/// (8 pairs) by `--method lumped:N`: 120 dof 13.6 s, 130 dof 20.8 s. A bound past them
/// would only let a run look hung.
pub mod limits {
    /// Fictitious joints per lumped link (100 joints: analysis in 1.5 s).
    pub const MAX_JOINTS: usize = 100;
    /// Beam elements per link (50 elements, 101 dof: 2.8 s).
    pub const MAX_ELEMENTS: usize = 50;
    /// Assumed modes per link (100 modes: 2.7 s).
    pub const MAX_MODES: usize = 100;
    /// Polynomial degree of `ritz(degree = D)` (rational Gram matrices grow fast past this).
    pub const MAX_RITZ_DEGREE: usize = 30;
    /// User shape functions of `ritz(shapes = [...])`.
    pub const MAX_SHAPES: usize = 30;
    /// Output samples per experiment.
    pub const MAX_SAMPLES: usize = 10_000_000;
    /// Generalised coordinates of a whole model, whatever the method (`--method` included):
    /// a two-link arm of 120 dof with 8 input/output pairs analyses in 13.6 s.
    pub const MAX_DOF: usize = 120;
    /// Midpoints layouts past this many joints degenerate (outer parts l/2^N): warn.
    pub const MIDPOINTS_WARN: usize = 6;
}

/// The functions of the expression language (the one table every stage reads).
pub use crate::functions::FUNCTIONS;
use crate::functions::{self, DimRule};

const LINK_FIELDS: &[&str] = &[
    "length",
    "mass",
    "density",
    "EI",
    "discretize",
    "joint_damping",
    "modal_damping",
    "inertia",
];
const ACTUATOR_FIELDS: &[&str] = &["inertia", "viscous", "coulomb", "gear", "stiffness", "mass"];
const PAYLOAD_FIELDS: &[&str] = &["mass", "inertia"];

/// Check a parsed file. Returns the model when there are no errors, and every diagnostic
/// (errors and warnings) found.
pub fn check(file: &ast::File) -> (Option<Model>, Diagnostics) {
    let mut c = Checker::default();
    let model = c.run(file);
    let mut d = c.diags;
    d.sort();
    if d.has_errors() {
        (None, d)
    } else {
        (model, d)
    }
}

/// The error for a verb that needs an input and an output (`analysis`, `a sweep`) run on a
/// model without one, located at the `model` statement.
pub fn no_input_or_output(model: &Model, verb: &str) -> Diagnostic {
    let missing = match (model.inputs.is_empty(), model.outputs.is_empty()) {
        (true, true) => "this model declares no `input` and no `output`",
        (true, false) => "this model declares no `input`",
        _ => "this model declares no `output`",
    };
    Diagnostic::error(
        model.span,
        format!("{verb} needs at least one `input` and one `output`"),
        missing,
    )
    .with_help("add e.g. `input torque = motor.torque` and `output tip = blade.tip.position`")
}

/// The type of an expression as the checker sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Ty {
    /// A number. `Some(Dim::NONE)` is a pure number (a literal, `pi`, `l1/l2`): dimensionless
    /// in a product, and SI in whatever field it is given to (`torque = 8`). `None` is a
    /// parameter written without a unit: its dimension is that of its use, so it is not checked.
    Num(Option<Dim>),
    Bool,
}

/// What names an expression may use besides the parameters.
#[derive(Clone, Copy, Default)]
struct Scope {
    /// `t`, inside experiments.
    time: bool,
    /// `x`, inside shape functions.
    x: bool,
    /// Output and input names, inside an experiment's input laws (closed loop).
    signals: bool,
}

/// A name an experiment's input law may read besides the parameters and `t`.
#[derive(Clone, Debug)]
struct LawSignal {
    /// `None` where the output failed its own checks (already reported).
    dim: Option<Dim>,
    /// Index into the inputs, for an input name.
    input: Option<usize>,
    /// An output with direct feedthrough from every input (none today, see
    /// [`Output::feedthrough`]).
    feedthrough: bool,
    span: Span,
}

#[derive(Default)]
struct Checker {
    /// Only ever appended to while checking (see [`Checker::error_count`]).
    diags: Diagnostics,
    /// How many of `diags` have been counted, and how many of those are errors.
    counted: std::cell::Cell<(usize, usize)>,
    param_index: HashMap<String, usize>,
    /// Parameter values (NaN where a parameter failed, so that no second error follows).
    values: Vec<f64>,
    dims: Vec<Option<Dim>>,
    failed: Vec<bool>,
    param_deps_cache: Vec<Vec<usize>>,
    /// Where each parameter is defined.
    param_spans: Vec<Span>,
    /// Where each parameter's defining expression is written.
    param_value_spans: Vec<Span>,
    /// Names of every link, actuator and input declared, even those that failed their checks,
    /// so that a failed block is not reported again as unknown where it is used.
    declared: Vec<String>,
    /// Names of every input declared, even those that failed their checks.
    declared_inputs: Vec<String>,
    /// Names of every link declared, even those that failed their checks.
    declared_links: Vec<String>,
    /// Names of every actuator declared, even those that failed their checks.
    declared_actuators: Vec<String>,
    /// Outputs and inputs by name, for the input laws of experiments.
    law_signals: HashMap<String, LawSignal>,
}

/// A numeric result: `None` where the value could not (or need not) be computed.
#[derive(Clone, Copy, Debug)]
struct Val {
    v: Option<f64>,
    ty: Ty,
}

impl Checker {
    /// How many errors have been found so far. The checks ask before and after each value
    /// (did this one fail?); counting only what was added since the last call keeps that
    /// constant time, where a count from the start made a file of 20,000 bad blocks take
    /// half a minute.
    fn error_count(&self) -> usize {
        let (seen, errors) = self.counted.get();
        let new = self.diags.0.get(seen..).unwrap_or_default();
        let errors = errors + new.iter().filter(|d| d.is_error()).count();
        self.counted.set((self.diags.len(), errors));
        errors
    }

    fn err(&mut self, span: Span, msg: impl Into<String>, label: impl Into<String>) {
        self.diags.push(Diagnostic::error(span, msg, label));
    }

    /// Something given twice: the error at the second, the first pointed at.
    fn twice(
        &mut self,
        span: Span,
        msg: impl Into<String>,
        label: &str,
        first: Span,
        first_label: &str,
    ) {
        self.diags
            .push(Diagnostic::error(span, msg, label).with_related(first, first_label));
    }

    fn run(&mut self, file: &ast::File) -> Option<Model> {
        let stmts = &file.statements;
        // model: the first statement, exactly once.
        let mut name = None;
        let mut model_span = Span::new(0, 0);
        for (i, s) in stmts.iter().enumerate() {
            if let StmtKind::Model(id) = &s.kind {
                if name.is_some() {
                    self.err(
                        s.span,
                        "`model` given more than once",
                        "a file describes exactly one model",
                    );
                } else {
                    name = Some(id.name.clone());
                    model_span = s.span;
                    if i != 0 {
                        self.err(
                            s.span,
                            "`model` must be the first statement",
                            "move this to the top of the file",
                        );
                    }
                }
            }
        }
        if name.is_none() {
            let span = stmts.first().map_or(Span::new(0, 0), |s| s.span);
            self.diags.push(
                Diagnostic::error(
                    Span::new(span.start, span.start),
                    "missing `model NAME` statement",
                    "expected `model NAME` as the first statement",
                )
                .with_help("a .flex file starts with e.g. `model seed_arm`")
                .with_category(Category::MissingStatement),
            );
        }

        let params = self.params(stmts);
        for s in stmts {
            if let StmtKind::Link(id, _) | StmtKind::Actuator(id, _) | StmtKind::Input(id, _) =
                &s.kind
            {
                self.declared.push(id.name.clone());
            }
            match &s.kind {
                StmtKind::Link(id, _) => self.declared_links.push(id.name.clone()),
                StmtKind::Actuator(id, _) => self.declared_actuators.push(id.name.clone()),
                _ => {}
            }
            if let StmtKind::Input(id, _) = &s.kind
                && !self.declared_inputs.contains(&id.name)
            {
                self.declared_inputs.push(id.name.clone());
            }
        }

        // Components: one namespace for links, actuators and payloads (the chain names them).
        let mut names: HashMap<String, Span> = HashMap::new();
        let mut links = Vec::new();
        let mut actuators = Vec::new();
        let mut payloads = Vec::new();
        let mut link_ast: Vec<(&Ident, &Vec<Field>)> = Vec::new();
        for s in stmts {
            let (id, kind) = match &s.kind {
                StmtKind::Link(id, _) => (id, "link"),
                StmtKind::Actuator(id, _) => (id, "actuator"),
                StmtKind::Payload(id, _) => (id, "payload"),
                _ => continue,
            };
            if id.name == "ground" {
                self.err(
                    id.span,
                    format!("`ground` is reserved and cannot name a {kind}"),
                    "choose another name",
                );
                continue;
            }
            if let Some(prev) = names.get(&id.name) {
                self.twice(
                    id.span,
                    format!("`{}` is defined twice", id.name),
                    "second definition",
                    *prev,
                    "first defined here",
                );
                continue;
            }
            names.insert(id.name.clone(), id.span);
            match &s.kind {
                StmtKind::Link(id, fields) => {
                    link_ast.push((id, fields));
                    links.push(self.link(id, fields, s.span));
                }
                StmtKind::Actuator(id, fields) => actuators.push(self.actuator(id, fields, s.span)),
                StmtKind::Payload(id, fields) => payloads.push(self.payload(id, fields, s.span)),
                _ => {}
            }
        }

        let chain = self.chain(stmts, &links, &actuators, &payloads);

        let mut gravity = None;
        for s in stmts {
            if let StmtKind::Gravity(e) = &s.kind {
                if gravity.is_some() {
                    self.err(s.span, "`gravity` given more than once", "remove one");
                    continue;
                }
                gravity = self
                    .quantity(e, "gravity", Dim::ACCELERATION, Scope::default())
                    .inspect(|q| {
                        self.nonneg(q, "gravity");
                    });
            }
        }

        let (inputs, outputs) = self.signals(stmts, &links, &actuators);
        let experiments = self.experiments(stmts, &inputs, &outputs, &links, &actuators);

        let dof: usize = links
            .iter()
            .flatten()
            .map(|l: &Link| l.method.dof())
            .sum::<usize>()
            + actuators
                .iter()
                .flatten()
                .filter(|a: &&Actuator| a.has_rotor_coordinate())
                .count();
        if dof > limits::MAX_DOF
            && let Some(s) = stmts.iter().find(|s| matches!(s.kind, StmtKind::Chain(_)))
        {
            self.err(
                s.span,
                format!(
                    "the model has {dof} degrees of freedom; at most {} are supported",
                    limits::MAX_DOF
                ),
                "too many generalised coordinates",
            );
        }

        Some(Model {
            name: name?,
            params: params?,
            param_order: self.param_order(),
            links: links.into_iter().collect::<Option<_>>()?,
            actuators: actuators.into_iter().collect::<Option<_>>()?,
            payloads: payloads.into_iter().collect::<Option<_>>()?,
            chain: chain?,
            gravity,
            inputs: inputs?,
            outputs: outputs?,
            experiments: experiments?,
            span: model_span,
        })
    }

    fn param_order(&self) -> Vec<usize> {
        crate::graph::order(&self.param_deps_cache)
    }
}

#[cfg(test)]
mod tests;
