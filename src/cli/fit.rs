//! Rendering stage for `flexdyn fit`: arguments to the library's [`flexdyn::fit`], and the
//! rendering of its result (text, JSON, SVG, the edited model file).

use std::path::{Path, PathBuf};

use flexdyn::Error as Failure;
use flexdyn::Method;
use flexdyn::fit::{self, Data, Kind, Outcome, Report};
use flexdyn::pipeline;

use super::output;

/// The command's arguments.
#[derive(Debug)]
pub struct Args {
    pub data: PathBuf,
    pub pair: Option<String>,
    pub method: Option<String>,
    pub json: bool,
    pub plot: Option<PathBuf>,
    pub write: Option<PathBuf>,
    pub refine_frequencies: bool,
}

/// `flexdyn fit FILE --data CSV …`.
pub fn run(l: &flexdyn::Loaded, a: &Args) -> Result<(), Failure> {
    let model = match a.method.as_deref() {
        None => l.model.clone(),
        Some(m) => {
            let method: Method = m.parse()?;
            if method.is_exact() {
                return Err(Failure::Usage(
                    "--method exact: a fit needs matrices; use lumped:N, modes:N, ritz:D or \
                     elements:N"
                        .into(),
                ));
            }
            let applied = method.apply(&l.model)?;
            for n in &applied.notes {
                output::note(n);
            }
            applied.model
        }
    };
    if a.write.is_some() {
        fit::writable(&l.model, &model).map_err(Failure::Usage)?;
    }
    let pair = fit::parse_pair(&model, a.pair.as_deref()).map_err(Failure::Usage)?;
    let data_name = a.data.display().to_string();
    output::reading(&a.data);
    let bytes = std::fs::read(&a.data)
        .map_err(|e| Failure::Usage(format!("cannot read {data_name}: {e}")))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Failure::Usage(format!("{data_name}: not UTF-8 text")))?;
    let data = fit::read_data(&data_name, &text, &model, pair).map_err(|e| {
        // Every bad line at once, each `data.csv:line:col: …`.
        let mut lines = e.lines();
        let first = lines.next().unwrap_or_default().to_string();
        for l in lines {
            output::note(&format!("error: {l}"));
        }
        Failure::Usage(first)
    })?;
    let method = pipeline::method_label(&model);
    let prepared = fit::prepare(&model, pair)?;
    let o = fit::run(prepared, &data, a.refine_frequencies)?;
    let r = fit::report(&model, &method, pair, &data, &o);
    for w in &r.warnings {
        output::note(&format!("warning: {w}"));
    }
    // Everything rendered, then the files committed together, then standard output.
    let mut files = output::Outputs::new();
    if let Some(dir) = &a.plot {
        let title = format!(
            "{}: {} → {}, measured and fitted",
            r.model, r.input, r.output
        );
        let svg = plot(&model, &r, &title, &data, &o).map_err(Failure::Numeric)?;
        files.stage_in(dir, &format!("fit_{}_{}.svg", r.input, r.output), svg);
    }
    if let Some(out) = &a.write {
        let text = edited(out, &l.source.name, &l.source.text, &l.model, &o)?;
        files.stage(out, text);
    }
    let text = if a.json {
        let s = serde_json::to_string_pretty(&r).map_err(|e| Failure::Numeric(e.to_string()))?;
        format!("{s}\n")
    } else {
        text_report(&r, &data, &o)
    };
    files.commit()?;
    output::stdout(&text)
}

/// Measured against fitted: magnitude (dB) and phase (degrees) of a frequency response, or
/// the output against time of a time record. SVG.
fn plot(
    model: &flexdyn::dsl::Model,
    r: &Report,
    title: &str,
    data: &Data,
    o: &Outcome,
) -> Result<String, String> {
    match data {
        Data::Frequency(d) => super::fit_plot::response_svg(
            title,
            &super::units::transfer(model, &r.input, &r.output),
            &d.omega,
            &d.h,
            &o.fit.fitted_response,
        ),
        Data::Time(d) => {
            let t: Vec<f64> = (0..d.y.len()).map(|i| i as f64 * d.dt).collect();
            let label = super::units::label(&r.output, &super::units::output(model, &r.output));
            super::fit_plot::time_svg(title, &label, &t, &d.y, &o.fit.fitted_output)
        }
    }
}

/// The model file with the fitted damping, for `--write OUT`.
fn edited(
    out: &Path,
    name: &str,
    source: &str,
    model: &flexdyn::dsl::Model,
    o: &Outcome,
) -> Result<String, Failure> {
    if !o.fit.modes.iter().any(|m| m.identified) {
        return Err(Failure::Numeric(format!(
            "--write {}: no damping ratio was identified; nothing written",
            out.display()
        )));
    }
    fit::edited_source(name, source, model, o)
}

fn text_report(r: &Report, data: &Data, o: &Outcome) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let what = match data {
        Data::Frequency(d) => format!(
            "frequency response, {} points, {} … {} rad/s",
            d.omega.len(),
            fit_num(d.omega[0]),
            fit_num(d.omega[d.omega.len() - 1])
        ),
        Data::Time(d) => format!(
            "time record, {} samples every {} s",
            d.y.len(),
            fit_num(d.dt)
        ),
    };
    let _ = writeln!(
        s,
        "model {} ({}), {} → {}",
        r.model, r.method, r.input, r.output
    );
    let _ = writeln!(s, "data: {what}");
    let _ = writeln!(s, "estimator: {}", r.estimator);
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "mode  ω model (rad/s)  ω fitted    ζ (modal)   ± σ         pole ζ      verdict"
    );
    for m in &r.modes {
        let verdict = if !m.fitted {
            "outside the band (prior kept)"
        } else if m.identified {
            "identified"
        } else {
            "NOT identified"
        };
        let sig = m.uncertainty.map_or("-".into(), |x| format!("{x:.2e}"));
        let pole = m.pole.map_or("-".into(), |p| fit_num(p.damping_ratio));
        let _ = writeln!(
            s,
            "{:>4}  {:<15}  {:<10}  {:<10}  {:<10}  {:<10}  {verdict}",
            m.index,
            fit_num(m.model_frequency),
            fit_num(m.frequency),
            fit_num(m.damping_ratio),
            sig,
            pole
        );
    }
    let _ = writeln!(s);
    let _ = writeln!(
        s,
        "relative residual {:.4} (start {:.4}), {} Gauss–Newton steps",
        r.residual, r.initial_residual, r.iterations
    );
    match (&o.prepared.kind, &r.joint_damping) {
        (Kind::JointDamping, Some(j)) => {
            let _ = writeln!(
                s,
                "joint_damping equivalent: {} N·m·s/rad on every fictitious joint; the modes' \
                 ratios with it differ from the fitted ones by at most {:.2} %",
                fit_num(j.value),
                100.0 * j.worst
            );
        }
        _ => {
            let list: Vec<String> = fit::written_ratios(o).iter().map(|z| fit_num(*z)).collect();
            let _ = writeln!(s, "modal_damping = [{}]", list.join(", "));
        }
    }
    let _ = writeln!(
        s,
        "(ζ (modal) is the ratio added in the modal basis, as `modal_damping` holds it; pole ζ \
         is the fitted model's, with the rotor's friction, as `analyze` reports it)"
    );
    s
}

fn fit_num(x: f64) -> String {
    flexdyn::runtime::fit::significant(x, 5)
}
