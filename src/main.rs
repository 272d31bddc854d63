//! The `flexdyn` command: wires the stages together and renders their results.

use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

mod codegen_cmd;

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
    /// input/output pair, and Bode plots. [not built yet]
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
    },
    /// Run an experiment in time: outputs sampled from 0 to its duration. [not built yet]
    Simulate {
        file: PathBuf,
        #[arg(long)]
        experiment: Option<String>,
        #[arg(long)]
        method: Option<String>,
        #[arg(long)]
        csv: Option<PathBuf>,
        #[arg(long)]
        plot: Option<PathBuf>,
        #[arg(long)]
        json: bool,
    },
    /// Every discretisation method at rising orders against the exact solution. [not built yet]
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
    /// Fit modal damping ratios to measured data. [not built yet]
    Fit {
        file: PathBuf,
        #[arg(long)]
        data: PathBuf,
        #[arg(long)]
        json: bool,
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
        Command::Analyze { .. } => not_built("analyze"),
        Command::Simulate { .. } => not_built("simulate"),
        Command::Compare { .. } => not_built("compare"),
        Command::Sweep { .. } => not_built("sweep"),
        Command::Fit { .. } => not_built("fit"),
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
            print!("{}", flexdyn::summary::summary(&l.model, &l.source.name));
            ExitCode::SUCCESS
        }
        None => ExitCode::from(2),
    }
}
