//! Check stage, experiments: duration, sampling, initial values and the input laws (with
//! the outputs and inputs they read, and algebraic loops among them).

use super::*;

impl Checker {
    /// The names an input law may read: every output and input declared (with no dimension
    /// where it failed its checks, so that its use is not reported again).
    pub(super) fn law_signals(
        &mut self,
        stmts: &[ast::Statement],
        inputs: &Option<Vec<Input>>,
        outputs: &Option<Vec<Output>>,
    ) {
        let mut table = HashMap::new();
        for s in stmts {
            let (id, is_input) = match &s.kind {
                StmtKind::Input(id, _) => (id, true),
                StmtKind::Output(id, _) => (id, false),
                _ => continue,
            };
            if table.contains_key(&id.name) {
                continue;
            }
            let sig = if is_input {
                let input = inputs.iter().flatten().position(|i| i.name == id.name);
                LawSignal {
                    dim: Some(Dim::TORQUE),
                    input,
                    feedthrough: false,
                    span: id.span,
                }
            } else {
                let out = outputs.iter().flatten().find(|o| o.name == id.name);
                LawSignal {
                    dim: out.map(Output::dim),
                    input: None,
                    feedthrough: out.is_some_and(Output::feedthrough),
                    span: id.span,
                }
            };
            table.insert(id.name.clone(), sig);
        }
        self.law_signals = table;
    }

    /// An algebraic loop among an experiment's input laws: an input that reads itself through
    /// other inputs, or through outputs with direct feedthrough. `laws[i]` is input `i`'s.
    pub(super) fn algebraic_loops(&mut self, inputs: &[Input], laws: &[ast::Expr]) {
        let n = inputs.len();
        let mut deps = vec![Vec::new(); n];
        for (i, e) in laws.iter().enumerate() {
            let mut names = Vec::new();
            collect_names(e, &mut names);
            for id in names {
                let Some(sig) = self.law_signals.get(&id.name) else {
                    continue;
                };
                let reads: Vec<usize> = match sig.input {
                    Some(j) => vec![j],
                    None if sig.feedthrough => (0..n).collect(),
                    None => Vec::new(),
                };
                for j in reads {
                    if !deps[i].contains(&j) {
                        deps[i].push(j);
                    }
                }
            }
        }
        for cyc in crate::graph::cycles(&deps) {
            let path: Vec<&str> = cyc
                .iter()
                .chain(cyc.first())
                .map(|&k| inputs[k].name.as_str())
                .collect();
            let first = cyc[0];
            let mut d = Diagnostic::error(
                laws[first].span,
                format!(
                    "algebraic loop: input `{}` depends on itself without dynamics in between: {}",
                    inputs[first].name,
                    path.join(" → ")
                ),
                "this input is part of the loop",
            );
            for &k in &cyc[1..] {
                d = d.with_related(laws[k].span, "in the loop");
            }
            self.diags.push(d.with_help(
                "an input may read the outputs (states of the model) and inputs that do not read it back",
            ));
        }
    }

    pub(super) fn experiments(
        &mut self,
        stmts: &[ast::Statement],
        inputs: &Option<Vec<Input>>,
        outputs: &Option<Vec<Output>>,
        links: &[Option<Link>],
        actuators: &[Option<Actuator>],
    ) -> Option<Vec<Experiment>> {
        self.law_signals(stmts, inputs, outputs);
        let mut out = Vec::new();
        let mut ok = true;
        let mut names: HashMap<String, Span> = HashMap::new();
        let time = Scope {
            time: true,
            signals: true,
            ..Scope::default()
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
            let declared = self.declared_inputs.clone();
            let input_names: Vec<&str> = match inputs {
                Some(v) => v.iter().map(|i| i.name.as_str()).collect(),
                // The inputs failed their checks: accept any declared input, check nothing more.
                None => declared.iter().map(String::as_str).collect(),
            };
            for item in items {
                match item {
                    ExpItem::Field(f) => {
                        let n = f.name.name.as_str();
                        if n != "duration" && n != "sample" && !input_names.contains(&n) {
                            let mut allowed = vec!["duration", "sample"];
                            allowed.extend(input_names.iter());
                            let inputs_text = match input_names.as_slice() {
                                [] => "`duration`, `sample` or `initial PATH = …` (the model declares no `input`)".to_string(),
                                names => format!(
                                    "`duration`, `sample`, `initial PATH = …` or an input name: {}",
                                    names
                                        .iter()
                                        .map(|n| format!("`{n}`"))
                                        .collect::<Vec<_>>()
                                        .join(", ")
                                ),
                            };
                            let mut d = Diagnostic::error(
                                f.name.span,
                                format!("unknown field `{n}` in experiment `{}`", id.name),
                                format!("expected an experiment field: {inputs_text}"),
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
            if let Some(inputs) = inputs
                && exprs.len() == inputs.len()
            {
                self.algebraic_loops(inputs, &exprs);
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
