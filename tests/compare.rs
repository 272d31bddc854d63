//! `compare` end to end on the seed's arm: the table's claims checked against the exact
//! solution (runtime::exact, certified root counts) and Rayleigh–Ritz theory.

use flexdyn::compare::{Comparison, compare};

fn seed() -> Comparison {
    let m = flexdyn::dsl::load_str("seed_arm.flex", include_str!("../examples/seed_arm.flex"))
        .expect("seed")
        .model;
    compare(&m).expect("compare")
}

#[test]
fn rayleigh_ritz_methods_are_upper_bounds_that_fall_monotonically() {
    let c = seed();
    for fam in ["ritz", "elements"] {
        let rows: Vec<_> = c.rows.iter().filter(|r| r.family == fam).collect();
        assert!(rows.len() >= 4, "{fam}");
        for r in &rows {
            for e in r.frequency_errors.iter().flatten() {
                assert!(*e >= -1e-12, "{}: below exact by {e}", r.method);
            }
        }
        for w in rows.windows(2) {
            for k in 0..3 {
                if let (Some(a), Some(b)) = (w[0].frequency_errors[k], w[1].frequency_errors[k]) {
                    assert!(
                        b <= a + 1e-12,
                        "{} → {}: mode {k} rose {a} → {b}",
                        w[0].method,
                        w[1].method
                    );
                }
            }
        }
    }
    let e16 = c
        .rows
        .iter()
        .find(|r| r.method == "elements:16")
        .expect("elements:16");
    // h⁴ convergence: 8.7e-8, 2.5e-6, 2.6e-5 here; (βh)⁴/1440 predicts 2.8e-5 for mode 3.
    assert!(e16.frequency_errors[0].is_some_and(|e| e < 1e-5));
    assert!(e16.frequency_errors[1].is_some_and(|e| e < 1e-5));
    assert!(e16.frequency_errors[2].is_some_and(|e| e < 3e-5));
}

/// The seed's arm's first free frequencies, computed outside flexdyn: the roots of the 4×4
/// boundary-condition determinant in mpmath (tests/reference/hub_beam_tip_inertia.py).
fn mpmath_seed() -> Vec<f64> {
    include_str!("reference/hub_beam_tip_inertia.csv")
        .lines()
        .filter_map(|l| l.strip_prefix("seed,"))
        .map(|l| l.split(',').nth(1).expect("omega").parse().expect("number"))
        .collect()
}

#[test]
fn assumed_modes_are_exact_and_lumped_converges_slowly() {
    let c = seed();
    // modes(N) and the exact column are built by the same root finder: check both against
    // the independent roots, not against each other.
    let reference = mpmath_seed();
    assert_eq!(reference.len(), 4);
    for (a, b) in c.exact_frequencies.iter().zip(&reference) {
        assert!(((a - b) / b).abs() < 1e-11, "exact {a} vs mpmath {b}");
    }
    let modes: Vec<_> = c.rows.iter().filter(|r| r.family == "modes").collect();
    assert!(modes.len() >= 4);
    for r in modes {
        assert!(!r.frequencies.is_empty());
        for (a, b) in r.frequencies.iter().zip(&reference) {
            assert!(
                ((a - b) / b).abs() < 1e-9,
                "{}: {a} vs mpmath {b}",
                r.method
            );
        }
    }
    let l6 = c
        .rows
        .iter()
        .find(|r| r.method == "lumped:6")
        .expect("lumped:6");
    assert!(
        l6.frequency_errors[2].is_some_and(|e| e > 0.05),
        "lumped:6 mode 3 is still poor"
    );
    // The seed's chapter V basis done right: one row, the corrected quintic.
    let mft = c
        .rows
        .iter()
        .find(|r| r.method == "ritz:5 (moment-free tip)")
        .expect("the moment-free quintic");
    assert_eq!(mft.dof, 4);
    for (w, want) in mft.frequencies.iter().zip([17.5101, 51.7751, 150.8022]) {
        assert!((w - want).abs() < 5e-5, "{:?}", mft.frequencies);
    }
    // The command's rendering of the same comparison.
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(["compare", "examples/seed_arm.flex"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("flexdyn compare runs");
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).expect("utf-8");
    assert!(text.contains(
        "errs by +43.8%, +31.3%, +5.9%: its coordinate q2 carries both the rigid rotation and \
         the shape, so the rotation is counted twice; the ritz rows above are the correct \
         Rayleigh–Ritz model"
    ));
    assert!(text.contains("N+1 joints for N good modes"));
    assert!(text.contains("the seed's chapter V"));
    assert!(text.contains("+43.8%"), "{text}");
}

#[test]
fn exact_reference_matches_the_seed() {
    let c = seed();
    // The seed's bisection gives ~7–8 digits (reference-values.md).
    assert!((c.exact_frequencies[0] - 17.50942188).abs() < 5e-6);
    assert!((c.exact_frequencies[2] - 148.36715).abs() < 5e-5);
}
