//! The command's rendering stage: text, JSON, CSV and SVG renderings of what the library
//! computed, and the file writer. Private to the binary: not the library's API.

pub mod analyze;
pub mod codegen;
pub mod compare;
pub mod figure;
pub mod fit;
pub mod fit_plot;
pub mod output;
pub mod plot;
pub mod report;
pub mod sim_plot;
pub mod simulate;
pub mod summary;
pub mod sweep;
pub mod sweep_plot;
pub mod units;
