//! Identification glue: measured data (CSV) and a checked model in, the runtime's damping
//! fit ([`flexdyn_runtime::fit`]) run on the model's linearisation, and the fitted ratios
//! written back into a copy of the model file (edited by byte spans of its syntax tree, so
//! its layout and comments stay).
//!
//! What is fitted, per method:
//! * `modes`, `ritz`, `elements`: the link's `modal_damping` ratios, on top of the rotor's
//!   viscous friction (the model's damping without its modal damping).
//! * `lumped`: modal ratios on top of the rotor's friction (the model without its
//!   `joint_damping`), then the one `joint_damping` value c whose model's poles best match
//!   the fitted model's in relative damping ratio (started from the first-order modal ratios
//!   ζₖ ≈ c·φₖᵀSφₖ/(2ωₖ), S the joints' damping pattern, φₖ mass-normalised); how close it
//!   comes is reported per mode.

#![allow(non_snake_case)]

use crate::pipeline::{self, Failure, NumericModel};
use flexdyn_dsl::ast::{self, StmtKind};
use flexdyn_dsl::model::{Discretization, Model, Quantity};
use flexdyn_runtime::fit::{self, Fit, FitError, FitModel, FitOptions, FrequencyData, TimeData};
use flexdyn_runtime::linear::{Analysis, SecondOrder};
use nalgebra::{Complex, DMatrix};
use serde::Serialize;

/// Rows a data file may have.
pub const MAX_ROWS: usize = 1_000_000;
/// Rows a data file must have at least.
pub const MIN_ROWS: usize = 8;
/// Errors listed from one data file before the rest are only counted.
const MAX_LISTED: usize = 20;
/// Relative tolerance on the uniformity of a time record's sampling.
const SAMPLING_TOL: f64 = 1e-6;

/// Measured data: a frequency response or a time record.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// A frequency response, `omega,re,im`.
    Frequency(FrequencyData),
    /// A time record, `t` and the pair's input and output columns.
    Time(TimeData),
}

/// The input/output pair a fit is about, by index into the model's lists.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pair {
    /// Index into the model's inputs.
    pub input: usize,
    /// Index into the model's outputs.
    pub output: usize,
}

/// `--pair INPUT:OUTPUT`, names as in the model; `None` is the first input and output.
pub fn parse_pair(model: &Model, s: Option<&str>) -> Result<Pair, String> {
    if model.inputs.is_empty() || model.outputs.is_empty() {
        return Err("a fit needs a model with at least one `input` and one `output`".into());
    }
    let Some(s) = s else {
        return Ok(Pair {
            input: 0,
            output: 0,
        });
    };
    let (i, o) = s
        .split_once(':')
        .ok_or_else(|| format!("--pair `{s}`: expected INPUT:OUTPUT"))?;
    let names = |v: Vec<&str>| v.join(", ");
    let input = model
        .inputs
        .iter()
        .position(|x| x.name == i.trim())
        .ok_or_else(|| {
            format!(
                "--pair `{s}`: no input `{i}` (inputs: {})",
                names(model.inputs.iter().map(|x| x.name.as_str()).collect())
            )
        })?;
    let output = model
        .outputs
        .iter()
        .position(|x| x.name == o.trim())
        .ok_or_else(|| {
            format!(
                "--pair `{s}`: no output `{o}` (outputs: {})",
                names(model.outputs.iter().map(|x| x.name.as_str()).collect())
            )
        })?;
    Ok(Pair { input, output })
}

/// Read a data file (module docs; the formats of `flex-language.md`): a header line, then
/// comma-separated numbers; blank lines and lines starting with `#` are skipped. Every
/// error is `name:line:column: what`, all of them at once (the first 20, then a count).
pub fn read_data(name: &str, text: &str, model: &Model, pair: Pair) -> Result<Data, String> {
    let mut errors: Vec<String> = Vec::new();
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((hline, header)) = lines.next() else {
        return Err(format!(
            "{name}: the file is empty (expected a header line)"
        ));
    };
    let cols: Vec<String> = header.split(',').map(|c| c.trim().to_string()).collect();
    let find = |n: &str| cols.iter().position(|c| c == n);
    let input = &model.inputs[pair.input].name;
    let output = &model.outputs[pair.output].name;
    let (wanted, time): (Vec<&str>, bool) = if find("omega").is_some() {
        (vec!["omega", "re", "im"], false)
    } else if find("t").is_some() {
        (vec!["t", input.as_str(), output.as_str()], true)
    } else {
        return Err(format!(
            "{name}:{hline}:1: the header names neither `omega` (a frequency response: omega,re,im) \
             nor `t` (a time record: t,{input},{output}); found `{header}`"
        ));
    };
    let idx: Vec<Option<usize>> = wanted.iter().map(|w| find(w)).collect();
    let missing: Vec<&str> = wanted
        .iter()
        .zip(&idx)
        .filter(|(_, i)| i.is_none())
        .map(|(w, _)| *w)
        .collect();
    if !missing.is_empty() {
        return Err(format!(
            "{name}:{hline}:1: missing column{} {} (the header has {})",
            if missing.len() > 1 { "s" } else { "" },
            missing
                .iter()
                .map(|m| format!("`{m}`"))
                .collect::<Vec<_>>()
                .join(", "),
            cols.iter()
                .map(|m| format!("`{m}`"))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    let idx: Vec<usize> = idx.into_iter().flatten().collect();
    let mut rows: Vec<(usize, [f64; 3])> = Vec::new();
    let mut count = 0usize;
    let mut push = |errors: &mut Vec<String>, e: String| {
        count += 1;
        if errors.len() < MAX_LISTED {
            errors.push(e);
        }
    };
    for (line, text) in lines {
        if rows.len() >= MAX_ROWS {
            push(
                &mut errors,
                format!("{name}:{line}:1: more than {MAX_ROWS} data rows"),
            );
            break;
        }
        // Byte offsets of the fields, for their columns.
        let mut fields: Vec<(usize, &str)> = Vec::new();
        let mut start = 0;
        for part in text.split(',') {
            fields.push((start, part));
            start += part.len() + 1;
        }
        if fields.len() != cols.len() {
            push(
                &mut errors,
                format!(
                    "{name}:{line}:1: {} fields where the header has {}",
                    fields.len(),
                    cols.len()
                ),
            );
            continue;
        }
        let mut v = [0.0; 3];
        let mut ok = true;
        for (slot, &c) in idx.iter().enumerate() {
            let (off, raw) = fields[c];
            let lead = raw.len() - raw.trim_start().len();
            let col = text[..off + lead].chars().count() + 1;
            let s = raw.trim();
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => v[slot] = x,
                Ok(_) => {
                    ok = false;
                    push(
                        &mut errors,
                        format!(
                            "{name}:{line}:{col}: `{s}` in column `{}` is not a finite number",
                            wanted[slot]
                        ),
                    );
                }
                Err(_) => {
                    ok = false;
                    push(
                        &mut errors,
                        format!(
                            "{name}:{line}:{col}: `{s}` in column `{}` is not a number",
                            wanted[slot]
                        ),
                    );
                }
            }
        }
        if !ok {
            continue;
        }
        let col0 = {
            let (off, raw) = fields[idx[0]];
            text[..off + (raw.len() - raw.trim_start().len())]
                .chars()
                .count()
                + 1
        };
        if !time && v[0] <= 0.0 {
            push(
                &mut errors,
                format!(
                    "{name}:{line}:{col0}: omega = {} : frequencies must be positive (rad/s)",
                    v[0]
                ),
            );
        }
        if let Some((_, prev)) = rows.last()
            && v[0] <= prev[0]
        {
            push(
                &mut errors,
                format!(
                    "{name}:{line}:{col0}: `{}` = {} does not increase (the row before has {})",
                    wanted[0], v[0], prev[0]
                ),
            );
        } else if time && rows.len() >= 2 {
            let dt = rows[1].1[0] - rows[0].1[0];
            let step = v[0] - rows[rows.len() - 1].1[0];
            if (step - dt).abs() > SAMPLING_TOL * dt {
                push(
                    &mut errors,
                    format!(
                        "{name}:{line}:{col0}: time step {step} differs from the first, {dt}: a time \
                         record must be uniformly sampled"
                    ),
                );
            }
        }
        rows.push((line, v));
    }
    if errors.is_empty() && rows.len() < MIN_ROWS {
        errors.push(format!(
            "{name}: {} data row{}; at least {MIN_ROWS} are needed",
            rows.len(),
            if rows.len() == 1 { "" } else { "s" }
        ));
    }
    if !errors.is_empty() {
        if count > errors.len() {
            errors.push(format!("… and {} more", count - errors.len()));
        }
        return Err(errors.join("\n"));
    }
    Ok(if time {
        Data::Time(TimeData {
            dt: rows[1].1[0] - rows[0].1[0],
            u: rows.iter().map(|r| r.1[1]).collect(),
            y: rows.iter().map(|r| r.1[2]).collect(),
        })
    } else {
        Data::Frequency(FrequencyData {
            omega: rows.iter().map(|r| r.1[0]).collect(),
            h: rows.iter().map(|r| Complex::new(r.1[1], r.1[2])).collect(),
        })
    })
}

/// The family of what is written back: `modal_damping` or `joint_damping`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// `modal_damping = [ζ…]` (modes, ritz, elements).
    ModalDamping,
    /// One `joint_damping` for every fictitious joint (lumped).
    JointDamping,
}

fn is_lumped(m: &Model) -> bool {
    m.links
        .iter()
        .any(|l| matches!(l.method, Discretization::Lumped { .. }))
}

fn is_continuous(m: &Model) -> bool {
    m.links.iter().any(|l| {
        !matches!(
            l.method,
            Discretization::Lumped { .. } | Discretization::Rigid
        )
    })
}

/// The model of a fit: the pair's matrices without modal (or joint) damping, the prior
/// ratios, and what the ratios become in the file.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// What the fitted ratios become in the file.
    pub kind: Kind,
    /// The pair's matrices the fit works on (without the damping it fits).
    pub fit_model: FitModel,
    /// The linearised model without modal/joint damping (all pairs).
    pub base: NumericModel,
    /// Lumped: the damping pattern S of unit joint damping on every flexible link.
    pub joint_pattern: Option<DMatrix<f64>>,
    /// The file's ratios (continuous) or the modal ratios of its joint damping (lumped).
    pub prior: Vec<f64>,
}

fn unit_quantity() -> Quantity {
    let expr = ast::Expr {
        kind: ast::ExprKind::Num("1".into()),
        span: ast::Span::default(),
    };
    Quantity {
        value: 1.0,
        expr,
        span: ast::Span::default(),
    }
}

/// Build the [`Prepared`] model of a fit (module docs).
pub fn prepare(model: &Model, pair: Pair) -> Result<Prepared, Failure> {
    if is_lumped(model) && is_continuous(model) {
        return Err(Failure::Numeric(
            "a fit needs one kind of flexible link: lumped, or continuous".into(),
        ));
    }
    let mut bare = model.clone();
    for l in &mut bare.links {
        l.modal_damping.clear();
        l.joint_damping = None;
    }
    let base = pipeline::linear_model(&bare)?;
    let fm = |nm: &NumericModel| FitModel {
        M: nm.m.clone(),
        D: nm.d.clone(),
        K: nm.k.clone(),
        b: nm.b.column(pair.input).into_owned(),
        cq: nm.cq.row(pair.output).transpose(),
        cv: nm.cv.row(pair.output).transpose(),
    };
    let fit_model = fm(&base);
    if is_lumped(model) {
        let mut unit = model.clone();
        for l in &mut unit.links {
            if matches!(l.method, Discretization::Lumped { .. }) {
                l.joint_damping = Some(unit_quantity());
            }
        }
        let s = pipeline::linear_model(&unit)?.d - &base.d;
        let full = pipeline::linear_model(model)?;
        let prior = modal_ratios(&base.m, &base.k, &(&full.d - &base.d))?;
        Ok(Prepared {
            kind: Kind::JointDamping,
            fit_model,
            base,
            joint_pattern: Some(s),
            prior,
        })
    } else {
        let prior = model
            .links
            .iter()
            .find(|l| !l.modal_damping.is_empty())
            .map(|l| l.modal_damping.iter().map(|q| q.value).collect())
            .unwrap_or_default();
        Ok(Prepared {
            kind: Kind::ModalDamping,
            fit_model,
            base,
            joint_pattern: None,
            prior,
        })
    }
}

/// φₖᵀDφₖ/(2ωₖ) of every flexible mode (mass-normalised φ): the first-order modal ratios
/// of a damping matrix D.
fn modal_ratios(m: &DMatrix<f64>, k: &DMatrix<f64>, d: &DMatrix<f64>) -> Result<Vec<f64>, Failure> {
    let n = m.nrows();
    let sys = SecondOrder::new(
        m.clone(),
        DMatrix::zeros(n, n),
        k.clone(),
        DMatrix::zeros(n, 1),
        DMatrix::zeros(1, n),
        DMatrix::zeros(1, n),
    )?;
    let modal = flexdyn_runtime::linear::modal_analysis(&sys)?;
    Ok((modal.rigid_modes..n)
        .map(|i| {
            let phi = modal.shapes.column(i);
            phi.dot(&(d * phi)) / (2.0 * modal.frequencies[i])
        })
        .collect())
}

/// One mode of a pole list: natural frequency and damping ratio.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PoleMode {
    /// Natural frequency |λ|, rad/s.
    pub frequency: f64,
    /// Damping ratio −Re λ / |λ|.
    pub damping_ratio: f64,
}

/// The oscillatory modes of a damped model, ascending in frequency (as `analyze` reports).
fn pole_modes(nm: &NumericModel, d: &DMatrix<f64>) -> Result<Vec<PoleMode>, Failure> {
    let sys = SecondOrder::new(
        nm.m.clone(),
        d.clone(),
        nm.k.clone(),
        nm.b.clone(),
        nm.cq.clone(),
        nm.cv.clone(),
    )?;
    let an = Analysis::new(sys)?;
    let mut v: Vec<PoleMode> = an
        .modes()
        .iter()
        .filter(|m| m.oscillatory)
        .map(|m| PoleMode {
            frequency: m.natural_frequency,
            damping_ratio: m.damping_ratio.unwrap_or(0.0),
        })
        .collect();
    v.sort_by(|a, b| a.frequency.total_cmp(&b.frequency));
    Ok(v)
}

/// The pole mode nearest in frequency to `w`.
fn nearest(poles: &[PoleMode], w: f64) -> Option<PoleMode> {
    poles
        .iter()
        .min_by(|a, b| (a.frequency - w).abs().total_cmp(&(b.frequency - w).abs()))
        .copied()
}

/// The equivalent joint damping of a lumped fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointDamping {
    /// c (N·m·s/rad), the same on every fictitious joint of every flexible link.
    pub value: f64,
    /// Per fitted, identified mode: the damping ratio of the pole of the model with c,
    /// and its relative difference to the fitted model's.
    pub ratios: Vec<f64>,
    /// Relative difference of each pole ratio to the fitted model's.
    pub relative_differences: Vec<f64>,
    /// The largest of those, in absolute value.
    pub worst: f64,
}

/// A fit with what the file will say.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The model the fit was made on.
    pub prepared: Prepared,
    /// The fit itself (ratios, residual, uncertainties).
    pub fit: Fit,
    /// The ratio of every flexible mode of the fitted model, lowest first.
    pub ratios: Vec<f64>,
    /// The fitted model's pole nearest each flexible mode (what `analyze` reports).
    pub poles: Vec<Option<PoleMode>>,
    /// The equivalent joint damping, for a lumped link.
    pub joint: Option<JointDamping>,
    /// What the data were: `frequency response` or `time record`.
    pub data_kind: &'static str,
}

/// A fit error as a failure: bad data or arguments exit 2, numerical failures 1.
pub fn failure(e: FitError) -> Failure {
    match e {
        FitError::TooFewPoints { .. }
        | FitError::BadGrid(_)
        | FitError::NoModeInBand { .. }
        | FitError::NoFlexibleMode
        | FitError::NonFinite(_)
        | FitError::Dimension(_) => Failure::Io(format!("fit: {e}")),
        _ => Failure::Numeric(format!("fit: {e}")),
    }
}

/// Fit the prepared model to the data (module docs).
pub fn run(prepared: Prepared, data: &Data, refine: bool) -> Result<Outcome, Failure> {
    let opts = FitOptions {
        prior: prepared.prior.clone(),
        refine_frequencies: refine,
        ..FitOptions::default()
    };
    let (f, data_kind) = match data {
        Data::Frequency(d) => (
            fit::fit_frequency_response(&prepared.fit_model, d, &opts),
            "frequency response",
        ),
        Data::Time(d) => (
            fit::fit_time_record(&prepared.fit_model, d, &opts),
            "time record",
        ),
    };
    let f = f.map_err(failure)?;
    let ratios = f.ratios(&prepared.prior);
    let base = &prepared.base;
    let modal = |r: &[f64]| {
        flexdyn_runtime::modal::modal_damping(&base.m, &base.k, &base.d, r)
            .map_err(|e| Failure::Numeric(e.to_string()))
    };
    let d_fit = modal(&ratios)?;
    let poles = pole_modes(base, &d_fit)?;
    let near: Vec<Option<PoleMode>> = f
        .modes
        .iter()
        .map(|m| nearest(&poles, m.model_frequency))
        .collect();
    let joint = match &prepared.joint_pattern {
        Some(s) => Some(equivalent_joint_damping(base, s, &f, &near)?),
        None => None,
    };
    Ok(Outcome {
        prepared,
        fit: f,
        ratios,
        poles: near,
        joint,
        data_kind,
    })
}

/// c minimising Σₖ ((c sₖ − ζₖ)/ζₖ)² over the identified modes, sₖ = φₖᵀSφₖ/(2ωₖ):
/// c = Σ(sₖ/ζₖ) / Σ(sₖ/ζₖ)²; then corrected so that the poles of D₀ + cS match the fitted
/// model's poles (least squares in relative terms), and those differences reported.
fn equivalent_joint_damping(
    base: &NumericModel,
    s: &DMatrix<f64>,
    f: &Fit,
    fitted_poles: &[Option<PoleMode>],
) -> Result<JointDamping, Failure> {
    let sk = modal_ratios(&base.m, &base.k, s)?;
    let (mut num, mut den) = (0.0, 0.0);
    for m in f.modes.iter().filter(|m| m.identified) {
        let a = sk[m.index - 1] / m.ratio;
        num += a;
        den += a * a;
    }
    let mut value = if den > 0.0 { (num / den).max(0.0) } else { 0.0 };
    // The pole ratios of D₀ + cS against the fitted model's (relative differences).
    let mismatch = |c: f64| -> Result<(Vec<f64>, Vec<f64>), Failure> {
        let poles = pole_modes(base, &(&base.d + s * c))?;
        let (mut ratios, mut diffs) = (Vec::new(), Vec::new());
        for (m, fp) in f.modes.iter().zip(fitted_poles) {
            if !m.identified {
                continue;
            }
            if let (Some(p), Some(fp)) = (nearest(&poles, m.model_frequency), fp) {
                ratios.push(p.damping_ratio);
                diffs.push((p.damping_ratio - fp.damping_ratio) / fp.damping_ratio);
            }
        }
        Ok((ratios, diffs))
    };
    // The first-order c is a start: the rotor's friction couples the modes, so c is then
    // corrected by Gauss–Newton on those differences (derivative by a 1e-4 relative step).
    for _ in 0..4 {
        if value <= 0.0 {
            break;
        }
        let (_, r0) = mismatch(value)?;
        let h = 1e-4 * value;
        let (_, r1) = mismatch(value + h)?;
        let (mut jr, mut jj) = (0.0, 0.0);
        for (a, b) in r0.iter().zip(&r1) {
            let j = (b - a) / h;
            jr += j * a;
            jj += j * j;
        }
        if jj <= 0.0 {
            break;
        }
        let next = (value - jr / jj).max(0.0);
        let done = (next - value).abs() <= 1e-10 * value;
        value = next;
        if done {
            break;
        }
    }
    let (ratios, diffs) = mismatch(value)?;
    let worst = diffs.iter().fold(0.0f64, |a, b| a.max(b.abs()));
    Ok(JointDamping {
        value,
        ratios,
        relative_differences: diffs,
        worst,
    })
}

/// The list written as `modal_damping`: every mode up to the last fitted one, then the
/// prior's values where they differ from the last written (the language repeats the last
/// value, so the modes above keep their prior ratios).
pub fn written_ratios(o: &Outcome) -> Vec<f64> {
    let last = o
        .fit
        .modes
        .iter()
        .rposition(|m| m.identified)
        .map_or(0, |i| i + 1);
    let mut v: Vec<f64> = o.ratios[..last].to_vec();
    let prior_at = |k: usize| {
        o.prepared
            .prior
            .get(k)
            .or(o.prepared.prior.last())
            .copied()
            .unwrap_or(0.0)
    };
    let n = o.ratios.len();
    let end = n.min(last.max(o.prepared.prior.len()) + 1);
    for k in last..end {
        v.push(prior_at(k));
    }
    // Repeats after the fitted modes say nothing (the last value repeats anyway).
    while v.len() > last.max(1) && v[v.len() - 1] == v[v.len() - 2] {
        v.pop();
    }
    v
}

/// A copy of the model's source with the fitted values (module docs): `modal_damping =
/// [..]` in the continuous link, or `joint_damping = c [N*m*s/rad]` in every lumped link;
/// an existing field's value is replaced in place, a missing one is added after the link's
/// last field. The result is checked to load before it is returned.
pub fn edited_source(
    name: &str,
    source: &str,
    model: &Model,
    o: &Outcome,
) -> Result<String, Failure> {
    let (file, diags) = flexdyn_dsl::parse::parse(source);
    if diags.has_errors() {
        return Err(Failure::Numeric(format!(
            "{name}: the model no longer parses"
        )));
    }
    let (field, value) = match (&o.prepared.kind, &o.joint) {
        (Kind::JointDamping, Some(j)) => (
            "joint_damping",
            format!("{} [N*m*s/rad]", fit::significant(j.value, 6)),
        ),
        _ => {
            let r = written_ratios(o);
            (
                "modal_damping",
                format!(
                    "[{}]",
                    r.iter()
                        .map(|z| fit::significant(*z, 6))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        }
    };
    let targets: Vec<&str> = model
        .links
        .iter()
        .filter(|l| match o.prepared.kind {
            Kind::JointDamping => matches!(l.method, Discretization::Lumped { .. }),
            Kind::ModalDamping => !matches!(
                l.method,
                Discretization::Lumped { .. } | Discretization::Rigid
            ),
        })
        .map(|l| l.name.as_str())
        .collect();
    let mut edits: Vec<(usize, usize, String)> = Vec::new();
    for st in &file.statements {
        let StmtKind::Link(id, fields) = &st.kind else {
            continue;
        };
        if !targets.contains(&id.name.as_str()) {
            continue;
        }
        if let Some(f) = fields.iter().find(|f| f.name.name == field) {
            let s = f.value.span();
            edits.push((s.start, s.end, value.clone()));
        } else if let Some(last) = fields.last() {
            let line_start = source[..last.span.start].rfind('\n').map_or(0, |i| i + 1);
            let before = &source[line_start..last.span.start];
            if before.trim().is_empty() {
                // Its own line: a new line after it (after any comment), same indentation.
                let eol = source[last.span.end..]
                    .find('\n')
                    .map_or(source.len(), |i| last.span.end + i);
                let eol = if source[..eol].ends_with('\r') {
                    eol - 1
                } else {
                    eol
                };
                edits.push((eol, eol, format!("\n{before}{field} = {value}")));
            } else {
                edits.push((last.span.end, last.span.end, format!("; {field} = {value}")));
            }
        }
    }
    if edits.is_empty() {
        return Err(Failure::Io(format!(
            "{name}: no link to write `{field}` into"
        )));
    }
    edits.sort_by_key(|e| std::cmp::Reverse(e.0));
    let mut out = source.to_string();
    for (a, b, text) in edits {
        out.replace_range(a..b, &text);
    }
    if let Err(e) = flexdyn_dsl::load_str(name, &out) {
        return Err(Failure::Numeric(format!(
            "the edited model does not load:\n{}",
            e.render()
        )));
    }
    Ok(out)
}

/// Whether `--write` can express a fit made with `--method`: the file's links must be of
/// the same family (continuous: `modal_damping`; lumped: `joint_damping`).
pub fn writable(file_model: &Model, fitted: &Model) -> Result<(), String> {
    if is_lumped(file_model) != is_lumped(fitted)
        || is_continuous(file_model) != is_continuous(fitted)
    {
        return Err(
            "--write with a --method of another family than the file's (lumped against modes, \
             ritz or elements): the file could not hold the fitted values; fit with the file's method"
                .into(),
        );
    }
    Ok(())
}

/// The report of `fit --json` (flex-language.md: `frequencies`, `damping_ratios`,
/// `residual`, one entry per flexible mode fitted; `null` for a ratio the data do not
/// identify), with the details after.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Natural frequency of each flexible mode fitted, rad/s.
    pub frequencies: Vec<f64>,
    /// Its fitted modal damping ratio; `null` where the data do not identify it.
    pub damping_ratios: Vec<Option<f64>>,
    /// Weighted relative residual of the fit.
    pub residual: f64,
    /// The model's name.
    pub model: String,
    /// The method label the fit was made with.
    pub method: String,
    /// Input name of the pair.
    pub input: String,
    /// Output name of the pair.
    pub output: String,
    /// `frequency response` or `time record`.
    pub data: &'static str,
    /// The estimator, in words ([`estimator`]).
    pub estimator: &'static str,
    /// What `--write` writes.
    pub writes: Kind,
    /// Every flexible mode in the band, fitted or not.
    pub modes: Vec<ModeReport>,
    /// Residual at the equation-error start.
    pub initial_residual: f64,
    /// Gauss–Newton iterations taken.
    pub iterations: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// The equivalent joint damping, for a lumped link.
    pub joint_damping: Option<JointDamping>,
    /// Warnings: modes outside the band or not identified.
    pub warnings: Vec<String>,
}

/// One flexible mode of the model in the report.
#[derive(Debug, Clone, Serialize)]
pub struct ModeReport {
    /// 1-based index of the flexible mode.
    pub index: usize,
    /// Its frequency in the model, rad/s.
    pub model_frequency: f64,
    /// Its frequency after the fit (refined with `--refine-frequencies`), rad/s.
    pub frequency: f64,
    /// Its fitted modal damping ratio.
    pub damping_ratio: f64,
    /// One standard deviation of the ratio, from the residual and the conditioning.
    pub uncertainty: Option<f64>,
    /// One standard deviation of the frequency, when refined.
    pub frequency_uncertainty: Option<f64>,
    /// Whether the mode was fitted (inside the measured band).
    pub fitted: bool,
    /// Whether the data identify its ratio.
    pub identified: bool,
    /// The fitted model's pole at this mode (what `analyze` of the written file reports).
    pub pole: Option<PoleMode>,
}

/// The estimator used on each kind of data.
pub fn estimator(data: &Data) -> &'static str {
    match data {
        Data::Frequency(_) => {
            "output error |H(iω) − H_meas|/|H_meas| weighted by ln-ω spacing; equation-error start"
        }
        Data::Time(_) => {
            "output error in time: the model's exact response to the recorded input (zero-order hold), from rest"
        }
    }
}

/// The report of a fit (`fit --json`), with the warnings for the user.
pub fn report(model: &Model, method: &str, pair: Pair, data: &Data, o: &Outcome) -> Report {
    let fin = |x: f64| x.is_finite().then_some(x);
    let fitted: Vec<&fit::FittedMode> = o.fit.modes.iter().filter(|m| m.fitted).collect();
    let mut warnings: Vec<String> = o
        .fit
        .modes
        .iter()
        .filter_map(|m| m.warning.clone())
        .collect();
    if let Some(j) = &o.joint
        && j.worst > 0.1
    {
        warnings.push(format!(
            "one joint_damping value does not fit every mode: the modes' ratios differ from the \
             fitted ones by up to {:.1} %",
            100.0 * j.worst
        ));
    }
    Report {
        frequencies: fitted.iter().map(|m| m.frequency).collect(),
        damping_ratios: fitted
            .iter()
            .map(|m| m.identified.then_some(m.ratio))
            .collect(),
        residual: o.fit.residual,
        model: model.name.clone(),
        method: method.to_string(),
        input: model.inputs[pair.input].name.clone(),
        output: model.outputs[pair.output].name.clone(),
        data: o.data_kind,
        estimator: estimator(data),
        writes: o.prepared.kind,
        modes: o
            .fit
            .modes
            .iter()
            .zip(&o.poles)
            .map(|(m, p)| ModeReport {
                index: m.index,
                model_frequency: m.model_frequency,
                frequency: m.frequency,
                damping_ratio: m.ratio,
                uncertainty: fin(m.sigma),
                frequency_uncertainty: fin(m.frequency_sigma),
                fitted: m.fitted,
                identified: m.identified,
                pole: *p,
            })
            .collect(),
        initial_residual: o.fit.initial_residual,
        iterations: o.fit.iterations,
        joint_damping: o.joint.clone(),
        warnings,
    }
}
