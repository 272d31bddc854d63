//! Experiment stage: numeric evaluation of an experiment's input expressions (functions of
//! the time `t`) and location of their discontinuities, for the simulator.
//!
//! [`TimeFn`] is one expression of `t`; [`InputLaws`] is every input law of an experiment
//! together, which may also read the model's outputs (a closed loop) and other inputs.
//!
//! An expression is compiled once ([`TimeFn::compile`]): parameters become their SI values,
//! units their SI factors, conditions evaluate to 1 (true) or 0 (false). Nothing here
//! panics; unknown names or functions (which the check stage already refuses) are typed
//! errors.
//!
//! **Discontinuities.** Every comparison `a < b` (any of `< <= > >= == !=`), `sign(x)`,
//! `abs(x)`, `min(a, b)` and `max(a, b)` has a *switching function* g (`a − b`, `x`, `x`,
//! `a − b`, `a − b`): between two consecutive zeros (or jumps) of every g, each condition
//! keeps its truth value and the expression is one smooth (analytic) piece. The zeros are
//! found by [`TimeFn::switches`] in two stages:
//! 1. *bracketing*, by interval arithmetic: an enclosure of g over [a, b] (outwardly rounded
//!    by one ulp per operation) that excludes 0 proves there is no switch there; other
//!    intervals are halved, down to 2⁻¹⁴ of the window and then, where the end values of g
//!    do not differ in sign (two zeros close together), down to 2⁻⁴⁰ of it within a budget;
//! 2. *bisection* on the discrete state sign(g) ∈ {−1, 0, 1, NaN} of a bracket whose ends
//!    differ, down to two adjacent floating-point numbers: the switch time returned is the
//!    first representable time with the new state (full precision, no tolerance).
//!
//! Switches of branches that are never taken are reported too (harmless: a step boundary
//! more). What is not found: a pair of zeros of one g closer than 2⁻⁴⁰ of the window, or
//! beyond the refinement budget (a tangency of g with 0 is, correctly, not a switch).

use crate::ast::{self, BinOp, ExprKind, UnOp};
use crate::functions::{self, Function, sign};
use crate::model::Model;
use crate::units;

/// Failure to compile an expression (only for expressions the check stage did not see).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    /// A name that is not `t`, `pi`, a parameter or (in an input law) a signal.
    #[error("unknown name `{name}`")]
    UnknownName {
        /// The name as written.
        name: String,
        /// Where it is written.
        span: ast::Span,
    },
    /// A unit the language's table does not have.
    #[error("unknown unit `{name}`")]
    UnknownUnit {
        /// The unit as written.
        name: String,
        /// Where it is written.
        span: ast::Span,
    },
    /// A function call with no built-in of that name and argument count.
    #[error("unknown function `{name}` with {args} argument(s)")]
    UnknownFunction {
        /// The function name as written.
        name: String,
        /// How many arguments the call gives.
        args: usize,
        /// Where the call is written.
        span: ast::Span,
    },
    /// A numeric literal that does not read as an `f64`.
    #[error("number `{text}` cannot be read")]
    BadNumber {
        /// The literal as written.
        text: String,
        /// Where it is written.
        span: ast::Span,
    },
    /// A name that is both a parameter and an input or output.
    #[error("`{name}` names both a parameter and a signal")]
    Ambiguous {
        /// The name as written.
        name: String,
        /// Where it is written.
        span: ast::Span,
    },
    /// An input law that reads itself through other inputs; `path` is `a → b → a`.
    #[error("algebraic loop: {path}")]
    AlgebraicLoop {
        /// The names along the loop, `a → b → a`.
        path: String,
        /// Where a law on the loop is written.
        span: ast::Span,
    },
    /// An experiment whose `inputs` list does not give one law per model input.
    #[error("the experiment gives {found} input expression(s) for {expected} input(s)")]
    InputCount {
        /// Number of inputs the model declares.
        expected: usize,
        /// Number of expressions the experiment gives.
        found: usize,
    },
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Cmp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

#[derive(Clone, Debug, PartialEq)]
enum Node {
    Const(f64),
    T,
    /// Output `k` of the model (input laws only).
    Y(usize),
    /// Input `j`'s value, from its own law (input laws only).
    U(usize),
    Neg(Box<Node>),
    Not(Box<Node>),
    Add(Box<Node>, Box<Node>),
    Sub(Box<Node>, Box<Node>),
    Mul(Box<Node>, Box<Node>),
    Div(Box<Node>, Box<Node>),
    Pow(Box<Node>, Box<Node>),
    Cmp(Cmp, Box<Node>, Box<Node>),
    And(Box<Node>, Box<Node>),
    Or(Box<Node>, Box<Node>),
    If(Box<Node>, Box<Node>, Box<Node>),
    F(Function, Box<Node>),
    Min(Box<Node>, Box<Node>),
    Max(Box<Node>, Box<Node>),
}

/// What an expression reads: the time, the outputs and the inputs computed so far.
#[derive(Clone, Copy)]
struct Env<'a> {
    t: f64,
    y: &'a [f64],
    u: &'a [f64],
}

impl Env<'_> {
    fn time(t: f64) -> Env<'static> {
        Env { t, y: &[], u: &[] }
    }
}

/// A compiled expression of `t`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeFn {
    root: Node,
    /// Switching functions of every comparison, `sign`, `abs`, `min`, `max`.
    switching: Vec<Node>,
}

fn truth(b: bool) -> f64 {
    if b { 1.0 } else { 0.0 }
}

impl Node {
    /// Whether the expression is finite wherever its arguments are, with no pole to hunt:
    /// built from finite constants, `t`, the outputs and inputs by +, −, ×, comparisons,
    /// conditions, division by a non-zero constant, whole non-negative constant powers, `sin`, `cos`, `tanh`, `abs`, `sign`,
    /// `min` and `max`. (`exp`, `sinh`, `cosh` are left out: they overflow to ∞ from finite
    /// arguments; ÷, `log`, `sqrt`, `tan` and other powers have poles or NaNs.)
    fn pole_free(&self) -> bool {
        match self {
            Node::Const(c) => c.is_finite(),
            Node::T | Node::Y(_) | Node::U(_) => true,
            Node::Neg(a) | Node::Not(a) => a.pole_free(),
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Cmp(_, a, b)
            | Node::And(a, b)
            | Node::Or(a, b)
            | Node::Min(a, b)
            | Node::Max(a, b) => a.pole_free() && b.pole_free(),
            Node::If(c, a, b) => c.pole_free() && a.pole_free() && b.pole_free(),
            Node::Pow(a, b) => {
                matches!(b.constant(), Some(e) if e >= 0.0 && e.fract() == 0.0 && e <= 64.0)
                    && a.pole_free()
            }
            Node::F(f, a) => {
                matches!(
                    f,
                    Function::Sin | Function::Cos | Function::Tanh | Function::Abs | Function::Sign
                ) && a.pole_free()
            }
            // Division only by a non-zero constant (a parameter, a unit's scale).
            Node::Div(a, b) => {
                matches!(b.constant(), Some(c) if c != 0.0 && c.is_finite()) && a.pole_free()
            }
        }
    }

    /// The value of a subexpression that reads neither time, outputs nor inputs (a
    /// parameter times a unit's scale is not folded at compile time).
    fn constant(&self) -> Option<f64> {
        let reads = contains(self, &|n| matches!(n, Node::T | Node::Y(_) | Node::U(_)));
        (!reads).then(|| self.at(0.0))
    }

    /// The value at time `t`, for an expression of `t` only.
    fn at(&self, t: f64) -> f64 {
        self.eval(&Env::time(t))
    }

    fn eval(&self, env: &Env) -> f64 {
        match self {
            Node::Const(c) => *c,
            Node::T => env.t,
            Node::Y(k) => env.y.get(*k).copied().unwrap_or(f64::NAN),
            Node::U(j) => env.u.get(*j).copied().unwrap_or(f64::NAN),
            Node::Neg(a) => -a.eval(env),
            Node::Not(a) => truth(a.eval(env) == 0.0),
            Node::Add(a, b) => a.eval(env) + b.eval(env),
            Node::Sub(a, b) => a.eval(env) - b.eval(env),
            Node::Mul(a, b) => a.eval(env) * b.eval(env),
            Node::Div(a, b) => a.eval(env) / b.eval(env),
            Node::Pow(a, b) => pow(a.eval(env), b.eval(env)),
            Node::Cmp(op, a, b) => {
                let (x, y) = (a.eval(env), b.eval(env));
                truth(match op {
                    Cmp::Lt => x < y,
                    Cmp::Le => x <= y,
                    Cmp::Gt => x > y,
                    Cmp::Ge => x >= y,
                    Cmp::Eq => x == y,
                    Cmp::Ne => x != y,
                })
            }
            Node::And(a, b) => truth(a.eval(env) != 0.0 && b.eval(env) != 0.0),
            Node::Or(a, b) => truth(a.eval(env) != 0.0 || b.eval(env) != 0.0),
            Node::If(c, a, b) => {
                if c.eval(env) != 0.0 {
                    a.eval(env)
                } else {
                    b.eval(env)
                }
            }
            Node::F(f, a) => (f.def().eval)(a.eval(env), f64::NAN),
            Node::Min(a, b) => a.eval(env).min(b.eval(env)),
            Node::Max(a, b) => a.eval(env).max(b.eval(env)),
        }
    }

    /// Whether the value depends on `t` on an open interval around `t` where no switching
    /// function changes sign: conditions, `sign` and the unselected sides of `if`, `min`,
    /// `max` are constant there. An output varies; input `j` varies where `varies_u[j]`.
    fn varies_near(&self, env: &Env, varies_u: &[bool]) -> bool {
        match self {
            Node::Const(_) => false,
            Node::T | Node::Y(_) => true,
            Node::U(j) => varies_u.get(*j).copied().unwrap_or(true),
            Node::Neg(a) => a.varies_near(env, varies_u),
            Node::Not(_) | Node::Cmp(..) | Node::And(..) | Node::Or(..) => false,
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b) => a.varies_near(env, varies_u) || b.varies_near(env, varies_u),
            Node::If(c, a, b) => {
                if c.eval(env) != 0.0 {
                    a.varies_near(env, varies_u)
                } else {
                    b.varies_near(env, varies_u)
                }
            }
            Node::F(Function::Sign, _) => false,
            Node::F(_, a) => a.varies_near(env, varies_u),
            Node::Min(a, b) | Node::Max(a, b) => {
                let pick_a = match self {
                    Node::Min(..) => a.eval(env) <= b.eval(env),
                    _ => a.eval(env) >= b.eval(env),
                };
                if pick_a {
                    a.varies_near(env, varies_u)
                } else {
                    b.varies_near(env, varies_u)
                }
            }
        }
    }

    fn collect_switching(&self, out: &mut Vec<Node>) {
        match self {
            Node::Const(_) | Node::T | Node::Y(_) | Node::U(_) => {}
            Node::Neg(a) | Node::Not(a) => a.collect_switching(out),
            Node::F(f, a) => {
                if matches!(f, Function::Sign | Function::Abs) {
                    out.push((**a).clone());
                }
                a.collect_switching(out);
            }
            Node::Cmp(_, a, b) | Node::Min(a, b) | Node::Max(a, b) => {
                out.push(Node::Sub(a.clone(), b.clone()));
                a.collect_switching(out);
                b.collect_switching(out);
            }
            Node::Add(a, b)
            | Node::Sub(a, b)
            | Node::Mul(a, b)
            | Node::Div(a, b)
            | Node::Pow(a, b)
            | Node::And(a, b)
            | Node::Or(a, b) => {
                a.collect_switching(out);
                b.collect_switching(out);
            }
            Node::If(c, a, b) => {
                c.collect_switching(out);
                a.collect_switching(out);
                b.collect_switching(out);
            }
        }
    }

    /// An enclosure of the value over `t ∈ [iv.lo, iv.hi]`.
    fn enclose(&self, iv: Iv) -> Iv {
        match self {
            Node::Const(c) => Iv::point(*c),
            Node::T => iv,
            // Switching functions are located only when they are functions of t alone.
            Node::Y(_) | Node::U(_) => Iv::WHOLE,
            Node::Neg(a) => a.enclose(iv).neg(),
            Node::Not(a) => a.enclose(iv).not(),
            Node::Add(a, b) => a.enclose(iv).add(b.enclose(iv)),
            Node::Sub(a, b) => a.enclose(iv).add(b.enclose(iv).neg()),
            Node::Mul(a, b) => a.enclose(iv).mul(b.enclose(iv)),
            Node::Div(a, b) => a.enclose(iv).div(b.enclose(iv)),
            Node::Pow(a, b) => a.enclose(iv).pow(b.enclose(iv)),
            Node::Cmp(op, a, b) => {
                let d = a.enclose(iv).add(b.enclose(iv).neg());
                if d.is_nan() {
                    return Iv::BOOL;
                }
                // Truth of `d op 0` over the enclosure of d = a − b.
                let (all, none) = match op {
                    Cmp::Lt => (d.hi < 0.0, d.lo >= 0.0),
                    Cmp::Le => (d.hi <= 0.0, d.lo > 0.0),
                    Cmp::Gt => (d.lo > 0.0, d.hi <= 0.0),
                    Cmp::Ge => (d.lo >= 0.0, d.hi < 0.0),
                    Cmp::Eq => (d.lo == 0.0 && d.hi == 0.0, d.lo > 0.0 || d.hi < 0.0),
                    Cmp::Ne => (d.lo > 0.0 || d.hi < 0.0, d.lo == 0.0 && d.hi == 0.0),
                };
                Iv::truth(all, none)
            }
            Node::And(a, b) => {
                let (x, y) = (a.enclose(iv), b.enclose(iv));
                Iv::truth(
                    x.surely_true() && y.surely_true(),
                    x.surely_false() || y.surely_false(),
                )
            }
            Node::Or(a, b) => {
                let (x, y) = (a.enclose(iv), b.enclose(iv));
                Iv::truth(
                    x.surely_true() || y.surely_true(),
                    x.surely_false() && y.surely_false(),
                )
            }
            Node::If(c, a, b) => {
                let cv = c.enclose(iv);
                if cv.surely_true() {
                    a.enclose(iv)
                } else if cv.surely_false() {
                    b.enclose(iv)
                } else {
                    a.enclose(iv).hull(b.enclose(iv))
                }
            }
            Node::F(f, a) => a.enclose(iv).apply(*f),
            Node::Min(a, b) => {
                let (x, y) = (a.enclose(iv), b.enclose(iv));
                Iv::new(x.lo.min(y.lo), x.hi.min(y.hi))
            }
            Node::Max(a, b) => {
                let (x, y) = (a.enclose(iv), b.enclose(iv));
                Iv::new(x.lo.max(y.lo), x.hi.max(y.hi))
            }
        }
    }
}

fn pow(x: f64, y: f64) -> f64 {
    if y.fract() == 0.0 && y.abs() <= 64.0 {
        x.powi(y as i32)
    } else {
        x.powf(y)
    }
}

/// A closed interval `[lo, hi]`; NaN bounds mean "undefined somewhere in the interval".
#[derive(Clone, Copy, Debug, PartialEq)]
struct Iv {
    lo: f64,
    hi: f64,
}

impl Iv {
    const WHOLE: Iv = Iv {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };
    const BOOL: Iv = Iv { lo: 0.0, hi: 1.0 };

    /// Outward rounding by one ulp: each elementary operation is correctly rounded or
    /// nearly so (libm functions within an ulp or two, hence two ulps for them).
    fn new(lo: f64, hi: f64) -> Iv {
        if lo.is_nan() || hi.is_nan() {
            return Iv {
                lo: f64::NAN,
                hi: f64::NAN,
            };
        }
        Iv {
            lo: lo.next_down(),
            hi: hi.next_up(),
        }
    }
    fn point(x: f64) -> Iv {
        Iv { lo: x, hi: x }
    }
    fn truth(all: bool, none: bool) -> Iv {
        if all {
            Iv::point(1.0)
        } else if none {
            Iv::point(0.0)
        } else {
            Iv::BOOL
        }
    }
    fn is_nan(self) -> bool {
        self.lo.is_nan() || self.hi.is_nan()
    }
    fn surely_true(self) -> bool {
        !self.is_nan() && (self.lo > 0.0 || self.hi < 0.0)
    }
    fn surely_false(self) -> bool {
        self.lo == 0.0 && self.hi == 0.0
    }
    fn excludes_zero(self) -> bool {
        !self.is_nan() && (self.lo > 0.0 || self.hi < 0.0)
    }
    fn hull(self, o: Iv) -> Iv {
        if self.is_nan() || o.is_nan() {
            return Iv::new(f64::NAN, f64::NAN);
        }
        Iv {
            lo: self.lo.min(o.lo),
            hi: self.hi.max(o.hi),
        }
    }
    fn neg(self) -> Iv {
        Iv {
            lo: -self.hi,
            hi: -self.lo,
        }
    }
    fn not(self) -> Iv {
        Iv::truth(self.surely_false(), self.surely_true())
    }
    fn add(self, o: Iv) -> Iv {
        Iv::new(self.lo + o.lo, self.hi + o.hi)
    }
    fn mul(self, o: Iv) -> Iv {
        let p = [
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ];
        // 0 · ∞ is NaN; the product of a bounded zero and an unbounded factor is unknown.
        if p.iter().any(|x| x.is_nan()) {
            return if self.is_nan() || o.is_nan() {
                Iv::new(f64::NAN, f64::NAN)
            } else {
                Iv::WHOLE
            };
        }
        Iv::new(
            p.iter().copied().fold(f64::INFINITY, f64::min),
            p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        )
    }
    fn div(self, o: Iv) -> Iv {
        if o.is_nan() || self.is_nan() {
            return Iv::new(f64::NAN, f64::NAN);
        }
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Iv::WHOLE;
        }
        self.mul(Iv::new(1.0 / o.hi, 1.0 / o.lo))
    }
    fn powi(self, n: i32) -> Iv {
        if n == 0 {
            return Iv::point(1.0);
        }
        if n < 0 {
            return Iv::point(1.0).div(self.powi(-n));
        }
        let (a, b) = (self.lo.powi(n), self.hi.powi(n));
        if n % 2 == 1 || self.lo >= 0.0 {
            Iv::new(a, b)
        } else if self.hi <= 0.0 {
            Iv::new(b, a)
        } else {
            Iv::new(0.0, a.max(b))
        }
    }
    fn pow(self, e: Iv) -> Iv {
        if self.is_nan() || e.is_nan() {
            return Iv::new(f64::NAN, f64::NAN);
        }
        if e.lo == e.hi && e.lo.fract() == 0.0 && e.lo.abs() <= 64.0 {
            return self.powi(e.lo as i32);
        }
        if self.lo > 0.0 {
            // x^y = exp(y ln x), monotone in each argument on x > 0.
            return e
                .mul(Iv::new(self.lo.ln(), self.hi.ln()))
                .apply(Function::Exp);
        }
        Iv::WHOLE
    }
    fn apply(self, f: Function) -> Iv {
        use std::f64::consts::{FRAC_PI_2, PI, TAU};
        if self.is_nan() {
            return self;
        }
        let mono = |g: fn(f64) -> f64| {
            let (a, b) = (g(self.lo), g(self.hi));
            Iv::new(a.next_down(), b.next_up())
        };
        match f {
            Function::Sin | Function::Cos => {
                if self.hi - self.lo >= TAU || !self.lo.is_finite() || !self.hi.is_finite() {
                    return Iv::new(-1.0, 1.0);
                }
                // cos has maxima at 2kπ and minima at (2k+1)π; sin(x) = cos(x − π/2).
                let shift = if f == Function::Sin { FRAC_PI_2 } else { 0.0 };
                let (a, b) = (self.lo - shift, self.hi - shift);
                let (ca, cb) = (a.cos(), b.cos());
                let has = |k0: f64| {
                    // Is some point k0 + 2kπ inside [a, b] (a little widened)?
                    let k = ((a - k0) / TAU).ceil();
                    k0 + k * TAU <= b + 1e-15 * b.abs().max(1.0)
                };
                let hi = if has(0.0) { 1.0 } else { ca.max(cb) };
                let lo = if has(PI) { -1.0 } else { ca.min(cb) };
                let w = 4.0 * f64::EPSILON * (1.0 + a.abs().max(b.abs()));
                Iv {
                    lo: (lo - w).max(-1.0),
                    hi: (hi + w).min(1.0),
                }
            }
            Function::Tan => {
                if self.hi - self.lo >= PI || !self.lo.is_finite() || !self.hi.is_finite() {
                    return Iv::WHOLE;
                }
                // A pole (k + 1/2)π inside makes tan unbounded.
                let k = ((self.lo - FRAC_PI_2) / PI).ceil();
                if FRAC_PI_2 + k * PI <= self.hi {
                    return Iv::WHOLE;
                }
                mono(f64::tan)
            }
            Function::Sinh => mono(f64::sinh),
            Function::Tanh => mono(f64::tanh),
            Function::Exp => mono(f64::exp),
            Function::Log => {
                if self.lo <= 0.0 {
                    Iv::new(f64::NAN, f64::NAN)
                } else {
                    mono(f64::ln)
                }
            }
            Function::Sqrt => {
                if self.lo < 0.0 {
                    Iv::new(f64::NAN, f64::NAN)
                } else {
                    mono(f64::sqrt)
                }
            }
            Function::Cosh => {
                let (a, b) = (self.lo.cosh(), self.hi.cosh());
                if self.lo <= 0.0 && self.hi >= 0.0 {
                    Iv::new(1.0, a.max(b).next_up())
                } else {
                    Iv::new(a.min(b).next_down(), a.max(b).next_up())
                }
            }
            Function::Abs => {
                if self.lo >= 0.0 {
                    self
                } else if self.hi <= 0.0 {
                    self.neg()
                } else {
                    Iv {
                        lo: 0.0,
                        hi: (-self.lo).max(self.hi),
                    }
                }
            }
            Function::Sign => Iv {
                lo: sign(self.lo),
                hi: sign(self.hi),
            },
            // Built as their own nodes (`Node::Min`, `Node::Max`), never as `Node::F`.
            Function::Min | Function::Max => Iv::WHOLE,
        }
    }
}

/// The discrete state of a switching function: sign(g), with NaN as its own state.
fn state(g: f64) -> i8 {
    if g.is_nan() {
        2
    } else if g > 0.0 {
        1
    } else if g < 0.0 {
        -1
    } else {
        0
    }
}

/// Subdivision below which brackets are refined by bisection (as a fraction of the window).
const BRACKET_DEPTH: u32 = 14;
/// Deepest subdivision while looking for two zeros of one function inside a bracket.
const MAX_DEPTH: u32 = 40;
/// Enclosure evaluations spent below the bracketing depth, per switching function.
const BUDGET: usize = 200_000;

impl TimeFn {
    /// Compile an expression of `t` at the model's parameter values (SI).
    pub fn compile(model: &Model, e: &ast::Expr) -> Result<TimeFn, EvalError> {
        Ok(TimeFn::from_root(lower(model, e, None)?))
    }

    /// An expression of `t` alone (no output or input nodes).
    fn from_root(root: Node) -> TimeFn {
        let mut switching = Vec::new();
        root.collect_switching(&mut switching);
        // A switching function that does not involve t never switches.
        let switching = time_switching(switching);
        TimeFn { root, switching }
    }

    /// The value at time `t` (conditions are 1 or 0).
    pub fn eval(&self, t: f64) -> f64 {
        self.root.at(t)
    }

    /// Whether the expression has no pole and no NaN for finite `t` (see `Node::pole_free`
    /// for the operations that guarantee it), so an input pole scan can be skipped.
    pub fn pole_free(&self) -> bool {
        self.root.pole_free()
    }

    /// Whether the expression is constant on the open interval around `t` bounded by the
    /// nearest switches (so `t` must not be a switch time itself).
    pub fn constant_near(&self, t: f64) -> bool {
        !self.root.varies_near(&Env::time(t), &[])
    }

    /// Every time in the open interval (t0, t1) where the expression may switch, ascending,
    /// without duplicates (see the module docs for how they are found).
    pub fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        switches(&self.switching, t0, t1)
    }
}

/// The switching functions that vary with time and read nothing else, without duplicates.
fn time_switching(all: Vec<Node>) -> Vec<Node> {
    let mut out: Vec<Node> = Vec::with_capacity(all.len());
    for g in all {
        if contains(&g, &|n| matches!(n, Node::T))
            && !contains(&g, &|n| matches!(n, Node::Y(_) | Node::U(_)))
            && !out.contains(&g)
        {
            out.push(g);
        }
    }
    out
}

/// Every zero of the switching functions in the open interval (t0, t1), ascending, merged.
fn switches(switching: &[Node], t0: f64, t1: f64) -> Vec<f64> {
    let mut out = Vec::new();
    if t1.partial_cmp(&t0) != Some(std::cmp::Ordering::Greater) {
        return out;
    }
    for g in switching {
        roots(g, t0, t1, &mut out);
    }
    out.sort_by(f64::total_cmp);
    // A zero of g that falls exactly on a sample point of the search shows up as two
    // state changes one ulp apart (−1 → 0 → 1): one switch. Likewise a switch within a
    // few ulps of an end of the window is at the end.
    let close = |a: f64, b: f64| (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs());
    let span = t0.abs().max(t1.abs());
    let mut merged: Vec<f64> = Vec::with_capacity(out.len());
    for t in out {
        let at_end = (t - t0).abs() <= 4.0 * f64::EPSILON * span
            || (t1 - t).abs() <= 4.0 * f64::EPSILON * span;
        if at_end || !(t > t0 && t < t1) {
            continue;
        }
        match merged.last() {
            Some(&p) if close(p, t) => {}
            _ => merged.push(t),
        }
    }
    merged
}

/// Whether some node of the tree satisfies `leaf`.
fn contains(n: &Node, leaf: &dyn Fn(&Node) -> bool) -> bool {
    if leaf(n) {
        return true;
    }
    match n {
        Node::Const(_) | Node::T | Node::Y(_) | Node::U(_) => false,
        Node::Neg(a) | Node::Not(a) | Node::F(_, a) => contains(a, leaf),
        Node::Add(a, b)
        | Node::Sub(a, b)
        | Node::Mul(a, b)
        | Node::Div(a, b)
        | Node::Pow(a, b)
        | Node::Cmp(_, a, b)
        | Node::And(a, b)
        | Node::Or(a, b)
        | Node::Min(a, b)
        | Node::Max(a, b) => contains(a, leaf) || contains(b, leaf),
        Node::If(c, a, b) => contains(c, leaf) || contains(a, leaf) || contains(b, leaf),
    }
}

/// The tree with every `U(j)` replaced by `by(j)`.
fn substitute_u(n: &Node, by: &dyn Fn(usize) -> Node) -> Node {
    let r = |a: &Node| Box::new(substitute_u(a, by));
    match n {
        Node::U(j) => by(*j),
        Node::Const(_) | Node::T | Node::Y(_) => n.clone(),
        Node::Neg(a) => Node::Neg(r(a)),
        Node::Not(a) => Node::Not(r(a)),
        Node::F(f, a) => Node::F(*f, r(a)),
        Node::Add(a, b) => Node::Add(r(a), r(b)),
        Node::Sub(a, b) => Node::Sub(r(a), r(b)),
        Node::Mul(a, b) => Node::Mul(r(a), r(b)),
        Node::Div(a, b) => Node::Div(r(a), r(b)),
        Node::Pow(a, b) => Node::Pow(r(a), r(b)),
        Node::Cmp(op, a, b) => Node::Cmp(*op, r(a), r(b)),
        Node::And(a, b) => Node::And(r(a), r(b)),
        Node::Or(a, b) => Node::Or(r(a), r(b)),
        Node::Min(a, b) => Node::Min(r(a), r(b)),
        Node::Max(a, b) => Node::Max(r(a), r(b)),
        Node::If(c, a, b) => Node::If(r(c), r(a), r(b)),
    }
}

/// Switch times of one switching function in (t0, t1), appended to `out`.
fn roots(g: &Node, t0: f64, t1: f64, out: &mut Vec<f64>) {
    let width = t1 - t0;
    let leaf = width * 0.5f64.powi(BRACKET_DEPTH as i32);
    let finest = width * 0.5f64.powi(MAX_DEPTH as i32);
    // Only the search for close pairs of zeros below the leaf size is budgeted: the
    // bracketing above it visits at most 2^(BRACKET_DEPTH+1) intervals.
    let mut budget = BUDGET;
    // Depth-first, left to right, so the times come out ascending.
    let mut stack = vec![(t0, t1, g.at(t0), g.at(t1))];
    while let Some((a, b, ga, gb)) = stack.pop() {
        let w = b - a;
        let (sa, sb) = (state(ga), state(gb));
        if w <= leaf && sa == sb {
            // Equal signs at both ends: an even number of zeros, if any. A zero end value
            // is a zero at the end itself (found by the neighbouring bracket) or a g that
            // vanishes identically, which switches nothing.
            if sa == 0 || sa == 2 || budget == 0 {
                continue;
            }
            budget -= 1;
        }
        if g.enclose(Iv { lo: a, hi: b }).excludes_zero() {
            continue;
        }
        if sa != sb && w <= leaf {
            out.push(bisect(g, a, b, ga));
            continue;
        }
        if w <= finest || w <= 4.0 * f64::EPSILON * a.abs().max(b.abs()) {
            // A tangency, or zeros closer than the finest subdivision.
            if sa != sb {
                out.push(bisect(g, a, b, ga));
            }
            continue;
        }
        let m = 0.5 * (a + b);
        let gm = g.at(m);
        stack.push((m, b, gm, gb));
        stack.push((a, m, ga, gm));
    }
}

/// Bisection on the discrete state of g: returns the first floating-point time whose state
/// differs from that at `a` (the two ends of the bracket differ).
fn bisect(g: &Node, mut a: f64, mut b: f64, ga: f64) -> f64 {
    let sa = state(ga);
    loop {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            return b;
        }
        if state(g.at(m)) == sa {
            a = m;
        } else {
            b = m;
        }
    }
}

/// Output and input names of an input law, as nodes.
type Signals = std::collections::HashMap<String, Node>;

fn lower(model: &Model, e: &ast::Expr, signals: Option<&Signals>) -> Result<Node, EvalError> {
    let rec = |x: &ast::Expr| lower(model, x, signals).map(Box::new);
    Ok(match &e.kind {
        ExprKind::Num(s) => match s.parse::<f64>() {
            Ok(v) => Node::Const(v),
            Err(_) => {
                return Err(EvalError::BadNumber {
                    text: s.clone(),
                    span: e.span,
                });
            }
        },
        ExprKind::Name(id) => match id.name.as_str() {
            "t" => Node::T,
            "pi" => Node::Const(std::f64::consts::PI),
            n => match (model.param_index(n), signals.and_then(|s| s.get(n))) {
                (Some(_), Some(_)) => {
                    return Err(EvalError::Ambiguous {
                        name: n.to_string(),
                        span: id.span,
                    });
                }
                (None, Some(node)) => node.clone(),
                (Some(i), None) => Node::Const(model.params[i].value),
                (None, None) => {
                    return Err(EvalError::UnknownName {
                        name: n.to_string(),
                        span: id.span,
                    });
                }
            },
        },
        ExprKind::WithUnit(a, u) => {
            let mut f = 1.0;
            for term in &u.terms {
                let Some(n) = &term.name else { continue };
                let Some(def) = units::lookup(&n.name) else {
                    return Err(EvalError::UnknownUnit {
                        name: n.name.clone(),
                        span: n.span,
                    });
                };
                f *= def.factor.value().powi(term.exp);
            }
            Node::Mul(rec(a)?, Box::new(Node::Const(f)))
        }
        ExprKind::Unary(UnOp::Neg, a) => Node::Neg(rec(a)?),
        ExprKind::Unary(UnOp::Not, a) => Node::Not(rec(a)?),
        ExprKind::Binary(op, a, b) => {
            let (x, y) = (rec(a)?, rec(b)?);
            match op {
                BinOp::Add => Node::Add(x, y),
                BinOp::Sub => Node::Sub(x, y),
                BinOp::Mul => Node::Mul(x, y),
                BinOp::Div => Node::Div(x, y),
                BinOp::Pow => Node::Pow(x, y),
                BinOp::Lt => Node::Cmp(Cmp::Lt, x, y),
                BinOp::Le => Node::Cmp(Cmp::Le, x, y),
                BinOp::Gt => Node::Cmp(Cmp::Gt, x, y),
                BinOp::Ge => Node::Cmp(Cmp::Ge, x, y),
                BinOp::Eq => Node::Cmp(Cmp::Eq, x, y),
                BinOp::Ne => Node::Cmp(Cmp::Ne, x, y),
                BinOp::And => Node::And(x, y),
                BinOp::Or => Node::Or(x, y),
            }
        }
        ExprKind::If(c, a, b) => Node::If(rec(c)?, rec(a)?, rec(b)?),
        ExprKind::Call(f, args) => {
            let unknown = || EvalError::UnknownFunction {
                name: f.name.clone(),
                args: args.len(),
                span: f.span,
            };
            let Some(def) = functions::lookup(&f.name).filter(|d| d.arity == args.len()) else {
                return Err(unknown());
            };
            match (def.function, args.as_slice()) {
                (Function::Min, [a, b]) => Node::Min(rec(a)?, rec(b)?),
                (Function::Max, [a, b]) => Node::Max(rec(a)?, rec(b)?),
                (g, [a]) => Node::F(g, rec(a)?),
                _ => return Err(unknown()),
            }
        }
    })
}

mod laws;
pub use laws::{Affine, InputLaws};

#[cfg(test)]
mod tests;
