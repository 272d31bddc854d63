//! Check stage, the chain: the serial order of actuators, links and payloads from the ground.

use super::*;

#[derive(Clone, Copy, PartialEq)]
enum Kind {
    Link,
    Actuator,
    Payload,
}

impl Checker {
    pub(super) fn chain(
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
                .with_help("e.g. `chain = ground, motor, blade, load`")
                .with_category(Category::MissingStatement),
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
        // By name, so that a long chain is not a quadratic search.
        let mut resolved: HashMap<&str, (Kind, usize)> = HashMap::new();
        for (i, p) in payloads.iter().enumerate() {
            if let Some(p) = p {
                resolved.insert(&p.name, (Kind::Payload, i));
            }
        }
        for (i, a) in actuators.iter().enumerate() {
            if let Some(a) = a {
                resolved.insert(&a.name, (Kind::Actuator, i));
            }
        }
        for (i, l) in links.iter().enumerate() {
            if let Some(l) = l {
                resolved.insert(&l.name, (Kind::Link, i));
            }
        }
        let lookup = |name: &str| resolved.get(name).copied();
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
        let declared_kind: HashMap<&str, Kind> =
            declared.iter().rev().map(|&(n, k, _)| (n, k)).collect();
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
                None => match declared_kind.get(id.name.as_str()) {
                    Some(&kind) => {
                        ok = false;
                        kind
                    }
                    None => {
                        let mut d = Diagnostic::error(
                            id.span,
                            format!("unknown name `{}` in the chain", id.name),
                            "no link, actuator or payload has this name",
                        )
                        .with_category(Category::UnknownName);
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
                self.diags.push(
                    Diagnostic::error(
                        *span,
                        format!("{what} `{name}` is not in the chain"),
                        "defined but never used",
                    )
                    .with_related(cspan, "the chain")
                    .with_category(Category::NotInChain),
                );
                ok = false;
            }
        }
        ok.then_some(items)
    }
}
