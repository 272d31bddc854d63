//! Direct numeric evaluation (reference semantics for the tape).

use super::expr::{Atom, Expr, Kind, Var};

/// Values for every variable kind.
#[derive(Clone, Copy, Debug, Default)]
pub struct Env<'a> {
    /// Parameter values in SI, indexed like `Model::params`.
    pub params: &'a [f64],
    /// Generalised coordinates q.
    pub q: &'a [f64],
    /// Generalised rates q̇.
    pub qd: &'a [f64],
    /// Time t, s.
    pub t: f64,
}

impl Env<'_> {
    /// # Panics
    /// If the index of `v` is outside the corresponding slice.
    pub fn get(&self, v: Var) -> f64 {
        let pick = |xs: &[f64], i: u32, what: &str| match xs.get(i as usize) {
            Some(x) => *x,
            None => panic!("Env: {what} index {i} out of range ({} given)", xs.len()),
        };
        match v {
            Var::Param(i) => pick(self.params, i, "parameter"),
            Var::Coord(i) => pick(self.q, i, "coordinate"),
            Var::Rate(i) => pick(self.qd, i, "rate"),
            Var::Time => self.t,
        }
    }
}

/// `x^r` for a rational exponent, with the same special cases the tape
/// uses so both agree bit for bit where they can.
pub(crate) fn pow_f64(x: f64, num: Option<(i64, i64)>, r: f64) -> f64 {
    match num {
        Some((n, 1)) if i32::try_from(n).is_ok() => x.powi(n as i32),
        Some((1, 2)) => x.sqrt(),
        Some((-1, 2)) => 1.0 / x.sqrt(),
        _ => x.powf(r),
    }
}

impl Expr {
    /// # Panics
    /// If a variable index is outside the slices of `env`.
    pub fn eval(&self, env: &Env<'_>) -> f64 {
        match self.kind() {
            Kind::Num(r) => r.to_f64(),
            Kind::Atom(Atom::Pi) => std::f64::consts::PI,
            Kind::Atom(Atom::Var(v)) => env.get(*v),
            Kind::Add(k, ts) => ts.iter().fold(k.to_f64(), |acc, t| acc + t.eval(env)),
            Kind::Mul(c, fs) => fs.iter().fold(c.to_f64(), |acc, f| acc * f.eval(env)),
            Kind::Pow(b, e) => {
                let x = b.eval(env);
                match e.as_rational() {
                    Some(r) => pow_f64(x, r.to_i64_pair(), r.to_f64()),
                    None => x.powf(e.eval(env)),
                }
            }
            Kind::Func(f, a) => f.apply_f64(a.eval(env)),
        }
    }
}
