//! Front end of the pipeline: the .flex grammar, AST, checks and diagnostics.
//!
//! ```
//! let src = include_str!("../../examples/seed_arm.flex");
//! let model = flexdyn_dsl::load_str("seed_arm.flex", src).expect("the seed's arm checks clean");
//! assert_eq!(model.model.dof(), 4);
//! ```

#![warn(missing_docs)]

pub mod ast;
pub mod check;
pub mod codegen;
pub mod continuous;
pub mod derive;
pub mod diag;
pub mod eval;
pub mod functions;
mod graph;
pub mod lower;
pub mod model;
// pest_derive generates `Rule` and `Rule::all_rules` without docs; the grammar is
// described in grammar.pest and shared/spec/flex-language.md.
#[allow(missing_docs)]
pub mod parse;
mod shape;
pub mod sym;
pub mod units;

#[cfg(test)]
mod front_tests;

pub use diag::{Category, Diagnostic, Diagnostics, Severity, SourceFile};
pub use model::Model;

/// A checked model together with its source (for later diagnostics) and its warnings.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The resolved model, values in SI.
    pub model: Model,
    /// The file it was read from, for diagnostics of later stages.
    pub source: SourceFile,
    /// The warnings of parsing and checking (no errors).
    pub warnings: Diagnostics,
}

/// A model that failed to load: the source and every diagnostic.
#[derive(Clone, Debug)]
pub struct LoadError {
    /// The file that was read.
    pub source: SourceFile,
    /// Every error and warning found, in source order.
    pub diagnostics: Diagnostics,
}

impl LoadError {
    /// Every diagnostic rendered with file:line:col, the line and a caret.
    pub fn render(&self) -> String {
        self.source.render_all(&self.diagnostics)
    }
}

/// Parse and check a model from raw bytes (the file as read): non-UTF-8 input is refused
/// with a located error, not a panic.
pub fn load_bytes(name: &str, bytes: &[u8]) -> Result<Loaded, LoadError> {
    // The byte-order mark is skipped here too, so that offsets agree with `load_str`'s.
    let bytes = bytes.strip_prefix("\u{feff}".as_bytes()).unwrap_or(bytes);
    match std::str::from_utf8(bytes) {
        Ok(text) => load_str(name, text),
        Err(e) => {
            let at = e.valid_up_to();
            let text = String::from_utf8_lossy(bytes).into_owned();
            // Offsets in the lossy text differ after the bad byte; the valid prefix is identical.
            let d = Diagnostic::error(
                diag::Span::new(at, at + 1),
                format!("the file is not valid UTF-8 (invalid byte at offset {at})"),
                "invalid UTF-8 here",
            )
            .with_help("save the model as UTF-8 text")
            .with_category(Category::Syntax);
            Err(LoadError {
                source: SourceFile::new(name, text),
                diagnostics: Diagnostics(vec![d]),
            })
        }
    }
}

/// Parse and check a model from text. A UTF-8 byte-order mark at the start is skipped (some
/// Windows editors write one): the source, and so every span and column, starts after it.
pub fn load_str(name: &str, text: &str) -> Result<Loaded, LoadError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let source = SourceFile::new(name, text);
    let (file, mut diags) = parse::parse(text);
    let (model, check_diags) = check::check(&file);
    // Syntax errors in one statement make names defined there unknown elsewhere; report
    // the check's findings only where they do not echo a syntax error.
    if diags.has_errors() {
        let syntax_only = check_diags
            .0
            .into_iter()
            .filter(|d| !d.category.may_echo_syntax_error());
        diags.0.extend(syntax_only);
        diags.sort();
        return Err(LoadError {
            source,
            diagnostics: diags,
        });
    }
    diags.extend(check_diags);
    diags.sort();
    match model {
        Some(model) if !diags.has_errors() => Ok(Loaded {
            model,
            source,
            warnings: diags,
        }),
        _ => Err(LoadError {
            source,
            diagnostics: diags,
        }),
    }
}
