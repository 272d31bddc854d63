//! Check stage: AST to resolved model — names, units and dimensions, physical sense, the chain.
//!
//! Every problem found is collected; the model is returned only when there is no error.

use crate::ast::{self, BinOp, ExpItem, ExprKind, Field, Ident, Span, StmtKind, UnOp, Value};
use crate::diag::{Diagnostic, Diagnostics, did_you_mean};
use crate::model::*;
use crate::units::{self, Dim};
use std::collections::HashMap;

/// Resource bounds, each enforced with an error that names it.
pub mod limits {
    /// Fictitious joints per lumped link (a 500-joint chain takes minutes to analyse).
    pub const MAX_JOINTS: usize = 500;
    /// Beam elements per link.
    pub const MAX_ELEMENTS: usize = 500;
    /// Assumed modes per link.
    pub const MAX_MODES: usize = 200;
    /// Polynomial degree of `ritz(degree = D)` (rational Gram matrices grow fast past this).
    pub const MAX_RITZ_DEGREE: usize = 30;
    /// User shape functions of `ritz(shapes = [...])`.
    pub const MAX_SHAPES: usize = 30;
    /// Output samples per experiment.
    pub const MAX_SAMPLES: usize = 10_000_000;
    /// Generalised coordinates of a whole model.
    pub const MAX_DOF: usize = 1200;
    /// Midpoints layouts past this many joints degenerate (outer parts l/2^N): warn.
    pub const MIDPOINTS_WARN: usize = 6;
}

/// The functions of the expression language, with their arity.
pub const FUNCTIONS: &[(&str, usize)] = &[
    ("sin", 1),
    ("cos", 1),
    ("tan", 1),
    ("sinh", 1),
    ("cosh", 1),
    ("tanh", 1),
    ("exp", 1),
    ("log", 1),
    ("sqrt", 1),
    ("abs", 1),
    ("sign", 1),
    ("min", 2),
    ("max", 2),
];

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
}

#[derive(Default)]
struct Checker {
    diags: Diagnostics,
    param_index: HashMap<String, usize>,
    /// Parameter values (NaN where a parameter failed, so that no second error follows).
    values: Vec<f64>,
    dims: Vec<Option<Dim>>,
    failed: Vec<bool>,
    param_deps_cache: Vec<Vec<usize>>,
    /// Names of every link, actuator and input declared, even those that failed their checks,
    /// so that a failed block is not reported again as unknown where it is used.
    declared: Vec<String>,
}

/// A numeric result: `None` where the value could not (or need not) be computed.
#[derive(Clone, Copy, Debug)]
struct Val {
    v: Option<f64>,
    ty: Ty,
}

impl Checker {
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
                .with_help("a .flex file starts with e.g. `model seed_arm`"),
            );
        }

        let params = self.params(stmts);
        for s in stmts {
            if let StmtKind::Link(id, _) | StmtKind::Actuator(id, _) | StmtKind::Input(id, _) =
                &s.kind
            {
                self.declared.push(id.name.clone());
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
        let experiments = self.experiments(stmts, &inputs, &links, &actuators);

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
        })
    }

    fn param_order(&self) -> Vec<usize> {
        let mut order = Vec::new();
        let mut state = vec![0u8; self.values.len()];
        fn visit(i: usize, deps: &[Vec<usize>], state: &mut [u8], order: &mut Vec<usize>) {
            if state[i] != 0 {
                return;
            }
            state[i] = 1;
            for &d in &deps[i] {
                visit(d, deps, state, order);
            }
            order.push(i);
        }
        let deps = &self.param_deps_cache;
        for i in 0..self.values.len() {
            visit(i, deps, &mut state, &mut order);
        }
        order
    }
}

// ---------------------------------------------------------------------------------------
// Parameters: resolved in any order, cycles reported with their path.

impl Checker {
    fn params(&mut self, stmts: &[ast::Statement]) -> Option<Vec<Param>> {
        let mut defs: Vec<(&Ident, &ast::Expr)> = Vec::new();
        for s in stmts {
            if let StmtKind::Param(id, e) = &s.kind {
                if id.name == "pi" || id.name == "t" || id.name == "x" {
                    self.err(
                        id.span,
                        format!("`{}` is reserved and cannot name a parameter", id.name),
                        "choose another name",
                    );
                    continue;
                }
                if let Some(&j) = self.param_index.get(&id.name) {
                    let prev = defs[j].0.span;
                    self.twice(
                        id.span,
                        format!("parameter `{}` is defined twice", id.name),
                        "second definition",
                        prev,
                        "first defined here",
                    );
                    continue;
                }
                self.param_index.insert(id.name.clone(), defs.len());
                defs.push((id, e));
            }
        }
        let n = defs.len();
        let mut deps = vec![Vec::new(); n];
        for (i, (_, e)) in defs.iter().enumerate() {
            let mut names = Vec::new();
            collect_names(e, &mut names);
            for id in names {
                if let Some(&j) = self.param_index.get(&id.name)
                    && !deps[i].contains(&j)
                {
                    deps[i].push(j);
                }
            }
        }
        // Cycles: depth-first search, reporting each cycle once at its first member.
        let mut state = vec![0u8; n]; // 0 new, 1 on stack, 2 done
        let mut in_cycle = vec![false; n];
        let mut stack = Vec::new();
        fn dfs(
            i: usize,
            deps: &[Vec<usize>],
            state: &mut [u8],
            stack: &mut Vec<usize>,
            cycles: &mut Vec<Vec<usize>>,
        ) {
            state[i] = 1;
            stack.push(i);
            for &j in &deps[i] {
                if state[j] == 1 {
                    let from = stack.iter().position(|&k| k == j).unwrap_or(0);
                    cycles.push(stack[from..].to_vec());
                } else if state[j] == 0 {
                    dfs(j, deps, state, stack, cycles);
                }
            }
            stack.pop();
            state[i] = 2;
        }
        let mut cycles = Vec::new();
        for i in 0..n {
            if state[i] == 0 {
                dfs(i, &deps, &mut state, &mut stack, &mut cycles);
            }
        }
        for cyc in &cycles {
            let path: Vec<&str> = cyc
                .iter()
                .chain(cyc.first())
                .map(|&k| defs[k].0.name.as_str())
                .collect();
            let first = cyc[0];
            let mut d = Diagnostic::error(
                defs[first].0.span,
                format!(
                    "parameters depend on each other in a cycle: {}",
                    path.join(" → ")
                ),
                "this parameter is part of a cycle",
            );
            for &k in &cyc[1..] {
                d = d.with_related(defs[k].0.span, "in the cycle");
            }
            self.diags
                .push(d.with_help("define one of them by a number"));
            for &k in cyc {
                in_cycle[k] = true;
            }
        }

        self.values = vec![f64::NAN; n];
        self.dims = vec![None; n];
        self.failed = vec![false; n];
        self.param_deps_cache = deps.clone();
        // Evaluate in dependency order.
        let mut done = vec![false; n];
        let mut order = Vec::new();
        fn topo(i: usize, deps: &[Vec<usize>], done: &mut [bool], order: &mut Vec<usize>) {
            if done[i] {
                return;
            }
            done[i] = true;
            for &j in &deps[i] {
                topo(j, deps, done, order);
            }
            order.push(i);
        }
        for i in 0..n {
            topo(i, &deps, &mut done, &mut order);
        }
        let errors_before = self.diags.errors().count();
        for &i in &order {
            if in_cycle[i] || deps[i].iter().any(|&j| self.failed[j]) {
                self.failed[i] = true;
                continue;
            }
            let (id, e) = defs[i];
            let before = self.diags.errors().count();
            let val = self.eval(e, Scope::default(), true);
            match (val.ty, val.v) {
                (Ty::Num(d), Some(v)) if self.diags.errors().count() == before => {
                    if !v.is_finite() {
                        self.err(
                            e.span,
                            format!("parameter `{}` is not a finite number", id.name),
                            "this evaluates to an infinite or undefined value",
                        );
                        self.failed[i] = true;
                    } else {
                        self.values[i] = v;
                        // `param n = 80`: no unit, so SI in whatever role it plays.
                        self.dims[i] = d.filter(|d| !d.is_none());
                    }
                }
                (Ty::Bool, _) => {
                    self.err(
                        e.span,
                        format!("parameter `{}` is a condition, not a number", id.name),
                        "expected a numeric expression",
                    );
                    self.failed[i] = true;
                }
                _ => self.failed[i] = true,
            }
        }
        if self.diags.errors().count() > errors_before || !cycles.is_empty() {
            return None;
        }
        Some(
            defs.iter()
                .enumerate()
                .map(|(i, (id, e))| Param {
                    name: id.name.clone(),
                    value: self.values[i],
                    dim: self.dims[i],
                    expr: (*e).clone(),
                    deps: deps[i].clone(),
                    span: id.span,
                })
                .collect(),
        )
    }
}

fn collect_names<'a>(e: &'a ast::Expr, out: &mut Vec<&'a Ident>) {
    match &e.kind {
        ExprKind::Num(_) => {}
        ExprKind::Name(id) => out.push(id),
        ExprKind::Unary(_, a) | ExprKind::WithUnit(a, _) => collect_names(a, out),
        ExprKind::Binary(_, a, b) => {
            collect_names(a, out);
            collect_names(b, out);
        }
        ExprKind::Call(_, args) => args.iter().for_each(|a| collect_names(a, out)),
        ExprKind::If(c, a, b) => {
            collect_names(c, out);
            collect_names(a, out);
            collect_names(b, out);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Expressions: values and dimensions.

fn dim_text(d: Option<Dim>) -> String {
    match d {
        Some(d) => d.to_string(),
        None => "unknown (a parameter without a unit)".into(),
    }
}

impl Checker {
    /// Evaluate an expression and infer its dimension. `numeric` asks for the value too
    /// (false inside experiments, where `t` varies and only the dimension is checked here).
    fn eval(&mut self, e: &ast::Expr, scope: Scope, numeric: bool) -> Val {
        let num = |v: Option<f64>, d: Option<Dim>| Val { v, ty: Ty::Num(d) };
        let bad = Val {
            v: None,
            ty: Ty::Num(None),
        };
        match &e.kind {
            ExprKind::Num(s) => match s.parse::<f64>() {
                Ok(v) if v.is_finite() => num(Some(v), Some(Dim::NONE)),
                _ => {
                    self.err(e.span, "number out of range", "expected a finite number");
                    bad
                }
            },
            ExprKind::Name(id) => {
                if id.name == "pi" {
                    return num(Some(std::f64::consts::PI), Some(Dim::NONE));
                }
                if id.name == "t" && scope.time {
                    return num(None, Some(Dim::TIME));
                }
                if id.name == "x" && scope.x {
                    return num(None, Some(Dim::LENGTH));
                }
                match self.param_index.get(&id.name) {
                    Some(&i) => {
                        if self.failed.get(i).copied().unwrap_or(false) {
                            return bad;
                        }
                        num(
                            self.values.get(i).copied().filter(|v| !v.is_nan()),
                            self.dims.get(i).copied().flatten(),
                        )
                    }
                    None => {
                        let mut d = Diagnostic::error(
                            id.span,
                            format!("unknown name `{}`", id.name),
                            "no parameter has this name",
                        );
                        if id.name == "t" {
                            d = d.with_help("time `t` can only be used inside an experiment");
                        } else if id.name == "x" {
                            d = d.with_help("`x` can only be used inside `ritz(shapes = [...])`");
                        } else if let Some(h) =
                            did_you_mean(&id.name, self.param_index.keys().map(String::as_str))
                        {
                            d = d.with_help(h);
                        }
                        self.diags.push(d);
                        bad
                    }
                }
            }
            ExprKind::WithUnit(inner, unit) => {
                let a = self.eval(inner, scope, numeric);
                let (factor, dim) = self.unit(unit);
                match a.ty {
                    Ty::Num(None) | Ty::Num(Some(Dim::NONE)) => {}
                    Ty::Num(Some(d)) => {
                        self.err(
                            unit.span,
                            format!("a unit cannot be applied to a value of dimension {d}"),
                            "a unit may follow only a plain number or a dimensionless expression",
                        );
                        return bad;
                    }
                    Ty::Bool => {
                        self.err(
                            unit.span,
                            "a unit cannot follow a condition",
                            "unexpected unit",
                        );
                        return bad;
                    }
                }
                match (a.v, factor, dim) {
                    (v, Some(f), Some(d)) => num(v.map(|v| v * f), Some(d)),
                    _ => bad,
                }
            }
            ExprKind::Unary(UnOp::Neg, a) => {
                let a = self.eval(a, scope, numeric);
                match a.ty {
                    Ty::Num(d) => num(a.v.map(|v| -v), d),
                    Ty::Bool => {
                        self.err(
                            e.span,
                            "cannot negate a condition",
                            "use `not` for conditions",
                        );
                        bad
                    }
                }
            }
            ExprKind::Unary(UnOp::Not, a) => {
                let a = self.eval(a, scope, numeric);
                if a.ty != Ty::Bool {
                    self.err(e.span, "`not` needs a condition", "expected a comparison");
                    return bad;
                }
                Val {
                    v: a.v.map(|v| if v != 0.0 { 0.0 } else { 1.0 }),
                    ty: Ty::Bool,
                }
            }
            ExprKind::Binary(op, a, b) => self.binary(e, *op, a, b, scope, numeric),
            ExprKind::If(c, a, b) => {
                let cv = self.eval(c, scope, numeric);
                if cv.ty != Ty::Bool {
                    self.err(
                        c.span,
                        "the condition of `if` is not a comparison",
                        "expected a condition such as `t < 0.2`",
                    );
                }
                let av = self.eval(a, scope, numeric);
                let bv = self.eval(b, scope, numeric);
                let d = match (av.ty, bv.ty) {
                    (Ty::Num(da), Ty::Num(db)) => match self.unify(da, db) {
                        Ok(d) => d,
                        Err(()) => {
                            self.err(
                                b.span,
                                format!(
                                    "the branches of `if` have different dimensions: {} and {}",
                                    dim_text(da),
                                    dim_text(db)
                                ),
                                format!("expected {}", dim_text(da)),
                            );
                            return bad;
                        }
                    },
                    _ => {
                        self.err(
                            e.span,
                            "the branches of `if` must be numbers",
                            "expected numbers",
                        );
                        return bad;
                    }
                };
                let v = match cv.v {
                    Some(c) if c != 0.0 => av.v,
                    Some(_) => bv.v,
                    None => None,
                };
                num(v, d)
            }
            ExprKind::Call(f, args) => self.call(e, f, args, scope, numeric),
        }
    }

    /// Dimensions of a sum: a plain number adopts the other side's.
    /// Dimensions of a sum: a pure number adopts the other side's (`l + 0.1`), and so does a
    /// parameter without a unit.
    fn unify(&self, a: Option<Dim>, b: Option<Dim>) -> Result<Option<Dim>, ()> {
        match (a, b) {
            (None, d) | (d, None) => Ok(d),
            (Some(x), Some(y)) if x == y => Ok(Some(x)),
            (Some(x), Some(y)) if x.is_none() => Ok(Some(y)),
            (Some(x), Some(y)) if y.is_none() => Ok(Some(x)),
            _ => Err(()),
        }
    }

    fn binary(
        &mut self,
        e: &ast::Expr,
        op: BinOp,
        a: &ast::Expr,
        b: &ast::Expr,
        scope: Scope,
        numeric: bool,
    ) -> Val {
        let bad = Val {
            v: None,
            ty: Ty::Num(None),
        };
        let av = self.eval(a, scope, numeric);
        let bv = self.eval(b, scope, numeric);
        if op.is_logical() {
            if av.ty != Ty::Bool || bv.ty != Ty::Bool {
                let which = if av.ty != Ty::Bool { a.span } else { b.span };
                self.err(
                    which,
                    format!("`{}` joins conditions, not numbers", op.symbol()),
                    "expected a comparison",
                );
                return bad;
            }
            let v = match (av.v, bv.v) {
                (Some(x), Some(y)) => Some(match op {
                    BinOp::And => f64::from(x != 0.0 && y != 0.0),
                    _ => f64::from(x != 0.0 || y != 0.0),
                }),
                _ => None,
            };
            return Val { v, ty: Ty::Bool };
        }
        let (Ty::Num(da), Ty::Num(db)) = (av.ty, bv.ty) else {
            self.err(
                e.span,
                format!("`{}` needs numbers, not conditions", op.symbol()),
                "a condition can only be used by `if`, `and`, `or`, `not`",
            );
            return bad;
        };
        let both = |f: fn(f64, f64) -> f64| match (av.v, bv.v) {
            (Some(x), Some(y)) => Some(f(x, y)),
            _ => None,
        };
        let mismatch = |me: &mut Self, what: &str| {
            me.err(
                b.span,
                format!(
                    "cannot {what} values of dimensions {} and {}",
                    dim_text(da),
                    dim_text(db)
                ),
                format!("expected {}", dim_text(da)),
            );
        };
        match op {
            BinOp::Add | BinOp::Sub => match self.unify(da, db) {
                Ok(d) => Val {
                    v: if op == BinOp::Add {
                        both(|x, y| x + y)
                    } else {
                        both(|x, y| x - y)
                    },
                    ty: Ty::Num(d),
                },
                Err(()) => {
                    mismatch(self, if op == BinOp::Add { "add" } else { "subtract" });
                    bad
                }
            },
            BinOp::Mul => Val {
                v: both(|x, y| x * y),
                ty: Ty::Num(mul_dims(da, db, false)),
            },
            BinOp::Div => {
                if numeric && bv.v == Some(0.0) {
                    self.err(b.span, "division by zero", "this is zero");
                    return bad;
                }
                Val {
                    v: both(|x, y| x / y),
                    ty: Ty::Num(mul_dims(da, db, true)),
                }
            }
            BinOp::Pow => {
                if db.is_some_and(|d| !d.is_none()) {
                    self.err(
                        b.span,
                        format!("an exponent must be dimensionless, found {}", dim_text(db)),
                        "expected a plain number",
                    );
                    return bad;
                }
                let d = match da {
                    Some(d) if !d.is_none() => match bv.v {
                        Some(n) if n.fract() == 0.0 && n.abs() <= 64.0 => d.pow(n as i32),
                        _ => {
                            self.err(
                                b.span,
                                format!(
                                    "a quantity of dimension {d} can only be raised to a constant integer power"
                                ),
                                "expected an integer",
                            );
                            return bad;
                        }
                    },
                    other => other,
                };
                Val {
                    v: both(f64::powf),
                    ty: Ty::Num(d),
                }
            }
            _ => {
                // Comparisons.
                if self.unify(da, db).is_err() {
                    mismatch(self, "compare");
                    return bad;
                }
                let v = match (av.v, bv.v) {
                    (Some(x), Some(y)) => Some(f64::from(match op {
                        BinOp::Lt => x < y,
                        BinOp::Le => x <= y,
                        BinOp::Gt => x > y,
                        BinOp::Ge => x >= y,
                        BinOp::Eq => x == y,
                        _ => x != y,
                    })),
                    _ => None,
                };
                Val { v, ty: Ty::Bool }
            }
        }
    }

    fn call(
        &mut self,
        e: &ast::Expr,
        f: &Ident,
        args: &[ast::Expr],
        scope: Scope,
        numeric: bool,
    ) -> Val {
        let bad = Val {
            v: None,
            ty: Ty::Num(None),
        };
        let Some(&(_, arity)) = FUNCTIONS.iter().find(|(n, _)| *n == f.name) else {
            let mut d = Diagnostic::error(
                f.span,
                format!("unknown function `{}`", f.name),
                "not a function of the language",
            )
            .with_help(format!(
                "the functions are {}",
                FUNCTIONS.iter().map(|f| f.0).collect::<Vec<_>>().join(" ")
            ));
            if let Some(h) = did_you_mean(&f.name, FUNCTIONS.iter().map(|f| f.0)) {
                d = d.with_help(h);
            }
            self.diags.push(d);
            return bad;
        };
        if args.len() != arity {
            self.err(
                e.span,
                format!(
                    "`{}` takes {arity} argument{}, found {}",
                    f.name,
                    if arity == 1 { "" } else { "s" },
                    args.len()
                ),
                format!("expected {arity}"),
            );
            return bad;
        }
        let vals: Vec<Val> = args.iter().map(|a| self.eval(a, scope, numeric)).collect();
        let mut dims = Vec::new();
        for (v, a) in vals.iter().zip(args) {
            match v.ty {
                Ty::Num(d) => dims.push(d),
                Ty::Bool => {
                    self.err(
                        a.span,
                        format!("`{}` needs a number", f.name),
                        "found a condition",
                    );
                    return bad;
                }
            }
        }
        let x = vals[0].v;
        let dim = match f.name.as_str() {
            "min" | "max" => match self.unify(dims[0], dims[1]) {
                Ok(d) => d,
                Err(()) => {
                    self.err(
                        args[1].span,
                        format!(
                            "`{}` of values with dimensions {} and {}",
                            f.name,
                            dim_text(dims[0]),
                            dim_text(dims[1])
                        ),
                        format!("expected {}", dim_text(dims[0])),
                    );
                    return bad;
                }
            },
            "abs" => dims[0],
            "sign" => Some(Dim::NONE),
            "sqrt" => {
                match dims[0] {
                    None => None,
                    Some(d) => match d.sqrt() {
                        Some(h) => Some(h),
                        None => {
                            self.err(
                            args[0].span,
                            format!("the square root of a quantity of dimension {d} has no dimension"),
                            "expected a dimension with even exponents",
                        );
                            return bad;
                        }
                    },
                }
            }
            _ => {
                if let Some(d) = dims[0].filter(|d| !d.is_none()) {
                    self.err(
                        args[0].span,
                        format!("`{}` needs a dimensionless argument, found {d}", f.name),
                        "expected a dimensionless value (angles are in rad)",
                    );
                    return bad;
                }
                Some(Dim::NONE)
            }
        };
        let v = x.map(|x| {
            let y = vals.get(1).and_then(|v| v.v).unwrap_or(f64::NAN);
            match f.name.as_str() {
                "sin" => x.sin(),
                "cos" => x.cos(),
                "tan" => x.tan(),
                "sinh" => x.sinh(),
                "cosh" => x.cosh(),
                "tanh" => x.tanh(),
                "exp" => x.exp(),
                "log" => x.ln(),
                "sqrt" => x.sqrt(),
                "abs" => x.abs(),
                "sign" => {
                    if x > 0.0 {
                        1.0
                    } else if x < 0.0 {
                        -1.0
                    } else {
                        0.0
                    }
                }
                "min" => x.min(y),
                _ => x.max(y),
            }
        });
        if numeric && v.is_some_and(f64::is_nan) {
            self.err(
                e.span,
                format!("`{}` is undefined here", f.name),
                "the argument is outside the function's domain",
            );
            return bad;
        }
        Val {
            v,
            ty: Ty::Num(dim),
        }
    }

    /// SI factor and dimension of a unit, or errors for unknown names.
    fn unit(&mut self, u: &ast::Unit) -> (Option<f64>, Option<Dim>) {
        let mut factor = 1.0;
        let mut dim = Dim::NONE;
        let mut ok = true;
        for t in &u.terms {
            let Some(name) = &t.name else { continue };
            match units::lookup(&name.name) {
                Some(def) => {
                    factor *= def.factor.value().powi(t.exp);
                    match def.dim.pow(t.exp) {
                        Some(d) => dim = dim.times(d),
                        None => ok = false,
                    }
                }
                None => {
                    let mut d = Diagnostic::error(
                        name.span,
                        format!("unknown unit `{}`", name.name),
                        "not a unit of the language",
                    )
                    .with_help(format!("the units are {}", units::unit_names()));
                    if let Some(h) = did_you_mean(&name.name, units::UNITS.iter().map(|u| u.name)) {
                        d = d.with_help(h);
                    }
                    self.diags.push(d);
                    ok = false;
                }
            }
        }
        if ok {
            (Some(factor), Some(dim))
        } else {
            (None, None)
        }
    }

    /// A field value: evaluate it, check its dimension against the field's.
    /// Whether an expression reads a parameter that already failed (its error is reported).
    fn poisoned(&self, e: &ast::Expr) -> bool {
        let mut names = Vec::new();
        collect_names(e, &mut names);
        names.iter().any(|id| {
            self.param_index
                .get(&id.name)
                .is_some_and(|&i| self.failed.get(i).copied().unwrap_or(true))
        })
    }

    fn quantity(
        &mut self,
        e: &ast::Expr,
        field: &str,
        want: Dim,
        scope: Scope,
    ) -> Option<Quantity> {
        if self.poisoned(e) {
            return None;
        }
        let before = self.diags.errors().count();
        let v = self.eval(e, scope, true);
        if self.diags.errors().count() > before {
            return None;
        }
        match v.ty {
            Ty::Bool => {
                self.err(
                    e.span,
                    format!("`{field}` is a number, not a condition"),
                    "expected a number",
                );
                None
            }
            Ty::Num(Some(d)) if d != want && !d.is_none() => {
                self.err(
                    e.span,
                    format!("`{field}` must have dimension {want}, found {d}"),
                    format!("expected {want}"),
                );
                None
            }
            Ty::Num(_) => {
                let value = v.v?;
                if !value.is_finite() {
                    self.err(
                        e.span,
                        format!("`{field}` is not a finite number"),
                        "expected a finite value",
                    );
                    return None;
                }
                Some(Quantity {
                    value,
                    expr: e.clone(),
                    span: e.span,
                })
            }
        }
    }

    fn positive(&mut self, q: &Quantity, what: &str) -> bool {
        if q.value <= 0.0 {
            self.err(
                q.span,
                format!("{what} must be positive, found {}", q.value),
                "expected a value > 0",
            );
            return false;
        }
        true
    }

    fn nonneg(&mut self, q: &Quantity, what: &str) -> bool {
        if q.value < 0.0 {
            self.err(
                q.span,
                format!("{what} cannot be negative, found {}", q.value),
                "expected a value ≥ 0",
            );
            return false;
        }
        true
    }

    /// A positive integer argument within a bound.
    fn count(
        &mut self,
        e: &ast::Expr,
        what: &str,
        min: usize,
        max: usize,
        bound: &str,
    ) -> Option<usize> {
        let q = self.quantity(e, what, Dim::NONE, Scope::default())?;
        let v = q.value;
        if v.fract() != 0.0 {
            self.err(
                e.span,
                format!("{what} must be a whole number, found {v}"),
                "expected an integer",
            );
            return None;
        }
        if v < min as f64 {
            self.err(
                e.span,
                format!("{what} must be at least {min}, found {v}"),
                format!("expected ≥ {min}"),
            );
            return None;
        }
        if v > max as f64 {
            self.err(
                e.span,
                format!("{what} is {v}, over the limit of {max} {bound}"),
                format!("at most {max}"),
            );
            return None;
        }
        Some(v as usize)
    }
}

fn mul_dims(a: Option<Dim>, b: Option<Dim>, div: bool) -> Option<Dim> {
    let (a, b) = (a?, b?);
    Some(if div { a.per(b) } else { a.times(b) })
}

// ---------------------------------------------------------------------------------------
// Blocks: links, actuators, payloads.

/// Fields of a block by name, with unknown and duplicate fields reported.
fn fields_by_name<'f>(
    c: &mut Checker,
    fields: &'f [Field],
    allowed: &[&str],
    block: &str,
) -> HashMap<&'f str, &'f Field> {
    let mut map: HashMap<&str, &Field> = HashMap::new();
    for f in fields {
        if !allowed.contains(&f.name.name.as_str()) {
            let mut d = Diagnostic::error(
                f.name.span,
                format!("unknown field `{}` in {block}", f.name.name),
                format!("expected one of: {}", allowed.join(", ")),
            );
            if let Some(h) = did_you_mean(&f.name.name, allowed.iter().copied()) {
                d = d.with_help(h);
            }
            c.diags.push(d);
            continue;
        }
        if let Some(prev) = map.get(f.name.name.as_str()) {
            c.twice(
                f.name.span,
                format!("field `{}` given twice", f.name.name),
                "second value",
                prev.name.span,
                "first given here",
            );
            continue;
        }
        map.insert(&f.name.name, f);
    }
    map
}

impl Checker {
    /// A field that must be a single expression of a dimension.
    fn expr_field(&mut self, f: Option<&&Field>, name: &str, want: Dim) -> Option<Quantity> {
        let f = f?;
        match &f.value {
            Value::Expr(e) => self.quantity(e, name, want, Scope::default()),
            other => {
                self.err(
                    other.span(),
                    format!("`{name}` takes a single value"),
                    format!("expected a value in {want}"),
                );
                None
            }
        }
    }

    fn require(&mut self, q: Option<&&Field>, name: &str, block_span: Span, block: &str) {
        if q.is_none() {
            self.err(
                Span::new(block_span.start, block_span.start),
                format!("{block} has no `{name}`"),
                format!("`{name}` is required"),
            );
        }
    }

    fn link(&mut self, id: &Ident, fields: &[Field], span: Span) -> Option<Link> {
        let what = format!("link `{}`", id.name);
        let f = fields_by_name(self, fields, LINK_FIELDS, &what);
        let errors = self.diags.errors().count();
        self.require(f.get("length"), "length", id.span, &what);
        let length = self.expr_field(f.get("length"), "length", Dim::LENGTH);
        if let Some(q) = &length {
            self.positive(q, "length");
        }
        let mass = match (f.get("mass"), f.get("density")) {
            (Some(_), Some(d)) => {
                self.err(
                    d.name.span,
                    format!("{what} gives both `mass` and `density`"),
                    "give only one",
                );
                None
            }
            (None, None) => {
                self.err(
                    id.span,
                    format!("{what} has no `mass` or `density`"),
                    "one of them is required",
                );
                None
            }
            (Some(_), None) => self
                .expr_field(f.get("mass"), "mass", Dim::MASS)
                .map(MassSpec::Total),
            (None, Some(_)) => self
                .expr_field(f.get("density"), "density", Dim::LINEAR_DENSITY)
                .map(MassSpec::PerLength),
        };
        if let Some(MassSpec::Total(q) | MassSpec::PerLength(q)) = &mass {
            self.positive(q, "mass");
        }
        let method = match f.get("discretize") {
            None => Some(Discretization::Rigid),
            Some(field) => match &field.value {
                Value::Method(m) => self.method(m, length.as_ref()),
                other => {
                    self.err(
                        other.span(),
                        "`discretize` takes a method",
                        "expected lumped, modes, ritz, elements or rigid",
                    );
                    None
                }
            },
        };
        let rigid = matches!(method, Some(Discretization::Rigid));
        let ei = self.expr_field(f.get("EI"), "EI", Dim::BENDING_STIFFNESS);
        if let Some(q) = &ei {
            self.positive(q, "EI");
        }
        if !rigid && !f.contains_key("EI") {
            self.err(
                id.span,
                format!("flexible {what} has no `EI`"),
                "bending stiffness `EI` is required unless the link is rigid",
            );
        }
        let joint_damping =
            self.expr_field(f.get("joint_damping"), "joint_damping", Dim::ROTARY_DAMPING);
        if let Some(q) = &joint_damping {
            self.nonneg(q, "joint_damping");
            if !matches!(method, Some(Discretization::Lumped { .. }) | None) {
                self.err(
                    f.get("joint_damping").map_or(q.span, |f| f.name.span),
                    "`joint_damping` applies to lumped links only",
                    "the link is not lumped",
                )
            }
        }
        let mut modal_damping = Vec::new();
        if let Some(field) = f.get("modal_damping") {
            let items: Vec<&ast::Expr> = match &field.value {
                Value::List(items, _) => items.iter().collect(),
                Value::Expr(e) => vec![e],
                Value::Method(m) => {
                    self.err(
                        m.span,
                        "`modal_damping` is a list of damping ratios",
                        "expected e.g. [0.01, 0.02]",
                    );
                    Vec::new()
                }
            };
            for e in items {
                if let Some(q) = self.quantity(e, "modal_damping", Dim::NONE, Scope::default()) {
                    if !(0.0..1.0).contains(&q.value) {
                        self.err(
                            q.span,
                            format!("a damping ratio must be in [0, 1), found {}", q.value),
                            "expected 0 ≤ ζ < 1",
                        );
                    }
                    modal_damping.push(q);
                }
            }
            if matches!(
                method,
                Some(Discretization::Lumped { .. } | Discretization::Rigid)
            ) {
                self.err(
                    field.name.span,
                    "`modal_damping` applies to modes, ritz and elements links",
                    "use `joint_damping` for a lumped link",
                );
            }
        }
        let inertia = self.expr_field(f.get("inertia"), "inertia", Dim::INERTIA);
        if let Some(q) = &inertia {
            self.positive(q, "inertia");
            if !rigid {
                self.err(
                    f.get("inertia").map_or(q.span, |f| f.name.span),
                    "`inertia` of a link applies to rigid links only",
                    "a flexible link's inertia follows from its mass and length",
                );
            }
        }
        if self.diags.errors().count() > errors {
            return None;
        }
        Some(Link {
            name: id.name.clone(),
            length: length?,
            mass: mass?,
            ei,
            method: method?,
            joint_damping,
            modal_damping,
            inertia,
            span,
        })
    }

    // method = lumped(...) | modes(N) | ritz(degree = D) | ritz(shapes = [...]) | elements(N) | rigid
    fn method(&mut self, m: &ast::Method, length: Option<&Quantity>) -> Option<Discretization> {
        use ast::MethodArg;
        let name = m.name.name.as_str();
        let positional = |c: &mut Checker, what: &str, min, max, bound: &str| -> Option<usize> {
            match m.args.as_slice() {
                [MethodArg::Positional(e)] => c.count(e, what, min, max, bound),
                _ => {
                    c.err(
                        m.span,
                        format!("`{name}` takes one number, the {what}"),
                        format!("expected `{name}(N)`"),
                    );
                    None
                }
            }
        };
        match name {
            "rigid" => {
                if !m.args.is_empty() {
                    self.err(m.span, "`rigid` takes no arguments", "expected `rigid`");
                }
                Some(Discretization::Rigid)
            }
            "modes" => positional(
                self,
                "number of modes",
                1,
                limits::MAX_MODES,
                "modes per link",
            )
            .map(Discretization::Modes),
            "elements" => positional(
                self,
                "number of elements",
                1,
                limits::MAX_ELEMENTS,
                "elements per link",
            )
            .map(Discretization::Elements),
            "ritz" => match m.args.as_slice() {
                [MethodArg::Named(n, Value::List(items, lspan))] if n.name == "shapes" => self
                    .shapes(items, *lspan, length)
                    .map(Discretization::RitzShapes),
                args if args
                    .iter()
                    .any(|a| matches!(a, MethodArg::Named(n, _) if n.name == "degree")) =>
                {
                    self.ritz_degree(args)
                }
                _ => {
                    self.err(
                        m.span,
                        "`ritz` takes `degree = D` or `shapes = [...]`",
                        "expected `ritz(degree = 5)` or `ritz(shapes = [x^2, x^3])`",
                    );
                    None
                }
            },
            _ => self.lumped(m, length),
        }
    }

    // ritz(degree = D) | ritz(degree = D, moment_free_tip = true | false)
    fn ritz_degree(&mut self, args: &[ast::MethodArg]) -> Option<Discretization> {
        use ast::MethodArg;
        let mut degree: Option<&ast::Expr> = None;
        let mut moment_free_tip = false;
        let mut seen: Vec<(&str, Span)> = Vec::new();
        let mut ok = true;
        for a in args {
            let (n, v) = match a {
                MethodArg::Named(n, v) => (n, v),
                MethodArg::At(n, _, _) => {
                    self.err(
                        n.span,
                        "`ritz` takes named arguments",
                        "expected `degree = D`",
                    );
                    ok = false;
                    continue;
                }
                MethodArg::Positional(e) => {
                    self.err(
                        e.span,
                        "`ritz` takes named arguments",
                        "expected `degree = D`",
                    );
                    ok = false;
                    continue;
                }
            };
            if let Some((_, first)) = seen.iter().find(|(k, _)| *k == n.name) {
                let first = *first;
                self.twice(
                    n.span,
                    format!("`{}` given twice", n.name),
                    "remove one",
                    first,
                    "first given here",
                );
                ok = false;
                continue;
            }
            seen.push((n.name.as_str(), n.span));
            match (n.name.as_str(), v) {
                ("degree", Value::Expr(e)) => degree = Some(e),
                ("moment_free_tip", Value::Expr(e)) => match &e.kind {
                    ExprKind::Name(id) if id.name == "true" => moment_free_tip = true,
                    ExprKind::Name(id) if id.name == "false" => moment_free_tip = false,
                    _ => {
                        self.err(
                            e.span,
                            "`moment_free_tip` is `true` or `false`",
                            "expected `true` or `false`",
                        );
                        ok = false;
                    }
                },
                ("degree" | "moment_free_tip", v) => {
                    self.err(
                        v.span(),
                        format!("`{}` takes a single value", n.name),
                        "expected `degree = D` or `moment_free_tip = true`",
                    );
                    ok = false;
                }
                _ => {
                    self.err(
                        n.span,
                        format!("unknown argument `{}` of `ritz(degree = D, ...)`", n.name),
                        "expected `degree = D` or `moment_free_tip = true | false`",
                    );
                    ok = false;
                }
            }
        }
        // Free tip: D − 1 shapes, so D ≥ 2; w''(l) = 0 removes one, so D ≥ 3.
        let min = if moment_free_tip { 3 } else { 2 };
        let degree = self.count(
            degree?,
            "degree",
            min,
            limits::MAX_RITZ_DEGREE,
            "(polynomial degree)",
        )?;
        ok.then_some(Discretization::RitzDegree {
            degree,
            moment_free_tip,
        })
    }

    fn lumped(&mut self, m: &ast::Method, length: Option<&Quantity>) -> Option<Discretization> {
        use ast::MethodArg;
        let mut joints = None;
        let mut positions = None;
        let mut layout = None;
        let mut stiffness = StiffnessRule::Seed;
        let mut rotary_inertia = false;
        let mut ok = true;
        let mut seen: Vec<&str> = Vec::new();
        fn word(v: &Value) -> Option<&str> {
            match v {
                Value::Expr(ast::Expr {
                    kind: ExprKind::Name(id),
                    ..
                }) => Some(id.name.as_str()),
                _ => None,
            }
        }
        for a in &m.args {
            let (n, span) = match a {
                MethodArg::Named(n, _) | MethodArg::At(n, _, _) => (n.name.as_str(), n.span),
                MethodArg::Positional(e) => {
                    self.err(
                        e.span,
                        "`lumped` takes named arguments",
                        "expected e.g. `joints = 3`",
                    );
                    ok = false;
                    continue;
                }
            };
            let key = if matches!(a, MethodArg::At(..)) {
                "joints at"
            } else {
                n
            };
            if seen.contains(&key)
                || (n == "joints" && seen.iter().any(|s| s.starts_with("joints")))
            {
                self.err(span, format!("`{key}` given twice"), "remove one");
                ok = false;
                continue;
            }
            seen.push(key);
            match (n, a) {
                ("joints", MethodArg::Named(_, Value::Expr(e))) => {
                    joints = self.count(
                        e,
                        "number of joints",
                        1,
                        limits::MAX_JOINTS,
                        "joints per link",
                    );
                    ok &= joints.is_some();
                }
                ("joints", MethodArg::At(_, items, s)) => {
                    positions = self.positions(items, *s, length);
                    ok &= positions.is_some();
                }
                ("layout", MethodArg::Named(_, v)) => match word(v) {
                    Some("midpoints") => layout = Some(Layout::Midpoints),
                    Some("uniform") => layout = Some(Layout::Uniform),
                    _ => {
                        self.err(
                            v.span(),
                            "unknown layout",
                            "expected `midpoints` or `uniform`",
                        );
                        ok = false;
                    }
                },
                ("stiffness", MethodArg::Named(_, v)) => match word(v) {
                    Some("seed") => stiffness = StiffnessRule::Seed,
                    Some("local") => stiffness = StiffnessRule::Local,
                    _ => {
                        self.err(
                            v.span(),
                            "unknown stiffness rule",
                            "expected `seed` or `local`",
                        );
                        ok = false;
                    }
                },
                ("rotary_inertia", MethodArg::Named(_, v)) => match word(v) {
                    Some("true") => rotary_inertia = true,
                    Some("false") => rotary_inertia = false,
                    _ => {
                        self.err(
                            v.span(),
                            "`rotary_inertia` is `true` or `false`",
                            "expected `true` or `false`",
                        );
                        ok = false;
                    }
                },
                _ => {
                    let allowed = ["joints", "layout", "stiffness", "rotary_inertia"];
                    let mut d = Diagnostic::error(
                        span,
                        format!("unknown argument `{n}` of `lumped`"),
                        "expected `joints = N`, `joints at [...]`, `layout = …`, `stiffness = …` or `rotary_inertia = …`",
                    );
                    if let Some(h) = did_you_mean(n, allowed) {
                        d = d.with_help(h);
                    }
                    self.diags.push(d);
                    ok = false;
                }
            }
        }
        if !ok {
            return None;
        }
        let (joints, layout, positions) = match (joints, positions) {
            (Some(_), Some(_)) => unreachable_pair(),
            (Some(n), None) => (n, layout.unwrap_or(Layout::Midpoints), Vec::new()),
            (None, Some(p)) => {
                if layout.is_some() {
                    self.err(
                        m.span,
                        "`layout` cannot be combined with `joints at [...]`",
                        "the positions are given explicitly",
                    );
                    return None;
                }
                (p.len(), Layout::Explicit, p)
            }
            (None, None) => {
                self.err(
                    m.span,
                    "`lumped` needs the number of joints",
                    "expected `joints = N` or `joints at [...]`",
                );
                return None;
            }
        };
        if layout == Layout::Midpoints && joints > limits::MIDPOINTS_WARN {
            self.diags.push(
                Diagnostic::warning(
                    m.span,
                    format!(
                        "the midpoints layout with {joints} joints has outer parts of l/2^{joints}; it degenerates past {} joints",
                        limits::MIDPOINTS_WARN
                    ),
                    "midpoints layout",
                )
                .with_help("use `layout = uniform` for many joints"),
            );
        }
        Some(Discretization::Lumped {
            joints,
            layout,
            positions,
            stiffness,
            rotary_inertia,
        })
    }

    /// `joints at [...]`: lengths strictly increasing inside (0, length).
    fn positions(
        &mut self,
        items: &[ast::Expr],
        span: Span,
        length: Option<&Quantity>,
    ) -> Option<Vec<Quantity>> {
        if items.is_empty() {
            self.err(
                span,
                "`joints at` needs at least one position",
                "expected e.g. `[l/2]`",
            );
            return None;
        }
        if items.len() > limits::MAX_JOINTS {
            self.err(
                span,
                format!(
                    "{} joints given, over the limit of {} joints per link",
                    items.len(),
                    limits::MAX_JOINTS
                ),
                "too many joints",
            );
            return None;
        }
        let qs: Vec<Option<Quantity>> = items
            .iter()
            .map(|e| self.quantity(e, "joint position", Dim::LENGTH, Scope::default()))
            .collect();
        let qs: Vec<Quantity> = qs.into_iter().collect::<Option<_>>()?;
        let mut prev = 0.0;
        let mut ok = true;
        for q in &qs {
            let l = length.map_or(f64::INFINITY, |l| l.value);
            if q.value <= prev || q.value >= l {
                let msg = if q.value <= prev {
                    "joint positions must increase strictly from the root".to_string()
                } else {
                    format!(
                        "joint position {} is not inside the link (length {l})",
                        q.value
                    )
                };
                self.err(
                    q.span,
                    msg,
                    "expected a position between the previous joint and the tip",
                );
                ok = false;
            }
            prev = q.value;
        }
        ok.then_some(qs)
    }

    /// `ritz(shapes = [...])`: functions of `x` with w(0) = w'(0) = 0 (checked numerically).
    fn shapes(
        &mut self,
        items: &[ast::Expr],
        span: Span,
        length: Option<&Quantity>,
    ) -> Option<Vec<ast::Expr>> {
        if items.is_empty() {
            self.err(
                span,
                "`shapes` needs at least one function of `x`",
                "expected e.g. `[x^2, x^3]`",
            );
            return None;
        }
        if items.len() > limits::MAX_SHAPES {
            self.err(
                span,
                format!(
                    "{} shapes given, over the limit of {}",
                    items.len(),
                    limits::MAX_SHAPES
                ),
                "too many shapes",
            );
            return None;
        }
        let scope = Scope {
            x: true,
            time: false,
        };
        let mut ok = true;
        for e in items {
            let before = self.diags.errors().count();
            let v = self.eval(e, scope, false);
            if self.diags.errors().count() > before {
                ok = false;
                continue;
            }
            if v.ty == Ty::Bool {
                self.err(
                    e.span,
                    "a shape function is a number, not a condition",
                    "expected a function of x",
                );
                ok = false;
                continue;
            }
            let l = length.map_or(1.0, |l| l.value);
            let (w0, dw0) = crate::shape::value_and_slope(e, &self.param_index, &self.values, 0.0);
            let (wl, _) = crate::shape::value_and_slope(e, &self.param_index, &self.values, l);
            // Scale by the tip value, or by l² when the shape vanishes at the tip (x²(l − x)).
            let scale = wl.abs().max(l * l * 1e-6).max(1e-300);
            let fails = if !w0.is_finite() || !dw0.is_finite() {
                Some("it is not defined at x = 0".to_string())
            } else if w0.abs() > 1e-12 * scale {
                Some(format!(
                    "w(0) = {w0:.4e}, but it must be 0 (clamped to the rotor frame)"
                ))
            } else if (dw0 * l).abs() > 1e-12 * scale {
                Some(format!(
                    "w'(0) = {dw0:.4e}, but it must be 0: the rigid rotation is the link's own coordinate"
                ))
            } else if !wl.is_finite() {
                Some("it is undefined at the tip".to_string())
            } else {
                None
            };
            if let Some(msg) = fails {
                self.err(
                    e.span,
                    format!("invalid shape function: {msg}"),
                    "this shape function",
                );
                ok = false;
            }
        }
        ok.then(|| items.to_vec())
    }

    fn actuator(&mut self, id: &Ident, fields: &[Field], span: Span) -> Option<Actuator> {
        let what = format!("actuator `{}`", id.name);
        let f = fields_by_name(self, fields, ACTUATOR_FIELDS, &what);
        let errors = self.diags.errors().count();
        self.require(f.get("inertia"), "inertia", id.span, &what);
        let inertia = self.expr_field(f.get("inertia"), "inertia", Dim::INERTIA);
        let viscous = self.expr_field(f.get("viscous"), "viscous", Dim::ROTARY_DAMPING);
        let coulomb = self.expr_field(f.get("coulomb"), "coulomb", Dim::TORQUE);
        let gear = self.expr_field(f.get("gear"), "gear", Dim::NONE);
        let stiffness = self.expr_field(f.get("stiffness"), "stiffness", Dim::ROTARY_STIFFNESS);
        let mass = self.expr_field(f.get("mass"), "mass", Dim::MASS);
        for (q, n) in [
            (&viscous, "viscous friction"),
            (&coulomb, "coulomb friction"),
            (&mass, "mass"),
        ] {
            if let Some(q) = q {
                self.nonneg(q, n);
            }
        }
        if let Some(q) = &inertia {
            if stiffness.is_some() {
                self.positive(
                    q,
                    "rotor inertia (with internal elasticity the rotor has its own coordinate)",
                );
            } else {
                self.nonneg(q, "inertia");
            }
        }
        if let Some(q) = &gear {
            self.positive(q, "gear ratio");
        }
        if let Some(q) = &stiffness {
            self.positive(q, "stiffness");
        }
        if self.diags.errors().count() > errors {
            return None;
        }
        Some(Actuator {
            name: id.name.clone(),
            inertia: inertia?,
            viscous,
            coulomb,
            gear,
            stiffness,
            mass,
            span,
        })
    }

    fn payload(&mut self, id: &Ident, fields: &[Field], span: Span) -> Option<Payload> {
        let what = format!("payload `{}`", id.name);
        let f = fields_by_name(self, fields, PAYLOAD_FIELDS, &what);
        let errors = self.diags.errors().count();
        self.require(f.get("mass"), "mass", id.span, &what);
        let mass = self.expr_field(f.get("mass"), "mass", Dim::MASS);
        let inertia = self.expr_field(f.get("inertia"), "inertia", Dim::INERTIA);
        if let Some(q) = &mass {
            self.nonneg(q, "payload mass");
        }
        if let Some(q) = &inertia {
            self.nonneg(q, "payload inertia");
        }
        if self.diags.errors().count() > errors {
            return None;
        }
        Some(Payload {
            name: id.name.clone(),
            mass: mass?,
            inertia,
            span,
        })
    }
}

fn unreachable_pair() -> (usize, Layout, Vec<Quantity>) {
    // `joints = N` and `joints at` are refused as a duplicate before this point.
    (0, Layout::Explicit, Vec::new())
}

// ---------------------------------------------------------------------------------------
// The chain, inputs, outputs, experiments.

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Link,
    Actuator,
    Payload,
}

impl Checker {
    fn chain(
        &mut self,
        stmts: &[ast::Statement],
        links: &[Option<Link>],
        actuators: &[Option<Actuator>],
        payloads: &[Option<Payload>],
    ) -> Option<Vec<ChainItem>> {
        let chains: Vec<(&Vec<Ident>, Span)> = stmts
            .iter()
            .filter_map(|s| match &s.kind {
                StmtKind::Chain(ids) => Some((ids, s.span)),
                _ => None,
            })
            .collect();
        let Some(&(ids, cspan)) = chains.first() else {
            let end = stmts.last().map_or(0, |s| s.span.end);
            self.diags.push(
                Diagnostic::error(
                    Span::new(end, end),
                    "the model has no `chain`",
                    "expected `chain = ground, ACTUATOR, LINK, …`",
                )
                .with_help("e.g. `chain = ground, motor, blade, load`"),
            );
            return None;
        };
        for (_, s) in &chains[1..] {
            self.err(
                *s,
                "`chain` given more than once",
                "a model has one serial chain",
            );
        }
        fn find<T>(v: &[Option<T>], name: &str, get: fn(&T) -> &str) -> Option<usize> {
            v.iter()
                .position(|x| x.as_ref().is_some_and(|x| get(x) == name))
        }
        let lookup = |name: &str| -> Option<(Kind, usize)> {
            find(links, name, |l| &l.name)
                .map(|i| (Kind::Link, i))
                .or_else(|| find(actuators, name, |a| &a.name).map(|i| (Kind::Actuator, i)))
                .or_else(|| find(payloads, name, |p| &p.name).map(|i| (Kind::Payload, i)))
        };
        // Declared names (even of blocks that failed) so that they are not "unknown".
        let declared: Vec<(&str, Kind, Span)> = stmts
            .iter()
            .filter_map(|s| match &s.kind {
                StmtKind::Link(id, _) => Some((id.name.as_str(), Kind::Link, id.span)),
                StmtKind::Actuator(id, _) => Some((id.name.as_str(), Kind::Actuator, id.span)),
                StmtKind::Payload(id, _) => Some((id.name.as_str(), Kind::Payload, id.span)),
                _ => None,
            })
            .collect();
        let mut ok = true;
        let mut items = Vec::new();
        let first = ids.first()?;
        if first.name != "ground" {
            self.err(
                first.span,
                "the chain must start at `ground`",
                "expected `ground`",
            );
            ok = false;
        }
        let mut used: HashMap<String, Span> = HashMap::new();
        // What may come next: after ground an actuator; after an actuator a link;
        // after a link a payload, an actuator or the end; after a payload an actuator or the end.
        let mut prev = Kind::Payload; // ground behaves like a payload: an actuator must follow
        let start = usize::from(first.name == "ground");
        for id in &ids[start..] {
            if id.name == "ground" {
                self.err(
                    id.span,
                    "`ground` can only start the chain",
                    "unexpected `ground`",
                );
                ok = false;
                continue;
            }
            let kind = match lookup(&id.name) {
                Some((k, i)) => {
                    items.push(match k {
                        Kind::Link => ChainItem::Link(i),
                        Kind::Actuator => ChainItem::Actuator(i),
                        Kind::Payload => ChainItem::Payload(i),
                    });
                    k
                }
                None => match declared.iter().find(|d| d.0 == id.name) {
                    Some(d) => {
                        ok = false;
                        d.1
                    }
                    None => {
                        let mut d = Diagnostic::error(
                            id.span,
                            format!("unknown name `{}` in the chain", id.name),
                            "no link, actuator or payload has this name",
                        );
                        if let Some(h) = did_you_mean(&id.name, declared.iter().map(|d| d.0)) {
                            d = d.with_help(h);
                        }
                        self.diags.push(d);
                        ok = false;
                        continue;
                    }
                },
            };
            if let Some(prev_span) = used.get(&id.name) {
                self.twice(
                    id.span,
                    format!("`{}` appears twice in the chain", id.name),
                    "second use",
                    *prev_span,
                    "first used here",
                );
                ok = false;
            }
            used.insert(id.name.clone(), id.span);
            let fits = match kind {
                Kind::Actuator => prev != Kind::Actuator,
                Kind::Link => prev == Kind::Actuator,
                Kind::Payload => prev == Kind::Link,
            };
            if !fits {
                let expected = match prev {
                    Kind::Actuator => "a link after an actuator (actuators join bodies)",
                    Kind::Link => "a payload or an actuator after a link",
                    Kind::Payload => "an actuator after `ground` or a payload",
                };
                let name = match kind {
                    Kind::Link => "link",
                    Kind::Actuator => "actuator",
                    Kind::Payload => "payload",
                };
                self.err(
                    id.span,
                    format!("{name} `{}` is out of place in the chain", id.name),
                    format!("expected {expected}"),
                );
                ok = false;
            }
            prev = kind;
        }
        if prev == Kind::Actuator {
            let last = ids.last().map_or(cspan, |i| i.span);
            self.err(
                last,
                "the chain ends with an actuator",
                "an actuator must drive a link",
            );
            ok = false;
        }
        for (name, kind, span) in &declared {
            if !used.contains_key(*name) {
                let what = match kind {
                    Kind::Link => "link",
                    Kind::Actuator => "actuator",
                    Kind::Payload => "payload",
                };
                self.twice(
                    *span,
                    format!("{what} `{name}` is not in the chain"),
                    "defined but never used",
                    cspan,
                    "the chain",
                );
                ok = false;
            }
        }
        ok.then_some(items)
    }

    /// Resolve a signal path: `motor.angle`, `blade.tip.position`, `blade.joint(2).deflection`,
    /// each with an optional `.rate`.
    fn signal(
        &mut self,
        p: &ast::Path,
        links: &[Option<Link>],
        actuators: &[Option<Actuator>],
    ) -> Option<(Signal, bool)> {
        let segs = &p.segs;
        let rate = segs.len() > 1
            && segs
                .last()
                .is_some_and(|s| s.name.name == "rate" && s.arg.is_none());
        let core = &segs[..segs.len() - usize::from(rate)];
        let head = &core[0].name;
        let names: Vec<String> = core[1..]
            .iter()
            .map(|s| {
                if s.arg.is_some() {
                    format!("{}()", s.name.name)
                } else {
                    s.name.name.clone()
                }
            })
            .collect();
        let names: Vec<&str> = names.iter().map(String::as_str).collect();
        let bad = |c: &mut Checker, what: &str, expected: &str| {
            c.err(
                p.span,
                format!("`{p}` is not a valid {what} path"),
                expected.to_string(),
            );
        };
        if let Some(ai) = actuators
            .iter()
            .position(|a| a.as_ref().is_some_and(|a| a.name == head.name))
        {
            let a = actuators[ai].as_ref()?;
            return match names.as_slice() {
                ["angle"] => Some((Signal::ActuatorAngle(ai), rate)),
                ["output_torque"] => {
                    if a.stiffness.is_none() {
                        self.err(
                            p.span,
                            format!("`{p}` needs internal elasticity"),
                            format!(
                                "actuator `{}` has no `stiffness`, so it has no reducer torque",
                                a.name
                            ),
                        );
                        None
                    } else {
                        Some((Signal::OutputTorque(ai), rate))
                    }
                }
                ["torque"] => {
                    self.err(
                        p.span,
                        format!("`{p}` is an input, not an output"),
                        "expected `.angle` or `.output_torque`",
                    );
                    None
                }
                _ => {
                    bad(
                        self,
                        "actuator",
                        "expected ACTUATOR.angle or ACTUATOR.output_torque (with .rate for the rate)",
                    );
                    None
                }
            };
        }
        if let Some(li) = links
            .iter()
            .position(|l| l.as_ref().is_some_and(|l| l.name == head.name))
        {
            let l = links[li].as_ref()?;
            return match names.as_slice() {
                ["tip", "position"] => Some((Signal::TipPosition(li), rate)),
                ["tip", "slope"] => Some((Signal::TipSlope(li), rate)),
                ["joint()", "deflection"] => {
                    let arg = core[1].arg.as_ref()?;
                    let Discretization::Lumped { joints, .. } = l.method else {
                        self.err(
                            p.span,
                            format!("`{p}`: joints exist only in lumped links"),
                            format!("link `{}` is {}", l.name, l.method.label()),
                        );
                        return None;
                    };
                    let i = self.count(arg, "joint number", 1, joints, "(the link's joints)")?;
                    Some((Signal::JointDeflection(li, i - 1), rate))
                }
                _ => {
                    bad(
                        self,
                        "link",
                        "expected LINK.tip.position, LINK.tip.slope or LINK.joint(i).deflection (with .rate for the rate)",
                    );
                    None
                }
            };
        }
        if self.declared.contains(&head.name) {
            // Defined, but its block failed its checks: that error is already reported.
            return None;
        }
        let known: Vec<&str> = links
            .iter()
            .flatten()
            .map(|l| l.name.as_str())
            .chain(actuators.iter().flatten().map(|a| a.name.as_str()))
            .collect();
        let mut d = Diagnostic::error(
            head.span,
            format!("unknown name `{}`", head.name),
            "no link or actuator has this name",
        );
        if let Some(h) = did_you_mean(&head.name, known) {
            d = d.with_help(h);
        }
        self.diags.push(d);
        None
    }

    fn signals(
        &mut self,
        stmts: &[ast::Statement],
        links: &[Option<Link>],
        actuators: &[Option<Actuator>],
    ) -> (Option<Vec<Input>>, Option<Vec<Output>>) {
        let mut inputs = Vec::new();
        let mut outputs = Vec::new();
        let mut ok = true;
        let mut names: HashMap<String, Span> = HashMap::new();
        for s in stmts {
            let (id, path, is_input) = match &s.kind {
                StmtKind::Input(id, p) => (id, p, true),
                StmtKind::Output(id, p) => (id, p, false),
                _ => continue,
            };
            if let Some(prev) = names.get(&id.name) {
                self.twice(
                    id.span,
                    format!("signal name `{}` is used twice", id.name),
                    "second definition",
                    *prev,
                    "first defined here",
                );
                ok = false;
                continue;
            }
            if ["duration", "sample", "t", "initial"].contains(&id.name.as_str()) {
                self.err(
                    id.span,
                    format!(
                        "`{}` is reserved inside experiments and cannot name a signal",
                        id.name
                    ),
                    "choose another name",
                );
                ok = false;
                continue;
            }
            names.insert(id.name.clone(), id.span);
            if is_input {
                let segs: Vec<&str> = path.segs.iter().map(|s| s.name.name.as_str()).collect();
                let ai = actuators
                    .iter()
                    .position(|a| a.as_ref().is_some_and(|a| a.name == segs[0]));
                match (ai, segs.as_slice()) {
                    (Some(ai), [_, "torque"]) if path.segs[1].arg.is_none() => {
                        if let Some(prev) = inputs.iter().find(|i: &&Input| i.actuator == ai) {
                            self.twice(
                                path.span,
                                format!("actuator `{}` is driven by two inputs", segs[0]),
                                "second input",
                                prev.span,
                                "first input",
                            );
                            ok = false;
                        } else {
                            inputs.push(Input {
                                name: id.name.clone(),
                                actuator: ai,
                                span: path.span,
                            });
                        }
                    }
                    (Some(_), _) => {
                        self.err(
                            path.span,
                            format!("`{path}` is not an input"),
                            "expected ACTUATOR.torque",
                        );
                        ok = false;
                    }
                    (None, _) if self.declared.iter().any(|d| d == segs[0]) => ok = false,
                    (None, _) => {
                        let known = actuators.iter().flatten().map(|a| a.name.as_str());
                        let mut d = Diagnostic::error(
                            path.segs[0].name.span,
                            format!("unknown actuator `{}`", segs[0]),
                            "inputs are actuator torques: expected ACTUATOR.torque",
                        );
                        if let Some(h) = did_you_mean(segs[0], known) {
                            d = d.with_help(h);
                        }
                        self.diags.push(d);
                        ok = false;
                    }
                }
            } else {
                match self.signal(path, links, actuators) {
                    Some((signal, rate)) => outputs.push(Output {
                        name: id.name.clone(),
                        signal,
                        rate,
                        path: path.to_string(),
                        span: path.span,
                    }),
                    None => ok = false,
                }
            }
        }
        (ok.then_some(inputs), ok.then_some(outputs))
    }

    fn experiments(
        &mut self,
        stmts: &[ast::Statement],
        inputs: &Option<Vec<Input>>,
        links: &[Option<Link>],
        actuators: &[Option<Actuator>],
    ) -> Option<Vec<Experiment>> {
        let mut out = Vec::new();
        let mut ok = true;
        let mut names: HashMap<String, Span> = HashMap::new();
        let time = Scope {
            time: true,
            x: false,
        };
        for s in stmts {
            let StmtKind::Experiment(id, items) = &s.kind else {
                continue;
            };
            if let Some(prev) = names.get(&id.name) {
                self.twice(
                    id.span,
                    format!("experiment `{}` is defined twice", id.name),
                    "second definition",
                    *prev,
                    "first defined here",
                );
                ok = false;
                continue;
            }
            names.insert(id.name.clone(), id.span);
            let errors = self.diags.errors().count();
            let mut fields: HashMap<&str, &Field> = HashMap::new();
            let mut initial = Vec::new();
            let declared = self.declared.clone();
            let input_names: Vec<&str> = match inputs {
                Some(v) => v.iter().map(|i| i.name.as_str()).collect(),
                // The inputs failed their checks: accept any declared name, check nothing more.
                None => declared.iter().map(String::as_str).collect(),
            };
            for item in items {
                match item {
                    ExpItem::Field(f) => {
                        let n = f.name.name.as_str();
                        if n != "duration" && n != "sample" && !input_names.contains(&n) {
                            let mut allowed = vec!["duration", "sample"];
                            allowed.extend(input_names.iter());
                            let allowed = allowed.clone();
                            let mut d = Diagnostic::error(
                                f.name.span,
                                format!("unknown field `{n}` in experiment `{}`", id.name),
                                format!(
                                    "expected `duration`, `sample`, `initial …` or an input: {}",
                                    allowed.join(", ")
                                ),
                            );
                            if let Some(h) = did_you_mean(n, allowed) {
                                d = d.with_help(h);
                            }
                            self.diags.push(d);
                            continue;
                        }
                        if let Some(prev) = fields.get(n) {
                            self.twice(
                                f.name.span,
                                format!("`{n}` given twice in experiment `{}`", id.name),
                                "second value",
                                prev.name.span,
                                "first given here",
                            );
                            continue;
                        }
                        fields.insert(n, f);
                    }
                    ExpItem::Initial(path, e, span) => {
                        let Some((signal, rate)) = self.signal(path, links, actuators) else {
                            continue;
                        };
                        if let Some(prev) = initial
                            .iter()
                            .find(|i: &&Initial| i.signal == signal && i.rate == rate)
                        {
                            self.twice(
                                path.span,
                                format!("initial value of `{path}` given twice"),
                                "second value",
                                prev.span,
                                "first given here",
                            );
                            continue;
                        }
                        let dim = match signal {
                            Signal::TipPosition(_) => Dim::LENGTH,
                            Signal::OutputTorque(_) => {
                                self.err(
                                    path.span,
                                    "the reducer torque is not a state and has no initial value",
                                    "expected an angle, position, slope or deflection",
                                );
                                continue;
                            }
                            _ => Dim::NONE,
                        };
                        let dim = if rate { dim.per(Dim::TIME) } else { dim };
                        if let Some(q) = self.quantity(e, "initial value", dim, Scope::default()) {
                            initial.push(Initial {
                                signal,
                                rate,
                                value: q,
                                path: path.to_string(),
                                span: *span,
                            });
                        }
                    }
                }
            }
            let what = format!("experiment `{}`", id.name);
            let get = |c: &mut Checker, n: &str| -> Option<Quantity> {
                match fields.get(n) {
                    None => {
                        c.err(
                            id.span,
                            format!("{what} has no `{n}`"),
                            format!("`{n}` is required"),
                        );
                        None
                    }
                    Some(f) => c.expr_field(Some(f), n, Dim::TIME),
                }
            };
            let duration = get(self, "duration");
            let sample = get(self, "sample");
            if let Some(d) = &duration {
                self.positive(d, "duration");
            }
            if let Some(s) = &sample {
                self.positive(s, "sample interval");
            }
            if let (Some(d), Some(s)) = (&duration, &sample)
                && d.value > 0.0
                && s.value > 0.0
            {
                if s.value > d.value {
                    self.err(
                        s.span,
                        format!(
                            "the sample interval {} s is longer than the duration {} s",
                            s.value, d.value
                        ),
                        "expected sample ≤ duration",
                    );
                } else if d.value / s.value + 1.0 > limits::MAX_SAMPLES as f64 {
                    self.err(
                        s.span,
                        format!(
                            "{} samples requested, over the limit of {} samples per experiment",
                            (d.value / s.value).floor() + 1.0,
                            limits::MAX_SAMPLES
                        ),
                        "make the sample interval longer",
                    );
                }
            }
            let mut exprs = Vec::new();
            for input in inputs.iter().flatten() {
                match fields.get(input.name.as_str()) {
                    None => {
                        self.err(
                            id.span,
                            format!("{what} gives no expression for input `{}`", input.name),
                            format!("expected `{} = <expression of t>`", input.name),
                        );
                    }
                    Some(f) => {
                        match &f.value {
                            Value::Expr(e) if self.poisoned(e) => {}
                            Value::Expr(e) => {
                                let before = self.diags.errors().count();
                                let v = self.eval(e, time, false);
                                if self.diags.errors().count() == before {
                                    match v.ty {
                                    Ty::Num(Some(d)) if d != Dim::TORQUE && !d.is_none() => self.err(
                                        e.span,
                                        format!("input `{}` is a torque: dimension N*m, found {d}", input.name),
                                        "expected N*m",
                                    ),
                                    Ty::Bool => self.err(e.span, format!("input `{}` is a condition, not a number", input.name), "expected a torque"),
                                    _ => exprs.push(e.clone()),
                                }
                                }
                            }
                            other => self.err(
                                other.span(),
                                format!("input `{}` takes an expression of t", input.name),
                                "expected an expression",
                            ),
                        }
                    }
                }
            }
            if self.diags.errors().count() > errors {
                ok = false;
                continue;
            }
            out.push(Experiment {
                name: id.name.clone(),
                duration: duration?,
                sample: sample?,
                inputs: exprs,
                initial,
                span: s.span,
            });
        }
        ok.then_some(out)
    }
}

#[cfg(test)]
mod tests;
