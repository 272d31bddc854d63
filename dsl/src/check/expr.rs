//! Check stage, expressions: values and dimensions.

use super::*;

pub(super) fn dim_text(d: Option<Dim>) -> String {
    match d {
        Some(d) => d.to_string(),
        None => "unknown (a parameter without a unit)".into(),
    }
}

impl Checker {
    /// Evaluate an expression and infer its dimension. `numeric` asks for the value too
    /// (false inside experiments, where `t` varies and only the dimension is checked here).
    pub(super) fn eval(&mut self, e: &ast::Expr, scope: Scope, numeric: bool) -> Val {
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
                if scope.signals
                    && let Some(sig) = self.law_signals.get(&id.name)
                {
                    if let Some(&i) = self.param_index.get(&id.name) {
                        let what = if sig.input.is_some() {
                            "an input"
                        } else {
                            "an output"
                        };
                        let d = Diagnostic::error(
                            id.span,
                            format!("`{}` names both a parameter and {what}", id.name),
                            "ambiguous in an experiment's input",
                        )
                        .with_related(
                            self.param_spans.get(i).copied().unwrap_or(id.span),
                            "the parameter",
                        )
                        .with_related(sig.span, "the signal")
                        .with_help("rename one of them");
                        self.diags.push(d);
                        return bad;
                    }
                    return match sig.dim {
                        Some(d) => num(None, Some(d)),
                        None => bad,
                    };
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
                    None if scope.signals => {
                        let mut d = Diagnostic::error(
                            id.span,
                            format!("unknown name `{}`", id.name),
                            "no parameter, output or input has this name",
                        )
                        .with_category(Category::UnknownName);
                        let known = self
                            .param_index
                            .keys()
                            .chain(self.law_signals.keys())
                            .map(String::as_str);
                        if let Some(h) = did_you_mean(&id.name, known) {
                            d = d.with_help(h);
                        }
                        self.diags.push(d);
                        bad
                    }
                    None => {
                        let mut d = Diagnostic::error(
                            id.span,
                            format!("unknown name `{}`", id.name),
                            "no parameter has this name",
                        )
                        .with_category(Category::UnknownName);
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

    /// Dimensions of a sum: a pure number adopts the other side's (`l + 0.1`), and so does a
    /// parameter without a unit.
    pub(super) fn unify(&self, a: Option<Dim>, b: Option<Dim>) -> Result<Option<Dim>, ()> {
        match (a, b) {
            (None, d) | (d, None) => Ok(d),
            (Some(x), Some(y)) if x == y => Ok(Some(x)),
            (Some(x), Some(y)) if x.is_none() => Ok(Some(y)),
            (Some(x), Some(y)) if y.is_none() => Ok(Some(x)),
            _ => Err(()),
        }
    }

    pub(super) fn binary(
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
            // A plain number times a signal in an input law is a gain in SI units: its
            // dimension is whatever makes the term a torque (`6 * speed`), as a parameter
            // without a unit would be. A gain with a unit is checked.
            BinOp::Mul | BinOp::Div if scope.signals && self.is_gain(a, b, op) => Val {
                v: None,
                ty: Ty::Num(None),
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

    pub(super) fn call(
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
        let Some(def) = functions::lookup(&f.name) else {
            let mut d = Diagnostic::error(
                f.span,
                format!("unknown function `{}`", f.name),
                "not a function of the language",
            )
            .with_help(format!(
                "the functions are {}",
                FUNCTIONS
                    .iter()
                    .map(|f| f.name)
                    .collect::<Vec<_>>()
                    .join(" ")
            ));
            if let Some(h) = did_you_mean(&f.name, FUNCTIONS.iter().map(|f| f.name)) {
                d = d.with_help(h);
            }
            self.diags.push(d);
            return bad;
        };
        let arity = def.arity;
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
        let dim = match def.dim {
            DimRule::Common => match self.unify(dims[0], dims[1]) {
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
            DimRule::Same => dims[0],
            DimRule::Pure => Some(Dim::NONE),
            DimRule::Root => {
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
            DimRule::Dimensionless => {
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
        let y = vals.get(1).and_then(|v| v.v).unwrap_or(f64::NAN);
        let v = x.map(|x| (def.eval)(x, y));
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
    pub(super) fn unit(&mut self, u: &ast::Unit) -> (Option<f64>, Option<Dim>) {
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
                    self.diags.push(units_error(name));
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

    /// Whether an expression reads a parameter that already failed (its error is reported).
    pub(super) fn poisoned(&self, e: &ast::Expr) -> bool {
        let mut names = Vec::new();
        collect_names(e, &mut names);
        names.iter().any(|id| {
            self.param_index
                .get(&id.name)
                .is_some_and(|&i| self.failed.get(i).copied().unwrap_or(true))
        })
    }

    /// A field value: evaluate it, check its dimension against the field's.
    pub(super) fn quantity(
        &mut self,
        e: &ast::Expr,
        field: &str,
        want: Dim,
        scope: Scope,
    ) -> Option<Quantity> {
        if self.poisoned(e) {
            return None;
        }
        let before = self.error_count();
        let v = self.eval(e, scope, true);
        if self.error_count() > before {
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
                let msg = format!("`{field}` must have dimension {want}, found {d}");
                // A field given one parameter: what is wrong is its definition (`param EI =
                // 77 [kg]`), the use only shows where it matters.
                let def = match &e.kind {
                    ExprKind::Name(id) => self
                        .param_index
                        .get(&id.name)
                        .and_then(|&i| self.param_value_spans.get(i))
                        .map(|&s| (id, s)),
                    _ => None,
                };
                let d = match def {
                    Some((id, at)) => Diagnostic::error(
                        at,
                        msg,
                        format!("`{}` is defined with dimension {d} here", id.name),
                    )
                    .with_related(e.span, format!("used here, where {want} is expected")),
                    None => Diagnostic::error(e.span, msg, format!("expected {want}")),
                };
                self.diags.push(d);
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

    pub(super) fn positive(&mut self, q: &Quantity, what: &str) -> bool {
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

    pub(super) fn nonneg(&mut self, q: &Quantity, what: &str) -> bool {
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
    pub(super) fn count(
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

impl Checker {
    /// `a * b` or `a / b` in an input law where one side is a plain number (no unit) and the
    /// other reads a signal (a divisor must be the number: `speed / 6`).
    pub(super) fn is_gain(&self, a: &ast::Expr, b: &ast::Expr, op: BinOp) -> bool {
        let reads_signal = |e: &ast::Expr| {
            let mut names = Vec::new();
            collect_names(e, &mut names);
            names
                .iter()
                .any(|id| self.law_signals.contains_key(&id.name))
        };
        (plain_number(b) && reads_signal(a))
            || (op == BinOp::Mul && plain_number(a) && reads_signal(b))
    }
}

/// A number written without a unit: `6`, `-0.5`, `2 * 3`.
pub(super) fn plain_number(e: &ast::Expr) -> bool {
    match &e.kind {
        ExprKind::Num(_) => true,
        ExprKind::Name(id) => id.name == "pi",
        ExprKind::Unary(UnOp::Neg, a) => plain_number(a),
        ExprKind::Binary(BinOp::Mul | BinOp::Div | BinOp::Add | BinOp::Sub, a, b) => {
            plain_number(a) && plain_number(b)
        }
        _ => false,
    }
}

pub(super) fn mul_dims(a: Option<Dim>, b: Option<Dim>, div: bool) -> Option<Dim> {
    let (a, b) = (a?, b?);
    Some(if div { a.per(b) } else { a.times(b) })
}

/// The error for a unit name the language does not have: what to write instead where it is
/// a unit people use (`rpm`), else a close spelling or the list of units.
pub(crate) fn units_error(name: &Ident) -> Diagnostic {
    let d = Diagnostic::error(
        name.span,
        format!("unknown unit `{}`", name.name),
        "not a unit of the language",
    );
    if let Some((what, instead)) = units::not_a_unit(&name.name) {
        return Diagnostic {
            message: format!("`{}` ({what}) is not a unit of the language", name.name),
            ..d
        }
        .with_help(instead);
    }
    match did_you_mean(&name.name, units::UNITS.iter().map(|u| u.name)) {
        Some(h) => d.with_help(format!("{h} (the units are {})", units::unit_names())),
        None => d.with_help(format!("the units are {}", units::unit_names())),
    }
}
