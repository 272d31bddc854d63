//! Symbolic expression stage of the flexdyn pipeline: a canonical computer
//! algebra kernel for the Lagrangian mechanics of planar chains.
//!
//! Expressions are immutable, reference-counted DAGs that are kept in a
//! canonical form at all times (expanded sums of monomials with exact
//! rational coefficients, sorted by a total order), so identities that the
//! derivation relies on reduce by construction and equal expressions are
//! `==`. On top of that: differentiation, substitution, numeric evaluation,
//! printing and compilation to a shared-subexpression tape.
//!
//! Canonical form, in short:
//! * a sum is `k + Σ c_i·m_i` with distinct monomials `m_i` in a fixed total
//!   order; a monomial is a product of factors `b^e` with distinct bases in
//!   a fixed order; products of sums and positive integer powers of sums are
//!   always expanded, negative and fractional powers of sums are kept as
//!   factors (with their content and, for integer exponents, sign pulled
//!   out);
//! * function arguments are canonical and sign-normalised by the leading
//!   coefficient (`cos(-u) = cos u`, `sin(-u) = -sin u`, likewise for the
//!   other odd/even functions, `abs` and `sign`);
//! * within a sum, `sin²u + cos²u = 1` and the angle-addition formulas are
//!   applied between matching terms of equal sign pattern, keeping any
//!   unmatched remainder of the coefficients.
//!
//! Known limits of the normal form: the trigonometric rewrites are local, so
//! e.g. `-cos²u` and `sin²u - 1` stay different; there is no rational
//! function normalisation (`(x+1)²/(x+1)` stays a sum of quotients because
//! the square is expanded before the division is seen); radicals of
//! different integers are not merged (`√2·√3 ≠ √6`); `0^-1` is kept
//! unevaluated (it evaluates to infinity) instead of panicking.

mod calculus;
mod display;
mod eval;
mod expr;
mod program;
mod rational;
mod tape;

pub use display::{DefaultNames, Displayed, Names};
pub use eval::Env;
pub use expr::{Atom, Expr, Func, Var, View};
pub use program::Program;
pub use rational::{ParseDecimalError, Rational};
pub use tape::{Op, Tape, compile};

#[cfg(test)]
mod tests;
