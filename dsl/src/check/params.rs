//! Check stage, parameters: resolved in any order, cycles reported with their path.

use super::*;

/// Most members of a parameter cycle named in its error (and pointed at); a longer cycle
/// is shown by its first members and its last, and counted.
const MAX_CYCLE_SHOWN: usize = 8;

impl Checker {
    pub(super) fn params(&mut self, stmts: &[ast::Statement]) -> Option<Vec<Param>> {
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
        let mut in_cycle = vec![false; n];
        let cycles = crate::graph::cycles(&deps);
        for cyc in &cycles {
            // A long cycle is named by its ends and counted: the message stays one line.
            let name = |k: usize| defs[k].0.name.as_str();
            let path = if cyc.len() <= MAX_CYCLE_SHOWN {
                let mut p: Vec<&str> = cyc.iter().map(|&k| name(k)).collect();
                p.push(name(cyc[0]));
                p.join(" → ")
            } else {
                let head: Vec<&str> = cyc[..MAX_CYCLE_SHOWN - 1]
                    .iter()
                    .map(|&k| name(k))
                    .collect();
                format!(
                    "{} → … → {} → {} ({} parameters)",
                    head.join(" → "),
                    name(cyc[cyc.len() - 1]),
                    name(cyc[0]),
                    cyc.len()
                )
            };
            let first = cyc[0];
            let mut d = Diagnostic::error(
                defs[first].0.span,
                format!("parameters depend on each other in a cycle: {path}"),
                "this parameter is part of a cycle",
            );
            for &k in cyc[1..].iter().take(MAX_CYCLE_SHOWN - 1) {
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
        self.param_spans = defs.iter().map(|(id, _)| id.span).collect();
        self.param_value_spans = defs.iter().map(|(_, e)| e.span).collect();
        // Evaluate in dependency order.
        let order = crate::graph::order(&deps);
        let errors_before = self.error_count();
        for &i in &order {
            if in_cycle[i] || deps[i].iter().any(|&j| self.failed[j]) {
                self.failed[i] = true;
                continue;
            }
            let (id, e) = defs[i];
            let before = self.error_count();
            let val = self.eval(e, Scope::default(), true);
            match (val.ty, val.v) {
                (Ty::Num(d), Some(v)) if self.error_count() == before => {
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
        if self.error_count() > errors_before || !cycles.is_empty() {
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

pub(super) fn collect_names<'a>(e: &'a ast::Expr, out: &mut Vec<&'a Ident>) {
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
