//! Compilation of many expressions into one straight-line program with
//! shared subexpressions, for fast repeated numeric evaluation and for code
//! generation (one `let tN = ...;` per op).

use std::collections::HashMap;
use std::sync::Mutex;

use super::eval::Env;
use super::expr::{Atom, Expr, FastMap, Func, Kind, Var};
use super::rational::Rational;

/// One instruction; operands are indices of earlier temporaries, so the ops
/// are already in a valid evaluation order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op {
    /// A numeric constant.
    Const(f64),
    /// The value of a parameter, coordinate, rate or time from the `Env`.
    Load(Var),
    /// `t_a + t_b`
    Add(u32, u32),
    /// `t_a - t_b`
    Sub(u32, u32),
    /// `t_a * t_b`
    Mul(u32, u32),
    /// `t_a / t_b`
    Div(u32, u32),
    /// `-t_a`
    Neg(u32),
    /// Only for exponents too large for a short multiplication chain.
    Powi(u32, i32),
    /// `t_a ^ c` for a constant non-integer exponent `c`.
    Powf(u32, f64),
    /// `a^b` with a symbolic exponent.
    Pow(u32, u32),
    /// `sqrt(t_a)`
    Sqrt(u32),
    /// An elementary function of `t_a`.
    Func(Func, u32),
}

impl Op {
    /// Whether this op does arithmetic (as opposed to providing a value).
    pub fn is_arithmetic(&self) -> bool {
        !matches!(self, Op::Const(_) | Op::Load(_))
    }

    /// Temporaries this op reads.
    pub fn operands(&self) -> impl Iterator<Item = u32> {
        let (a, b) = match *self {
            Op::Const(_) | Op::Load(_) => (None, None),
            Op::Add(x, y) | Op::Sub(x, y) | Op::Mul(x, y) | Op::Div(x, y) | Op::Pow(x, y) => {
                (Some(x), Some(y))
            }
            Op::Neg(x) | Op::Powi(x, _) | Op::Powf(x, _) | Op::Sqrt(x) | Op::Func(_, x) => {
                (Some(x), None)
            }
        };
        a.into_iter().chain(b)
    }
}

/// Hashable identity of an op, for value numbering.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
enum OpKey {
    Const(u64),
    Load(Var),
    Bin(u8, u32, u32),
    Un(u8, u32),
    Powi(u32, i32),
    Powf(u32, u64),
    Func(Func, u32),
}

fn key(op: &Op) -> OpKey {
    match *op {
        Op::Const(c) => OpKey::Const(c.to_bits()),
        Op::Load(v) => OpKey::Load(v),
        // Commutative ops get a canonical operand order.
        Op::Add(a, b) => OpKey::Bin(0, a.min(b), a.max(b)),
        Op::Mul(a, b) => OpKey::Bin(2, a.min(b), a.max(b)),
        Op::Sub(a, b) => OpKey::Bin(1, a, b),
        Op::Div(a, b) => OpKey::Bin(3, a, b),
        Op::Pow(a, b) => OpKey::Bin(4, a, b),
        Op::Neg(a) => OpKey::Un(0, a),
        Op::Sqrt(a) => OpKey::Un(1, a),
        Op::Powi(a, n) => OpKey::Powi(a, n),
        Op::Powf(a, x) => OpKey::Powf(a, x.to_bits()),
        Op::Func(f, a) => OpKey::Func(f, a),
    }
}

/// A compiled straight-line program computing several outputs.
#[derive(Debug)]
pub struct Tape {
    ops: Vec<Op>,
    outputs: Vec<u32>,
    /// Reused between calls so evaluation does not allocate.
    scratch: Mutex<Vec<f64>>,
}

impl Clone for Tape {
    fn clone(&self) -> Self {
        Tape {
            ops: self.ops.clone(),
            outputs: self.outputs.clone(),
            scratch: Mutex::new(Vec::new()),
        }
    }
}

/// Compiles `exprs` into one tape; output `i` is `exprs[i]`.
pub fn compile(exprs: &[Expr]) -> Tape {
    let mut c = Compiler::default();
    let outputs = exprs.iter().map(|e| c.expr(e)).collect();
    Tape {
        ops: c.ops,
        outputs,
        scratch: Mutex::new(Vec::new()),
    }
}

impl Tape {
    /// All temporaries in evaluation order; temporary `i` is `ops()[i]`.
    pub fn ops(&self) -> &[Op] {
        &self.ops
    }

    /// Temporary holding each output.
    pub fn outputs(&self) -> &[u32] {
        &self.outputs
    }

    /// Arithmetic operations and function calls (constants and loads are
    /// not counted).
    pub fn op_count(&self) -> usize {
        self.ops.iter().filter(|o| o.is_arithmetic()).count()
    }

    /// Evaluates all outputs into `out`.
    ///
    /// # Panics
    /// If `out.len()` differs from the number of outputs, or a variable index
    /// is outside `env`.
    pub fn eval(&self, env: &Env<'_>, out: &mut [f64]) {
        match self.scratch.try_lock() {
            Ok(mut s) => self.eval_with(env, &mut s, out),
            // Another thread is using the shared buffer.
            Err(_) => self.eval_with(env, &mut Vec::new(), out),
        }
    }

    /// As [`Tape::eval`], with a caller-owned scratch buffer.
    pub fn eval_with(&self, env: &Env<'_>, scratch: &mut Vec<f64>, out: &mut [f64]) {
        assert_eq!(out.len(), self.outputs.len(), "Tape::eval: output length");
        scratch.resize(self.ops.len(), 0.0);
        let s = scratch.as_mut_slice();
        for (i, op) in self.ops.iter().enumerate() {
            let at = |k: u32| s[k as usize];
            let v = match *op {
                Op::Const(c) => c,
                Op::Load(v) => env.get(v),
                Op::Add(a, b) => at(a) + at(b),
                Op::Sub(a, b) => at(a) - at(b),
                Op::Mul(a, b) => at(a) * at(b),
                Op::Div(a, b) => at(a) / at(b),
                Op::Neg(a) => -at(a),
                Op::Powi(a, n) => at(a).powi(n),
                Op::Powf(a, x) => at(a).powf(x),
                Op::Pow(a, b) => at(a).powf(at(b)),
                Op::Sqrt(a) => at(a).sqrt(),
                Op::Func(f, a) => f.apply_f64(at(a)),
            };
            s[i] = v;
        }
        for (o, &k) in out.iter_mut().zip(&self.outputs) {
            *o = s[k as usize];
        }
    }
}

/// Exponents up to this size become multiplication chains.
const MAX_CHAIN: i64 = 64;

#[derive(Default)]
struct Compiler {
    ops: Vec<Op>,
    numbering: HashMap<OpKey, u32>,
    memo: FastMap<Expr, u32>,
}

impl Compiler {
    fn emit(&mut self, op: Op) -> u32 {
        let k = key(&op);
        if let Some(&i) = self.numbering.get(&k) {
            return i;
        }
        let i = u32::try_from(self.ops.len()).unwrap_or(u32::MAX);
        self.ops.push(op);
        self.numbering.insert(k, i);
        i
    }

    fn constant(&mut self, r: &Rational) -> u32 {
        self.emit(Op::Const(r.to_f64()))
    }

    fn expr(&mut self, e: &Expr) -> u32 {
        if let Some(&i) = self.memo.get(e) {
            return i;
        }
        let i = match e.kind() {
            Kind::Num(r) => self.constant(r),
            Kind::Atom(Atom::Pi) => self.emit(Op::Const(std::f64::consts::PI)),
            Kind::Atom(Atom::Var(v)) => self.emit(Op::Load(*v)),
            Kind::Func(f, a) => {
                let a = self.expr(a);
                self.emit(Op::Func(*f, a))
            }
            Kind::Pow(b, x) => match x.as_rational() {
                Some(r) => {
                    let b = self.expr(b);
                    self.power(b, r)
                }
                None => {
                    let (b, x) = (self.expr(b), self.expr(x));
                    self.emit(Op::Pow(b, x))
                }
            },
            Kind::Mul(c, fs) => {
                let m = self.monomial(fs);
                self.scaled(m, c)
            }
            Kind::Add(k, ts) => self.sum(k, ts),
        };
        self.memo.insert(e.clone(), i);
        i
    }

    fn power(&mut self, b: u32, r: &Rational) -> u32 {
        match r.to_i64_pair() {
            Some((n, 1)) if n < 0 => {
                let p = self.power(b, &-r);
                let one = self.emit(Op::Const(1.0));
                self.emit(Op::Div(one, p))
            }
            Some((n, 1)) if n <= MAX_CHAIN => self.chain(b, n),
            Some((n, 1)) if i32::try_from(n).is_ok() => self.emit(Op::Powi(b, n as i32)),
            Some((1, 2)) => self.emit(Op::Sqrt(b)),
            Some((-1, 2)) => {
                let s = self.emit(Op::Sqrt(b));
                let one = self.emit(Op::Const(1.0));
                self.emit(Op::Div(one, s))
            }
            _ => self.emit(Op::Powf(b, r.to_f64())),
        }
    }

    /// `b^n` by squaring; the intermediate powers are shared through value
    /// numbering, so `x^2` and `x^4` reuse one `x*x`.
    fn chain(&mut self, b: u32, n: i64) -> u32 {
        match n {
            1 => b,
            _ if n % 2 == 0 => {
                let h = self.chain(b, n / 2);
                self.emit(Op::Mul(h, h))
            }
            _ => {
                let h = self.chain(b, n - 1);
                self.emit(Op::Mul(h, b))
            }
        }
    }

    /// Product of factors, numerator and denominator separately so that
    /// there is a single division. Factors are multiplied left to right in
    /// canonical order, which makes common prefixes (`l^2*m` in every entry
    /// of a mass matrix) shared.
    fn monomial(&mut self, fs: &[Expr]) -> u32 {
        let mut num: Option<u32> = None;
        let mut den: Option<u32> = None;
        for f in fs {
            let (b, x) = f.base_exp();
            let (slot, v) = match x.as_rational() {
                Some(r) if r.is_negative() => {
                    let b = self.expr(b);
                    (&mut den, self.power(b, &-r))
                }
                _ => (&mut num, self.expr(f)),
            };
            let acc = match *slot {
                Some(a) => Some(self.emit(Op::Mul(a, v))),
                None => Some(v),
            };
            *slot = acc;
        }
        let num = match num {
            Some(n) => n,
            None => self.emit(Op::Const(1.0)),
        };
        match den {
            Some(d) => self.emit(Op::Div(num, d)),
            None => num,
        }
    }

    fn scaled(&mut self, m: u32, c: &Rational) -> u32 {
        if c.is_one() {
            m
        } else if *c == Rational::MINUS_ONE {
            self.emit(Op::Neg(m))
        } else {
            let k = self.constant(c);
            self.emit(Op::Mul(k, m))
        }
    }

    /// Positive terms are added, negative ones subtracted with their
    /// absolute coefficient, so no negations are needed except for a sum
    /// without any positive part.
    fn sum(&mut self, k: &Rational, ts: &[Expr]) -> u32 {
        let mut acc: Option<u32> = None;
        let mut pending_neg: Vec<u32> = Vec::new();
        for t in ts {
            let c = t.coeff();
            let m = self.monomial(t.key());
            let v = self.scaled(m, &c.abs());
            if c.is_negative() {
                match acc {
                    Some(a) => acc = Some(self.emit(Op::Sub(a, v))),
                    None => pending_neg.push(v),
                }
            } else {
                acc = Some(match acc {
                    Some(a) => self.emit(Op::Add(a, v)),
                    None => v,
                });
                for n in pending_neg.drain(..) {
                    if let Some(a) = acc {
                        acc = Some(self.emit(Op::Sub(a, n)));
                    }
                }
            }
        }
        if !k.is_zero() && k.is_positive() {
            let kc = self.constant(k);
            acc = Some(match acc {
                Some(a) => self.emit(Op::Add(a, kc)),
                None => kc,
            });
            for n in pending_neg.drain(..) {
                if let Some(a) = acc {
                    acc = Some(self.emit(Op::Sub(a, n)));
                }
            }
        }
        if !pending_neg.is_empty() {
            // Only negative terms: -(a + b + ...).
            let mut s = pending_neg[0];
            for &n in &pending_neg[1..] {
                s = self.emit(Op::Add(s, n));
            }
            acc = Some(self.emit(Op::Neg(s)));
        }
        let mut acc = match acc {
            Some(a) => a,
            None => return self.constant(k),
        };
        if k.is_negative() {
            let kc = self.constant(&k.abs());
            acc = self.emit(Op::Sub(acc, kc));
        }
        acc
    }
}
