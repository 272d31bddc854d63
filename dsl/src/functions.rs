//! Every stage that reads expressions: the functions of the expression language, in one
//! table — name, arity, dimension rule, numeric value, slope (shape functions), symbolic
//! lowering and Rust spelling. The check stage, the experiment evaluator (with its interval
//! enclosures, keyed on [`Function`]), the lowering to symbols, the shape-function checker
//! and the code generator all read it, so a function is added in one place.

use crate::sym;

/// A function of the language.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Function {
    /// `sin(x)`, x in rad.
    Sin,
    /// `cos(x)`, x in rad.
    Cos,
    /// `tan(x)`, x in rad.
    Tan,
    /// `sinh(x)`
    Sinh,
    /// `cosh(x)`
    Cosh,
    /// `tanh(x)`
    Tanh,
    /// `exp(x)`
    Exp,
    /// `log(x)`, the natural logarithm.
    Log,
    /// `sqrt(x)`
    Sqrt,
    /// `abs(x)`
    Abs,
    /// `sign(x)`: 1, −1, or x itself at ±0.
    Sign,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
}

/// How a function's result dimension follows from its arguments'.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DimRule {
    /// A dimensionless argument (angles are in rad) and result: `sin`, `exp`, `log`, ….
    Dimensionless,
    /// The argument's dimension: `abs`.
    Same,
    /// Any argument, a dimensionless result: `sign`.
    Pure,
    /// Half the argument's exponents, which must be even: `sqrt`.
    Root,
    /// Two arguments of one dimension, the result of it: `min`, `max`.
    Common,
}

/// How generated Rust code spells a function applied to `f64` operands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RustSpelling {
    /// An associated function of `f64`: `f64::NAME(x)` or `f64::NAME(x, y)`.
    F64(&'static str),
    /// `sign`: 1, −1, or the argument itself at ±0 (and NaN), unlike `f64::signum` which
    /// maps ±0 to ±1. Each code generator writes it out for its operand form.
    Sign,
}

/// One row of the table.
#[derive(Clone, Copy, Debug)]
pub struct FunctionDef {
    /// Which function the row describes.
    pub function: Function,
    /// As written in a `.flex` file.
    pub name: &'static str,
    /// Number of arguments, 1 or 2.
    pub arity: usize,
    /// How the result's dimension follows from the arguments'.
    pub dim: DimRule,
    /// The value; unary functions ignore the second argument.
    pub eval: fn(f64, f64) -> f64,
    /// The derivative of a unary function (for the slope of a shape function); `None` where
    /// shape functions do not support it (`sign`, `min`, `max`: their value is NaN there).
    pub slope: Option<fn(f64) -> f64>,
    /// The symbolic function of one argument; `None` where it has no place in the
    /// equations of motion (`min`, `max`: refused with a located error).
    pub sym: Option<fn(&sym::Expr) -> sym::Expr>,
    /// How generated Rust code spells it.
    pub rust: RustSpelling,
}

/// sign(x): 1, −1, or x itself (±0, NaN).
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        x
    }
}

macro_rules! unary {
    ($f:ident, $name:literal, $dim:expr, $eval:expr, $slope:expr, $sym:expr, $rust:expr) => {
        FunctionDef {
            function: Function::$f,
            name: $name,
            arity: 1,
            dim: $dim,
            eval: $eval,
            slope: $slope,
            sym: $sym,
            rust: $rust,
        }
    };
}

/// The functions of the language, in the order the language page lists them (and the
/// order of [`Function`]'s variants).
#[rustfmt::skip]
pub const FUNCTIONS: &[FunctionDef] = {
    use DimRule::*;
    use RustSpelling::F64;
    use sym::Expr as S;
    &[
        //     variant name    dimension      value                slope                           symbolic      Rust
        unary!(Sin,  "sin",  Dimensionless, |x, _| x.sin(),  Some(f64::cos),                  Some(S::sin),  F64("sin")),
        unary!(Cos,  "cos",  Dimensionless, |x, _| x.cos(),  Some(|x| -x.sin()),              Some(S::cos),  F64("cos")),
        unary!(Tan,  "tan",  Dimensionless, |x, _| x.tan(),  Some(|x| 1.0 / x.cos().powi(2)), Some(S::tan),  F64("tan")),
        unary!(Sinh, "sinh", Dimensionless, |x, _| x.sinh(), Some(f64::cosh),                 Some(S::sinh), F64("sinh")),
        unary!(Cosh, "cosh", Dimensionless, |x, _| x.cosh(), Some(f64::sinh),                 Some(S::cosh), F64("cosh")),
        unary!(Tanh, "tanh", Dimensionless, |x, _| x.tanh(), Some(|x| 1.0 / x.cosh().powi(2)), Some(S::tanh), F64("tanh")),
        unary!(Exp,  "exp",  Dimensionless, |x, _| x.exp(),  Some(f64::exp),                  Some(S::exp),  F64("exp")),
        unary!(Log,  "log",  Dimensionless, |x, _| x.ln(),   Some(|x| 1.0 / x),               Some(S::log),  F64("ln")),
        unary!(Sqrt, "sqrt", Root,          |x, _| x.sqrt(), Some(|x| 0.5 / x.sqrt()),        Some(S::sqrt), F64("sqrt")),
        // The slope of |x| at 0 is taken as 1 (signum), the right derivative.
        unary!(Abs,  "abs",  Same,          |x, _| x.abs(),  Some(f64::signum),               Some(S::abs),  F64("abs")),
        unary!(Sign, "sign", Pure,          |x, _| sign(x),  None,                            Some(S::sign), RustSpelling::Sign),
        // Two arguments; no symbolic form (refused in the equations of motion), no slope.
        FunctionDef { function: Function::Min, name: "min", arity: 2, dim: Common, eval: f64::min,
                      slope: None, sym: None, rust: F64("min") },
        FunctionDef { function: Function::Max, name: "max", arity: 2, dim: Common, eval: f64::max,
                      slope: None, sym: None, rust: F64("max") },
    ]
};

/// The function of this name, if the language has one.
pub fn lookup(name: &str) -> Option<&'static FunctionDef> {
    FUNCTIONS.iter().find(|f| f.name == name)
}

impl Function {
    /// Its row of the table.
    pub fn def(self) -> &'static FunctionDef {
        // The table lists every variant in declaration order (tested below).
        &FUNCTIONS[self as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_is_in_variant_order_with_unique_names() {
        for (i, f) in FUNCTIONS.iter().enumerate() {
            assert_eq!(f.function as usize, i, "{}", f.name);
            assert_eq!(f.function.def().name, f.name);
            assert_eq!(lookup(f.name).map(|d| d.function), Some(f.function));
            assert_eq!(f.arity == 2, f.dim == DimRule::Common, "{}", f.name);
        }
        assert_eq!(FUNCTIONS.len(), 13);
        // Every symbolic function is one of the language's, so the code generator spells it.
        for f in sym::Func::ALL {
            assert!(
                lookup(f.name()).is_some_and(|d| d.sym.is_some()),
                "{}",
                f.name()
            );
        }
        assert!(lookup("sinus").is_none());
    }

    #[test]
    fn slopes_match_central_differences() {
        for f in FUNCTIONS {
            let Some(slope) = f.slope else { continue };
            for x in [0.3, 0.7, 1.3] {
                let h = 1e-6;
                let fd = ((f.eval)(x + h, 0.0) - (f.eval)(x - h, 0.0)) / (2.0 * h);
                assert!(
                    (slope(x) - fd).abs() < 1e-7 * fd.abs().max(1.0),
                    "{} at {x}",
                    f.name
                );
            }
        }
    }

    #[test]
    fn symbolic_lowering_agrees_with_the_numeric_value() {
        let x = sym::Expr::rational(3, 10);
        for f in FUNCTIONS {
            let Some(lower) = f.sym else { continue };
            let s = lower(&x);
            let v = s.eval(&sym::Env::default());
            assert!(
                (v - (f.eval)(0.3, 0.0)).abs() < 1e-15,
                "{}: {v} vs {}",
                f.name,
                (f.eval)(0.3, 0.0)
            );
        }
        assert_eq!(sign(-0.0).to_bits(), (-0.0f64).to_bits());
        assert!(sign(f64::NAN).is_nan());
    }
}
