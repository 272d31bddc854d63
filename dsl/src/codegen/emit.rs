//! Codegen stage, inner step: one sym `Tape` becomes straight-line Rust — one `let tN = …;`
//! per live operation, operands always a temporary, a literal or a plain load, so no
//! precedence or evaluation-order question arises in the emitted text.
//!
//! One rewrite happens on the way out. The chain's mass matrix and velocity terms are full of
//! `cos(q_i − q_j)` and `sin(q_i − q_j)`: n(n−1)/2 distinct angle differences, each of which
//! would cost a libm call. By the angle-addition formulas they are products of the n sines and
//! cosines of the coordinates themselves, computed once (`f64::sin_cos(q[i])`), which turns
//! O(n²) transcendental calls into O(n) and three flops each. The symbolic engine keeps the
//! contracted form on purpose (it is canonical and short); the expansion is only a better way
//! to evaluate it.

use proc_macro2::{Ident, Literal, Span, TokenStream};
use quote::{format_ident, quote};
use std::collections::BTreeSet;
use std::str::FromStr;

use crate::functions::RustSpelling;
use crate::sym::{Expr, Func, Op, Var, compile};

/// Straight-line code for a list of expressions.
pub(crate) struct Emitted {
    /// The `let` statements, in evaluation order.
    pub body: TokenStream,
    /// One value per input expression: a temporary, a literal or a plain load.
    pub values: Vec<TokenStream>,
    /// Arithmetic operations and elementary-function calls in `body` (a `sin_cos` counts as
    /// two calls; loads and literals count nothing).
    pub ops: usize,
}

/// How each variable is read in the function being generated; `None` when the function has
/// no such argument (the caller turns that into a diagnostic).
pub(crate) trait Spelling {
    fn load(&self, v: Var) -> Option<Load>;
}

/// A load is either written in place (`p.l`, `q[2]`) or, when it costs something (a derived
/// parameter is a method call), bound once to a temporary.
pub(crate) enum Load {
    Inline(TokenStream),
    Bound(TokenStream),
}

/// How a `sin`/`cos` of coordinates is evaluated from the per-coordinate sines and cosines.
#[derive(Clone, Copy)]
enum Trig {
    /// `sin q_i` or `cos q_i`.
    Single(Func, u32),
    /// `f(q_i ± q_j)`; `plus` for the sum.
    Pair(Func, u32, u32, bool),
}

/// A literal for an `f64` that reads back bit for bit (Rust's shortest round-trip form, with
/// an exponent where that is shorter, `1e-20`). A negative one is `-` and the literal: it
/// only ever stands as a whole operand, where unary minus binds tighter than any operator.
pub(crate) fn float(x: f64) -> TokenStream {
    if x.is_nan() {
        return quote!(f64::NAN);
    }
    if x.is_infinite() {
        return if x > 0.0 {
            quote!(f64::INFINITY)
        } else {
            quote!(f64::NEG_INFINITY)
        };
    }
    if x == std::f64::consts::PI {
        return quote!(::core::f64::consts::PI);
    }
    let text = format!("{:?}", x.abs());
    let lit = Literal::from_str(&text).unwrap_or_else(|_| Literal::f64_unsuffixed(x.abs()));
    if x.is_sign_negative() {
        quote!(-#lit)
    } else {
        quote!(#lit)
    }
}

pub(crate) fn index(i: usize) -> Literal {
    Literal::usize_unsuffixed(i)
}

fn temp(k: usize) -> Ident {
    format_ident!("t{}", k)
}

fn sin_ident(i: u32) -> Ident {
    format_ident!("s{}", i)
}

fn cos_ident(i: u32) -> Ident {
    format_ident!("c{}", i)
}

/// Compile `exprs` into one tape and write it out. `Err` names a variable the function has
/// no argument for.
pub(crate) fn straight_line(exprs: &[Expr], names: &dyn Spelling) -> Result<Emitted, Var> {
    let tape = compile(exprs);
    let ops = tape.ops();
    let coord = |k: u32| match ops.get(k as usize) {
        Some(Op::Load(Var::Coord(i))) => Some(*i),
        _ => None,
    };
    // Which trig ops are evaluated from the per-coordinate sines and cosines.
    let trig: Vec<Option<Trig>> = ops
        .iter()
        .map(|op| match *op {
            Op::Func(f @ (Func::Sin | Func::Cos), a) => {
                if let Some(i) = coord(a) {
                    return Some(Trig::Single(f, i));
                }
                match ops.get(a as usize) {
                    Some(&Op::Sub(x, y)) => Some(Trig::Pair(f, coord(x)?, coord(y)?, false)),
                    Some(&Op::Add(x, y)) => Some(Trig::Pair(f, coord(x)?, coord(y)?, true)),
                    _ => None,
                }
            }
            _ => None,
        })
        .collect();
    // Liveness, backwards from the outputs: a rewritten trig op reads no temporaries.
    let mut live = vec![false; ops.len()];
    for &o in tape.outputs() {
        if let Some(l) = live.get_mut(o as usize) {
            *l = true;
        }
    }
    let mut angles: BTreeSet<u32> = BTreeSet::new();
    for k in (0..ops.len()).rev() {
        if !live[k] {
            continue;
        }
        match trig[k] {
            Some(Trig::Single(_, i)) => {
                angles.insert(i);
            }
            Some(Trig::Pair(_, i, j, _)) => {
                angles.insert(i);
                angles.insert(j);
            }
            None => {
                for a in ops[k].operands() {
                    if let Some(l) = live.get_mut(a as usize) {
                        *l = true;
                    }
                }
            }
        }
    }

    // What each temporary is called at its uses.
    let mut value: Vec<TokenStream> = Vec::with_capacity(ops.len());
    let mut body = TokenStream::new();
    let mut count = 0;
    for &i in &angles {
        let (s, c) = (sin_ident(i), cos_ident(i));
        let qi = match names.load(Var::Coord(i)) {
            Some(Load::Inline(t) | Load::Bound(t)) => t,
            None => return Err(Var::Coord(i)),
        };
        body.extend(quote!(let (#s, #c) = f64::sin_cos(#qi);));
        count += 2;
    }
    // Temporaries are numbered in the order they are bound, so the text reads t0, t1, ….
    let mut next = 0;
    let mut fresh = || {
        next += 1;
        temp(next - 1)
    };
    for (k, op) in ops.iter().enumerate() {
        // Operands are always earlier temporaries, so `value[a]` exists.
        let v = |a: u32| value.get(a as usize).cloned().unwrap_or_default();
        let rhs = match *op {
            Op::Const(c) => {
                value.push(float(c));
                continue;
            }
            Op::Load(var) => {
                match names.load(var) {
                    Some(Load::Inline(tokens)) => value.push(tokens),
                    Some(Load::Bound(tokens)) if live[k] => {
                        let t = fresh();
                        body.extend(quote!(let #t = #tokens;));
                        value.push(quote!(#t));
                    }
                    Some(Load::Bound(_)) => value.push(TokenStream::new()),
                    // A variable the function has no argument for is an error only where
                    // it is actually read.
                    None if live[k] => return Err(var),
                    None => value.push(TokenStream::new()),
                }
                continue;
            }
            _ if !live[k] => {
                value.push(TokenStream::new());
                continue;
            }
            _ if trig[k].is_some() => match trig[k] {
                Some(Trig::Single(Func::Sin, i)) => {
                    value.push(sin_ident(i).into_token_stream());
                    continue;
                }
                Some(Trig::Single(_, i)) => {
                    value.push(cos_ident(i).into_token_stream());
                    continue;
                }
                Some(Trig::Pair(f, i, j, plus)) => {
                    let (si, ci, sj, cj) = (sin_ident(i), cos_ident(i), sin_ident(j), cos_ident(j));
                    count += 3;
                    match (f, plus) {
                        (Func::Cos, false) => quote!(#ci * #cj + #si * #sj),
                        (Func::Cos, true) => quote!(#ci * #cj - #si * #sj),
                        (_, false) => quote!(#si * #cj - #ci * #sj),
                        (_, true) => quote!(#si * #cj + #ci * #sj),
                    }
                }
                None => TokenStream::new(),
            },
            Op::Add(a, b) => {
                count += 1;
                let (a, b) = (v(a), v(b));
                quote!(#a + #b)
            }
            Op::Sub(a, b) => {
                count += 1;
                let (a, b) = (v(a), v(b));
                quote!(#a - #b)
            }
            Op::Mul(a, b) => {
                count += 1;
                let (a, b) = (v(a), v(b));
                quote!(#a * #b)
            }
            Op::Div(a, b) => {
                count += 1;
                let (a, b) = (v(a), v(b));
                quote!(#a / #b)
            }
            Op::Neg(a) => {
                count += 1;
                let a = v(a);
                quote!(-#a)
            }
            Op::Powi(a, n) => {
                count += 1;
                let a = v(a);
                quote!(f64::powi(#a, #n))
            }
            Op::Powf(a, x) => {
                count += 1;
                let (a, x) = (v(a), float(x));
                quote!(f64::powf(#a, #x))
            }
            Op::Pow(a, b) => {
                count += 1;
                let (a, b) = (v(a), v(b));
                quote!(f64::powf(#a, #b))
            }
            Op::Sqrt(a) => {
                count += 1;
                let a = v(a);
                quote!(f64::sqrt(#a))
            }
            Op::Func(f, a) => {
                count += 1;
                let a = v(a);
                function(f, &a)
            }
        };
        let t = fresh();
        body.extend(quote!(let #t = #rhs;));
        value.push(quote!(#t));
    }
    let values = tape
        .outputs()
        .iter()
        .map(|&o| value.get(o as usize).cloned().unwrap_or_default())
        .collect();
    Ok(Emitted {
        body,
        values,
        ops: count,
    })
}

use quote::ToTokens as _;

/// An elementary function applied to a simple operand (a temporary, literal or load, so it
/// may be repeated).
fn function(f: Func, a: &TokenStream) -> TokenStream {
    match crate::functions::lookup(f.name()).map(|d| d.rust) {
        Some(RustSpelling::F64(name)) => {
            let name = Ident::new(name, Span::call_site());
            quote!(f64::#name(#a))
        }
        // `f64::signum` maps ±0 to ±1; the language's sign(0) is 0 (as `Func::apply_f64`).
        Some(RustSpelling::Sign) => {
            quote!(if #a > 0.0 { 1.0 } else if #a < 0.0 { -1.0 } else { #a })
        }
        // Every symbolic function is a function of the language (tested in `functions`).
        None => quote!(f64::NAN),
    }
}
