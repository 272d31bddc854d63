//! Check stage, signals: output paths (`motor.angle.rate`, `blade.joint(2).deflection`),
//! inputs and outputs.

use super::*;

impl Checker {
    /// Resolve a signal path: `motor.angle`, `blade.tip.position`, `blade.joint(2).deflection`,
    /// each with an optional `.rate`.
    pub(super) fn signal(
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
        // The path's shape is checked from the block's kind alone, so that a link or
        // actuator that failed its own checks does not hide a wrong path into it.
        let ai = actuators
            .iter()
            .position(|a| a.as_ref().is_some_and(|a| a.name == head.name));
        let li = links
            .iter()
            .position(|l| l.as_ref().is_some_and(|l| l.name == head.name));
        let failed_actuator = self.declared_actuators.contains(&head.name);
        let failed_link = self.declared_links.contains(&head.name);
        if ai.is_some() || (li.is_none() && failed_actuator) {
            match names.as_slice() {
                ["angle"] | ["output_torque"] => {}
                ["torque"] => {
                    self.err(
                        p.span,
                        format!("`{p}` is an input, not an output"),
                        "expected `.angle` or `.output_torque`",
                    );
                    return None;
                }
                _ => {
                    bad(
                        self,
                        "actuator",
                        "expected ACTUATOR.angle or ACTUATOR.output_torque (with .rate for the rate)",
                    );
                    return None;
                }
            }
            // A failed actuator: its own error is already reported.
            let ai = ai?;
            let a = actuators[ai].as_ref()?;
            return match names.as_slice() {
                ["output_torque"] if a.stiffness.is_none() => {
                    self.err(
                        p.span,
                        format!("`{p}` needs internal elasticity"),
                        format!(
                            "actuator `{}` has no `stiffness`, so it has no reducer torque",
                            a.name
                        ),
                    );
                    None
                }
                ["output_torque"] => Some((Signal::OutputTorque(ai), rate)),
                _ => Some((Signal::ActuatorAngle(ai), rate)),
            };
        }
        if li.is_some() || failed_link {
            match names.as_slice() {
                ["tip", "position"] | ["tip", "slope"] | ["joint()", "deflection"] => {}
                _ => {
                    bad(
                        self,
                        "link",
                        "expected LINK.tip.position, LINK.tip.slope or LINK.joint(i).deflection (with .rate for the rate)",
                    );
                    return None;
                }
            }
            // A failed link: its own error is already reported.
            let li = li?;
            let l = links[li].as_ref()?;
            return match names.as_slice() {
                ["tip", "position"] => Some((Signal::TipPosition(li), rate)),
                ["tip", "slope"] => Some((Signal::TipSlope(li), rate)),
                _ => {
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
            };
        }
        if self.declared_inputs.contains(&head.name) {
            self.err(
                head.span,
                format!("`{}` is an input, not a link or actuator", head.name),
                "an output reads a link or an actuator: expected e.g. `motor.angle`",
            );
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
        )
        .with_category(Category::UnknownName);
        if let Some(h) = did_you_mean(&head.name, known) {
            d = d.with_help(h);
        }
        self.diags.push(d);
        None
    }

    pub(super) fn signals(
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
            if ["duration", "sample", "t", "pi", "initial"].contains(&id.name.as_str()) {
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
}
