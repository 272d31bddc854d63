//! Human-readable printing through a caller-supplied naming of variables.
//!
//! Output follows the canonical order, so one expression always prints the
//! same way and equal expressions print identically.

use std::fmt::{self, Write};

use super::expr::{Atom, Expr, Kind, Var};
use super::rational::Rational;

/// How variables are spelled.
pub trait Names {
    /// Write the name of `v` to `out`.
    fn write_var(&self, v: Var, out: &mut dyn Write) -> fmt::Result;
}

impl<F, S> Names for F
where
    F: Fn(Var) -> S,
    S: fmt::Display,
{
    fn write_var(&self, v: Var, out: &mut dyn Write) -> fmt::Result {
        write!(out, "{}", self(v))
    }
}

/// `p0, q0, qd0, t`: enough to read an expression without a model.
#[derive(Clone, Copy, Debug, Default)]
pub struct DefaultNames;

impl Names for DefaultNames {
    fn write_var(&self, v: Var, out: &mut dyn Write) -> fmt::Result {
        match v {
            Var::Param(i) => write!(out, "p{i}"),
            Var::Coord(i) => write!(out, "q{i}"),
            Var::Rate(i) => write!(out, "qd{i}"),
            Var::Time => out.write_str("t"),
        }
    }
}

/// An expression paired with names; implements `Display`.
pub struct Displayed<'a, N: ?Sized> {
    expr: &'a Expr,
    names: &'a N,
}

impl<N: ?Sized> fmt::Debug for Displayed<'_, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Displayed")
            .field("expr", self.expr)
            .finish_non_exhaustive()
    }
}

impl<N: Names + ?Sized> fmt::Display for Displayed<'_, N> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Printer { names: self.names }.expr(self.expr, f, 0)
    }
}

impl Expr {
    /// The expression as text, with variables spelled by `names`.
    pub fn display<'a, N: Names + ?Sized>(&'a self, names: &'a N) -> Displayed<'a, N> {
        Displayed { expr: self, names }
    }
}

impl fmt::Display for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        Printer {
            names: &DefaultNames,
        }
        .expr(self, f, 0)
    }
}

impl fmt::Debug for Expr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Expr({self})")
    }
}

const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const POWER: u8 = 3;
const ATOM: u8 = 4;

struct Printer<'a, N: ?Sized> {
    names: &'a N,
}

fn negative_exponent(e: &Expr) -> Option<Rational> {
    e.as_rational().filter(|r| r.is_negative()).map(|r| -r)
}

impl<N: Names + ?Sized> Printer<'_, N> {
    fn precedence(e: &Expr) -> u8 {
        match e.kind() {
            Kind::Num(r) if r.is_negative() => SUM,
            Kind::Num(r) if !r.is_integer() => PRODUCT,
            Kind::Num(_) | Kind::Atom(_) | Kind::Func(..) => ATOM,
            Kind::Pow(_, x) if negative_exponent(x).is_some() => PRODUCT,
            Kind::Pow(_, x) if x.as_rational().is_some_and(is_half) => ATOM,
            Kind::Pow(..) => POWER,
            Kind::Mul(c, _) if c.is_negative() => SUM,
            Kind::Mul(..) => PRODUCT,
            Kind::Add(..) => SUM,
        }
    }

    fn expr(&self, e: &Expr, out: &mut dyn Write, ctx: u8) -> fmt::Result {
        let paren = Self::precedence(e) < ctx;
        if paren {
            out.write_char('(')?;
        }
        self.bare(e, out)?;
        if paren {
            out.write_char(')')?;
        }
        Ok(())
    }

    fn bare(&self, e: &Expr, out: &mut dyn Write) -> fmt::Result {
        match e.kind() {
            Kind::Num(r) => write!(out, "{r}"),
            Kind::Atom(Atom::Pi) => out.write_str("pi"),
            Kind::Atom(Atom::Var(v)) => self.names.write_var(*v, out),
            Kind::Func(f, a) => {
                write!(out, "{}(", f.name())?;
                self.expr(a, out, 0)?;
                out.write_char(')')
            }
            Kind::Pow(b, x) => match x.as_rational() {
                Some(r) if r.is_negative() => {
                    self.monomial(&Rational::ONE, std::slice::from_ref(e), out)
                }
                Some(r) => self.power(b, r, out),
                None => {
                    self.expr(b, out, ATOM)?;
                    out.write_char('^')?;
                    self.expr(x, out, ATOM)
                }
            },
            Kind::Mul(c, fs) => {
                if c.is_negative() {
                    out.write_char('-')?;
                }
                self.monomial(&c.abs(), fs, out)
            }
            Kind::Add(k, ts) => {
                for (i, t) in ts.iter().enumerate() {
                    let neg = t.coeff().is_negative();
                    match (i, neg) {
                        (0, true) => out.write_char('-')?,
                        (0, false) => {}
                        (_, true) => out.write_str(" - ")?,
                        (_, false) => out.write_str(" + ")?,
                    }
                    match t.kind() {
                        Kind::Mul(c, fs) => self.monomial(&c.abs(), fs, out)?,
                        _ => self.expr(t, out, PRODUCT)?,
                    }
                }
                if !k.is_zero() {
                    let sign = if k.is_negative() { " - " } else { " + " };
                    write!(out, "{sign}{}", k.abs())?;
                }
                Ok(())
            }
        }
    }

    /// `b^r` for a positive rational `r`.
    fn power(&self, b: &Expr, r: &Rational, out: &mut dyn Write) -> fmt::Result {
        if r.is_one() {
            return self.expr(b, out, ATOM);
        }
        if is_half(r) {
            out.write_str("sqrt(")?;
            self.expr(b, out, 0)?;
            return out.write_char(')');
        }
        self.expr(b, out, ATOM)?;
        if r.is_integer() {
            write!(out, "^{r}")
        } else {
            write!(out, "^({r})")
        }
    }

    /// `c · Π fs` for `c > 0`, with negative powers written as a quotient.
    fn monomial(&self, c: &Rational, fs: &[Expr], out: &mut dyn Write) -> fmt::Result {
        let mut num: Vec<&Expr> = Vec::new();
        let mut den: Vec<(&Expr, Rational)> = Vec::new();
        for f in fs {
            let (b, x) = f.base_exp();
            match negative_exponent(x) {
                Some(r) => den.push((b, r)),
                None => num.push(f),
            }
        }
        let join = |out: &mut dyn Write, first: &mut bool| -> fmt::Result {
            if !*first {
                out.write_char('*')?;
            }
            *first = false;
            Ok(())
        };
        let mut first = true;
        if den.is_empty() {
            if !c.is_one() || num.is_empty() {
                join(out, &mut first)?;
                write!(out, "{c}")?;
            }
        } else {
            let n = Rational::from(c.numer());
            if !n.is_one() || num.is_empty() {
                join(out, &mut first)?;
                write!(out, "{n}")?;
            }
        }
        for f in &num {
            join(out, &mut first)?;
            self.expr(f, out, POWER)?;
        }
        if den.is_empty() {
            return Ok(());
        }
        out.write_char('/')?;
        let d = Rational::from(c.denom());
        let parts = den.len() + usize::from(!d.is_one());
        if parts > 1 {
            out.write_char('(')?;
        }
        let mut first = true;
        if !d.is_one() {
            join(out, &mut first)?;
            write!(out, "{d}")?;
        }
        for (b, r) in &den {
            join(out, &mut first)?;
            self.power(b, r, out)?;
        }
        if parts > 1 {
            out.write_char(')')?;
        }
        Ok(())
    }
}

fn is_half(r: &Rational) -> bool {
    r.to_i64_pair() == Some((1, 2))
}
