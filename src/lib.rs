//! The flexdyn facade: re-exports the language, the runtime and the macro.
pub use flexdyn_dsl as dsl;
/// `flexdyn::model!("path/to/model.flex")`: the model's equations of motion as Rust code,
/// generated at compile time (README, "Generated code").
pub use flexdyn_macros::model;
pub use flexdyn_runtime as runtime;
pub use nalgebra;

pub mod analyze;
pub mod compare;
pub mod exact_model;
pub mod fit;
pub mod fit_plot;
pub mod output;
pub mod pipeline;
pub mod plot;
pub mod sim_plot;
pub mod simulate;
pub mod summary;
