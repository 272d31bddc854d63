//! Codegen stage, parameters: the `Params` struct (one field per independent parameter, in
//! SI, `Default` from the file) and one method per derived parameter, translated from the
//! file's own expression so that changing a field changes everything computed from it.
//!
//! Derived parameters are translated from the syntax tree rather than from the symbolic form
//! because a parameter may use what the equations of motion may not (`if`, comparisons,
//! `min`, `max`): such a parameter is legal as long as no field of the mechanics reads it.

use proc_macro2::{Ident, Span, TokenStream};
use quote::quote;
use std::collections::HashSet;

use super::emit::float;
use crate::ast::{BinOp, Expr, ExprKind, UnOp};
use crate::diag::SourceFile;
use crate::functions::RustSpelling;
use crate::model::{Model, Param};
use crate::units;

/// Words that cannot even be raw identifiers.
const NOT_RAW: [&str; 5] = ["self", "Self", "super", "crate", "_"];

/// Reserved in some edition (`gen` in 2024, `try`, `async`, `dyn` in 2018) or for the future:
/// always written raw, so the code compiles in a crate of any edition.
const RESERVED: [&str; 17] = [
    "abstract", "async", "await", "become", "box", "do", "dyn", "final", "gen", "macro",
    "override", "priv", "try", "typeof", "unsized", "virtual", "yield",
];

/// A Rust identifier for a name of the file: itself where that is a plain identifier, a raw
/// identifier (`r#as`) for a keyword, and `name_` for the few words that cannot be raw.
/// `taken` keeps the spellings unique.
pub(crate) fn ident(name: &str, taken: &mut HashSet<String>) -> Ident {
    let mut base = if NOT_RAW.contains(&name) {
        format!("{name}_")
    } else {
        name.to_string()
    };
    while taken.contains(&base) {
        base.push('_');
    }
    taken.insert(base.clone());
    if syn::parse_str::<Ident>(&base).is_ok() && !RESERVED.contains(&base.as_str()) {
        Ident::new(&base, Span::call_site())
    } else {
        Ident::new_raw(&base, Span::call_site())
    }
}

/// Whether a parameter is a field (its definition reads no other parameter).
pub(crate) fn is_independent(p: &Param) -> bool {
    p.deps.is_empty()
}

/// The Rust spellings of every parameter (fields and methods share one namespace on purpose:
/// a user reading `p.mb()` and `p.l` should never wonder which `l` is meant).
pub(crate) fn param_idents(model: &Model) -> Vec<Ident> {
    let mut taken = HashSet::new();
    model
        .params
        .iter()
        .map(|p| ident(&p.name, &mut taken))
        .collect()
}

/// The text of the parameter's definition as written, for its doc comment.
fn definition_text(source: &SourceFile, p: &Param) -> String {
    let text = source
        .text
        .get(p.expr.span.start..p.expr.span.end)
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    format!("{} = {}", p.name, text)
}

/// The SI value with its unit: `1.61 m`, `80 (dimensionless)`.
fn value_text(p: &Param) -> String {
    match p.dim {
        Some(d) if d.is_none() => format!("{} (dimensionless)", p.value),
        Some(d) => format!("{} {d}", p.value),
        None => format!("{} (no unit given: SI of wherever it is used)", p.value),
    }
}

/// What the doc comment of a parameter baked into quadrature entries adds.
const FROZEN_NOTE: &str = " Frozen in the shape-function integrals computed by quadrature: \
    those entries keep the file's value when this changes (see the module docs).";

/// `pub struct Params`, its `Default` and the derived-parameter methods. `frozen` lists the
/// parameters whose file values some generated entries bake in.
pub(crate) fn params(
    model: &Model,
    source: &SourceFile,
    names: &[Ident],
    frozen: &[usize],
) -> TokenStream {
    let mut fields = TokenStream::new();
    let mut defaults = TokenStream::new();
    let mut methods = TokenStream::new();
    for (i, p) in model.params.iter().enumerate() {
        let name = &names[i];
        let (line, _) = source.line_col(p.span.start);
        let def = definition_text(source, p);
        let value = value_text(p);
        let note = if frozen.contains(&i) { FROZEN_NOTE } else { "" };
        if is_independent(p) {
            let doc = format!(" `{def}` ({}:{line}): {value}.{note}", source.name);
            let value = float(p.value);
            fields.extend(quote!(#[doc = #doc] pub #name: f64,));
            defaults.extend(quote!(#name: #value,));
        } else {
            let doc = format!(
                " `{def}` ({}:{line}): derived, computed from the fields; the file's values give {value}.{note}",
                source.name
            );
            let body = expr(&p.expr, model, names);
            methods.extend(quote! {
                #[doc = #doc]
                #[must_use]
                pub fn #name(&self) -> f64 {
                    #body
                }
            });
        }
    }
    let model_name = &model.name;
    let struct_doc = format!(
        " The parameters of `{model_name}` that are set directly (SI units); \
         `Params::default()` has the values of {}.",
        source.name
    );
    let methods = if methods.is_empty() {
        TokenStream::new()
    } else {
        quote! {
            impl Params {
                #methods
            }
        }
    };
    quote! {
        #[doc = #struct_doc]
        #[derive(::core::clone::Clone, ::core::marker::Copy, ::core::fmt::Debug, ::core::cmp::PartialEq)]
        pub struct Params {
            #fields
        }

        impl ::core::default::Default for Params {
            fn default() -> Self {
                Params { #defaults }
            }
        }

        #methods
    }
}

/// The SI factor of a unit, computed exactly as the check stage computes it so that the
/// method returns the value the file reports.
fn unit_factor(u: &crate::ast::Unit) -> f64 {
    let mut factor = 1.0;
    for t in &u.terms {
        if let Some(def) = t.name.as_ref().and_then(|n| units::lookup(&n.name)) {
            factor *= def.factor.value().powi(t.exp);
        }
    }
    factor
}

/// Binding strength of what [`term`] returns: a child weaker than its context is
/// parenthesised, so the method reads like the file (`self.rho * self.h * self.e * self.l`).
const OR: u8 = 1;
const AND: u8 = 2;
const CMP: u8 = 3;
const ADD: u8 = 4;
const MUL: u8 = 5;
const UNARY: u8 = 6;
const ATOM: u8 = 7;

fn at_least(t: (TokenStream, u8), prec: u8) -> TokenStream {
    let (tokens, p) = t;
    if p >= prec { tokens } else { quote!((#tokens)) }
}

/// An expression of the file as Rust, inside `impl Params` (`self.l`, `self.mb()`).
/// Comparisons and `and`/`or`/`not` become `bool`, as the checker typed them; a checked model
/// never mixes the two, so the result type-checks.
fn expr(e: &Expr, model: &Model, names: &[Ident]) -> TokenStream {
    let this = quote!(self);
    expr_with(e, &|id| param_path(&this, model, names, &id.name))
}

/// A parameter (or `pi`) as Rust, read through `this` (`self`, `p`).
pub(crate) fn param_path(
    this: &TokenStream,
    model: &Model,
    names: &[Ident],
    name: &str,
) -> TokenStream {
    match model.param_index(name) {
        Some(i) => {
            let n = &names[i];
            if is_independent(&model.params[i]) {
                quote!(#this.#n)
            } else {
                quote!(#this.#n())
            }
        }
        // `pi` (and, in a checked parameter, nothing else).
        None => quote!(::core::f64::consts::PI),
    }
}

/// An expression of the file as Rust, every name spelled by `name` (an atom: a path, a
/// call or an indexed slice).
pub(crate) fn expr_with(e: &Expr, name: &dyn Fn(&crate::ast::Ident) -> TokenStream) -> TokenStream {
    term(e, name).0
}

fn term(e: &Expr, name: &dyn Fn(&crate::ast::Ident) -> TokenStream) -> (TokenStream, u8) {
    let rec = |x: &Expr, prec: u8| at_least(term(x, name), prec);
    let literal = |v: f64| (float(v), if v < 0.0 { UNARY } else { ATOM });
    match &e.kind {
        ExprKind::Num(s) => literal(s.parse::<f64>().unwrap_or(f64::NAN)),
        ExprKind::Name(id) => (name(id), ATOM),
        ExprKind::WithUnit(a, u) => {
            let f = unit_factor(u);
            match &a.kind {
                // A number with a unit is one SI value, as in the checker.
                ExprKind::Num(s) => literal(s.parse::<f64>().unwrap_or(f64::NAN) * f),
                _ if f == 1.0 => term(a, name),
                _ => {
                    let (a, f) = (rec(a, MUL), float(f));
                    (quote!(#a * #f), MUL)
                }
            }
        }
        ExprKind::Unary(UnOp::Neg, a) => {
            let a = rec(a, UNARY);
            (quote!(-#a), UNARY)
        }
        ExprKind::Unary(UnOp::Not, a) => {
            let a = rec(a, UNARY);
            (quote!(!#a), UNARY)
        }
        ExprKind::Binary(BinOp::Pow, a, b) => {
            let (a, b) = (rec(a, 0), rec(b, 0));
            (quote!(f64::powf(#a, #b)), ATOM)
        }
        ExprKind::Binary(op, a, b) => {
            let prec = match op {
                BinOp::Or => OR,
                BinOp::And => AND,
                BinOp::Add | BinOp::Sub => ADD,
                BinOp::Mul | BinOp::Div => MUL,
                _ => CMP,
            };
            // Left-associative: the left operand may bind as strongly as the operator, the
            // right one must bind more strongly; comparisons do not chain in Rust.
            let left = if prec == CMP { prec + 1 } else { prec };
            let (a, b) = (rec(a, left), rec(b, prec + 1));
            let tokens = match op {
                BinOp::Add => quote!(#a + #b),
                BinOp::Sub => quote!(#a - #b),
                BinOp::Mul => quote!(#a * #b),
                BinOp::Div => quote!(#a / #b),
                BinOp::Lt => quote!(#a < #b),
                BinOp::Le => quote!(#a <= #b),
                BinOp::Gt => quote!(#a > #b),
                BinOp::Ge => quote!(#a >= #b),
                BinOp::Eq => quote!(#a == #b),
                BinOp::Ne => quote!(#a != #b),
                BinOp::And => quote!(#a && #b),
                _ => quote!(#a || #b),
            };
            (tokens, prec)
        }
        ExprKind::If(c, a, b) => {
            let (c, a, b) = (rec(c, 0), rec(a, 0), rec(b, 0));
            // As an operand an `if` always needs its parentheses.
            (quote!(if #c { #a } else { #b }), 0)
        }
        ExprKind::Call(f, args) => {
            let a: Vec<TokenStream> = args.iter().map(|x| rec(x, 0)).collect();
            let x = a.first().cloned().unwrap_or_else(|| quote!(f64::NAN));
            let y = a.get(1).cloned().unwrap_or_else(|| quote!(f64::NAN));
            let tokens = match crate::functions::lookup(&f.name).map(|d| (d.rust, d.arity)) {
                Some((RustSpelling::F64(name), 1)) => {
                    let name = Ident::new(name, Span::call_site());
                    quote!(f64::#name(#x))
                }
                Some((RustSpelling::F64(name), _)) => {
                    let name = Ident::new(name, Span::call_site());
                    quote!(f64::#name(#x, #y))
                }
                Some((RustSpelling::Sign, _)) => quote!({
                    let x: f64 = #x;
                    if x > 0.0 { 1.0 } else if x < 0.0 { -1.0 } else { x }
                }),
                // The checker refuses unknown functions; NaN keeps this total.
                None => quote!(f64::NAN),
            };
            (tokens, ATOM)
        }
    }
}
