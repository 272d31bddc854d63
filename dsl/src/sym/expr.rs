//! The canonical expression type and its simplifying constructors.
//!
//! Every `Expr` that exists is in canonical form; the only way to build one
//! is through the constructors here, which normalise as they go. Structural
//! equality is therefore the equality the rest of the pipeline relies on.

use std::cmp::Ordering;
use std::collections::{HashMap, HashSet};
use std::hash::{BuildHasherDefault, Hash, Hasher};
use std::sync::{Arc, LazyLock};

use super::rational::{ParseDecimalError, Rational};

/// A variable an expression can depend on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Var {
    /// A model parameter (length, mass, stiffness, ...).
    Param(u32),
    /// A generalised coordinate `q_i`.
    Coord(u32),
    /// A generalised rate `qd_i`.
    Rate(u32),
    /// Time `t`, s.
    Time,
}

/// A leaf that is not a number.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Atom {
    /// π, kept exact.
    Pi,
    /// A parameter, coordinate, rate or time.
    Var(Var),
}

/// Elementary functions. Square roots are powers with exponent 1/2, so they
/// combine with other powers of the same base.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Func {
    /// `sin`
    Sin,
    /// `cos`
    Cos,
    /// `tan`
    Tan,
    /// `sinh`
    Sinh,
    /// `cosh`
    Cosh,
    /// `tanh`
    Tanh,
    /// `exp`
    Exp,
    /// `log`, the natural logarithm.
    Log,
    /// `abs`
    Abs,
    /// `sign`: −1, 0 or 1.
    Sign,
}

impl Func {
    /// Every function, in declaration order.
    pub const ALL: [Func; 10] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Exp,
        Func::Log,
        Func::Abs,
        Func::Sign,
    ];

    /// The function's .flex (and Rust method) spelling, `"sin"`.
    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Abs => "abs",
            Func::Sign => "sign",
        }
    }

    /// The function evaluated in floating point, `sign(0) = 0`.
    pub fn apply_f64(self, x: f64) -> f64 {
        match self {
            Func::Sin => x.sin(),
            Func::Cos => x.cos(),
            Func::Tan => x.tan(),
            Func::Sinh => x.sinh(),
            Func::Cosh => x.cosh(),
            Func::Tanh => x.tanh(),
            Func::Exp => x.exp(),
            Func::Log => x.ln(),
            Func::Abs => x.abs(),
            // f64::signum maps 0 to 1, which is not the sign function.
            Func::Sign => {
                if x > 0.0 {
                    1.0
                } else if x < 0.0 {
                    -1.0
                } else {
                    x
                }
            }
        }
    }
}

/// A canonical symbolic expression; cloning is a reference-count bump.
#[derive(Clone)]
pub struct Expr(Arc<Node>);

struct Node {
    /// Structural hash, so hashing and most inequality tests are O(1).
    hash: u64,
    /// Over-approximation of the variables present, so `diff` and `subs`
    /// can skip constant subtrees without walking them.
    mask: u64,
    kind: Kind,
}

/// Invariants (established by the constructors, relied on everywhere):
/// * `Pow(b, e)`: `e` is neither 0 nor 1; `b` is not 1.
/// * `Mul(c, fs)`: `c != 0`, `fs` non-empty, sorted by [`factor_cmp`] with
///   pairwise distinct bases, no factor is a number, product or sum; not
///   `c == 1` with a single factor.
/// * `Add(k, ts)`: `ts` non-empty, sorted by [`key_cmp`] with pairwise
///   distinct monomial keys, no term is a number or sum; not `k == 0` with a
///   single term.
#[derive(PartialEq, Eq)]
pub(crate) enum Kind {
    Num(Rational),
    Atom(Atom),
    Pow(Expr, Expr),
    Mul(Rational, Arc<[Expr]>),
    Add(Rational, Arc<[Expr]>),
    Func(Func, Expr),
}

/// Read-only structural view for code generators and other walkers.
#[derive(Clone, Copy, Debug)]
pub enum View<'a> {
    /// An exact rational number.
    Const(&'a Rational),
    /// π or a variable.
    Atom(Atom),
    /// `constant + Σ terms`; `constant` may be zero.
    Sum {
        /// The exact constant term.
        constant: &'a Rational,
        /// The non-constant terms, in canonical order.
        terms: &'a [Expr],
    },
    /// `coeff · Π factors`.
    Product {
        /// The exact rational coefficient.
        coeff: &'a Rational,
        /// The non-numeric factors, in canonical order.
        factors: &'a [Expr],
    },
    /// `base ^ exp`
    Pow {
        /// The base.
        base: &'a Expr,
        /// The exponent, a number or a symbolic expression.
        exp: &'a Expr,
    },
    /// An elementary function of one argument.
    Func(Func, &'a Expr),
}

pub(crate) fn mix(h: u64, x: u64) -> u64 {
    (h.rotate_left(5) ^ x).wrapping_mul(0x517c_c1b7_2722_0a95)
}

fn finish(mut h: u64) -> u64 {
    // murmur3 finaliser: the cached hash is used directly as a HashMap hash.
    h ^= h >> 33;
    h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
    h ^= h >> 33;
    h = h.wrapping_mul(0xc4ce_b9fe_1a85_ec53);
    h ^ (h >> 33)
}

pub(crate) fn var_bit(v: Var) -> u64 {
    match v {
        Var::Param(i) => 1 << (i % 32),
        Var::Coord(i) => 1 << (32 + i % 14),
        Var::Rate(i) => 1 << (46 + i % 14),
        Var::Time => 1 << 60,
    }
}

/// Passes the pre-mixed structural hash through.
#[derive(Default, Debug, Clone, Copy)]
pub(crate) struct IdHasher(u64);

impl Hasher for IdHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = mix(self.0, u64::from(b));
        }
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = if self.0 == 0 { n } else { mix(self.0, n) };
    }
    fn write_usize(&mut self, n: usize) {
        self.write_u64(finish(n as u64));
    }
}

pub(crate) type FastMap<K, V> = HashMap<K, V, BuildHasherDefault<IdHasher>>;

static ZERO: LazyLock<Expr> = LazyLock::new(|| Expr::num(Rational::ZERO));
static ONE: LazyLock<Expr> = LazyLock::new(|| Expr::num(Rational::ONE));
static ONE_Q: Rational = Rational::ONE;

impl Expr {
    fn make(kind: Kind) -> Expr {
        let (hash, mask) = match &kind {
            Kind::Num(r) => (mix(1, r.digest()), 0),
            Kind::Atom(a) => {
                let (code, mask) = match *a {
                    Atom::Pi => (0, 0),
                    Atom::Var(v) => {
                        let code = match v {
                            Var::Param(i) => 1 + 4 * u64::from(i),
                            Var::Coord(i) => 2 + 4 * u64::from(i),
                            Var::Rate(i) => 3 + 4 * u64::from(i),
                            Var::Time => 4,
                        };
                        (code, var_bit(v))
                    }
                };
                (mix(2, code), mask)
            }
            Kind::Pow(b, e) => (mix(mix(3, b.0.hash), e.0.hash), b.0.mask | e.0.mask),
            Kind::Mul(c, fs) => {
                let mut h = mix(4, c.digest());
                let mut m = 0;
                for f in fs.iter() {
                    h = mix(h, f.0.hash);
                    m |= f.0.mask;
                }
                (h, m)
            }
            Kind::Add(c, ts) => {
                let mut h = mix(5, c.digest());
                let mut m = 0;
                for t in ts.iter() {
                    h = mix(h, t.0.hash);
                    m |= t.0.mask;
                }
                (h, m)
            }
            Kind::Func(f, a) => (mix(mix(6, *f as u64), a.0.hash), a.0.mask),
        };
        Expr(Arc::new(Node {
            hash: finish(hash),
            mask,
            kind,
        }))
    }

    pub(crate) fn kind(&self) -> &Kind {
        &self.0.kind
    }

    pub(crate) fn mask(&self) -> u64 {
        self.0.mask
    }

    /// Identity of the shared node, for memoising walks over DAGs.
    pub(crate) fn node_id(&self) -> usize {
        Arc::as_ptr(&self.0) as usize
    }

    pub(crate) fn may_depend(&self, v: Var) -> bool {
        self.0.mask & var_bit(v) != 0
    }

    // ---------------------------------------------------------------- leaves

    /// The exact rational number `r`.
    pub fn num(r: Rational) -> Expr {
        Expr::make(Kind::Num(r))
    }

    /// The integer `n`.
    pub fn integer(n: i64) -> Expr {
        Expr::num(Rational::integer(n))
    }

    /// `n / d`.
    ///
    /// # Panics
    /// If `d == 0`.
    pub fn rational(n: i64, d: i64) -> Expr {
        match Rational::new(n, d) {
            Some(r) => Expr::num(r),
            None => panic!("Expr::rational: zero denominator"),
        }
    }

    /// Exact value of a decimal literal such as `"1.61"`, `"7.36e10"`, `".5"`.
    pub fn decimal(s: &str) -> Result<Expr, ParseDecimalError> {
        Rational::from_decimal(s).map(Expr::num)
    }

    /// The number 0.
    pub fn zero() -> Expr {
        ZERO.clone()
    }

    /// The number 1.
    pub fn one() -> Expr {
        ONE.clone()
    }

    /// π.
    pub fn pi() -> Expr {
        Expr::make(Kind::Atom(Atom::Pi))
    }

    /// The variable `v`.
    pub fn var(v: Var) -> Expr {
        Expr::make(Kind::Atom(Atom::Var(v)))
    }

    /// Model parameter number `i` (index into `Model::params`).
    pub fn param(i: u32) -> Expr {
        Expr::var(Var::Param(i))
    }

    /// Generalised coordinate `q_i`.
    pub fn coord(i: u32) -> Expr {
        Expr::var(Var::Coord(i))
    }

    /// Generalised rate `qd_i`.
    pub fn rate(i: u32) -> Expr {
        Expr::var(Var::Rate(i))
    }

    /// Time `t`.
    pub fn time() -> Expr {
        Expr::var(Var::Time)
    }

    // --------------------------------------------------------------- queries

    /// The expression's top-level form, for walkers outside this module.
    pub fn view(&self) -> View<'_> {
        match self.kind() {
            Kind::Num(r) => View::Const(r),
            Kind::Atom(a) => View::Atom(*a),
            Kind::Add(k, ts) => View::Sum {
                constant: k,
                terms: ts,
            },
            Kind::Mul(c, fs) => View::Product {
                coeff: c,
                factors: fs,
            },
            Kind::Pow(b, e) => View::Pow { base: b, exp: e },
            Kind::Func(f, a) => View::Func(*f, a),
        }
    }

    /// Whether it is exactly the number 0.
    pub fn is_zero(&self) -> bool {
        matches!(self.kind(), Kind::Num(r) if r.is_zero())
    }

    /// Whether it is exactly the number 1.
    pub fn is_one(&self) -> bool {
        matches!(self.kind(), Kind::Num(r) if r.is_one())
    }

    /// The exact value, when the expression is a number.
    pub fn as_rational(&self) -> Option<&Rational> {
        match self.kind() {
            Kind::Num(r) => Some(r),
            _ => None,
        }
    }

    /// The variable, when the expression is a single variable.
    pub fn as_var(&self) -> Option<Var> {
        match self.kind() {
            Kind::Atom(Atom::Var(v)) => Some(*v),
            _ => None,
        }
    }

    /// Rational factor in front of a term (1 for anything but a product).
    pub(crate) fn coeff(&self) -> &Rational {
        match self.kind() {
            Kind::Mul(c, _) => c,
            Kind::Num(r) => r,
            _ => &ONE_Q,
        }
    }

    /// The factors of a term, i.e. the part that decides likeness.
    pub(crate) fn key(&self) -> &[Expr] {
        match self.kind() {
            Kind::Mul(_, fs) => fs,
            _ => std::slice::from_ref(self),
        }
    }

    /// `(base, exponent)` of a factor.
    pub(crate) fn base_exp(&self) -> (&Expr, &Expr) {
        match self.kind() {
            Kind::Pow(b, e) => (b, e),
            _ => (self, &ONE),
        }
    }

    /// Sign normalisation of function arguments looks at the coefficient of
    /// the first term in canonical order.
    pub(crate) fn leading_negative(&self) -> bool {
        match self.kind() {
            Kind::Num(r) | Kind::Mul(r, _) => r.is_negative(),
            Kind::Add(_, ts) => ts[0].leading_negative(),
            _ => false,
        }
    }

    /// Same monomial with another coefficient; `self` must be a term.
    fn with_coeff(&self, c: Rational) -> Expr {
        debug_assert!(!matches!(self.kind(), Kind::Add(..) | Kind::Num(_)));
        if c.is_zero() {
            return Expr::zero();
        }
        match self.kind() {
            Kind::Mul(old, fs) => {
                if *old == c {
                    self.clone()
                } else if c.is_one() && fs.len() == 1 {
                    fs[0].clone()
                } else {
                    Expr::make(Kind::Mul(c, fs.clone()))
                }
            }
            _ if c.is_one() => self.clone(),
            _ => Expr::make(Kind::Mul(c, Arc::from([self.clone()]))),
        }
    }

    /// `c · self`, distributing over sums.
    pub fn scale(&self, c: &Rational) -> Expr {
        if c.is_zero() {
            return Expr::zero();
        }
        if c.is_one() {
            return self.clone();
        }
        match self.kind() {
            Kind::Num(r) => Expr::num(r * c),
            Kind::Mul(r, _) => self.with_coeff(r * c),
            // Scaling keeps the term order and every relation between
            // coefficients, so the result is canonical as is.
            Kind::Add(k, ts) => Expr::make(Kind::Add(
                k * c,
                ts.iter().map(|t| t.with_coeff(t.coeff() * c)).collect(),
            )),
            _ => self.with_coeff(c.clone()),
        }
    }

    /// Parts of a sum as a flat list of summands (constant included).
    fn into_summands(self) -> Vec<Expr> {
        match self.kind() {
            Kind::Add(k, ts) => {
                let mut v: Vec<Expr> = ts.to_vec();
                if !k.is_zero() {
                    v.push(Expr::num(k.clone()));
                }
                v
            }
            _ => vec![self],
        }
    }

    // ---------------------------------------------------------------- powers

    /// `self ^ n` for an integer `n`, simplified.
    pub fn powi(&self, n: i64) -> Expr {
        self.pow_rational(&Rational::integer(n))
    }

    /// `self ^ e`, simplified; a numeric exponent is taken exactly.
    pub fn pow(&self, e: &Expr) -> Expr {
        match e.kind() {
            Kind::Num(r) => self.pow_rational(r),
            _ => {
                if self.is_one() {
                    Expr::one()
                } else {
                    Expr::make(Kind::Pow(self.clone(), e.clone()))
                }
            }
        }
    }

    /// `self ^ (1/2)`, simplified.
    pub fn sqrt(&self) -> Expr {
        match Rational::new(1, 2) {
            Some(half) => self.pow_rational(&half),
            None => unreachable!(),
        }
    }

    fn raw_pow(&self, r: Rational) -> Expr {
        Expr::make(Kind::Pow(self.clone(), Expr::num(r)))
    }

    /// `self ^ r` for an exact rational `r`, simplified.
    pub fn pow_rational(&self, r: &Rational) -> Expr {
        if r.is_zero() {
            return Expr::one();
        }
        if r.is_one() {
            return self.clone();
        }
        let int = r.to_i64();
        match self.kind() {
            Kind::Num(c) => num_pow(c, r),
            Kind::Pow(b, e) => match int {
                // (b^e)^n = b^(e n) holds for integer n whatever b and e are.
                Some(_) => b.pow(&e.scale(r)),
                None => self.raw_pow(r.clone()),
            },
            Kind::Mul(c, fs) => match int {
                Some(_) => {
                    let cr = num_pow(c, r);
                    let mut items = Vec::with_capacity(fs.len() + 1);
                    items.push(cr);
                    items.extend(fs.iter().map(|f| f.pow_rational(r)));
                    mul_many(Rational::ONE, items)
                }
                None => {
                    // (c x)^r = |c|^r (±x)^r is valid on the principal branch.
                    let a = c.abs();
                    if a.is_one() {
                        self.raw_pow(r.clone())
                    } else {
                        let inner = self.with_coeff(Rational::integer(c.signum()));
                        mul_many(
                            Rational::ONE,
                            vec![num_pow(&a, r), inner.raw_pow(r.clone())],
                        )
                    }
                }
            },
            Kind::Add(..) => match int {
                Some(n) if n > 0 => {
                    expand(Rational::ONE, Vec::new(), vec![self.clone(); n as usize])
                }
                Some(_) => {
                    let (c, p) = primitive(self, true);
                    num_pow(&c, r) * p.raw_pow(r.clone())
                }
                None => {
                    let (c, p) = primitive(self, false);
                    if c.is_one() {
                        self.raw_pow(r.clone())
                    } else {
                        num_pow(&c, r) * p.raw_pow(r.clone())
                    }
                }
            },
            Kind::Atom(_) | Kind::Func(..) => self.raw_pow(r.clone()),
        }
    }

    // ------------------------------------------------------------- functions

    /// `f(u)`, simplified (odd functions take out a leading minus sign, `f(0)` folds where exact).
    pub fn func(f: Func, u: &Expr) -> Expr {
        let raw = |u: Expr| Expr::make(Kind::Func(f, u));
        match f {
            Func::Sin | Func::Tan | Func::Sinh | Func::Tanh => {
                if u.is_zero() {
                    Expr::zero()
                } else if u.leading_negative() {
                    -raw(-u)
                } else {
                    raw(u.clone())
                }
            }
            Func::Cos | Func::Cosh => {
                if u.is_zero() {
                    Expr::one()
                } else if u.leading_negative() {
                    raw(-u)
                } else {
                    raw(u.clone())
                }
            }
            Func::Exp => match u.kind() {
                _ if u.is_zero() => Expr::one(),
                // log is only real for positive arguments, where this holds.
                Kind::Func(Func::Log, x) => x.clone(),
                _ => raw(u.clone()),
            },
            Func::Log => match u.kind() {
                _ if u.is_one() => Expr::zero(),
                Kind::Func(Func::Exp, x) => x.clone(),
                _ => raw(u.clone()),
            },
            Func::Abs => match u.kind() {
                Kind::Num(c) => Expr::num(c.abs()),
                Kind::Func(Func::Abs, _) => u.clone(),
                Kind::Mul(c, _) if !c.abs().is_one() => {
                    Expr::func(Func::Abs, &u.with_coeff(Rational::ONE)).scale(&c.abs())
                }
                Kind::Pow(_, e)
                    if e.as_rational()
                        .and_then(Rational::to_i64)
                        .is_some_and(|n| n % 2 == 0) =>
                {
                    u.clone()
                }
                _ if u.leading_negative() => raw(-u),
                _ => raw(u.clone()),
            },
            Func::Sign => match u.kind() {
                Kind::Num(c) => Expr::integer(c.signum()),
                Kind::Func(Func::Sign, _) => u.clone(),
                Kind::Mul(c, _) if !c.abs().is_one() => {
                    let s = Rational::integer(c.signum());
                    Expr::func(Func::Sign, &u.with_coeff(Rational::ONE)).scale(&s)
                }
                _ if u.leading_negative() => -raw(-u),
                _ => raw(u.clone()),
            },
        }
    }

    /// `sin(self)`
    pub fn sin(&self) -> Expr {
        Expr::func(Func::Sin, self)
    }
    /// `cos(self)`
    pub fn cos(&self) -> Expr {
        Expr::func(Func::Cos, self)
    }
    /// `tan(self)`
    pub fn tan(&self) -> Expr {
        Expr::func(Func::Tan, self)
    }
    /// `sinh(self)`
    pub fn sinh(&self) -> Expr {
        Expr::func(Func::Sinh, self)
    }
    /// `cosh(self)`
    pub fn cosh(&self) -> Expr {
        Expr::func(Func::Cosh, self)
    }
    /// `tanh(self)`
    pub fn tanh(&self) -> Expr {
        Expr::func(Func::Tanh, self)
    }
    /// `exp(self)`
    pub fn exp(&self) -> Expr {
        Expr::func(Func::Exp, self)
    }
    /// `log(self)`, the natural logarithm.
    pub fn log(&self) -> Expr {
        Expr::func(Func::Log, self)
    }
    /// `abs(self)`
    pub fn abs(&self) -> Expr {
        Expr::func(Func::Abs, self)
    }
    /// `sign(self)`
    pub fn sign(&self) -> Expr {
        Expr::func(Func::Sign, self)
    }

    // ---------------------------------------------------------- n-ary forms

    /// Sum of many expressions at once (cheaper than folding `+`).
    pub fn sum<I: IntoIterator<Item = Expr>>(items: I) -> Expr {
        add_many(items.into_iter().collect())
    }

    /// Product of many expressions at once.
    pub fn product<I: IntoIterator<Item = Expr>>(items: I) -> Expr {
        mul_many(Rational::ONE, items.into_iter().collect())
    }
}

// ------------------------------------------------------------------ numbers

/// `c^r` for rationals: exact when possible, otherwise `k · c^s` with the
/// fractional part `0 < s < 1`, so equal values get one representation.
fn num_pow(c: &Rational, r: &Rational) -> Expr {
    if let Some(n) = r.to_i64() {
        return match c.powi(n) {
            Some(v) => Expr::num(v),
            // 0^-n is kept unevaluated rather than panicking; it evaluates
            // to infinity numerically.
            None => Expr::num(c.clone()).raw_pow(r.clone()),
        };
    }
    if c.is_zero() {
        return if r.is_negative() {
            Expr::num(c.clone()).raw_pow(r.clone())
        } else {
            Expr::zero()
        };
    }
    if c.is_one() {
        return Expr::one();
    }
    if c.is_negative() {
        return Expr::num(c.clone()).raw_pow(r.clone());
    }
    let (Some((p, q)), true) = (r.to_i64_pair(), c.is_integer()) else {
        // A fractional base: treat numerator and denominator separately so
        // that 1/sqrt(2) and sqrt(1/2) coincide.
        if !c.is_integer() {
            let n = Expr::num(Rational::from(c.numer()));
            let d = Expr::num(Rational::from(c.denom()));
            return num_pow_expr(&n, r) * num_pow_expr(&d, &-r);
        }
        return Expr::num(c.clone()).raw_pow(r.clone());
    };
    if let Some(v) = u32::try_from(q)
        .ok()
        .and_then(|q| c.exact_root(q))
        .and_then(|root| root.powi(p))
    {
        return Expr::num(v);
    }
    let k = p.div_euclid(q);
    let s = p.rem_euclid(q);
    let frac = match Rational::new(s, q) {
        Some(f) => f,
        None => unreachable!(),
    };
    let mut whole = c.powi(k).unwrap_or(Rational::ONE);
    let mut inside = c.clone();
    if let (Some(n), Ok(qq)) = (c.to_i64(), u32::try_from(q)) {
        let (out, rest) = split_power(n, qq);
        if out > 1 {
            // c^(s/q) = out^s · rest^(s/q)
            whole = &whole * &Rational::integer(out).powi(s).unwrap_or(Rational::ONE);
            inside = Rational::integer(rest);
        }
    }
    if inside.is_one() {
        return Expr::num(whole);
    }
    let radical = Expr::num(inside).raw_pow(frac);
    if whole.is_one() {
        radical
    } else {
        Expr::make(Kind::Mul(whole, Arc::from([radical])))
    }
}

/// `n = out^q · rest` with `out` as large as trial division finds cheaply;
/// bounded so that a huge literal cannot stall construction.
fn split_power(n: i64, q: u32) -> (i64, i64) {
    const LIMIT: i64 = 1 << 32;
    if !(2..LIMIT).contains(&n) || q < 2 {
        return (1, n);
    }
    let (mut out, mut rest) = (1i64, n);
    let mut d: i64 = 2;
    while let Some(dq) = d.checked_pow(q) {
        if dq > rest {
            break;
        }
        while rest % dq == 0 {
            rest /= dq;
            out *= d;
        }
        d += 1;
    }
    (out, rest)
}

fn num_pow_expr(c: &Expr, r: &Rational) -> Expr {
    match c.kind() {
        Kind::Num(c) => num_pow(c, r),
        _ => c.pow_rational(r),
    }
}

/// Splits a sum into `content · primitive part`: the content is the
/// positive gcd of the coefficients, times -1 when `with_sign` and the
/// leading term is negative.
fn primitive(s: &Expr, with_sign: bool) -> (Rational, Expr) {
    let Kind::Add(k, ts) = s.kind() else {
        return (Rational::ONE, s.clone());
    };
    let mut g = k.abs();
    for t in ts.iter() {
        g = if g.is_zero() {
            t.coeff().abs()
        } else {
            g.gcd(&t.coeff().abs())
        };
    }
    if with_sign && s.leading_negative() {
        g = -g;
    }
    if g.is_one() {
        return (g, s.clone());
    }
    let inv = g.recip().unwrap_or(Rational::ONE);
    (g, s.scale(&inv))
}

// ------------------------------------------------------------------- order

fn rank(k: &Kind) -> u8 {
    match k {
        Kind::Num(_) => 0,
        Kind::Atom(_) => 1,
        Kind::Pow(..) => 2,
        Kind::Mul(..) => 3,
        Kind::Add(..) => 4,
        Kind::Func(..) => 5,
    }
}

fn cmp_slices(a: &[Expr], b: &[Expr], f: fn(&Expr, &Expr) -> Ordering) -> Ordering {
    for (x, y) in a.iter().zip(b) {
        match f(x, y) {
            Ordering::Equal => {}
            o => return o,
        }
    }
    a.len().cmp(&b.len())
}

/// Order of factors in a product: by base, then exponent, so that equal
/// bases are adjacent after sorting.
pub(crate) fn factor_cmp(a: &Expr, b: &Expr) -> Ordering {
    if Arc::ptr_eq(&a.0, &b.0) {
        return Ordering::Equal;
    }
    let (ba, ea) = a.base_exp();
    let (bb, eb) = b.base_exp();
    ba.cmp(bb).then_with(|| ea.cmp(eb))
}

/// Order of terms in a sum by their coefficient-free monomial.
pub(crate) fn key_cmp(a: &Expr, b: &Expr) -> Ordering {
    if Arc::ptr_eq(&a.0, &b.0) {
        return Ordering::Equal;
    }
    cmp_slices(a.key(), b.key(), factor_cmp)
}

fn term_cmp(a: &Expr, b: &Expr) -> Ordering {
    key_cmp(a, b).then_with(|| a.coeff().cmp(b.coeff()))
}

impl Ord for Expr {
    fn cmp(&self, o: &Self) -> Ordering {
        if Arc::ptr_eq(&self.0, &o.0) {
            return Ordering::Equal;
        }
        match (self.kind(), o.kind()) {
            (Kind::Num(a), Kind::Num(b)) => a.cmp(b),
            (Kind::Atom(a), Kind::Atom(b)) => a.cmp(b),
            (Kind::Pow(b1, e1), Kind::Pow(b2, e2)) => b1.cmp(b2).then_with(|| e1.cmp(e2)),
            (Kind::Mul(c1, f1), Kind::Mul(c2, f2)) => {
                cmp_slices(f1, f2, factor_cmp).then_with(|| c1.cmp(c2))
            }
            (Kind::Add(k1, t1), Kind::Add(k2, t2)) => {
                cmp_slices(t1, t2, term_cmp).then_with(|| k1.cmp(k2))
            }
            (Kind::Func(f1, a1), Kind::Func(f2, a2)) => f1.cmp(f2).then_with(|| a1.cmp(a2)),
            (a, b) => rank(a).cmp(&rank(b)),
        }
    }
}

impl PartialOrd for Expr {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl PartialEq for Expr {
    fn eq(&self, o: &Self) -> bool {
        Arc::ptr_eq(&self.0, &o.0) || (self.0.hash == o.0.hash && self.0.kind == o.0.kind)
    }
}

impl Eq for Expr {}

impl Hash for Expr {
    fn hash<H: Hasher>(&self, state: &mut H) {
        state.write_u64(self.0.hash);
    }
}

// ------------------------------------------------------------ construction

fn build_mul(c: Rational, fs: Vec<Expr>) -> Expr {
    if c.is_zero() {
        return Expr::zero();
    }
    match fs.len() {
        0 => Expr::num(c),
        1 if c.is_one() => fs.into_iter().next().unwrap_or_else(Expr::one),
        _ => Expr::make(Kind::Mul(c, Arc::from(fs))),
    }
}

fn build_add(k: Rational, ts: Vec<Expr>) -> Expr {
    match ts.len() {
        0 => Expr::num(k),
        1 if k.is_zero() => ts.into_iter().next().unwrap_or_else(Expr::zero),
        _ => Expr::make(Kind::Add(k, Arc::from(ts))),
    }
}

/// Canonical product `coeff · Π items`.
pub(crate) fn mul_many(mut coeff: Rational, items: Vec<Expr>) -> Expr {
    let mut fs: Vec<Expr> = Vec::with_capacity(items.len() + 2);
    for x in items {
        match x.kind() {
            Kind::Num(r) => coeff = &coeff * r,
            Kind::Mul(c, f) => {
                coeff = &coeff * c;
                fs.extend(f.iter().cloned());
            }
            _ => fs.push(x),
        }
    }
    if coeff.is_zero() {
        return Expr::zero();
    }
    if fs.is_empty() {
        return Expr::num(coeff);
    }
    // A bare sum is about to be expanded anyway; pulling out its content
    // first lets it cancel against a power of the same primitive sum, e.g.
    // (2x + 2) / (x + 1) = 2.
    let has_sum_power = fs
        .iter()
        .any(|f| matches!(f.kind(), Kind::Pow(b, _) if matches!(b.kind(), Kind::Add(..))));
    if has_sum_power {
        for f in fs.iter_mut() {
            if matches!(f.kind(), Kind::Add(..)) {
                let (c, p) = primitive(f, true);
                coeff = &coeff * &c;
                *f = p;
            }
        }
    }
    fs.sort_by(factor_cmp);

    let mut out: Vec<Expr> = Vec::with_capacity(fs.len());
    let mut sums: Vec<Expr> = Vec::new();
    let mut renormalise = false;
    let mut i = 0;
    while i < fs.len() {
        let base = fs[i].base_exp().0;
        let mut j = i + 1;
        while j < fs.len() && fs[j].base_exp().0 == base {
            j += 1;
        }
        let merged = if j == i + 1 {
            fs[i].clone()
        } else {
            let exp = add_many(fs[i..j].iter().map(|f| f.base_exp().1.clone()).collect());
            match (base.kind(), exp.as_rational().and_then(Rational::to_i64)) {
                // Repeated sums go straight to expansion; pow() would expand
                // through here again.
                (Kind::Add(..), Some(n)) if n > 0 => {
                    sums.extend(std::iter::repeat_n(base.clone(), n as usize));
                    i = j;
                    continue;
                }
                _ => base.pow(&exp),
            }
        };
        match merged.kind() {
            Kind::Num(r) => coeff = &coeff * r,
            Kind::Add(..) => sums.push(merged),
            Kind::Mul(..) => {
                renormalise = true;
                out.push(merged);
            }
            _ => out.push(merged),
        }
        i = j;
    }
    if renormalise {
        out.extend(sums);
        return mul_many(coeff, out);
    }
    if sums.is_empty() {
        build_mul(coeff, out)
    } else {
        expand(coeff, out, sums)
    }
}

/// Distributes `coeff · Π rest` over the product of `sums`.
fn expand(coeff: Rational, rest: Vec<Expr>, sums: Vec<Expr>) -> Expr {
    let mut acc = vec![build_mul(coeff, rest)];
    for s in sums {
        let parts = s.into_summands();
        let mut next = Vec::with_capacity(acc.len() * parts.len());
        for a in &acc {
            for p in &parts {
                next.push(mul2(a, p));
            }
        }
        // Collecting like terms after each factor keeps powers of sums from
        // growing combinatorially before the final collection.
        acc = add_many(next).into_summands();
    }
    add_many(acc)
}

fn mul2(a: &Expr, b: &Expr) -> Expr {
    match (a.kind(), b.kind()) {
        (Kind::Num(r), _) => b.scale(r),
        (_, Kind::Num(r)) => a.scale(r),
        _ => mul_many(Rational::ONE, vec![a.clone(), b.clone()]),
    }
}

/// Canonical sum of `items`.
pub(crate) fn add_many(items: Vec<Expr>) -> Expr {
    let mut k = Rational::ZERO;
    let mut ts: Vec<Expr> = Vec::with_capacity(items.len());
    for x in items {
        match x.kind() {
            Kind::Num(r) => k = &k + r,
            Kind::Add(c, t) => {
                k = &k + c;
                ts.extend(t.iter().cloned());
            }
            _ => ts.push(x),
        }
    }
    if ts.is_empty() {
        return Expr::num(k);
    }
    ts.sort_by(key_cmp);
    let mut out: Vec<Expr> = Vec::with_capacity(ts.len());
    let mut i = 0;
    while i < ts.len() {
        let mut j = i + 1;
        while j < ts.len() && key_cmp(&ts[i], &ts[j]) == Ordering::Equal {
            j += 1;
        }
        if j == i + 1 {
            out.push(ts[i].clone());
        } else {
            let mut c = Rational::ZERO;
            for t in &ts[i..j] {
                c = &c + t.coeff();
            }
            if !c.is_zero() {
                out.push(ts[i].with_coeff(c));
            }
        }
        i = j;
    }
    if let Some(again) = pythagoras(&out, &k).or_else(|| angle_sums(&out, &k)) {
        return add_many(again);
    }
    build_add(k, out)
}

fn sin_power(f: &Expr) -> Option<&Expr> {
    let Kind::Pow(b, e) = f.kind() else {
        return None;
    };
    let Kind::Func(Func::Sin, u) = b.kind() else {
        return None;
    };
    match e.as_rational().and_then(Rational::to_i64) {
        Some(n) if n >= 2 => Some(u),
        _ => None,
    }
}

/// Applies `sin²u + cos²u = 1` between a term `a·sinⁿu·R` and a partner
/// `b·sinⁿ⁻²u·cos²u·R` of the same sign: the common part `m` (the smaller
/// coefficient) becomes `m·sinⁿ⁻²u·R`, the rest stays. Returns the new
/// summands when anything changed.
fn pythagoras(ts: &[Expr], k: &Rational) -> Option<Vec<Expr>> {
    if !ts
        .iter()
        .any(|t| t.key().iter().any(|f| sin_power(f).is_some()))
    {
        return None;
    }
    let present = trig_present(ts);
    let mut coeffs: Vec<Rational> = ts.iter().map(|t| t.coeff().clone()).collect();
    let mut extra: Vec<Expr> = Vec::new();
    for i in 0..ts.len() {
        for f in ts[i].key() {
            let Some(u) = sin_power(f) else { continue };
            if coeffs[i].is_zero() {
                break;
            }
            if !present.contains(&(Func::Cos, u)) {
                continue;
            }
            let mono = ts[i].with_coeff(Rational::ONE);
            let reduced = mul2(&mono, &Expr::func(Func::Sin, u).powi(-2));
            let partner = mul2(&reduced, &Expr::func(Func::Cos, u).powi(2));
            let Ok(j) = ts.binary_search_by(|t| key_cmp(t, &partner)) else {
                continue;
            };
            let (a, b) = (&coeffs[i], &coeffs[j]);
            if j == i || b.is_zero() || a.is_negative() != b.is_negative() {
                continue;
            }
            let m = if a.abs() <= b.abs() {
                a.clone()
            } else {
                b.clone()
            };
            coeffs[i] = &coeffs[i] - &m;
            coeffs[j] = &coeffs[j] - &m;
            extra.push(reduced.scale(&m));
        }
    }
    if extra.is_empty() {
        return None;
    }
    let mut items: Vec<Expr> = ts
        .iter()
        .zip(coeffs)
        .filter(|(_, c)| !c.is_zero())
        .map(|(t, c)| t.with_coeff(c))
        .collect();
    items.extend(extra);
    items.push(Expr::num(k.clone()));
    Some(items)
}

/// The `(function, argument)` pairs of all sines and cosines that occur as
/// factors, so that rewrites can skip partner searches that cannot succeed
/// without building the partner.
fn trig_present(ts: &[Expr]) -> HashSet<(Func, &Expr)> {
    ts.iter()
        .flat_map(|t| t.key())
        .filter_map(|f| match f.base_exp().0.kind() {
            Kind::Func(g @ (Func::Sin | Func::Cos), u) => Some((*g, u)),
            _ => None,
        })
        .collect()
}

/// `sin u` or `cos u` raised to a positive integer power.
fn trig_factor(f: &Expr) -> Option<(Func, &Expr)> {
    let (b, e) = f.base_exp();
    let Kind::Func(g @ (Func::Sin | Func::Cos), u) = b.kind() else {
        return None;
    };
    match e.as_rational().and_then(Rational::to_i64) {
        Some(n) if n >= 1 => Some((*g, u)),
        _ => None,
    }
}

/// Applies the angle-addition formulas between a term holding
/// `cos a · cos b` (or `sin a · cos b`) and the partner holding
/// `sin a · sin b` (or `cos a · sin b`) with the same remaining factors:
///
/// * `c₁ CaCb + c₂ SaSb = m cos(a ∓ b) + rest` (same / opposite signs),
/// * `c₁ SaCb + c₂ CaSb = m sin(a ± b) + rest`,
///
/// with `|m| = min(|c₁|, |c₂|)`. Kinetic energies built from Cartesian
/// velocities of a chain collapse to the familiar `cos(q_i - q_j)` form this
/// way. Every rewrite lowers the number of trigonometric factors, so
/// repeating until nothing changes terminates.
fn angle_sums(ts: &[Expr], k: &Rational) -> Option<Vec<Expr>> {
    let trig_count = |t: &Expr| t.key().iter().filter(|f| trig_factor(f).is_some()).count();
    if !ts.iter().any(|t| trig_count(t) >= 2) {
        return None;
    }
    let present = trig_present(ts);
    let mut coeffs: Vec<Rational> = ts.iter().map(|t| t.coeff().clone()).collect();
    let mut extra: Vec<Expr> = Vec::new();
    for i in 0..ts.len() {
        let key = ts[i].key();
        'pairs: for x in 0..key.len() {
            for y in x + 1..key.len() {
                if coeffs[i].is_zero() {
                    break 'pairs;
                }
                let (Some((f1, u1)), Some((f2, u2))) = (trig_factor(&key[x]), trig_factor(&key[y]))
                else {
                    continue;
                };
                // `cosines`: the term is cos a cos b; otherwise sin a cos b.
                let (cosines, a, b) = match (f1, f2) {
                    (Func::Cos, Func::Cos) => (true, u1, u2),
                    (Func::Sin, Func::Cos) => (false, u1, u2),
                    (Func::Cos, Func::Sin) => (false, u2, u1),
                    // sin a sin b is handled from its cos a cos b partner.
                    _ => continue,
                };
                let needed = if cosines { Func::Sin } else { Func::Cos };
                if !present.contains(&(needed, a)) || !present.contains(&(Func::Sin, b)) {
                    continue;
                }
                let first = if cosines { a.cos() } else { a.sin() };
                let reduced = mul_many(
                    Rational::ONE,
                    vec![
                        ts[i].with_coeff(Rational::ONE),
                        first.powi(-1),
                        b.cos().powi(-1),
                    ],
                );
                let swapped = if cosines { a.sin() } else { a.cos() };
                let partner = mul_many(Rational::ONE, vec![reduced.clone(), swapped, b.sin()]);
                let Ok(j) = ts.binary_search_by(|t| key_cmp(t, &partner)) else {
                    continue;
                };
                if j == i || coeffs[j].is_zero() {
                    continue;
                }
                let same = coeffs[i].is_negative() == coeffs[j].is_negative();
                let mut m = coeffs[i].abs().min(coeffs[j].abs());
                if coeffs[i].is_negative() {
                    m = -m;
                }
                coeffs[i] = &coeffs[i] - &m;
                coeffs[j] = if same {
                    &coeffs[j] - &m
                } else {
                    &coeffs[j] + &m
                };
                let combined = match (cosines, same) {
                    (true, true) => (a - b).cos(),
                    (true, false) => (a + b).cos(),
                    (false, true) => (a + b).sin(),
                    (false, false) => (a - b).sin(),
                };
                extra.push(mul_many(m, vec![reduced, combined]));
            }
        }
    }
    if extra.is_empty() {
        return None;
    }
    let mut items: Vec<Expr> = ts
        .iter()
        .zip(coeffs)
        .filter(|(_, c)| !c.is_zero())
        .map(|(t, c)| t.with_coeff(c))
        .collect();
    items.extend(extra);
    items.push(Expr::num(k.clone()));
    Some(items)
}

// ------------------------------------------------------------ arithmetic

fn add2(a: &Expr, b: &Expr) -> Expr {
    let term = |e: &Expr| !matches!(e.kind(), Kind::Num(_) | Kind::Add(..));
    if term(a) && term(b) && key_cmp(a, b) == Ordering::Equal {
        let c = a.coeff() + b.coeff();
        return if c.is_zero() {
            Expr::zero()
        } else {
            a.with_coeff(c)
        };
    }
    match (a.kind(), b.kind()) {
        (Kind::Num(x), Kind::Num(y)) => Expr::num(x + y),
        (Kind::Num(x), _) if x.is_zero() => b.clone(),
        (_, Kind::Num(y)) if y.is_zero() => a.clone(),
        _ => add_many(vec![a.clone(), b.clone()]),
    }
}

fn sub2(a: &Expr, b: &Expr) -> Expr {
    add2(a, &-b)
}

fn div2(a: &Expr, b: &Expr) -> Expr {
    match b.kind() {
        Kind::Num(r) => match r.recip() {
            Some(inv) => a.scale(&inv),
            None => mul2(a, &b.powi(-1)),
        },
        _ => mul2(a, &b.powi(-1)),
    }
}

macro_rules! expr_binop {
    ($tr:ident, $m:ident, $f:expr) => {
        impl std::ops::$tr<&Expr> for &Expr {
            type Output = Expr;
            fn $m(self, o: &Expr) -> Expr {
                $f(self, o)
            }
        }
        impl std::ops::$tr<Expr> for &Expr {
            type Output = Expr;
            fn $m(self, o: Expr) -> Expr {
                $f(self, &o)
            }
        }
        impl std::ops::$tr<&Expr> for Expr {
            type Output = Expr;
            fn $m(self, o: &Expr) -> Expr {
                $f(&self, o)
            }
        }
        impl std::ops::$tr<Expr> for Expr {
            type Output = Expr;
            fn $m(self, o: Expr) -> Expr {
                $f(&self, &o)
            }
        }
    };
}

expr_binop!(Add, add, add2);
expr_binop!(Sub, sub, sub2);
expr_binop!(Mul, mul, mul2);
expr_binop!(Div, div, div2);

impl std::ops::Neg for &Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        self.scale(&Rational::MINUS_ONE)
    }
}

impl std::ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        self.scale(&Rational::MINUS_ONE)
    }
}

macro_rules! expr_assign {
    ($tr:ident, $m:ident, $f:ident) => {
        impl std::ops::$tr<&Expr> for Expr {
            fn $m(&mut self, o: &Expr) {
                *self = $f(self, o);
            }
        }
        impl std::ops::$tr<Expr> for Expr {
            fn $m(&mut self, o: Expr) {
                *self = $f(self, &o);
            }
        }
    };
}

expr_assign!(AddAssign, add_assign, add2);
expr_assign!(SubAssign, sub_assign, sub2);
expr_assign!(MulAssign, mul_assign, mul2);
expr_assign!(DivAssign, div_assign, div2);

impl std::iter::Sum for Expr {
    fn sum<I: Iterator<Item = Expr>>(iter: I) -> Expr {
        Expr::sum(iter)
    }
}

impl std::iter::Product for Expr {
    fn product<I: Iterator<Item = Expr>>(iter: I) -> Expr {
        Expr::product(iter)
    }
}

impl From<i64> for Expr {
    fn from(n: i64) -> Self {
        Expr::integer(n)
    }
}

impl From<i32> for Expr {
    fn from(n: i32) -> Self {
        Expr::integer(i64::from(n))
    }
}

impl From<Rational> for Expr {
    fn from(r: Rational) -> Self {
        Expr::num(r)
    }
}

impl From<num_rational::BigRational> for Expr {
    fn from(r: num_rational::BigRational) -> Self {
        Expr::num(Rational::from_big(r))
    }
}

impl From<Var> for Expr {
    fn from(v: Var) -> Self {
        Expr::var(v)
    }
}

impl Default for Expr {
    fn default() -> Self {
        Expr::zero()
    }
}
