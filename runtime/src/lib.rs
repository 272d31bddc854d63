//! Numerical stage of the pipeline: evaluated matrices in; state space, linear analysis and
//! the exact transcendental solution out. The runtime never parses text.

#![warn(missing_docs)]
// Unit tests compare with nalgebra's own decompositions freely.
#![cfg_attr(test, allow(clippy::disallowed_methods))]

pub mod exact;
pub mod fit;
pub mod linalg;
pub mod linear;
pub mod modal;
pub mod model;
pub mod sim;
