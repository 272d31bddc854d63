//! Codegen stage, experiments: each `experiment` block of the file as a type implementing
//! `flexdyn::runtime::sim::experiment::Experiment` — its duration, sample interval, input
//! laws (straight-line Rust of `t`, the parameters and, for a feedback law, the outputs)
//! and their switching functions — so the runtime simulates a generated model's
//! experiments as `flexdyn simulate` does the file's.

use proc_macro2::{Ident, TokenStream};
use quote::{format_ident, quote};

use super::emit::{float, index};
use super::params::{expr_with, param_path};
use crate::ast::{BinOp, Expr, ExprKind};
use crate::model::{Experiment, Model};

/// What a name in a law is.
enum Name {
    T,
    Output(usize),
    Input(usize),
    Param,
}

fn resolve(model: &Model, name: &str) -> Name {
    if name == "t" {
        Name::T
    } else if model.param_index(name).is_some() || name == "pi" {
        Name::Param
    } else if let Some(i) = model.outputs.iter().position(|o| o.name == name) {
        Name::Output(i)
    } else if let Some(j) = model.inputs.iter().position(|i| i.name == name) {
        Name::Input(j)
    } else {
        Name::Param
    }
}

/// Whether `e` names `t` (directly, not through a parameter).
fn reads_t(model: &Model, e: &Expr) -> bool {
    any_name(e, &|n| matches!(resolve(model, n), Name::T))
}

fn any_name(e: &Expr, f: &dyn Fn(&str) -> bool) -> bool {
    match &e.kind {
        ExprKind::Num(_) => false,
        ExprKind::Name(id) => f(&id.name),
        ExprKind::Unary(_, a) | ExprKind::WithUnit(a, _) => any_name(a, f),
        ExprKind::Binary(_, a, b) => any_name(a, f) || any_name(b, f),
        ExprKind::Call(_, args) => args.iter().any(|a| any_name(a, f)),
        ExprKind::If(c, a, b) => any_name(c, f) || any_name(a, f) || any_name(b, f),
    }
}

/// The switching functions of time of `e` (those that read neither outputs nor inputs:
/// a state-dependent condition is left to the integrator's error control).
fn switching(model: &Model, e: &Expr, out: &mut Vec<Expr>) {
    let time_only = |x: &Expr| {
        reads_t(model, x)
            && !any_name(x, &|n| {
                matches!(resolve(model, n), Name::Output(_) | Name::Input(_))
            })
    };
    let difference = |a: &Expr, b: &Expr| Expr {
        kind: ExprKind::Binary(BinOp::Sub, Box::new(a.clone()), Box::new(b.clone())),
        span: e.span,
    };
    match &e.kind {
        ExprKind::Num(_) | ExprKind::Name(_) => {}
        ExprKind::Unary(_, a) | ExprKind::WithUnit(a, _) => switching(model, a, out),
        ExprKind::Binary(op, a, b) => {
            if matches!(
                op,
                BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
            ) {
                let g = difference(a, b);
                if time_only(&g) {
                    out.push(g);
                }
            }
            switching(model, a, out);
            switching(model, b, out);
        }
        ExprKind::Call(f, args) => {
            match (f.name.as_str(), args.as_slice()) {
                ("sign" | "abs", [x]) if time_only(x) => out.push(x.clone()),
                ("min" | "max", [a, b]) => {
                    let g = difference(a, b);
                    if time_only(&g) {
                        out.push(g);
                    }
                }
                _ => {}
            }
            for a in args {
                switching(model, a, out);
            }
        }
        ExprKind::If(c, a, b) => {
            for x in [c, a, b] {
                switching(model, x, out);
            }
        }
    }
}

/// Whether `e` is constant between the switch times of its switching functions: `t` only
/// inside conditions and `sign`, no output.
fn piecewise_constant(model: &Model, e: &Expr) -> bool {
    match &e.kind {
        ExprKind::Num(_) => true,
        ExprKind::Name(id) => matches!(resolve(model, &id.name), Name::Param | Name::Input(_)),
        ExprKind::Unary(_, a) | ExprKind::WithUnit(a, _) => piecewise_constant(model, a),
        ExprKind::Binary(op, a, b) => {
            matches!(
                op,
                BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne
            ) && !any_name(e, &|n| matches!(resolve(model, n), Name::Output(_)))
                || piecewise_constant(model, a) && piecewise_constant(model, b)
        }
        ExprKind::Call(f, args) => {
            f.name == "sign" && !any_name(e, &|n| matches!(resolve(model, n), Name::Output(_)))
                || args.iter().all(|a| piecewise_constant(model, a))
        }
        ExprKind::If(c, a, b) => {
            piecewise_constant(model, c)
                && piecewise_constant(model, a)
                && piecewise_constant(model, b)
        }
    }
}

/// The order in which the laws are evaluated: a law that names another input after it
/// (the check stage refuses cycles).
fn order(model: &Model, laws: &[Expr]) -> Vec<usize> {
    let n = laws.len();
    let deps: Vec<Vec<usize>> = laws
        .iter()
        .map(|e| {
            (0..n)
                .filter(|&j| {
                    any_name(
                        e,
                        &|name| matches!(resolve(model, name), Name::Input(k) if k == j),
                    )
                })
                .collect()
        })
        .collect();
    let mut done = vec![false; n];
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let before = out.len();
        for i in 0..n {
            if !done[i] && deps[i].iter().all(|&j| done[j] || j == i) {
                done[i] = true;
                out.push(i);
            }
        }
        if out.len() == before {
            // A cycle the check stage would have refused: evaluate in file order.
            out.extend((0..n).filter(|&i| !done[i]));
            break;
        }
    }
    out
}

fn type_name(name: &str) -> Ident {
    let camel: String = name
        .split('_')
        .filter(|w| !w.is_empty())
        .map(|w| {
            let mut c = w.chars();
            c.next()
                .map_or(String::new(), |f| f.to_uppercase().chain(c).collect())
        })
        .collect();
    format_ident!(
        "{}",
        if camel.is_empty() {
            "Experiment".into()
        } else {
            camel
        }
    )
}

fn one(model: &Model, names: &[Ident], e: &Experiment) -> TokenStream {
    let p = quote!(p);
    let spell = |id: &crate::ast::Ident| match resolve(model, &id.name) {
        Name::T => quote!(t),
        Name::Output(i) => {
            let i = index(i);
            quote!(y.get(#i).copied().unwrap_or(f64::NAN))
        }
        Name::Input(j) => {
            let j = index(j);
            quote!(u[#j])
        }
        Name::Param => param_path(&p, model, names, &id.name),
    };
    let ty = type_name(&e.name);
    let name = &e.name;
    let duration = expr_with(&e.duration.expr, &spell);
    let sample = expr_with(&e.sample.expr, &spell);
    let laws: Vec<TokenStream> = order(model, &e.inputs)
        .into_iter()
        .map(|j| {
            let v = expr_with(&e.inputs[j], &spell);
            let j = index(j);
            quote!(u[#j] = #v;)
        })
        .collect();
    let mut g = Vec::new();
    for law in &e.inputs {
        switching(model, law, &mut g);
    }
    let ng = index(g.len());
    let g: Vec<TokenStream> = g
        .iter()
        .enumerate()
        .map(|(k, x)| {
            let v = expr_with(x, &spell);
            let k = index(k);
            quote!(g[#k] = #v;)
        })
        .collect();
    let reads = e
        .inputs
        .iter()
        .any(|x| any_name(x, &|n| matches!(resolve(model, n), Name::Output(_))));
    let constant = e.inputs.iter().all(|x| piecewise_constant(model, x));
    let doc = format!(
        " `experiment {name}` of the file: {} s sampled every {} s{}.",
        e.duration.value,
        e.sample.value,
        if reads {
            ", a feedback law of the outputs"
        } else {
            ""
        }
    );
    let zero = float(0.0);
    quote! {
        #[doc = #doc]
        #[derive(Clone, Copy, Debug, Default, PartialEq)]
        pub struct #ty(pub super::Params);

        impl ::flexdyn::runtime::sim::experiment::Experiment for #ty {
            fn name(&self) -> &str { #name }
            fn duration(&self) -> f64 { let p = &self.0; #duration }
            fn sample(&self) -> f64 { let p = &self.0; #sample }
            fn inputs(&self) -> usize { super::NU }
            fn reads_outputs(&self) -> bool { #reads }
            fn piecewise_constant(&self) -> bool { #constant }
            fn law(&self, t: f64, y: &[f64], u: &mut [f64]) {
                let p = &self.0;
                if u.len() < super::NU {
                    return;
                }
                for x in u.iter_mut() {
                    *x = #zero;
                }
                #(#laws)*
            }
            fn switching_functions(&self) -> usize { #ng }
            fn switching(&self, t: f64, g: &mut [f64]) {
                let p = &self.0;
                if g.len() < #ng {
                    return;
                }
                #(#g)*
            }
        }
    }
}

/// `pub mod experiments { … }`: one type per experiment without `initial` values (those
/// start from a deflected state that only the file's front end computes, so they are left
/// out and the module docs say so).
pub(crate) fn experiments(model: &Model, names: &[Ident]) -> TokenStream {
    let (generated, left_out): (Vec<&Experiment>, Vec<&Experiment>) =
        model.experiments.iter().partition(|e| e.initial.is_empty());
    let items: Vec<TokenStream> = generated.iter().map(|e| one(model, names, e)).collect();
    let mut doc = String::from(
        " The file's experiments, one type each (`Params` inside): run them with \
         `flexdyn::simulate::run_generated`.",
    );
    if !left_out.is_empty() {
        let left: Vec<&str> = left_out.iter().map(|e| e.name.as_str()).collect();
        doc += &format!(
            " Not generated (they start from `initial` values): {}.",
            left.join(", ")
        );
    }
    quote! {
        #[doc = #doc]
        pub mod experiments {
            #(#items)*
        }
    }
}
