//! Rendering stage for `flexdyn codegen`: the code the `model!` macro generates, formatted,
//! or (`--stats`) the operation count of each generated function.

use flexdyn::Error;

/// `flexdyn codegen FILE [--stats]`.
pub fn codegen(l: &flexdyn::Loaded, stats: bool) -> Result<(), Error> {
    let generated = flexdyn::dsl::codegen::generate_with_stats(&l.model, &l.source)?;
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
        return super::output::stdout(&table);
    }
    let code = flexdyn::dsl::codegen::pretty(&generated.tokens).map_err(|e| {
        Error::Numeric(format!(
            "flexdyn codegen: internal error: the generated code does not parse: {e}"
        ))
    })?;
    super::output::stdout(&code)
}
