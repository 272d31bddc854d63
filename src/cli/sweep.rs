//! Rendering stage for `flexdyn sweep`: the text summary, the JSON, and the files of the SVG
//! root loci and mode curves ([`super::sweep_plot`]).

use flexdyn::Error as Failure;
use flexdyn::runtime::linear::C64;
use flexdyn::sweep::{Branch, Sweep};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::output::Outputs;
use super::summary::fmt_num;

fn pair(c: &C64) -> [f64; 2] {
    [c.re, c.im]
}

fn branch_json(b: &Branch) -> Vec<Option<[f64; 2]>> {
    b.iter().map(|z| z.as_ref().map(pair)).collect()
}

#[derive(Serialize)]
struct ModeJson {
    branches: [usize; 2],
    frequency: Vec<Option<f64>>,
    damping_ratio: Vec<Option<f64>>,
}

#[derive(Serialize)]
struct PairJson {
    input: String,
    output: String,
    nominal: Vec<[f64; 2]>,
    zeros: Vec<Vec<[f64; 2]>>,
    branches: Vec<Vec<Option<[f64; 2]>>>,
}

#[derive(Serialize)]
struct SweepJson<'a> {
    model: &'a str,
    method: &'a str,
    param: &'a str,
    unit: &'a str,
    nominal: f64,
    values: &'a [f64],
    poles: Vec<Vec<[f64; 2]>>,
    nominal_poles: Vec<[f64; 2]>,
    branches: Vec<Vec<Option<[f64; 2]>>>,
    modes: Vec<ModeJson>,
    zeros: Vec<PairJson>,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    skipped: &'a [flexdyn::sweep::Skipped],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    notes: &'a [String],
}

/// `sweep --json`: `param`, `values`, `poles` per value (the stable part of the schema), plus
/// the tracked branches (`null` where a branch has no point), the modes and every pair's zeros.
pub fn json(s: &Sweep) -> Result<String, Failure> {
    let j = SweepJson {
        model: &s.model,
        method: &s.method,
        param: &s.param,
        unit: &s.unit,
        nominal: s.nominal,
        values: &s.values,
        poles: s
            .poles
            .iter()
            .map(|p| p.iter().map(pair).collect())
            .collect(),
        nominal_poles: s.nominal_poles.iter().map(pair).collect(),
        branches: s.branches.iter().map(branch_json).collect(),
        modes: s
            .modes
            .iter()
            .map(|m| ModeJson {
                branches: m.branches,
                frequency: m.frequency.clone(),
                damping_ratio: m.damping_ratio.clone(),
            })
            .collect(),
        zeros: s
            .pairs
            .iter()
            .map(|p| PairJson {
                input: p.input.clone(),
                output: p.output.clone(),
                nominal: p.nominal.iter().map(pair).collect(),
                zeros: p
                    .zeros
                    .iter()
                    .map(|z| z.iter().map(pair).collect())
                    .collect(),
                branches: p.branches.iter().map(branch_json).collect(),
            })
            .collect(),
        skipped: &s.skipped,
        notes: &s.notes,
    };
    serde_json::to_string(&j)
        .map(|t| t + "\n")
        .map_err(|e| Failure::Numeric(e.to_string()))
}

fn unit(s: &Sweep) -> String {
    if s.unit.is_empty() {
        String::new()
    } else {
        format!(" [{}]", s.unit)
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), fmt_num)
}

fn z(c: Option<C64>) -> String {
    match c {
        None => "–".into(),
        Some(c) if c.im == 0.0 => fmt_num(c.re),
        Some(c) => format!(
            "{} {} {}i",
            fmt_num(c.re),
            if c.im < 0.0 { "-" } else { "+" },
            fmt_num(c.im.abs())
        ),
    }
}

/// The summary: each mode's frequency and damping ratio at the first, nominal-nearest and
/// last values, and each pair's zero branches from the first value to the last.
pub fn text(s: &Sweep) -> String {
    let mut o = String::new();
    let u = unit(s);
    let (first, last) = (0, s.values.len() - 1);
    let _ = writeln!(
        o,
        "model {} — method {}: {} values of {} from {} to {}{u} (nominal {})",
        s.model,
        s.method,
        s.values.len(),
        s.param,
        fmt_num(s.values[first]),
        fmt_num(s.values[last]),
        fmt_num(s.nominal)
    );
    let _ = writeln!(
        o,
        "\nmodes (natural frequency rad/s, damping ratio), {} = {} → {}",
        s.param,
        fmt_num(s.values[first]),
        fmt_num(s.values[last])
    );
    for (k, m) in s.modes.iter().enumerate() {
        let _ = writeln!(
            o,
            "  mode {}: ω {} → {}, ζ {} → {}",
            k + 1,
            opt(m.frequency[first]),
            opt(m.frequency[last]),
            opt(m.damping_ratio[first]),
            opt(m.damping_ratio[last])
        );
    }
    let paired: Vec<usize> = s.modes.iter().flat_map(|m| m.branches).collect();
    for (i, b) in s.branches.iter().enumerate() {
        if !paired.contains(&i) {
            let _ = writeln!(o, "  real pole: {} → {}", z(b[first]), z(b[last]));
        }
    }
    for p in &s.pairs {
        let _ = writeln!(o, "\n{} → {}: zeros, first → last value", p.input, p.output);
        for b in &p.branches {
            if b[first].is_some_and(|c| c.im < 0.0) {
                continue;
            }
            let _ = writeln!(o, "  {} → {}", z(b[first]), z(b[last]));
        }
    }
    for k in &s.skipped {
        let _ = writeln!(
            o,
            "\nskipped {} = {}: {}",
            s.param,
            fmt_num(k.value),
            k.reason
        );
    }
    for n in &s.notes {
        let _ = writeln!(o, "\nnote: {n}");
    }
    o
}

/// Every figure, rendered before any is written (a failure writes nothing): one root locus
/// per input/output pair and the mode curves, staged in `out`.
pub fn plots(out: &mut Outputs, dir: &Path, s: &Sweep, log: bool) -> Result<(), Failure> {
    for (k, p) in s.pairs.iter().enumerate() {
        let svg = super::sweep_plot::locus_svg(s, k).map_err(Failure::Numeric)?;
        out.stage_in(
            dir,
            &format!("root_locus_{}_{}_{}.svg", s.param, p.input, p.output),
            svg,
        );
    }
    let modes = super::sweep_plot::modes_svg(s, log).map_err(Failure::Numeric)?;
    out.stage_in(dir, &format!("modes_{}.svg", s.param), modes);
    Ok(())
}

/// A progress bar over the values on stderr, only when stderr is a terminal.
pub fn progress_bar(points: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(points as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("sweeping {bar:40} {pos}/{len} ({elapsed})")
    {
        bar.set_style(style);
    }
    Some(bar)
}

/// `flexdyn sweep`: parse the range, sweep, render.
pub fn command(model: &flexdyn::Model, a: &Args) -> Result<(), Failure> {
    use flexdyn::sweep::{self, Bound, Spec};
    let model = match a.method.as_deref() {
        None => model.clone(),
        Some(m) => {
            let m: flexdyn::Method = m.parse()?;
            if m.is_exact() {
                return Err(Failure::Usage(
                    "--method exact: the sweep needs a matrix model (lumped, modes, ritz, elements)"
                        .into(),
                ));
            }
            let applied = m.apply(model)?;
            for n in &applied.notes {
                super::output::note(n);
            }
            applied.model
        }
    };
    let spec = Spec {
        param: a.param.clone(),
        from: Bound::parse(&a.from, "--from", &model, &a.param)?,
        to: Bound::parse(&a.to, "--to", &model, &a.param)?,
        points: a.points.unwrap_or(sweep::DEFAULT_POINTS),
        log: a.log,
        skip_invalid: a.skip_invalid,
        at: a
            .at
            .as_deref()
            .map(|t| flexdyn::pose::Pose::parse(t, &model))
            .transpose()?,
    };
    let bar = if spec.points >= 200 {
        progress_bar(spec.points)
    } else {
        None
    };
    let s = sweep::sweep(&model, &spec, &|k| {
        if let Some(b) = &bar {
            b.set_position(k as u64);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = s?;
    for k in &s.skipped {
        super::output::note(&format!(
            "skipped {} = {}: {}",
            s.param,
            fmt_num(k.value),
            k.reason
        ));
    }
    // Everything is rendered before anything is written.
    let out = if a.json { json(&s)? } else { text(&s) };
    let mut files = Outputs::new();
    if let Some(dir) = &a.plot {
        plots(&mut files, dir, &s, a.log)?;
    }
    files.commit()?;
    super::output::stdout(&out)
}

/// The arguments of `flexdyn sweep`.
#[derive(Debug)]
pub struct Args {
    pub param: String,
    pub from: String,
    pub to: String,
    pub points: Option<usize>,
    pub log: bool,
    pub method: Option<String>,
    pub json: bool,
    pub plot: Option<PathBuf>,
    pub skip_invalid: bool,
    pub at: Option<String>,
}
