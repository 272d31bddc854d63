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
const RITZ: &str = include_str!("../../../examples/seed_ritz.flex");
const SHAPES: &str = include_str!("../../../examples/seed_ritz_shapes.flex");
const ELEMENTS: &str = include_str!("../../../examples/seed_elements.flex");

fn load(name: &str, src: &str) -> crate::Loaded {
    crate::load_str(name, src).unwrap_or_else(|e| panic!("{}", e.render()))
}

#[test]
fn seed_arm_generates_a_module_that_parses() {
    let l = load("seed_arm.flex", SEED);
    let tokens = generate(&l.model, &l.source).expect("generates");
    let file: syn::File = syn::parse2(tokens.clone()).expect("the generated code parses");
    let [syn::Item::Mod(m)] = file.items.as_slice() else {
        panic!("one module expected");
    };
    assert_eq!(m.ident, "seed_arm");
    let fns = function_names(tokens);
    for f in LUMPED_API {
        assert!(fns.iter().any(|g| g == f), "{f} missing from {fns:?}");
    }
    let code = generate_pretty(&l.model, &l.source).expect("prints");
    // Every path into the facade is absolute, and nothing in it can panic on a bad value.
    assert!(code.contains("::flexdyn::nalgebra::SMatrix"));
    for bad in ["unwrap()", "expect(", "panic!", "unsafe"] {
        assert!(!code.contains(bad), "generated code contains {bad}");
    }
}

/// The functions of a generated module.
fn function_names(tokens: TokenStream) -> Vec<String> {
    let file: syn::File = syn::parse2(tokens).expect("the generated code parses");
    let [syn::Item::Mod(m)] = file.items.as_slice() else {
        panic!("one module expected");
    };
    m.content
        .as_ref()
        .expect("inline module")
        .1
        .iter()
        .filter_map(|i| match i {
            syn::Item::Fn(f) => Some(f.sig.ident.to_string()),
            _ => None,
        })
        .collect()
}

const LUMPED_API: [&str; 11] = [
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
];

/// Ritz, user shapes, elements and modes generate the lumped API plus the linear-model
/// functions; nothing in them can panic.
#[test]
fn continuous_links_generate_modules_that_parse() {
    let cases = [
        ("seed_ritz.flex", RITZ, "structural_damping_matrix"),
        ("seed_ritz_shapes.flex", SHAPES, "structural_damping_matrix"),
        ("seed_elements.flex", ELEMENTS, "structural_damping_matrix"),
        ("seed_modes.flex", MODES, "beam_params"),
    ];
    for (name, src, own) in cases {
        let l = load(name, src);
        let fns = function_names(generate(&l.model, &l.source).expect("generates"));
        for f in LUMPED_API.iter().chain(&[
            "modal_damping_ratios",
            "linear_model",
            "linear_model_uncached",
            own,
        ]) {
            assert!(
                fns.iter().any(|g| g == f),
                "{name}: {f} missing from {fns:?}"
            );
        }
        let code = generate_pretty(&l.model, &l.source).expect("prints");
        for bad in ["unwrap()", "expect(", "panic!", "unsafe", "borrow_mut"] {
            assert!(!code.contains(bad), "{name}: generated code contains {bad}");
        }
    }
    // Without modal damping there is nothing to decompose: D is straight-line code.
    let plain = RITZ.replace("    modal_damping = [0.01]\n", "");
    let l = load("plain.flex", &plain);
    let code = generate_pretty(&l.model, &l.source).expect("prints");
    assert!(!code.contains("fixed_modal_damping"), "{code}");
    assert!(!code.contains("structural_damping_matrix"));
}

/// Non-polynomial shapes: the module docs and the frozen fields say which parameters the
/// quadrature entries bake in.
#[test]
fn quadrature_documents_the_frozen_parameters() {
    let src = SHAPES.replace(
        "ritz(shapes = [x^2, x^3, x^4])",
        "ritz(shapes = [1 - cos(pi*x/(2*l)), x^2])",
    );
    let l = load("cos.flex", &src);
    let code = generate_pretty(&l.model, &l.source).expect("prints");
    assert!(code.contains("Gauss–Legendre sums"), "{code}");
    assert!(code.contains("at the file's values of `l`"), "{code}");
    let frozen: Vec<&str> = code
        .lines()
        .filter(|x| x.contains("Frozen in the"))
        .collect();
    assert_eq!(frozen.len(), 1, "{frozen:?}");
    assert!(frozen[0].contains("`l = 1.61 [m]`"), "{frozen:?}");
    // Polynomial shapes freeze nothing.
    let l = load("seed_ritz_shapes.flex", SHAPES);
    let code = generate_pretty(&l.model, &l.source).expect("prints");
    assert!(!code.contains("Frozen") && !code.contains("Gauss"));
}

/// A continuous link in a multi-link chain generates the chain's module (`codegen/chain.rs`);
/// what code generation still refuses is a located error from the continuous derivation
/// (reducer elasticity on a single continuous link, lumped-only outputs).
#[test]
fn unsupported_chains_are_located_errors() {
    let two = include_str!("../../../examples/two_link.flex")
        .replacen("lumped(joints = 2, layout = uniform)", "elements(2)", 1)
        .replace("output bend = upper.joint(1).deflection\n", "")
        .replace("joint_damping = 0.01 [N*m*s/rad]", "");
    let l = load("two.flex", &two);
    let code = generate_pretty(&l.model, &l.source).expect("a chain with continuous links");
    assert!(code.contains("pub const DOF: usize = 8;"), "{code}");
    assert_eq!(
        l.model.chain_coordinates(),
        [
            "upper.angle",
            "upper.w1",
            "upper.s1",
            "upper.w2",
            "upper.s2",
            "fore.part1",
            "fore.part2",
            "fore.part3"
        ]
    );
    assert!(code.contains("\"fore.part3\""), "{code}");
    let geared = include_str!("../../../examples/harmonic_drive.flex")
        .replace("lumped(joints = 3)", "ritz(degree = 4)")
        .replace("    joint_damping = 0.005 * n^2 * cr\n", "")
        .replace(
            "output Ts     = motor.output_torque         # reducer torque, seed eq. 6.5\n",
            "",
        );
    let l = load("geared.flex", &geared);
    let d = generate(&l.model, &l.source).expect_err("refused");
    let short = l.source.short(&d.0[0]);
    assert!(
        short.contains("internal elasticity (`stiffness`)"),
        "{short}"
    );
    let joint = include_str!("../../../examples/seed_arm.flex")
        .replace("lumped(joints = 3)", "modes(2)")
        .replace(
            "    joint_damping = 0.005 * cr      # the seed prints \"c = 0.005c\": c = 0.005·c_r\n",
            "",
        )
        .replace(
            "output load_angle = blade.tip.slope",
            "output load_angle = blade.tip.slope\noutput bend = blade.joint(1).deflection",
        );
    match crate::load_str("joint.flex", &joint) {
        Ok(l) => {
            let d = generate(&l.model, &l.source).expect_err("refused");
            assert!(!d.0.is_empty());
        }
        // The checker may already refuse a joint output on a modes link.
        Err(e) => assert!(!e.diagnostics.0.is_empty()),
    }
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
    assert_eq!(g.stats.len(), 11);
    // K = (EI/l)·[3, −3, 6]: one division and three products.
    assert_eq!(get("stiffness_matrix"), 4);
    // No gravity in the file: nothing to compute.
    assert_eq!(get("gravity"), 0);
    assert!(get("mass_matrix") > 0);
    // The tangent differentiates M, h and gravity: more work than M alone, but of its order.
    assert!(get("nonlinear_tangent") > get("mass_matrix"));
    assert!(get("nonlinear_tangent") < 10 * (get("mass_matrix") + get("h")));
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
