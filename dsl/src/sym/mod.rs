//! Symbolic expression stage of the flexdyn pipeline: a canonical computer
//! algebra kernel for the Lagrangian mechanics of planar chains.
//!
//! Expressions are immutable, reference-counted DAGs that are kept in a
//! canonical form at all times (expanded sums of monomials with exact
//! rational coefficients, sorted by a total order), so identities that the
//! derivation relies on reduce by construction and equal expressions are
//! `==`. On top of that: differentiation, substitution, numeric evaluation,
//! printing and compilation to a shared-subexpression tape.

mod calculus;
mod display;
mod eval;
mod expr;
mod rational;
mod tape;

pub use display::{DefaultNames, Displayed, Names};
pub use eval::Env;
pub use expr::{Atom, Expr, Func, Var, View};
pub use rational::{ParseDecimalError, Rational};
pub use tape::{Op, Tape, compile};

#[cfg(test)]
mod tests;
