//! The flexdyn facade: re-exports the language, the runtime and the macro.
pub use flexdyn_dsl as dsl;
pub use flexdyn_runtime as runtime;
pub use nalgebra;

pub mod analyze;
pub mod exact_model;
pub mod pipeline;
pub mod plot;
pub mod sim_plot;
pub mod simulate;
pub mod summary;
