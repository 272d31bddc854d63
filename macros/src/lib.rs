//! Compile-time stage of the pipeline: the `model!` procedural macro, a thin shim —
//! parse the literal, read the file, hand it to `flexdyn_dsl::codegen::generate`, and turn
//! every failure into a compile error. Nothing here knows about mechanics.

use proc_macro::TokenStream;
use proc_macro2::{Span, TokenStream as TokenStream2};
use quote::quote;
use std::path::{Path, PathBuf};
use syn::LitStr;

/// `flexdyn::model!("models/arm.flex")`: a module named after the model with its equations
/// of motion (see the README, "Generated code"). The path is relative to the calling crate's
/// `Cargo.toml`; cargo rebuilds when the file changes. Errors in the file are compile errors
/// that name `file:line:col`.
#[proc_macro]
pub fn model(input: TokenStream) -> TokenStream {
    expand(input.into())
        .unwrap_or_else(syn::Error::into_compile_error)
        .into()
}

/// The expansion as an ordinary function: `Err` becomes `compile_error!`s at the literal.
fn expand(input: TokenStream2) -> syn::Result<TokenStream2> {
    if input.is_empty() {
        return Err(syn::Error::new(
            Span::call_site(),
            "expected the path of a .flex file: `flexdyn::model!(\"models/arm.flex\")`",
        ));
    }
    let lit: LitStr = syn::parse2(input).map_err(|e| {
        syn::Error::new(
            e.span(),
            "expected one string literal, the path of a .flex file relative to Cargo.toml",
        )
    })?;
    let written = lit.value();
    let span = lit.span();
    if written.is_empty() {
        return Err(syn::Error::new(span, "the path is empty"));
    }
    if Path::new(&written).is_absolute() {
        return Err(syn::Error::new(
            span,
            format!(
                "`{written}` is absolute; give the path relative to the crate's Cargo.toml \
                 so that the crate builds on another machine"
            ),
        ));
    }
    let dir = std::env::var_os("CARGO_MANIFEST_DIR").ok_or_else(|| {
        syn::Error::new(
            span,
            "CARGO_MANIFEST_DIR is not set (is this built by cargo?)",
        )
    })?;
    let path = PathBuf::from(dir).join(&written);
    // The message names the path as written: the absolute one differs between machines.
    let bytes = std::fs::read(&path).map_err(|e| {
        syn::Error::new(
            span,
            format!("cannot read `{written}` (relative to the crate's Cargo.toml): {e}"),
        )
    })?;
    // Cargo tracks the file through this; without it an edit to the model would not
    // rebuild the crate. `include_bytes!` where the text is not UTF-8 (it still tracks it).
    let abs = path.to_string_lossy().into_owned();
    let track = if std::str::from_utf8(&bytes).is_ok() {
        quote!(
            const _: &str = ::core::include_str!(#abs);
        )
    } else {
        quote!(
            const _: &[u8] = ::core::include_bytes!(#abs);
        )
    };
    let result = flexdyn_dsl::load_bytes(&written, &bytes)
        .map_err(|e| (e.source, e.diagnostics))
        .and_then(|l| {
            flexdyn_dsl::codegen::generate(&l.model, &l.source).map_err(|d| (l.source, d))
        });
    match result {
        Ok(code) => Ok(quote!(#track #code)),
        Err((source, diagnostics)) => {
            // Every error, each its own compile error (all are shown at once).
            let mut errors = diagnostics
                .errors()
                .map(|d| syn::Error::new(span, message(&source, d)));
            let mut all = errors.next().unwrap_or_else(|| {
                syn::Error::new(span, format!("`{written}` is not a valid model"))
            });
            for e in errors {
                all.combine(e);
            }
            let errs = all.into_compile_error();
            Ok(quote!(#track #errs))
        }
    }
}

/// `file:line:col: message`, then the line of the model with a caret under the offending
/// text and any help — what the command line prints, compacted for a compiler message.
fn message(source: &flexdyn_dsl::SourceFile, d: &flexdyn_dsl::Diagnostic) -> String {
    let (line, col) = source.line_col(d.span.start);
    let mut msg = format!("{}:{line}:{col}: {}", source.name, d.message);
    if let Some(text) = source.text.lines().nth(line.saturating_sub(1)) {
        let (end_line, end_col) = source.line_col(d.span.end);
        let width = if end_line == line && end_col > col {
            end_col - col
        } else {
            1
        };
        let number = line.to_string();
        let pad = " ".repeat(number.len());
        msg.push_str(&format!(
            "\n{number} | {text}\n{pad} | {}{} {}",
            " ".repeat(col - 1),
            "^".repeat(width),
            d.label
        ));
    }
    if let Some(h) = &d.help {
        msg.push_str(&format!("\n= help: {h}"));
    }
    msg
}
