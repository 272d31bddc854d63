//! Check stage, blocks: links, actuators, payloads and their fields.

use super::*;

/// Fields of a block by name, with unknown and duplicate fields reported.
pub(super) fn fields_by_name<'f>(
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
    pub(super) fn expr_field(
        &mut self,
        f: Option<&&Field>,
        name: &str,
        want: Dim,
    ) -> Option<Quantity> {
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

    pub(super) fn require(
        &mut self,
        q: Option<&&Field>,
        name: &str,
        block_span: Span,
        block: &str,
    ) {
        if q.is_none() {
            self.err(
                Span::new(block_span.start, block_span.start),
                format!("{block} has no `{name}`"),
                format!("`{name}` is required"),
            );
        }
    }

    pub(super) fn link(&mut self, id: &Ident, fields: &[Field], span: Span) -> Option<Link> {
        let what = format!("link `{}`", id.name);
        let f = fields_by_name(self, fields, LINK_FIELDS, &what);
        let errors = self.error_count();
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
        if self.error_count() > errors {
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
}

impl Checker {
    pub(super) fn actuator(
        &mut self,
        id: &Ident,
        fields: &[Field],
        span: Span,
    ) -> Option<Actuator> {
        let what = format!("actuator `{}`", id.name);
        let f = fields_by_name(self, fields, ACTUATOR_FIELDS, &what);
        let errors = self.error_count();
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
        if self.error_count() > errors {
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

    pub(super) fn payload(&mut self, id: &Ident, fields: &[Field], span: Span) -> Option<Payload> {
        let what = format!("payload `{}`", id.name);
        let f = fields_by_name(self, fields, PAYLOAD_FIELDS, &what);
        let errors = self.error_count();
        self.require(f.get("mass"), "mass", id.span, &what);
        let mass = self.expr_field(f.get("mass"), "mass", Dim::MASS);
        let inertia = self.expr_field(f.get("inertia"), "inertia", Dim::INERTIA);
        if let Some(q) = &mass {
            self.nonneg(q, "payload mass");
        }
        if let Some(q) = &inertia {
            self.nonneg(q, "payload inertia");
        }
        if self.error_count() > errors {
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
