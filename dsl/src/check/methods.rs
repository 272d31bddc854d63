//! Check stage, methods: the `discretize = …` of a link and its arguments (lumped layouts,
//! joint positions, ritz degree and shape functions).

use super::*;

impl Checker {
    // method = lumped(...) | modes(N) | ritz(degree = D) | ritz(shapes = [...]) | elements(N) | rigid
    pub(super) fn method(
        &mut self,
        m: &ast::Method,
        length: Option<&Quantity>,
    ) -> Option<Discretization> {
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
    pub(super) fn ritz_degree(&mut self, args: &[ast::MethodArg]) -> Option<Discretization> {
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

    pub(super) fn lumped(
        &mut self,
        m: &ast::Method,
        length: Option<&Quantity>,
    ) -> Option<Discretization> {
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
    pub(super) fn positions(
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
    pub(super) fn shapes(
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
            ..Scope::default()
        };
        let mut ok = true;
        for e in items {
            let before = self.error_count();
            let v = self.eval(e, scope, false);
            if self.error_count() > before {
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
}

pub(super) fn unreachable_pair() -> (usize, Layout, Vec<Quantity>) {
    // `joints = N` and `joints at` are refused as a duplicate before this point.
    (0, Layout::Explicit, Vec::new())
}
