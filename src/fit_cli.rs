//! The `fit` command: arguments to [`flexdyn::fit`], and the rendering of its result.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use flexdyn::fit::{self, Data, Kind, Outcome, Report};
use flexdyn::pipeline::{self, Failure};

/// The command's arguments.
#[derive(Debug)]
pub struct Args {
    pub file: PathBuf,
    pub data: PathBuf,
    pub pair: Option<String>,
    pub method: Option<String>,
    pub json: bool,
    pub plot: Option<PathBuf>,
    pub write: Option<PathBuf>,
    pub refine_frequencies: bool,
}

pub fn run(a: &Args) -> ExitCode {
    let Some(l) = super::load(&a.file) else {
        return ExitCode::from(2);
    };
    let usage = |msg: String| {
        eprintln!("error: {msg}");
        ExitCode::from(2)
    };
    let model = match a.method.as_deref() {
        None => l.model.clone(),
        Some("exact") => {
            return usage(
                "--method exact: a fit needs matrices; use lumped:N, modes:N, ritz:D or elements:N"
                    .into(),
            );
        }
        Some(m) => match pipeline::parse_method(m) {
            Ok(d) => l.model.clone().with_method(&d),
            Err(e) => return usage(format!("--method {e}")),
        },
    };
    if a.write.is_some()
        && let Err(e) = fit::writable(&l.model, &model)
    {
        return usage(e);
    }
    let pair = match fit::parse_pair(&model, a.pair.as_deref()) {
        Ok(p) => p,
        Err(e) => return usage(e),
    };
    let data_name = a.data.display().to_string();
    let text = match std::fs::read(&a.data) {
        Ok(b) => match String::from_utf8(b) {
            Ok(t) => t,
            Err(_) => return usage(format!("{data_name}: not UTF-8 text")),
        },
        Err(e) => return usage(format!("cannot read {data_name}: {e}")),
    };
    let data = match fit::read_data(&data_name, &text, &model, pair) {
        Ok(d) => d,
        Err(e) => {
            eprintln!(
                "{}",
                e.lines()
                    .map(|l| format!("error: {l}"))
                    .collect::<Vec<_>>()
                    .join("\n")
            );
            return ExitCode::from(2);
        }
    };
    let method = pipeline::method_label(&model);
    let run = || -> Result<(), Failure> {
        let prepared = fit::prepare(&model, pair)?;
        let o = fit::run(prepared, &data, a.refine_frequencies)?;
        let r = fit::report(&model, &method, pair, &data, &o);
        for w in &r.warnings {
            eprintln!("warning: {w}");
        }
        if let Some(dir) = &a.plot {
            let title = format!(
                "{}: {} → {}, measured and fitted",
                r.model, r.input, r.output
            );
            let svg = fit::plot(&title, &data, &o).map_err(Failure::Numeric)?;
            let p = flexdyn::output::write_file(
                dir,
                &format!("fit_{}_{}.svg", r.input, r.output),
                &svg,
            )?;
            eprintln!("wrote {}", p.display());
        }
        if let Some(out) = &a.write {
            write(out, &l.source.name, &l.source.text, &l.model, &o)?;
        }
        if a.json {
            let s =
                serde_json::to_string_pretty(&r).map_err(|e| Failure::Numeric(e.to_string()))?;
            flexdyn::output::stdout(&format!("{s}\n"));
        } else {
            flexdyn::output::stdout(&text_report(&r, &data, &o));
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => super::fail(&l.source, f),
    }
}

fn write(
    out: &Path,
    name: &str,
    source: &str,
    model: &flexdyn::dsl::Model,
    o: &Outcome,
) -> Result<(), Failure> {
    if !o.fit.modes.iter().any(|m| m.identified) {
        return Err(Failure::Numeric(format!(
            "--write {}: no damping ratio was identified; nothing written",
            out.display()
        )));
    }
    let text = fit::edited_source(name, source, model, o)?;
    flexdyn::output::write_atomic(out, &text)
        .map_err(|e| Failure::Io(format!("cannot write {}: {e}", out.display())))?;
    eprintln!("wrote {}", out.display());
    Ok(())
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
