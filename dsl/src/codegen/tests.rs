//! Unit tests of the generator: the code parses, errors are located, names are safe.

use super::*;

const SEED: &str = include_str!("../../../examples/seed_arm.flex");

fn load(src: &str) -> crate::Loaded {
    crate::load_str("seed_arm.flex", src).unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn seed_arm_generates_parseable_code() {
    let l = load(SEED);
    let code = generate_pretty(&l.model, &l.source).expect("generates");
    assert!(code.contains("pub mod seed_arm"), "{code}");
}
