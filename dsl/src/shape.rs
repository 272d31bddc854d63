//! Check stage helper: evaluate a shape function of `x` with its slope (forward-mode dual numbers).

use crate::ast::{BinOp, Expr, ExprKind, UnOp};
use std::collections::HashMap;

/// A value and its derivative with respect to `x`.
#[derive(Clone, Copy, Debug)]
struct Dual(f64, f64);

/// w(x) and w'(x) of a shape expression; parameters are read by name from `index`/`values`.
/// Units inside a shape are applied as their SI factors. Non-numeric constructs give NaN.
pub fn value_and_slope(
    e: &Expr,
    index: &HashMap<String, usize>,
    values: &[f64],
    x: f64,
) -> (f64, f64) {
    let d = eval(e, index, values, x);
    (d.0, d.1)
}

fn eval(e: &Expr, index: &HashMap<String, usize>, values: &[f64], x: f64) -> Dual {
    let nan = Dual(f64::NAN, f64::NAN);
    let rec = |e: &Expr| eval(e, index, values, x);
    match &e.kind {
        ExprKind::Num(s) => Dual(s.parse().unwrap_or(f64::NAN), 0.0),
        ExprKind::Name(id) => match id.name.as_str() {
            "x" => Dual(x, 1.0),
            "pi" => Dual(std::f64::consts::PI, 0.0),
            n => index
                .get(n)
                .and_then(|&i| values.get(i))
                .map_or(nan, |&v| Dual(v, 0.0)),
        },
        ExprKind::WithUnit(a, u) => {
            let f: f64 = u
                .terms
                .iter()
                .filter_map(|t| {
                    let n = t.name.as_ref()?;
                    crate::units::lookup(&n.name).map(|d| d.factor.value().powi(t.exp))
                })
                .product();
            let a = rec(a);
            Dual(a.0 * f, a.1 * f)
        }
        ExprKind::Unary(UnOp::Neg, a) => {
            let a = rec(a);
            Dual(-a.0, -a.1)
        }
        ExprKind::Unary(UnOp::Not, _) | ExprKind::If(..) => nan,
        ExprKind::Binary(op, a, b) => {
            let (a, b) = (rec(a), rec(b));
            match op {
                BinOp::Add => Dual(a.0 + b.0, a.1 + b.1),
                BinOp::Sub => Dual(a.0 - b.0, a.1 - b.1),
                BinOp::Mul => Dual(a.0 * b.0, a.1 * b.0 + a.0 * b.1),
                BinOp::Div => Dual(a.0 / b.0, (a.1 * b.0 - a.0 * b.1) / (b.0 * b.0)),
                BinOp::Pow => {
                    let v = a.0.powf(b.0);
                    // d(a^b) = b a^(b-1) a' + a^b ln(a) b'; the second term only when b varies.
                    let da = if b.0 == 0.0 {
                        0.0
                    } else {
                        b.0 * a.0.powf(b.0 - 1.0) * a.1
                    };
                    let db = if b.1 == 0.0 { 0.0 } else { v * a.0.ln() * b.1 };
                    Dual(v, da + db)
                }
                _ => nan,
            }
        }
        ExprKind::Call(f, args) => {
            let a = args.first().map_or(nan, rec);
            let Some((eval, slope)) = crate::functions::lookup(&f.name)
                .and_then(|d| d.slope.map(|slope| (d.eval, slope)))
            else {
                return nan;
            };
            let (v, d) = (eval(a.0, f64::NAN), slope(a.0));
            // A flat argument contributes nothing, even where f' is infinite (sqrt at 0).
            Dual(v, if a.1 == 0.0 { 0.0 } else { d * a.1 })
        }
    }
}
