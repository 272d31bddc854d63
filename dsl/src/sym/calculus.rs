//! Differentiation, substitution and variable queries.
//!
//! Walks memoise on node identity: expressions are DAGs (the same `Arc` is
//! often shared many times), and a tree walk would redo shared work.

use std::collections::{BTreeSet, HashSet};

use super::expr::{Expr, FastMap, Func, Kind, Var, add_many, mul_many, var_bit};
use super::rational::Rational;

impl Expr {
    /// Partial derivative with respect to `v` (all other variables, including
    /// coordinates and rates when differentiating by time, are held fixed).
    pub fn diff(&self, v: Var) -> Expr {
        let mut memo = FastMap::default();
        diff_rec(self, v, &mut memo)
    }

    /// Replaces every occurrence of `v` by `e`.
    pub fn subs(&self, v: Var, e: &Expr) -> Expr {
        let f = |w: Var| (w == v).then(|| e.clone());
        let mut memo = FastMap::default();
        subs_rec(self, &f, var_bit(v), &mut memo)
    }

    /// Replaces each variable `w` for which `f(w)` is `Some`.
    pub fn subs_all(&self, f: &dyn Fn(Var) -> Option<Expr>) -> Expr {
        let mut memo = FastMap::default();
        subs_rec(self, f, u64::MAX, &mut memo)
    }

    /// Every variable the expression reads.
    pub fn free_vars(&self) -> BTreeSet<Var> {
        let mut out = BTreeSet::new();
        let mut seen = HashSet::new();
        collect_vars(self, &mut out, &mut seen);
        out
    }

    /// Whether the expression reads `v`.
    pub fn depends_on(&self, v: Var) -> bool {
        if !self.may_depend(v) {
            return false;
        }
        match self.kind() {
            Kind::Num(_) => false,
            Kind::Atom(a) => *a == super::expr::Atom::Var(v),
            Kind::Pow(b, e) => b.depends_on(v) || e.depends_on(v),
            Kind::Mul(_, xs) | Kind::Add(_, xs) => xs.iter().any(|x| x.depends_on(v)),
            Kind::Func(_, a) => a.depends_on(v),
        }
    }
}

fn collect_vars(e: &Expr, out: &mut BTreeSet<Var>, seen: &mut HashSet<usize>) {
    if e.mask() == 0 || !seen.insert(e.node_id()) {
        return;
    }
    match e.kind() {
        Kind::Num(_) => {}
        Kind::Atom(a) => {
            if let super::expr::Atom::Var(v) = a {
                out.insert(*v);
            }
        }
        Kind::Pow(b, x) => {
            collect_vars(b, out, seen);
            collect_vars(x, out, seen);
        }
        Kind::Mul(_, xs) | Kind::Add(_, xs) => {
            for x in xs.iter() {
                collect_vars(x, out, seen);
            }
        }
        Kind::Func(_, a) => collect_vars(a, out, seen),
    }
}

fn diff_rec(e: &Expr, v: Var, memo: &mut FastMap<usize, Expr>) -> Expr {
    if !e.may_depend(v) {
        return Expr::zero();
    }
    if let Some(d) = memo.get(&e.node_id()) {
        return d.clone();
    }
    let d = match e.kind() {
        Kind::Num(_) => Expr::zero(),
        Kind::Atom(a) => {
            if *a == super::expr::Atom::Var(v) {
                Expr::one()
            } else {
                Expr::zero()
            }
        }
        Kind::Add(_, ts) => add_many(ts.iter().map(|t| diff_rec(t, v, memo)).collect()),
        Kind::Mul(c, fs) => {
            let mut terms = Vec::new();
            for i in 0..fs.len() {
                let di = diff_rec(&fs[i], v, memo);
                if di.is_zero() {
                    continue;
                }
                let mut items: Vec<Expr> = Vec::with_capacity(fs.len());
                items.extend(fs[..i].iter().cloned());
                items.extend(fs[i + 1..].iter().cloned());
                items.push(di);
                terms.push(mul_many(c.clone(), items));
            }
            add_many(terms)
        }
        Kind::Pow(b, x) => match x.as_rational() {
            Some(r) => {
                let db = diff_rec(b, v, memo);
                if db.is_zero() {
                    Expr::zero()
                } else {
                    let lower = b.pow_rational(&(r - &Rational::ONE));
                    mul_many(r.clone(), vec![lower, db])
                }
            }
            None => {
                // d(b^x) = b^x (x' log b + x b'/b)
                let db = diff_rec(b, v, memo);
                let dx = diff_rec(x, v, memo);
                let inner = &dx * &b.log() + &(x * &db) / b;
                e * &inner
            }
        },
        Kind::Func(f, u) => {
            let du = diff_rec(u, v, memo);
            if du.is_zero() {
                Expr::zero()
            } else {
                outer_derivative(*f, u) * du
            }
        }
    };
    memo.insert(e.node_id(), d.clone());
    d
}

fn outer_derivative(f: Func, u: &Expr) -> Expr {
    match f {
        Func::Sin => u.cos(),
        Func::Cos => -u.sin(),
        Func::Tan => u.cos().powi(-2),
        Func::Sinh => u.cosh(),
        Func::Cosh => u.sinh(),
        Func::Tanh => u.cosh().powi(-2),
        Func::Exp => u.exp(),
        Func::Log => u.powi(-1),
        Func::Abs => u.sign(),
        // Zero away from the jump, which is all a numeric model can use.
        Func::Sign => Expr::zero(),
    }
}

fn subs_rec(
    e: &Expr,
    f: &dyn Fn(Var) -> Option<Expr>,
    filter: u64,
    memo: &mut FastMap<usize, Expr>,
) -> Expr {
    if e.mask() & filter == 0 {
        return e.clone();
    }
    if let Some(r) = memo.get(&e.node_id()) {
        return r.clone();
    }
    let r = match e.kind() {
        Kind::Num(_) => e.clone(),
        Kind::Atom(super::expr::Atom::Var(v)) => f(*v).unwrap_or_else(|| e.clone()),
        Kind::Atom(_) => e.clone(),
        Kind::Add(k, ts) => {
            let new: Vec<Expr> = ts.iter().map(|t| subs_rec(t, f, filter, memo)).collect();
            if new
                .iter()
                .zip(ts.iter())
                .all(|(a, b)| a.node_id() == b.node_id())
            {
                e.clone()
            } else {
                let mut items = new;
                items.push(Expr::num(k.clone()));
                add_many(items)
            }
        }
        Kind::Mul(c, fs) => {
            let new: Vec<Expr> = fs.iter().map(|t| subs_rec(t, f, filter, memo)).collect();
            if new
                .iter()
                .zip(fs.iter())
                .all(|(a, b)| a.node_id() == b.node_id())
            {
                e.clone()
            } else {
                mul_many(c.clone(), new)
            }
        }
        Kind::Pow(b, x) => {
            let (nb, nx) = (subs_rec(b, f, filter, memo), subs_rec(x, f, filter, memo));
            if nb.node_id() == b.node_id() && nx.node_id() == x.node_id() {
                e.clone()
            } else {
                nb.pow(&nx)
            }
        }
        Kind::Func(g, u) => {
            let nu = subs_rec(u, f, filter, memo);
            if nu.node_id() == u.node_id() {
                e.clone()
            } else {
                Expr::func(*g, &nu)
            }
        }
    };
    memo.insert(e.node_id(), r.clone());
    r
}
