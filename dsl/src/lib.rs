//! Front end of the pipeline: the .flex grammar, AST, checks and diagnostics.
