//! The `model!` procedural macro: a thin shim (code generation arrives with issue 5).
