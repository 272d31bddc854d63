//! Numerical stage of the pipeline: evaluated matrices in; state space, linear analysis and
//! the exact transcendental solution out. The runtime never parses text.

pub mod exact;
pub mod fit;
pub mod linear;
pub mod modal;
pub mod model;
pub mod sim;
