//! The flexdyn library: a `.flex` model in, numbers out — loading a file and overriding its
//! method, the numeric linear model, linear analysis with checked zeros, the exact solution,
//! the method comparison and experiments in time, for a model read at run time or generated
//! at compile time by [`model!`]. The `flexdyn` command is a thin layer over it that parses
//! arguments and renders.
//!
//! ```
//! let model = flexdyn::load_str("arm.flex", include_str!("../examples/seed_arm.flex"))?;
//! let report = flexdyn::analyze::analyze_model(&model)?;
//! assert_eq!(report.dof, 4);
//! let run = flexdyn::simulate::run(&model, &Default::default(), &mut |_| {}, None)?;
//! assert_eq!(run.record.t.len(), 2001);
//! # Ok::<(), flexdyn::Error>(())
//! ```
#![warn(missing_docs)]

pub use flexdyn_dsl as dsl;
/// `flexdyn::model!("path/to/model.flex")`: the model's equations of motion as Rust code,
/// generated at compile time (README, "Generated code").
pub use flexdyn_macros::model;
pub use flexdyn_runtime as runtime;
pub use nalgebra;

pub mod analyze;
pub mod chain;
pub mod compare;
pub mod error;
pub mod exact_model;
pub mod fit;
pub mod generated;
mod lumped_terms;
pub mod method;
pub mod pipeline;
pub mod pose;
pub mod simulate;
pub mod sweep;

pub use error::{Error, Result};
pub use flexdyn_dsl::{Loaded, Model};
pub use method::Method;

/// Largest model file read, bytes: far above any hand-written model, small enough that a
/// mistaken `/dev/zero` or a log file is refused at once.
pub const MAX_FILE_BYTES: u64 = 4 << 20;

/// Read and check a model file. Every diagnostic of an invalid file is in the error
/// ([`Error::Invalid`]); warnings of a valid one are in [`Loaded::warnings`]. Only regular
/// files of at most [`MAX_FILE_BYTES`] are read (a FIFO or a device is refused before it
/// can block or grow without bound).
pub fn load(path: &std::path::Path) -> Result<Loaded> {
    use std::io::Read as _;
    let name = path.display().to_string();
    let cannot = |e: &dyn std::fmt::Display| Error::Usage(format!("cannot read {name}: {e}"));
    // Stat before opening: opening a FIFO without a writer blocks.
    if !std::fs::metadata(path).map_err(|e| cannot(&e))?.is_file() {
        return Err(cannot(&"not a regular file"));
    }
    let file = std::fs::File::open(path).map_err(|e| cannot(&e))?;
    let meta = file.metadata().map_err(|e| cannot(&e))?;
    if !meta.is_file() {
        return Err(cannot(&"not a regular file"));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(cannot(&format!(
            "{} bytes, more than the limit of {MAX_FILE_BYTES} bytes for a model file",
            meta.len()
        )));
    }
    let mut bytes = Vec::new();
    // The bound holds even if the file grows while it is read.
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| cannot(&e))?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(cannot(&format!(
            "more than the limit of {MAX_FILE_BYTES} bytes for a model file"
        )));
    }
    Ok(dsl::load_bytes(&name, &bytes)?)
}

/// Check a model from text (`name` is what diagnostics call the file).
pub fn load_str(name: &str, text: &str) -> Result<Model> {
    Ok(dsl::load_str(name, text)?.model)
}
