//! Tests of the linear-analysis stage against independently printed values (a 1999
//! dissertation's lumped flexible-beam model), stiff chains and properties.

// Reference values are quoted with all the digits of their (high-precision) source.
#![allow(clippy::excessive_precision)]

mod beam;
mod bench;
mod chain;
mod models;
mod props;
mod unit;
