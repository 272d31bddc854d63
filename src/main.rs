//! The `flexdyn` command: wires the stages together and renders their results.

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod codegen_cmd;
mod fit_cli;

#[derive(Parser, Debug)]
#[command(
    name = "flexdyn",
    version,
    about = "Models of flexible structures and flexible-link robots from .flex files",
    long_about = "flexdyn reads a .flex model (links, fictitious joints, actuators, payloads, a serial \
chain, inputs, outputs, experiments), derives its equations of motion and analyses them.\n\n\
Exit codes: 0 success, 2 invalid model or arguments (located diagnostics on stderr), \
1 a numerical failure."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Parse and validate a model; print a summary (parameters in SI, links with their
    /// method and degrees of freedom, the chain, inputs, outputs, experiments).
    Check {
        /// The .flex model file.
        file: PathBuf,
    },
    /// State space, poles, zeros, transfer-function polynomials and modes for every
    /// input/output pair, and Bode plots (one SVG per pair with --plot DIR).
    Analyze {
        file: PathBuf,
        /// Override the discretisation of every flexible link: lumped:N, modes:N, ritz:D,
        /// elements:N or exact.
        #[arg(long)]
        method: Option<String>,
        /// Print the stable JSON schema instead of the report.
        #[arg(long)]
        json: bool,
        /// Write Bode plots (SVG) into this directory.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// With `--method exact`: how many flexible poles and zeros to compute (default 5).
        #[arg(long)]
        modes: Option<usize>,
    },
    /// Run an experiment in time: outputs sampled every `sample` from 0 to its duration
    /// (CSV: t, outputs, inputs; SVG plots; JSON on stdout).
    Simulate {
        file: PathBuf,
        /// The experiment to run (default: the first in the file).
        #[arg(long)]
        experiment: Option<String>,
        /// Override the discretisation of every flexible link: lumped:N, …
        #[arg(long)]
        method: Option<String>,
        /// Write the samples as CSV (columns t, every output, every input).
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Write one SVG per output (against time, inputs beneath) into this directory.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Print {"t": [...], "outputs": {name: [...]}, "inputs": {name: [...]}, ...}.
        #[arg(long)]
        json: bool,
        /// Integrate the linearisation about rest exactly (no dry friction).
        #[arg(long)]
        linear: bool,
        /// Integrate the full nonlinear equations with dry friction.
        #[arg(long)]
        nonlinear: bool,
    },
    /// Every discretisation method at rising orders against the exact solution: errors of the
    /// free frequencies and colocated zeros, degrees of freedom, time; --plot DIR writes a
    /// convergence plot and Bode overlays.
    Compare {
        file: PathBuf,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Poles as one parameter varies (root locus). [not built yet]
    Sweep {
        file: PathBuf,
        #[arg(long)]
        param: String,
        #[arg(long)]
        from: String,
        #[arg(long)]
        to: String,
        #[arg(long)]
        points: Option<usize>,
        #[arg(long)]
        log: bool,
        #[arg(long)]
        json: bool,
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Fit modal damping ratios (one per flexible mode inside the measured band) to a
    /// measured frequency response (CSV omega,re,im) or time record (CSV t,INPUT,OUTPUT).
    Fit {
        file: PathBuf,
        /// The measurements: `omega,re,im` (rad/s; output/input) or `t` and the pair's
        /// input and output columns by name.
        #[arg(long)]
        data: PathBuf,
        /// The input/output pair measured (default: the first input and output).
        #[arg(long)]
        pair: Option<String>,
        /// Override the discretisation of every flexible link: lumped:N, modes:N, ritz:D,
        /// elements:N.
        #[arg(long)]
        method: Option<String>,
        /// Print {"frequencies": [...], "damping_ratios": [...], "residual": r, ...}.
        #[arg(long)]
        json: bool,
        /// Write measured against fitted response (SVG) into this directory.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Write a copy of the model file with the fitted damping (layout and comments kept).
        #[arg(long)]
        write: Option<PathBuf>,
        /// Also fit each mode's frequency (within ±20 % of the model's).
        #[arg(long)]
        refine_frequencies: bool,
    },
    /// Print the Rust code that `flexdyn::model!` generates for the model.
    Codegen {
        file: PathBuf,
        /// Print the operation count of each generated function instead of the code.
        #[arg(long)]
        stats: bool,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check { file } => check(&file),
        Command::Analyze {
            file,
            method,
            json,
            plot,
            modes,
        } => analyze(&file, method.as_deref(), json, plot.as_deref(), modes),
        Command::Simulate {
            file,
            experiment,
            method,
            csv,
            plot,
            json,
            linear,
            nonlinear,
        } => {
            let Some(l) = load(&file) else {
                return ExitCode::from(2);
            };
            let args = flexdyn::simulate::Args {
                experiment,
                method,
                csv,
                plot,
                json,
                linear,
                nonlinear,
            };
            match flexdyn::simulate::command(&l.model, &args) {
                Ok(()) => ExitCode::SUCCESS,
                Err(flexdyn::simulate::CommandError::Usage(msg)) => {
                    eprintln!("error: {msg}");
                    ExitCode::from(2)
                }
                Err(flexdyn::simulate::CommandError::Pipeline(f)) => fail(&l.source, f),
            }
        }
        Command::Compare { file, json, plot } => compare(&file, json, plot.as_deref()),
        Command::Sweep { .. } => not_built("sweep"),
        Command::Fit {
            file,
            data,
            pair,
            method,
            json,
            plot,
            write,
            refine_frequencies,
        } => fit_cli::run(&fit_cli::Args {
            file,
            data,
            pair,
            method,
            json,
            plot,
            write,
            refine_frequencies,
        }),
        Command::Codegen { file, stats } => codegen_cmd::codegen(&file, stats),
    }
}

fn not_built(verb: &str) -> ExitCode {
    eprintln!(
        "flexdyn {verb}: not built yet in this version of flexdyn (only `check` is); nothing was computed."
    );
    ExitCode::from(2)
}

/// Read and check a model, printing every diagnostic; `None` after a fatal one.
fn load(path: &Path) -> Option<flexdyn::dsl::Loaded> {
    let name = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: cannot read {name}: {e}");
            return None;
        }
    };
    match flexdyn::dsl::load_bytes(&name, &bytes) {
        Ok(l) => {
            if !l.warnings.is_empty() {
                eprint!("{}", l.source.render_all(&l.warnings));
            }
            Some(l)
        }
        Err(e) => {
            eprint!("{}", e.render());
            None
        }
    }
}

fn check(path: &Path) -> ExitCode {
    match load(path) {
        Some(l) => {
            flexdyn::output::stdout(&flexdyn::summary::summary(&l.model, &l.source.name));
            ExitCode::SUCCESS
        }
        None => ExitCode::from(2),
    }
}

/// Exit code and message for a pipeline failure.
fn fail(source: &flexdyn::dsl::SourceFile, f: flexdyn::pipeline::Failure) -> ExitCode {
    match f {
        flexdyn::pipeline::Failure::Model(d) => {
            eprint!("{}", source.render_all(&d));
            ExitCode::from(2)
        }
        flexdyn::pipeline::Failure::Numeric(msg) => {
            eprintln!("error: {msg}");
            ExitCode::from(1)
        }
        flexdyn::pipeline::Failure::Io(msg) => {
            eprintln!("error: {msg}");
            ExitCode::from(2)
        }
    }
}

fn analyze(
    path: &Path,
    method: Option<&str>,
    json: bool,
    plot: Option<&Path>,
    modes: Option<usize>,
) -> ExitCode {
    use flexdyn::pipeline;
    let Some(l) = load(path) else {
        return ExitCode::from(2);
    };
    if modes.is_some() && method != Some("exact") {
        eprintln!("error: --modes applies to --method exact only");
        return ExitCode::from(2);
    }
    let modes = modes.unwrap_or(5);
    if !(1..=flexdyn::dsl::check::limits::MAX_MODES).contains(&modes) {
        eprintln!(
            "error: --modes {modes}: between 1 and {} modes",
            flexdyn::dsl::check::limits::MAX_MODES
        );
        return ExitCode::from(2);
    }

    let model = match method {
        None => l.model,
        Some("exact") => {
            let model = l.model;
            let run = || -> Result<(), pipeline::Failure> {
                let report = flexdyn::exact_model::exact_report(&model, modes)?;
                if let Some(dir) = plot {
                    for p in flexdyn::analyze::exact_bode_plots(dir, &model, &report)? {
                        eprintln!("wrote {}", p.display());
                    }
                }
                emit(&report, json)
            };
            return match run() {
                Ok(()) => ExitCode::SUCCESS,
                Err(f) => fail(&l.source, f),
            };
        }
        Some(m) => match pipeline::parse_method(m) {
            Ok(d) => {
                if let flexdyn::dsl::model::Discretization::Lumped { joints, .. } = d
                    && joints > flexdyn::dsl::check::limits::MIDPOINTS_WARN
                {
                    eprintln!(
                        "warning: --method {m}: the midpoints layout with {joints} joints has outer \
                         parts of l/2^{joints}; write `layout = uniform` in the file for many joints"
                    );
                }
                l.model.with_method(&d)
            }
            Err(e) => {
                eprintln!("error: --method {e}");
                return ExitCode::from(2);
            }
        },
    };
    if model.inputs.is_empty() || model.outputs.is_empty() {
        eprintln!(
            "error: {}: analysis needs at least one `input` and one `output`",
            l.source.name
        );
        return ExitCode::from(2);
    }
    let label = pipeline::method_label(&model);
    let run = || -> Result<(), pipeline::Failure> {
        let nm = pipeline::linear_model(&model)?;
        let (report, an) = flexdyn::analyze::analyze(&model.name, &label, &nm)?;
        if let Some(dir) = plot {
            for p in flexdyn::analyze::bode_plots(dir, &report, &an)? {
                eprintln!("wrote {}", p.display());
            }
        }
        emit(&report, json)
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => fail(&l.source, f),
    }
}

fn emit(report: &flexdyn::analyze::Report, json: bool) -> Result<(), flexdyn::pipeline::Failure> {
    if json {
        let s = serde_json::to_string_pretty(report)
            .map_err(|e| flexdyn::pipeline::Failure::Numeric(e.to_string()))?;
        flexdyn::output::stdout(&format!("{s}\n"));
    } else {
        flexdyn::output::stdout(&flexdyn::analyze::text(report));
    }
    Ok(())
}

fn compare(path: &Path, json: bool, plot: Option<&Path>) -> ExitCode {
    let Some(l) = load(path) else {
        return ExitCode::from(2);
    };
    let run = || -> Result<(), flexdyn::pipeline::Failure> {
        let c = flexdyn::compare::compare(&l.model)?;
        if let Some(dir) = plot {
            for p in flexdyn::compare::plots(dir, &l.model, &c)? {
                eprintln!("wrote {}", p.display());
            }
        }
        if json {
            let s = serde_json::to_string_pretty(&c)
                .map_err(|e| flexdyn::pipeline::Failure::Numeric(e.to_string()))?;
            flexdyn::output::stdout(&format!("{s}\n"));
        } else {
            flexdyn::output::stdout(&flexdyn::compare::text(&c));
        }
        Ok(())
    };
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => fail(&l.source, f),
    }
}
