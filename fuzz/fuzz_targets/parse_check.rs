//! Fuzz target: parse + check any bytes, then derive and linearise what checks clean; must
//! never panic, and errors must be located (the property is fuzz/check_one.rs, shared with
//! the stable replay test dsl/tests/fuzz_corpus.rs).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "../check_one.rs"]
mod check_one;

fuzz_target!(|data: &[u8]| check_one::check_one(data));
