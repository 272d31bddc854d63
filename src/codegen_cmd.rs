//! Rendering stage for `flexdyn codegen`: the code the `model!` macro generates, formatted,
//! or (`--stats`) the operation count of each generated function.

use std::path::Path;
use std::process::ExitCode;

pub fn codegen(path: &Path, stats: bool) -> ExitCode {
    let Some(l) = super::load(path) else {
        return ExitCode::from(2);
    };
    let generated = match flexdyn::dsl::codegen::generate_with_stats(&l.model, &l.source) {
        Ok(g) => g,
        Err(d) => {
            eprint!("{}", l.source.render_all(&d));
            return ExitCode::from(2);
        }
    };
    if stats {
        let width = generated
            .stats
            .iter()
            .map(|s| s.name.len())
            .max()
            .unwrap_or(0);
        let mut table = format!("{:width$}  ops\n", "function");
        for s in &generated.stats {
            table.push_str(&format!("{:width$}  {:>3}\n", s.name, s.ops));
        }
        let total: usize = generated.stats.iter().map(|s| s.ops).sum();
        table.push_str(&format!("{:width$}  {total:>3}\n", "total"));
        flexdyn::output::stdout(&table);
        return ExitCode::SUCCESS;
    }
    match flexdyn::dsl::codegen::pretty(&generated.tokens) {
        Ok(code) => {
            flexdyn::output::stdout(&code);
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("flexdyn codegen: internal error: the generated code does not parse: {e}");
            ExitCode::from(1)
        }
    }
}
