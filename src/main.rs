//! The `flexdyn` command: wires the stages together and renders their results.

use clap::{Parser, Subcommand};
use flexdyn::{Error, Method};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod cli;

use cli::output;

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
        /// Linearise about a pose: joint angles by actuator name, radians unless a unit is
        /// given (`--at "shoulder=0.3, elbow=-30 [deg]"`), unnamed joints at 0. With gravity
        /// the operating point is the static equilibrium there.
        #[arg(long)]
        at: Option<String>,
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
        /// Start from the static equilibrium at a pose (`--at "shoulder=0.3, elbow=-30
        /// [deg]"`): the experiment's inputs are added to the holding torques.
        #[arg(long)]
        at: Option<String>,
        /// Relative tolerance of the stiff integrator (default 1e-6; the absolute one is a
        /// hundredth of it), between 1e-12 and 1e-2. Exact linear runs ignore it; a linear
        /// run with a feedback law that is not affine in the outputs uses it.
        #[arg(long)]
        rtol: Option<f64>,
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
    /// Poles and every pair's zeros as one parameter varies, tracked into branches (root
    /// loci): text, JSON, or SVG root loci and mode curves with --plot DIR.
    Sweep {
        file: PathBuf,
        /// The parameter to vary (any `param` of the file; those reading it follow).
        #[arg(long)]
        param: String,
        /// First value: `200 [N*m/rad]`, a plain SI number, or `1x` (times the nominal).
        #[arg(long, allow_hyphen_values = true)]
        from: String,
        /// Last value, as --from (`1e4x`).
        #[arg(long, allow_hyphen_values = true)]
        to: String,
        /// Number of values, ends included (default 101).
        #[arg(long)]
        points: Option<usize>,
        /// Space the values geometrically.
        #[arg(long)]
        log: bool,
        /// Override the discretisation of every flexible link: lumped:N, modes:N, ritz:D,
        /// elements:N.
        #[arg(long)]
        method: Option<String>,
        /// Print JSON: param, values, poles per value, branches, modes and zeros.
        #[arg(long)]
        json: bool,
        /// Write root loci (one SVG per input/output pair) and mode curves into this directory.
        #[arg(long)]
        plot: Option<PathBuf>,
        /// Leave out values that make the model invalid (each is said) instead of stopping.
        #[arg(long)]
        skip_invalid: bool,
        /// Linearise about a pose at every value (`--at "shoulder=0.3, elbow=-30 [deg]"`;
        /// with gravity, the static equilibrium there).
        #[arg(long)]
        at: Option<String>,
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
    /// One self-contained HTML page: the summary, the analysis (poles, modes, zeros per
    /// pair, Bode and pole–zero plots), the comparison of methods (single-link models) and
    /// every experiment's simulation, figures inline.
    Report {
        file: PathBuf,
        /// The page to write (default: the file's stem with .html, in the current directory).
        #[arg(short = 'o', long = "output")]
        output: Option<PathBuf>,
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
    match dispatch(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            match &e {
                Error::Invalid(l) => output::stderr(&l.render()),
                Error::Model(d) => {
                    // Diagnostics without their source: still every one, unlocated.
                    for d in &d.0 {
                        output::note(&format!("error: {}", d.message));
                    }
                }
                Error::Usage(m) | Error::Numeric(m) | Error::Io(m) => {
                    output::note(&format!("error: {m}"))
                }
            }
            ExitCode::from(e.exit_code())
        }
    }
}

fn dispatch(command: Command) -> Result<(), Error> {
    match command {
        Command::Check { file } => {
            let l = load(&file)?;
            output::stdout(&cli::summary::summary(&l.model, &l.source.name))
        }
        Command::Analyze {
            file,
            method,
            json,
            plot,
            modes,
            at,
        } => {
            let l = load(&file)?;
            analyze(
                &l,
                method.as_deref(),
                json,
                plot.as_deref(),
                modes,
                at.as_deref(),
            )
            .map_err(|e| e.located(&l.source))
        }
        Command::Simulate {
            file,
            experiment,
            method,
            csv,
            plot,
            json,
            linear,
            nonlinear,
            at,
            rtol,
        } => {
            let l = load(&file)?;
            let args = cli::simulate::Args {
                at,
                rtol,
                experiment,
                method,
                csv,
                plot,
                json,
                linear,
                nonlinear,
            };
            cli::simulate::command(&l.model, &args).map_err(|e| e.located(&l.source))
        }
        Command::Compare { file, json, plot } => {
            let l = load(&file)?;
            compare(&l.model, json, plot.as_deref()).map_err(|e| e.located(&l.source))
        }
        Command::Sweep {
            file,
            param,
            from,
            to,
            points,
            log,
            method,
            json,
            plot,
            skip_invalid,
            at,
        } => {
            let l = load(&file)?;
            let args = cli::sweep::Args {
                at,
                param,
                from,
                to,
                points,
                log,
                method,
                json,
                plot,
                skip_invalid,
            };
            cli::sweep::command(&l.model, &args).map_err(|e| e.located(&l.source))
        }
        Command::Fit {
            file,
            data,
            pair,
            method,
            json,
            plot,
            write,
            refine_frequencies,
        } => {
            let l = load(&file)?;
            let args = cli::fit::Args {
                data,
                pair,
                method,
                json,
                plot,
                write,
                refine_frequencies,
            };
            cli::fit::run(&l, &args).map_err(|e| e.located(&l.source))
        }
        Command::Report { file, output: out } => {
            let l = load(&file)?;
            cli::report::command(&l, &file, out.as_deref()).map_err(|e| e.located(&l.source))?;
            Ok(())
        }
        Command::Codegen { file, stats } => {
            let l = load(&file)?;
            cli::codegen::codegen(&l, stats).map_err(|e| e.located(&l.source))
        }
    }
}

/// Read and check a model, printing its warnings.
fn load(path: &Path) -> Result<flexdyn::Loaded, Error> {
    output::reading(path);
    let l = flexdyn::load(path)?;
    if !l.warnings.is_empty() {
        output::stderr(&l.source.render_all(&l.warnings));
    }
    Ok(l)
}

fn analyze(
    l: &flexdyn::Loaded,
    method: Option<&str>,
    json: bool,
    plot: Option<&Path>,
    modes: Option<usize>,
    at: Option<&str>,
) -> Result<(), Error> {
    let method: Option<Method> = method.map(str::parse).transpose()?;
    let exact = method.is_some_and(Method::is_exact);
    if exact && at.is_some() {
        return Err(Error::Usage(
            "--at: the exact solution is about rest only".into(),
        ));
    }
    if modes.is_some() && !exact {
        return Err(Error::Usage(
            "--modes applies to --method exact only".into(),
        ));
    }
    let modes = modes.unwrap_or(5);
    let max = flexdyn::dsl::check::limits::MAX_MODES;
    if !(1..=max).contains(&modes) {
        return Err(Error::Usage(format!(
            "--modes {modes}: between 1 and {max} modes"
        )));
    }
    let mut files = output::Outputs::new();
    if exact {
        let report = flexdyn::exact_model::exact_report(&l.model, modes)?;
        if let Some(dir) = plot {
            let curves = flexdyn::exact_model::exact_bode_curves(&l.model, &report)?;
            cli::analyze::bode_plots(&mut files, dir, &l.model, &report, &curves, true)?;
        }
        return emit(files, &report, json);
    }
    let model = match method {
        None => l.model.clone(),
        Some(m) => {
            let applied = m.apply(&l.model)?;
            for n in &applied.notes {
                output::note(n);
            }
            applied.model
        }
    };
    // A model without inputs or outputs still has poles and modes: they are what one asks
    // of it (the report says there are no pairs).
    let label = flexdyn::pipeline::method_label(&model);
    let pose = at
        .map(|t| flexdyn::pose::Pose::parse(t, &model))
        .transpose()?;
    let (nm, op) = flexdyn::pose::linear_model_posed(&model, pose.as_ref())?;
    let (mut report, an) = flexdyn::analyze::analyze(&model.name, &label, &nm)?;
    report.operating_point = op;
    if let Some(dir) = plot {
        let curves = flexdyn::analyze::bode_curves(&report, &an)?;
        cli::analyze::bode_plots(&mut files, dir, &model, &report, &curves, false)?;
    }
    emit(files, &report, json)
}

/// Render the report, commit the plots, then print.
fn emit(
    files: output::Outputs,
    report: &flexdyn::analyze::Report,
    json: bool,
) -> Result<(), Error> {
    let text = if json {
        let s = serde_json::to_string_pretty(report).map_err(|e| Error::Numeric(e.to_string()))?;
        format!("{s}\n")
    } else {
        cli::analyze::text(report)
    };
    files.commit()?;
    output::stdout(&text)
}

fn compare(model: &flexdyn::Model, json: bool, plot: Option<&Path>) -> Result<(), Error> {
    let c = flexdyn::compare::compare(model)?;
    let mut files = output::Outputs::new();
    if let Some(dir) = plot {
        cli::compare::plots(&mut files, dir, model, &c)?;
    }
    let text = if json {
        let s = serde_json::to_string_pretty(&c).map_err(|e| Error::Numeric(e.to_string()))?;
        format!("{s}\n")
    } else {
        cli::compare::text(&c)
    };
    files.commit()?;
    output::stdout(&text)
}
