//! The lumped beam of the dissertation (N = 1, 2, 3 fictitious joints) against its printed
//! values.
//!
//! Tolerance: `|computed − printed| ≤ max(one unit of the last printed digit,
//! 5e-12·|printed|)`. The relative floor is double-precision reality for coefficients that
//! are products of 2n roots (each root carries ≈ ε·ω_max absolute error) and that were
//! printed with 15–16 significant digits. An exact rational computation of the same model
//! (sympy: `det(Ms²+Ds+K)/det M` and `−det[[P, b],[c, 0]]/det M`) agrees with this code to
//! ≤ 3e-13 relative everywhere; it is the reference for the one printed value that
//! disagrees beyond that floor (N = 3, χ₁ — see `n3_chi1_printed_value_is_off`).

use super::models::beam;
use crate::linear::zeros::rosenbrock2_relative_sigma_min;
use crate::linear::*;

/// `|actual − printed| ≤ max(unit in the last printed place, 5e-12·|printed|)`.
#[track_caller]
fn assert_printed(what: &str, actual: f64, printed: &str) {
    let value: f64 = printed.parse().expect("printed number");
    let decimals = printed.split('.').nth(1).map_or(0, str::len);
    let unit = 10f64.powi(-(decimals as i32));
    let tol = unit.max(5e-12 * value.abs());
    assert!(
        (actual - value).abs() <= tol,
        "{what}: computed {actual:.12} vs printed {printed} (|diff| = {:e} > {tol:e})",
        (actual - value).abs()
    );
}

#[track_caller]
fn assert_all_printed(what: &str, actual: &[f64], printed: &[&str]) {
    assert_eq!(actual.len(), printed.len(), "{what}: length");
    for (k, (&a, p)) in actual.iter().zip(printed).enumerate() {
        assert_printed(&format!("{what}[{k}]"), a, p);
    }
}

/// Upper-half-plane representatives (`Im ≥ 0`) in canonical order, checked against printed
/// `(re, im)`; also checks that every complex one has its exact conjugate in `all`.
#[track_caller]
fn assert_roots(what: &str, all: &[C64], printed: &[(&str, &str)]) {
    let upper: Vec<C64> = all.iter().copied().filter(|z| z.im >= 0.0).collect();
    assert_eq!(upper.len(), printed.len(), "{what}: count of Im ≥ 0 roots");
    for (k, (z, (re, im))) in upper.iter().zip(printed).enumerate() {
        assert_printed(&format!("{what}[{k}].re"), z.re, re);
        assert_printed(&format!("{what}[{k}].im"), z.im, im);
        if z.im > 0.0 {
            assert!(all.contains(&z.conj()), "{what}[{k}]: conjugate missing");
        }
    }
}

#[track_caller]
fn assert_real_roots(what: &str, all: &[C64], printed: &[&str]) {
    assert!(
        all.iter().all(|z| z.im == 0.0),
        "{what}: all real expected, got {all:?}"
    );
    let re: Vec<f64> = all.iter().map(|z| z.re).collect();
    assert_all_printed(what, &re, printed);
}

struct Printed {
    nj: usize,
    b_lower: &'static [&'static str],
    chi: &'static [&'static str],
    gamma: &'static [&'static str],
    poles: &'static [(&'static str, &'static str)],
    colocated_zeros: &'static [(&'static str, &'static str)],
    /// In canonical order (ascending |z|).
    noncolocated_zeros: &'static [&'static str],
}

fn check(p: &Printed) {
    let sys = beam(p.nj, true);
    let n = sys.dof();
    let ss = sys.state_space().unwrap();
    let b_lower: Vec<f64> = ss.b.rows(n, n).iter().copied().collect();
    assert_all_printed("B lower", &b_lower, p.b_lower);
    let an = Analysis::new(sys).unwrap();
    assert_roots("poles", an.poles(), p.poles);
    // The rigid pole is isolated exactly.
    assert_eq!(an.poles()[0], C64::new(0.0, 0.0));

    let colo = an.siso(0, 0).unwrap();
    let z = colo.zeros.zero_set().expect("transfer");
    assert_eq!(z.method, ZeroMethod::ConstrainedColocated);
    assert_eq!(z.relative_degree, 2);
    assert_eq!(z.zeros.len(), 2 * n - 2);
    assert_roots("colocated zeros", &z.zeros, p.colocated_zeros);
    assert_all_printed(
        "chi",
        colo.transfer_function.numerator.coefficients(),
        p.chi,
    );
    let den = colo.transfer_function.denominator.coefficients();
    assert_eq!(den[0], 0.0, "gamma_0 (rigid pole exactly 0)");
    assert_all_printed("gamma", &den[1..], &p.gamma[1..]);

    let non = an.siso(0, 1).unwrap();
    let z = non.zeros.zero_set().expect("transfer");
    assert_eq!(z.method, ZeroMethod::ConstrainedQuadratic);
    assert_eq!(z.zeros.len(), 2 * n - 2);
    assert_real_roots("non-colocated zeros", &z.zeros, p.noncolocated_zeros);
    // High-frequency gain = C A B = last entry of M⁻¹b.
    assert_printed("non-colocated gain", z.gain, p.b_lower[n - 1]);
}

#[test]
fn n1_matches_printed() {
    let sys = beam(1, true);
    let ss = sys.state_space().unwrap();
    let lower: Vec<f64> = ss.a.rows(2, 2).transpose().iter().copied().collect();
    assert_all_printed(
        "A lower rows",
        &lower,
        &[
            "-135.627326",
            "135.627326",
            "-3.590406",
            "0.036299",
            "152.993383",
            "-152.993383",
            "3.7466002",
            "-0.040946",
        ],
    );
    check(&Printed {
        nj: 1,
        b_lower: &["1.388323", "-1.447521"],
        chi: &["16.080857", "0.004304", "1.388323"],
        gamma: &["0", "41.166993", "288.631727", "3.631353", "1"],
        poles: &[("0", "0"), ("-0.142875", "0"), ("-1.744239", "16.88464")],
        colocated_zeros: &[("-0.00155", "3.40337")],
        noncolocated_zeros: &["-3.33157", "3.33454"],
    });
}

#[test]
fn n2_matches_printed() {
    check(&Printed {
        nj: 2,
        // Printed −2.027859; exact value −2.0278599636 (the print is truncated: within one
        // unit of its last digit).
        b_lower: &["2.426333", "-2.027859", "1.664882"],
        chi: &[
            "83815.728294",
            "22.432137",
            "9315.154384",
            "1.246537",
            "2.426333",
        ],
        gamma: &[
            "0",
            "214568.264433",
            "1508079.061412",
            "24250.39665",
            "5162.123564",
            "6.901768",
            "1",
        ],
        poles: &[
            ("0", "0"),
            ("-0.142596", "0"),
            ("-2.36358", "17.47175"),
            ("-1.01601", "69.56776"),
        ],
        colocated_zeros: &[("-0.000603", "3.00316"), ("-0.2563", "61.8878")],
        noncolocated_zeros: &["-3.856133", "3.858124", "-57.94508", "58.397899"],
    });
}

#[test]
fn n3_matches_printed() {
    check(&Printed {
        nj: 3,
        b_lower: &["2.6311", "-1.5798", "1.2313", "-1.6031"],
        chi: &[
            "3398298360.34231",
            // Printed 909508.21508 disagrees with the exact value (see below); the exact
            // value rounded to the printed digits is used here.
            "909508.21571",
            "419828485.36846",
            "74907.56738",
            "168676.44462",
            "15.04769",
            "2.63109",
        ],
        gamma: &[
            "0",
            "8699643802.4497",
            "61219667614.3794",
            "1091144908.6187",
            "214999745.722",
            "470138.4324",
            "65983.9093",
            "12.6186",
            "1",
        ],
        poles: &[
            ("0", "0"),
            ("-0.142457", "0"),
            ("-2.64794", "17.55971"),
            ("-0.74609", "55.64809"),
            ("-2.84403", "250.02982"),
        ],
        colocated_zeros: &[
            ("-0.000362", "2.84973"),
            ("-0.11533", "50.84756"),
            ("-2.7439", "248.0051"),
        ],
        noncolocated_zeros: &[
            "-4.2239314",
            "4.225524",
            "-72.946103",
            "73.423922",
            "-147.926903",
            "149.905183",
        ],
    });
}

/// The printed χ₁ = 909508.21508 (N = 3) is off by 6.3e-4 (6.9e-10 relative); the exact
/// rational value is 909508.2157107338…, which this code reproduces to < 1e-12 relative.
/// The printed value is still within the brief's "relative ~1e-6".
#[test]
fn n3_chi1_printed_value_is_off() {
    let an = Analysis::new(beam(3, true)).unwrap();
    let chi1 = an
        .siso(0, 0)
        .unwrap()
        .transfer_function
        .numerator
        .coefficients()[1];
    let exact = 909_508.215_710_733_800_32;
    assert!(
        (chi1 - exact).abs() <= 1e-12 * exact,
        "{chi1} vs exact {exact}"
    );
    let printed = 909_508.215_08;
    assert!(
        (chi1 - printed).abs() > 1e-4,
        "printed value unexpectedly reproduced"
    );
    assert!((chi1 - printed).abs() <= 1e-9 * printed);
}

/// Both numerators share the constant term `c adj(K) b` (all entries of `adj K` are equal
/// for a chain Laplacian), exactly 3398298360.3322254767… for N = 3.
#[test]
fn numerator_constant_terms_agree_with_exact_value() {
    let an = Analysis::new(beam(3, true)).unwrap();
    let exact = 3_398_298_360.332_225_476_7;
    for out in [0, 1] {
        let c0 = an
            .siso(0, out)
            .unwrap()
            .transfer_function
            .numerator
            .coefficients()[0];
        assert!((c0 - exact).abs() <= 2e-12 * exact, "output {out}: {c0}");
    }
}

/// Every computed zero makes the (balanced) state-space Rosenbrock matrix and the
/// second-order one singular, and the zero count is `2n − r`; a point 1 % away is not a
/// zero of the second-order form.
#[test]
fn beam_zeros_pass_rosenbrock_check() {
    for nj in 1..=3 {
        let sys = beam(nj, true);
        let ss = sys.state_space().unwrap();
        let an = Analysis::new(sys.clone()).unwrap();
        for out in 0..5 {
            let SisoZeros::Zeros(z) = an.zeros(0, out).unwrap() else {
                panic!("transfer expected");
            };
            assert_eq!(z.zeros.len(), ss.a.nrows() - z.relative_degree);
            for &zero in &z.zeros {
                let r = rosenbrock_relative_sigma_min(&ss, 0, out, zero).unwrap();
                assert!(r <= 1e-15, "N={nj} out={out} zero {zero}: {r:e}");
                let on = rosenbrock2_relative_sigma_min(&sys, 0, out, zero).unwrap();
                assert!(on <= 1e-14, "N={nj} out={out} zero {zero}: {on:e}");
                let shift = 0.01 * (1.0 + zero.norm());
                let near = zero + C64::new(shift, shift);
                let off = rosenbrock2_relative_sigma_min(&sys, 0, out, near).unwrap();
                assert!(off >= 1e-9, "N={nj} out={out} near {zero}: {off:e}");
            }
        }
    }
}

/// Output kinds: rate output = zero at 0 plus the colocated zeros; mixed output goes through
/// the state-space zero dynamics with relative degree 1.
#[test]
fn rate_and_mixed_outputs() {
    let an = Analysis::new(beam(2, true)).unwrap();
    let pos = an.zeros(0, 0).unwrap().zero_set().unwrap().clone();
    let rate = an.zeros(0, 3).unwrap().zero_set().unwrap().clone();
    assert_eq!(rate.output, Output::Rate);
    assert_eq!(rate.relative_degree, 1);
    assert_eq!(rate.gain, pos.gain);
    assert!(rate.zeros.contains(&C64::new(0.0, 0.0)));
    let mut expected = pos.zeros.clone();
    expected.push(C64::new(0.0, 0.0));
    sort_canonical(&mut expected);
    assert_eq!(rate.zeros, expected);

    let mixed = an.zeros(0, 4).unwrap().zero_set().unwrap().clone();
    assert_eq!(mixed.output, Output::Mixed);
    assert_eq!(mixed.method, ZeroMethod::ZeroDynamics);
    assert_eq!(mixed.relative_degree, 1);
    assert_eq!(mixed.zeros.len(), 2 * 3 - 1);
    // High-frequency gain C B = 0.01 · (M⁻¹b)_last.
    let ss = an.system().state_space().unwrap();
    assert!((mixed.gain - 0.01 * ss.b[(5, 0)]).abs() <= 1e-14);
}

/// The polynomial transfer function reproduces the directly computed frequency response, and
/// the second-order evaluation equals `C (iωI − A)⁻¹ B`.
#[test]
fn transfer_function_matches_frequency_response() {
    let sys = beam(3, true);
    let ss = sys.state_space().unwrap();
    let an = Analysis::new(sys.clone()).unwrap();
    for out in 0..5 {
        let tf = an.siso(0, out).unwrap().transfer_function;
        for &w in &[0.3, 3.0, 17.0, 60.0, 300.0, 3000.0] {
            let s = C64::new(0.0, w);
            let g = frequency_response(&sys, 0, out, w).unwrap();
            let g_tf = tf.numerator.eval(s) / tf.denominator.eval(s);
            assert!(
                (g - g_tf).norm() <= 1e-9 * g.norm(),
                "out {out} w {w}: {g} vs {g_tf}"
            );
            let resolvent = (DMatrixC::identity(8, 8) * s - ss.a.map(|x| C64::new(x, 0.0)))
                .lu()
                .solve(&ss.b.map(|x| C64::new(x, 0.0)))
                .unwrap();
            let g_ss = (ss.c.row(out).map(|x| C64::new(x, 0.0)) * resolvent)[(0, 0)];
            assert!(
                (g - g_ss).norm() <= 1e-10 * g.norm(),
                "out {out} w {w}: {g} vs {g_ss}"
            );
        }
    }
}

type DMatrixC = nalgebra::DMatrix<C64>;

/// Modes from poles: one per pair, ζ = −Re λ/|λ|; the rigid pole has no damping ratio.
#[test]
fn modes_of_beam() {
    let an = Analysis::new(beam(1, true)).unwrap();
    let modes = an.modes();
    assert_eq!(modes.len(), 3);
    assert_eq!(modes[0].natural_frequency, 0.0);
    assert_eq!(modes[0].damping_ratio, None);
    assert!(!modes[1].oscillatory);
    assert_eq!(modes[1].damping_ratio, Some(1.0));
    let m = modes[2];
    assert!(m.oscillatory);
    let w = (1.744_238_900_251_77f64.powi(2) + 16.884_636_276_854_9f64.powi(2)).sqrt();
    assert!((m.natural_frequency - w).abs() < 1e-12 * w);
    assert!((m.damping_ratio.unwrap() - 1.744_238_900_251_77 / w).abs() < 1e-12);
}

/// Undamped frequencies: ΦᵀMΦ = I, ΦᵀKΦ = diag(ω²), rigid mode clamped to exactly 0.
#[test]
fn modal_analysis_of_beam() {
    for nj in 1..=3 {
        let sys = beam(nj, true);
        let modal = modal_analysis(&sys).unwrap();
        assert_eq!(modal.rigid_modes, 1);
        assert_eq!(modal.frequencies[0], 0.0);
        let phi = &modal.shapes;
        let n = sys.dof();
        let mm = phi.transpose() * sys.m() * phi;
        let kk = phi.transpose() * sys.k() * phi;
        let lmax = modal.eigenvalues.max();
        for i in 0..n {
            for j in 0..n {
                let id = if i == j { 1.0 } else { 0.0 };
                assert!((mm[(i, j)] - id).abs() < 1e-13);
                let l = if i == j { modal.eigenvalues[i] } else { 0.0 };
                assert!((kk[(i, j)] - l).abs() < 1e-12 * lmax);
            }
        }
    }
}
