//! Derive stage, first step: field expressions of the resolved model as symbolic expressions.
//!
//! Parameters become `Param(i)` atoms (index into `Model::params`), numbers stay exact
//! (decimal literals are rationals), units become their exact SI factors.

use crate::ast::{self, BinOp, ExprKind, UnOp};
use crate::diag::Diagnostic;
use crate::model::Model;
use crate::sym::{Expr, Rational};

/// Names other than parameters that an expression may use.
#[derive(Clone, Debug, Default)]
pub struct Bindings {
    /// `t`, time (experiments).
    pub time: bool,
    /// `x`, the position along a link (shape functions).
    pub x: Option<Expr>,
}

/// Lower an expression. Conditionals, comparisons and `min`/`max` have no place in the
/// equations of motion; they are refused with a located error.
pub fn lower(model: &Model, e: &ast::Expr, b: &Bindings) -> Result<Expr, Diagnostic> {
    let rec = |x: &ast::Expr| lower(model, x, b);
    let refuse = |what: &str| {
        Diagnostic::error(
            e.span,
            format!("{what} cannot appear in a value the equations of motion use"),
            "not allowed here",
        )
        .with_help(
            "compute it in a parameter that does not feed the mechanics, or use a plain value",
        )
    };
    Ok(match &e.kind {
        ExprKind::Num(s) => Expr::decimal(s).map_err(|_| {
            Diagnostic::error(e.span, "number cannot be read exactly", "unreadable number")
        })?,
        ExprKind::Name(id) => match id.name.as_str() {
            "pi" => Expr::pi(),
            "t" if b.time => Expr::time(),
            "x" if b.x.is_some() => b.x.clone().unwrap_or_default(),
            n => match model.param_index(n) {
                Some(i) => Expr::param(i as u32),
                None => {
                    return Err(Diagnostic::error(
                        id.span,
                        format!("unknown name `{n}`"),
                        "no parameter has this name",
                    ));
                }
            },
        },
        ExprKind::WithUnit(a, u) => {
            let mut f = Expr::one();
            for t in &u.terms {
                let Some(n) = &t.name else { continue };
                let Some(def) = crate::units::lookup(&n.name) else {
                    return Err(Diagnostic::error(
                        n.span,
                        format!("unknown unit `{}`", n.name),
                        "not a unit",
                    ));
                };
                let r = Expr::rational(def.factor.num, def.factor.den)
                    * Expr::pi().powi(i64::from(def.factor.pi));
                f *= r.powi(i64::from(t.exp));
            }
            rec(a)? * f
        }
        ExprKind::Unary(UnOp::Neg, a) => -rec(a)?,
        ExprKind::Unary(UnOp::Not, _) => return Err(refuse("`not`")),
        ExprKind::Binary(op, a, c) => {
            let (x, y) = (rec(a)?, rec(c)?);
            match op {
                BinOp::Add => x + y,
                BinOp::Sub => x - y,
                BinOp::Mul => x * y,
                BinOp::Div => x / y,
                BinOp::Pow => match y.as_rational().and_then(Rational::to_i64_pair) {
                    Some((n, 1)) => x.powi(n),
                    _ => x.pow(&y),
                },
                _ => return Err(refuse("a comparison")),
            }
        }
        ExprKind::If(..) => return Err(refuse("`if … then … else`")),
        ExprKind::Call(f, args) => {
            let a = rec(&args[0])?;
            match crate::functions::lookup(&f.name).and_then(|d| d.sym) {
                Some(g) => g(&a),
                None => return Err(refuse(&format!("`{}`", f.name))),
            }
        }
    })
}
