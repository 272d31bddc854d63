//! Rendering stage for `flexdyn check`: a readable summary of a resolved model.

use flexdyn_dsl::model::*;
use std::fmt::Write as _;

/// Parameters with SI values and units, links with method and degrees of freedom, the
/// chain, inputs, outputs and experiments.
pub fn summary(m: &Model, file: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {} ({file}): {} degrees of freedom",
        m.name,
        m.dof()
    );
    if !m.params.is_empty() {
        let _ = writeln!(s, "\nparameters (SI)");
        let w = m.params.iter().map(|p| p.name.len()).max().unwrap_or(0);
        for p in &m.params {
            let unit = match (written_unit(&p.expr), p.dim) {
                (Some((text, true)), _) => format!(" {text}"),
                (Some((text, false)), Some(d)) => format!(" {d}   (written in {text})"),
                (_, Some(d)) => format!(" {d}"),
                (_, None) => String::new(),
            };
            let _ = writeln!(s, "  {:<w$} = {}{unit}", p.name, fmt_num(p.value));
        }
    }
    let _ = writeln!(s, "\nchain");
    let mut line = vec!["ground".to_string()];
    for item in &m.chain {
        line.push(match *item {
            ChainItem::Actuator(i) => m.actuators[i].name.clone(),
            ChainItem::Link(i) => m.links[i].name.clone(),
            ChainItem::Payload(i) => m.payloads[i].name.clone(),
        });
    }
    let _ = writeln!(s, "  {}", line.join(" → "));
    for item in &m.chain {
        match *item {
            ChainItem::Actuator(i) => {
                let a = &m.actuators[i];
                let mut parts = vec![format!("inertia {} kg*m^2", fmt_num(a.inertia.value))];
                let opt = |q: &Option<Quantity>, unit: &str| {
                    q.as_ref().map(|q| format!("{} {unit}", fmt_num(q.value)))
                };
                for (q, name, unit) in [
                    (&a.viscous, "viscous", "N*m*s/rad"),
                    (&a.coulomb, "coulomb", "N*m"),
                    (&a.gear, "gear", ""),
                    (&a.stiffness, "stiffness", "N*m/rad"),
                    (&a.mass, "mass", "kg"),
                ] {
                    if let Some(v) = opt(q, unit) {
                        parts.push(format!("{name} {}", v.trim_end()));
                    }
                }
                let extra = if a.has_rotor_coordinate() {
                    ", 1 dof (rotor angle)"
                } else {
                    ""
                };
                let _ = writeln!(s, "  actuator {}: {}{extra}", a.name, parts.join(", "));
            }
            ChainItem::Link(i) => {
                let l = &m.links[i];
                let mut parts = vec![
                    format!("length {} m", fmt_num(l.length.value)),
                    format!("mass {} kg", fmt_num(l.total_mass())),
                ];
                if let Some(ei) = &l.ei {
                    parts.push(format!("EI {} N*m^2", fmt_num(ei.value)));
                }
                let _ = writeln!(
                    s,
                    "  link {}: {}; {}, {} dof",
                    l.name,
                    parts.join(", "),
                    method_text(&l.method),
                    l.method.dof()
                );
                if let Some(c) = &l.joint_damping {
                    let _ = writeln!(s, "    joint damping {} N*m*s/rad", fmt_num(c.value));
                }
                if !l.modal_damping.is_empty() {
                    let z: Vec<String> = l.modal_damping.iter().map(|q| fmt_num(q.value)).collect();
                    let _ = writeln!(s, "    modal damping ratios [{}]", z.join(", "));
                }
            }
            ChainItem::Payload(i) => {
                let p = &m.payloads[i];
                let inertia = p.inertia.as_ref().map_or(String::new(), |q| {
                    format!(", inertia {} kg*m^2", fmt_num(q.value))
                });
                let _ = writeln!(
                    s,
                    "  payload {}: mass {} kg{inertia}",
                    p.name,
                    fmt_num(p.mass.value)
                );
            }
        }
    }
    if let Some(g) = &m.gravity {
        let _ = writeln!(s, "\ngravity {} m/s^2 along -y", fmt_num(g.value));
    }
    let _ = writeln!(s, "\ninputs");
    if m.inputs.is_empty() {
        let _ = writeln!(s, "  (none)");
    }
    for i in &m.inputs {
        let _ = writeln!(s, "  {} = {}.torque", i.name, m.actuators[i.actuator].name);
    }
    let _ = writeln!(s, "\noutputs");
    if m.outputs.is_empty() {
        let _ = writeln!(s, "  (none)");
    }
    for o in &m.outputs {
        let _ = writeln!(s, "  {} = {}", o.name, o.path);
    }
    if !m.experiments.is_empty() {
        let _ = writeln!(s, "\nexperiments");
        for e in &m.experiments {
            let _ = writeln!(
                s,
                "  {}: {} s sampled every {} s ({} samples), {} input expression{}{}",
                e.name,
                fmt_num(e.duration.value),
                fmt_num(e.sample.value),
                e.samples(),
                e.inputs.len(),
                if e.inputs.len() == 1 { "" } else { "s" },
                if e.initial.is_empty() {
                    String::new()
                } else {
                    format!(", {} initial value(s)", e.initial.len())
                }
            );
        }
    }
    s
}

/// The unit a parameter was written with, and whether it is already SI (factor 1).
fn written_unit(e: &flexdyn_dsl::ast::Expr) -> Option<(String, bool)> {
    use flexdyn_dsl::ast::ExprKind;
    let ExprKind::WithUnit(_, u) = &e.kind else {
        return None;
    };
    let mut text = String::new();
    let mut si = true;
    for (i, t) in u.terms.iter().enumerate() {
        let name = t.name.as_ref().map_or("1", |n| n.name.as_str());
        if let Some(def) = flexdyn_dsl::units::lookup(name) {
            si &= def.factor == flexdyn_dsl::units::Factor::ONE;
        }
        if i > 0 {
            text.push(if t.exp < 0 { '/' } else { '*' });
        } else if t.exp < 0 {
            text.push_str("1/");
        }
        text.push_str(name);
        if t.exp.abs() != 1 {
            text.push_str(&format!("^{}", t.exp.abs()));
        }
    }
    Some((text, si))
}

fn method_text(d: &Discretization) -> String {
    match d {
        Discretization::Rigid => "rigid".into(),
        Discretization::Lumped {
            joints,
            layout,
            stiffness,
            rotary_inertia,
            ..
        } => {
            let layout = match layout {
                Layout::Midpoints => "midpoints",
                Layout::Uniform => "uniform",
                Layout::Explicit => "explicit positions",
            };
            let k = match stiffness {
                StiffnessRule::Seed => "seed",
                StiffnessRule::Local => "local",
            };
            let ri = if *rotary_inertia {
                ", with part rotary inertia"
            } else {
                ""
            };
            format!(
                "lumped, {joints} joint{} ({layout} layout, {k} stiffness{ri})",
                if *joints == 1 { "" } else { "s" }
            )
        }
        Discretization::Modes(n) => format!("assumed modes, {n} flexible"),
        Discretization::RitzDegree {
            degree,
            moment_free_tip,
        } => format!(
            "Rayleigh–Ritz, polynomial degree {degree}{}",
            if *moment_free_tip {
                " with w''(l) = 0 (moment-free tip)"
            } else {
                ""
            }
        ),
        Discretization::RitzShapes(s) => format!("Rayleigh–Ritz, {} user shapes", s.len()),
        Discretization::Elements(n) => format!("{n} cubic beam elements"),
    }
}

/// Numbers as an engineer writes them: up to 6 significant digits, no trailing zeros.
pub fn fmt_num(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-4..1e7).contains(&a) {
        let digits = (6 - 1 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((m, e)) if m.contains('.') => {
                format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.'))
            }
            _ => s,
        }
    }
}
