//! Unit tests of the generator: the code parses, unsupported models give located errors,
//! names and literals survive the trip into Rust. (That the generated functions compute the
//! right numbers is tested where they can be compiled: the facade's `tests/codegen.rs`.)

use super::emit::float;
use super::params::ident;
use super::*;
use crate::sym::compile;
use std::collections::HashSet;

const SEED: &str = include_str!("../../../examples/seed_arm.flex");
const MODES: &str = include_str!("../../../examples/seed_modes.flex");

fn load(name: &str, src: &str) -> crate::Loaded {
    crate::load_str(name, src).unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn seed_arm_generates_a_module_that_parses() {
    let l = load("seed_arm.flex", SEED);
    let tokens = generate(&l.model, &l.source).expect("generates");
    let file: syn::File = syn::parse2(tokens).expect("the generated code parses");
    let [syn::Item::Mod(m)] = file.items.as_slice() else {
        panic!("one module expected");
    };
    assert_eq!(m.ident, "seed_arm");
    let items = &m.content.as_ref().expect("inline module").1;
    let fns: Vec<String> = items
        .iter()
        .filter_map(|i| match i {
            syn::Item::Fn(f) => Some(f.sig.ident.to_string()),
            _ => None,
        })
        .collect();
    for f in [
        "mass_matrix",
        "h",
        "gravity",
        "stiffness_matrix",
        "gravity_stiffness_matrix",
        "damping_matrix",
        "input_matrix",
        "output_position_matrix",
        "output_rate_matrix",
        "outputs",
        "state_space",
    ] {
        assert!(fns.iter().any(|g| g == f), "{f} missing from {fns:?}");
    }
    let code = generate_pretty(&l.model, &l.source).expect("prints");
    // Every path into the facade is absolute, and nothing in it can panic on a bad value.
    assert!(code.contains("::flexdyn::nalgebra::SMatrix"));
    for bad in ["unwrap()", "expect(", "panic!", "unsafe"] {
        assert!(!code.contains(bad), "generated code contains {bad}");
    }
}

#[test]
fn every_unsupported_link_is_a_located_error() {
    let l = load("seed_modes.flex", MODES);
    let d = generate(&l.model, &l.source).expect_err("modes are not generated");
    assert_eq!(d.len(), 1);
    let short = l.source.short(&d.0[0]);
    assert!(
        short.starts_with("seed_modes.flex:13:1: error: code generation supports lumped and rigid links only; link `blade` is discretised by modes:3"),
        "{short}"
    );
    // Two links, two methods, two errors.
    let two = include_str!("../../../examples/two_link.flex")
        .replacen("lumped(joints = 2, layout = uniform)", "elements(2)", 1)
        .replacen(
            "lumped(joints = 2, layout = uniform)",
            "ritz(degree = 4)",
            1,
        )
        .replace("output bend = upper.joint(1).deflection\n", "")
        .replace("joint_damping = 0.01 [N*m*s/rad]", "");
    let l = load("two.flex", &two);
    let d = generate(&l.model, &l.source).expect_err("refused");
    let msgs: Vec<String> = d.0.iter().map(|x| l.source.short(x)).collect();
    assert_eq!(msgs.len(), 2, "{msgs:?}");
    assert!(
        msgs[0].contains("`upper` is discretised by elements:2"),
        "{msgs:?}"
    );
    assert!(
        msgs[1].contains("`fore` is discretised by ritz:4"),
        "{msgs:?}"
    );
}

#[test]
fn literals_read_back_bit_for_bit() {
    for x in [
        0.1,
        1e-20,
        7.36e10,
        -2.5,
        1.0 / 3.0,
        f64::MIN_POSITIVE,
        f64::MAX,
        -0.0,
        std::f64::consts::PI,
        0.37568,
    ] {
        let text = float(x).to_string().replace(' ', "");
        let back = match text.as_str() {
            "::core::f64::consts::PI" => std::f64::consts::PI,
            t => t.parse::<f64>().unwrap_or_else(|_| panic!("{t}")),
        };
        assert_eq!(back.to_bits(), x.to_bits(), "{x} printed as {text}");
    }
    assert_eq!(float(f64::NAN).to_string().replace(' ', ""), "f64::NAN");
    assert_eq!(
        float(f64::NEG_INFINITY).to_string().replace(' ', ""),
        "f64::NEG_INFINITY"
    );
}

#[test]
fn names_become_valid_distinct_identifiers() {
    let mut taken = HashSet::new();
    let names: Vec<String> = [
        "l", "type", "as", "self", "self_", "Self", "_", "EI", "gen", "try",
    ]
    .iter()
    .map(|n| ident(n, &mut taken).to_string())
    .collect();
    assert_eq!(
        names,
        [
            "l", "r#type", "r#as", "self_", "self__", "Self_", "__", "EI", "r#gen", "r#try"
        ]
    );
    for n in &names {
        syn::parse_str::<syn::Ident>(n).unwrap_or_else(|_| panic!("{n} is not an identifier"));
    }
}

/// sin/cos of coordinate differences come from one `sin_cos` per coordinate; the count of
/// operations reflects it (3 flops per difference instead of a subtraction and a call).
#[test]
fn trig_of_coordinate_differences_uses_sin_cos() {
    struct Q;
    impl Spelling for Q {
        fn load(&self, v: Var) -> Option<Load> {
            match v {
                Var::Coord(i) => {
                    let i = index(i as usize);
                    Some(Load::Inline(quote!(q[#i])))
                }
                _ => None,
            }
        }
    }
    let (q0, q1, q2) = (Expr::coord(0), Expr::coord(1), Expr::coord(2));
    let exprs = [
        (&q0 - &q1).cos(),
        (&q0 - &q2).sin(),
        (&q1 + &q2).cos(),
        q0.sin(),
    ];
    let e = straight_line(&exprs, &Q).expect("emits");
    let text = e.body.to_string();
    assert_eq!(text.matches("sin_cos").count(), 3, "{text}");
    assert!(!text.contains("f64 :: cos"), "{text}");
    // 3 sin_cos (2 calls each) + 3 differences of 3 flops; sin q0 is free.
    assert_eq!(e.ops, 6 + 9);
    // The tape alone: 3 sub/add + 4 calls.
    assert_eq!(compile(&exprs).op_count(), 7);
    // A variable the function has no argument for is reported, not emitted.
    let r = straight_line(&[Expr::rate(0)], &Q);
    assert!(matches!(r, Err(Var::Rate(0))));
}

#[test]
fn stats_count_each_function() {
    let l = load("seed_arm.flex", SEED);
    let g = generate_with_stats(&l.model, &l.source).expect("generates");
    let get = |n: &str| {
        g.stats
            .iter()
            .find(|s| s.name == n)
            .map(|s| s.ops)
            .unwrap_or_else(|| panic!("{n}"))
    };
    assert_eq!(g.stats.len(), 10);
    // K = (EI/l)·[3, −3, 6]: one division and three products.
    assert_eq!(get("stiffness_matrix"), 4);
    // No gravity in the file: nothing to compute.
    assert_eq!(get("gravity"), 0);
    assert!(get("mass_matrix") > 0);
}

#[test]
fn models_too_large_are_refused_with_a_located_error() {
    let big = SEED.replace(
        "lumped(joints = 3)",
        "lumped(joints = 70, layout = uniform)",
    );
    let l = load("big.flex", &big);
    let d = generate(&l.model, &l.source).expect_err("too large");
    let short = l.source.short(&d.0[0]);
    assert!(
        short.starts_with("big.flex:13:1: error: code generation is limited to 64 degrees of freedom; this model has 71"),
        "{short}"
    );
}
