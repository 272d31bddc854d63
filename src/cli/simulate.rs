//! Rendering stage for `flexdyn simulate`: CSV, JSON, SVG plots and the summary of a run;
//! the run itself is the library's ([`flexdyn::simulate::run`]).

use std::io::Write;
use std::path::{Path, PathBuf};

use flexdyn::Error;
use flexdyn::method::Method;
use flexdyn::simulate::{Mode, Run, Settings, run};
use flexdyn_dsl::model::Model;

use super::output::Outputs;

/// CSV: `t`, every output, every input (spec: Data files).
pub fn write_csv(w: &mut dyn Write, run: &Run) -> std::io::Result<()> {
    flexdyn::simulate::write_csv(w, &run.outputs, &run.inputs, &run.record)
}

/// Named series in file order, serialised as a JSON object.
struct Series<'a>(&'a [String], &'a [Vec<f64>]);

impl serde::Serialize for Series<'_> {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (name, v) in self.0.iter().zip(self.1) {
            map.serialize_entry(name, v)?;
        }
        map.end()
    }
}

/// `--json`: `{ "model", "experiment", "mode", "method", "t": [...], "outputs": {name: [...]},
/// "inputs": {name: [...]}, "stats": {...} }`, series in the file's order, SI units.
pub fn json(run: &Run) -> Result<String, Error> {
    #[derive(serde::Serialize)]
    struct Out<'a> {
        model: &'a str,
        experiment: &'a str,
        mode: &'a str,
        method: &'a str,
        t: &'a [f64],
        outputs: Series<'a>,
        inputs: Series<'a>,
        stats: Stats<'a>,
    }
    #[derive(serde::Serialize)]
    struct Stats<'a> {
        steps: usize,
        rejected_steps: usize,
        exponentials: usize,
        input_switches: usize,
        friction_events: usize,
        evaluations: usize,
        notes: &'a [String],
    }
    let r = &run.record;
    let out = Out {
        model: &run.model,
        experiment: &run.experiment,
        mode: run.mode.label(),
        method: &run.method,
        t: &r.t,
        outputs: Series(&run.outputs, &r.y),
        inputs: Series(&run.inputs, &r.u),
        stats: Stats {
            steps: r.stats.steps,
            rejected_steps: r.stats.rejected,
            exponentials: r.stats.exponentials,
            input_switches: r.stats.switches,
            friction_events: r.stats.events,
            evaluations: r.stats.evaluations,
            notes: &run.notes,
        },
    };
    serde_json::to_string(&out).map_err(|e| Error::Numeric(e.to_string()))
}

/// The SVG of each output against time, the inputs beneath.
pub fn svgs(run: &Run, model: &Model) -> Result<Vec<String>, Error> {
    let inputs: Vec<(String, String, Vec<f64>)> = run
        .inputs
        .iter()
        .zip(&run.record.u)
        .map(|(n, u)| (n.clone(), super::units::input(model, n), u.clone()))
        .collect();
    run.outputs
        .iter()
        .enumerate()
        .map(|(i, name)| {
            super::sim_plot::time_svg(
                &format!("{} · {}: {}", run.model, run.experiment, name),
                &run.record.t,
                (name, &super::units::output(model, name)),
                &run.record.y[i],
                run.friction_levels[i],
                &inputs,
            )
            .map_err(Error::Numeric)
        })
        .collect()
}

/// One SVG per output (the output against time, each input beneath on its own axis), into
/// `dir`; units from the model's signals.
pub fn plots(out: &mut Outputs, dir: &Path, run: &Run, model: &Model) -> Result<(), Error> {
    for (i, svg) in svgs(run, model)?.into_iter().enumerate() {
        let name = &run.outputs[i];
        let safe: String = name
            .chars()
            .map(|c| {
                if c.is_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect();
        out.stage_in(
            dir,
            &format!("{}_{}_{safe}.svg", run.model, run.experiment),
            svg,
        );
    }
    Ok(())
}

/// Arguments of `flexdyn simulate`.
#[derive(Clone, Debug, Default)]
pub struct Args {
    pub experiment: Option<String>,
    pub method: Option<String>,
    pub csv: Option<PathBuf>,
    pub plot: Option<PathBuf>,
    pub json: bool,
    pub linear: bool,
    pub nonlinear: bool,
    pub at: Option<String>,
    /// The integrator's relative tolerance (`--rtol`; atol is rtol/100).
    pub rtol: Option<f64>,
}

/// `flexdyn simulate`: run, then write what was asked: every file rendered first and all
/// committed together after a successful run (a failure writes none). Without `--csv`, `--json` or `--plot`, a short summary is printed.
pub fn command(model: &Model, args: &Args) -> Result<(), Error> {
    let model = match args.method.as_deref() {
        None => model.clone(),
        Some(m) => {
            let method: Method = m.parse()?;
            if method.is_exact() {
                return Err(Error::Usage(
                    "--method exact is for analysis only; simulate needs a discretisation \
                     (lumped:N, …)"
                        .into(),
                ));
            }
            let applied = method.apply(model)?;
            for n in &applied.notes {
                super::output::note(n);
            }
            applied.model
        }
    };
    let mode = match (args.linear, args.nonlinear) {
        (true, true) => {
            return Err(Error::Usage(
                "--linear and --nonlinear exclude each other".into(),
            ));
        }
        (true, false) => Some(Mode::Linear),
        (false, true) => Some(Mode::Nonlinear),
        _ => None,
    };
    let at = args
        .at
        .as_deref()
        .map(|t| flexdyn::pose::Pose::parse(t, &model))
        .transpose()?;
    let tolerances = args.rtol.map(tolerances).transpose()?;
    let settings = Settings {
        experiment: args.experiment.clone(),
        mode,
        tolerances,
        at,
    };
    let bar = super::sim_plot::progress_bar();
    let mut tick = |f: f64| {
        if let Some(b) = &bar {
            b.set_position((f * 1000.0) as u64);
        }
    };
    let result = run(&model, &settings, &mut tick, None);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let run = result?;
    for note in &run.notes {
        super::output::note(&format!("note: {note}"));
    }
    let mut files = Outputs::new();
    if let Some(path) = &args.csv {
        let mut csv = Vec::new();
        write_csv(&mut csv, &run).map_err(|e| Error::Io(format!("CSV: {e}")))?;
        files.stage(path, csv);
    }
    if let Some(dir) = &args.plot {
        plots(&mut files, dir, &run, &model)?;
    }
    let text = if args.json {
        Some(format!("{}\n", json(&run)?))
    } else {
        None
    };
    files.commit()?;
    if let Some(text) = text {
        super::output::stdout(&text)?;
    } else if args.csv.is_none() && args.plot.is_none() {
        super::output::stdout(&summary(&run))?;
    }
    Ok(())
}

/// `--rtol R`: the library's rule (`Tolerances::relative`), its range in the error.
fn tolerances(rtol: f64) -> Result<flexdyn::runtime::sim::ode::Tolerances, Error> {
    use flexdyn::runtime::sim::ode::Tolerances;
    Tolerances::relative(rtol).ok_or_else(|| {
        let range = Tolerances::RTOL_RANGE;
        Error::Usage(format!(
            "--rtol {rtol}: expected a relative tolerance between {:e} and {:e}",
            range.start(),
            range.end()
        ))
    })
}

/// A few lines about a run: samples, extremes of every output.
pub fn summary(run: &Run) -> String {
    let r = &run.record;
    let mut s = format!(
        "{} · experiment {} · {} model ({}) · {} samples to t = {} s\n",
        run.model,
        run.experiment,
        run.mode.label(),
        run.method,
        r.t.len(),
        r.t.last().copied().unwrap_or(0.0)
    );
    for (name, y) in run.outputs.iter().zip(&r.y) {
        let (lo, hi) = y
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                (a.min(*x), b.max(*x))
            });
        s += &format!(
            "  {name:<16} min {lo:>14.6e}  max {hi:>14.6e}  final {:>14.6e}\n",
            y.last().copied().unwrap_or(0.0)
        );
    }
    s += &format!(
        "  steps {}, input switches {}, exponentials {}, friction events {}\n",
        r.stats.steps, r.stats.switches, r.stats.exponentials, r.stats.events
    );
    s
}
