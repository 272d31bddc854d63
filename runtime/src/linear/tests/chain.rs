//! Stiff uniform chains: poles against the generalised-eigenproblem frequencies and a
//! high-precision reference; tip-position zeros.

use nalgebra::DMatrix;

use super::models::uniform_chain;
use crate::linear::poles::{damping_in_modes, poles_from_modal};
use crate::linear::zeros::rosenbrock2_relative_sigma_min;
use crate::linear::*;

/// ω of the undamped uniform chains from a 40-digit mpmath computation of the same models
/// (Cholesky of M, `eigsy` of L⁻¹KL⁻ᵀ): modes 1, 2, 3 and the two highest.
const CHAIN101_REFERENCE: [(usize, f64); 5] = [
    (1, 17.584_473_044_741_957_004_06),
    (2, 52.301_814_963_414_026_535_27),
    (3, 149.985_198_698_311_527_536_3),
    (99, 3_781_179.144_403_145_453_092),
    (100, 7_567_011.615_912_803_324_480),
];
const CHAIN40_REFERENCE: [(usize, f64); 5] = [
    (1, 17.700_703_529_125_925_912_92),
    (2, 53.301_148_904_407_507_007_66),
    (3, 152.684_472_282_698_328_952_8),
    (38, 230_257.541_835_446_496_874_1),
    (39, 462_374.802_678_391_299_563_6),
];

/// Undamped 40-part chain (ω from 17.7 to 4.6e5 rad/s, ω² spanning 7e8): the poles are
/// ±iω with ω from the generalised eigenproblem — exactly on the decoupled path, and to
/// 1e-9 relative through the general Schur path on the scaled modal matrix.
#[test]
fn stiff_chain_undamped_poles_match_modal_frequencies() {
    let sys = uniform_chain(40, false);
    let an = Analysis::new(sys.clone()).unwrap();
    let omega = &an.modal().frequencies;
    assert_eq!(an.modal().rigid_modes, 1);
    assert!(omega[39] / omega[1] > 2e4);
    let modal = an.modal();
    let dm = damping_in_modes(modal, sys.d());
    for general in [false, true] {
        let poles = if general {
            poles_from_modal(modal, &dm, true).unwrap()
        } else {
            an.poles().to_vec()
        };
        assert_eq!(poles.len(), 80);
        let upper: Vec<C64> = poles.iter().copied().filter(|z| z.im >= 0.0).collect();
        // The rigid mode: a double pole at 0 (undamped), both with Im = 0.
        assert_eq!(upper.len(), 41);
        assert!(
            upper[0].norm() <= 1e-9 && upper[1].norm() <= 1e-9,
            "{:?}",
            &upper[..2]
        );
        for i in 1..40 {
            let p = upper[i + 1];
            let rel = (p.im - omega[i]).abs() / omega[i];
            assert!(
                rel <= 1e-9,
                "general={general} mode {i}: {p} vs {}",
                omega[i]
            );
            assert!(
                p.re.abs() <= 1e-9 * omega[i],
                "general={general} mode {i}: {p}"
            );
            if !general {
                assert_eq!(p, C64::new(0.0, omega[i]));
            }
        }
    }
    assert_matches_reference(omega.as_slice(), &CHAIN40_REFERENCE);
}

/// Low modes to ≤ 1e-13 relative (the refinement on the original pencil; the dense
/// reduction alone is off by 5e-10 on the 40-part and 8e-8 on the 101-part chain), all
/// listed modes to ≤ 1e-10.
fn assert_matches_reference(omega: &[f64], reference: &[(usize, f64)]) {
    for &(i, w) in reference {
        let rel = (omega[i] - w).abs() / w;
        let tol = if i <= 3 { 1e-13 } else { 1e-10 };
        assert!(
            rel <= tol,
            "mode {i}: {} vs reference {w} (rel {rel:e})",
            omega[i]
        );
    }
}

/// The 101-part chain (ω from 17.6 to 7.6e6 rad/s: ω² spans 2e11).
#[test]
fn chain101_frequencies_match_high_precision_reference() {
    let modal = modal_analysis(&uniform_chain(101, false)).unwrap();
    assert_eq!(modal.rigid_modes, 1);
    assert_matches_reference(modal.frequencies.as_slice(), &CHAIN101_REFERENCE);
}

/// Lowest damped poles of the 40-part chain from a 40-digit mpmath eigen-decomposition of
/// the same `A` (−0.142028790750058684…, −2.40160831253895823… ± 17.5451467234653779…i,
/// −0.80795043371441022… ± 53.2123769993005747…i).
#[test]
fn chain40_damped_poles_match_high_precision_reference() {
    let an = Analysis::new(uniform_chain(40, true)).unwrap();
    let p = an.poles();
    let reference = [
        C64::new(0.0, 0.0),
        C64::new(-0.142_028_790_750_058_684_7, 0.0),
        C64::new(-2.401_608_312_538_958_237, -17.545_146_723_465_377_99),
        C64::new(-2.401_608_312_538_958_237, 17.545_146_723_465_377_99),
        C64::new(-0.807_950_433_714_410_228, -53.212_376_999_300_574_77),
        C64::new(-0.807_950_433_714_410_228, 53.212_376_999_300_574_77),
    ];
    for (k, r) in reference.iter().enumerate() {
        let err = (p[k] - r).norm();
        assert!(
            err <= 1e-13 * r.norm().max(1.0),
            "pole {k}: {} vs {r} ({err:e})",
            p[k]
        );
    }
}

/// `η(λ) = σ_min(P(λ)) / (|λ|²‖M‖ + |λ|‖D‖ + ‖K‖)`, the backward error of `λ` as an
/// eigenvalue of `P(s) = Ms² + Ds + K` (Tisseur 2000), Frobenius norms.
fn qep_backward_error(sys: &SecondOrder, lambda: C64) -> f64 {
    let n = sys.dof();
    let p = DMatrix::<C64>::from_fn(n, n, |i, j| {
        lambda * lambda * sys.m()[(i, j)] + lambda * sys.d()[(i, j)] + sys.k()[(i, j)]
    });
    let sv = p.singular_values();
    let s = lambda.norm();
    sv.min() / (s * s * sys.m().norm() + s * sys.d().norm() + sys.k().norm())
}

/// Damped 40-part chain (non-proportional damping: general Schur path, then polishing):
/// every pole is an eigenvalue of the quadratic pencil to backward error ≤ 1e-15.
#[test]
fn stiff_chain_damped_poles_have_tiny_backward_error() {
    let sys = uniform_chain(40, true);
    let an = Analysis::new(sys.clone()).unwrap();
    let poles = an.poles();
    assert_eq!(poles.len(), 80);
    assert_eq!(poles[0], C64::new(0.0, 0.0));
    for &p in poles {
        let eta = qep_backward_error(&sys, p);
        assert!(eta <= 1e-13, "pole {p}: backward error {eta:e}");
        if p.im != 0.0 {
            assert!(poles.contains(&p.conj()));
        }
    }
    // Stable, lightly damped modes.
    assert!(poles.iter().all(|p| p.re <= 0.0));
}

/// Tip position `y = Σ L_j q_j` of a 12-part chain: non-minimum-phase, all zeros real and
/// in ± pairs; each passes the Rosenbrock check.
#[test]
fn twelve_part_chain_tip_zeros_are_real_pairs() {
    for damped in [false, true] {
        let sys = uniform_chain(12, damped);
        let ss = sys.state_space().unwrap();
        let an = Analysis::new(sys).unwrap();
        let SisoZeros::Zeros(z) = an.zeros(0, 2).unwrap() else {
            panic!("tip output must have a transfer");
        };
        assert_eq!(z.method, ZeroMethod::ConstrainedQuadratic);
        assert_eq!(z.relative_degree, 2);
        assert_eq!(z.zeros.len(), ss.a.nrows() - 2);
        assert!(z.zeros.iter().all(|x| x.im == 0.0), "{:?}", z.zeros);
        let mut neg: Vec<f64> = z
            .zeros
            .iter()
            .filter(|x| x.re < 0.0)
            .map(|x| -x.re)
            .collect();
        let mut pos: Vec<f64> = z
            .zeros
            .iter()
            .filter(|x| x.re > 0.0)
            .map(|x| x.re)
            .collect();
        neg.sort_by(f64::total_cmp);
        pos.sort_by(f64::total_cmp);
        assert_eq!(neg.len(), 11);
        assert_eq!(pos.len(), 11);
        // Undamped: exact ± symmetry (P(s) = P(−s)) to 1e-11. Damped: the joint damping
        // shifts the pairs (up to 7 % for the highest pair, ~7e-4 for the lowest).
        let tol = if damped { 0.1 } else { 1e-11 };
        for (a, b) in neg.iter().zip(&pos) {
            assert!((a - b).abs() <= tol * b, "damped={damped}: -{a} vs {b}");
        }
        // Rosenbrock: the state-space matrix is singular at every zero (σ_min/σ_max ≤ 1e-15),
        // but with ‖A‖ ≈ ω_max² it is numerically singular 1 % away from the high zeros too,
        // so the sharp check is the second-order form: ≤ 1e-14 at the zero, ≥ 1e-12 at 1 %.
        for &zero in &z.zeros {
            let r = rosenbrock_relative_sigma_min(&ss, 0, 2, zero).unwrap();
            assert!(r <= 1e-15, "zero {zero}: {r:e}");
            let on = rosenbrock2_relative_sigma_min(an.system(), 0, 2, zero).unwrap();
            assert!(on <= 1e-14, "zero {zero}: {on:e}");
            let shift = 0.01 * zero.norm();
            let near = zero + C64::new(shift, shift);
            let off = rosenbrock2_relative_sigma_min(an.system(), 0, 2, near).unwrap();
            assert!(off >= 1e-12, "near {zero}: {off:e}");
        }
    }
}

/// The error estimate discriminates where σ_min/σ_max does not (issue 10): at each computed
/// of the 4 lowest tip zeros of a 6-part chain it is ≤ 1e-7; at the same value moved by 1e-6 relative it is
/// at least 1e-6 (the error it then has), i.e. it bounds the error itself. (The tip zeros of
/// longer chains are genuinely ill-conditioned: at 40 parts the lowest has an estimate of
/// ≈ 5e-6, which the estimate then reports rather than hides.)
#[test]
fn zero_error_estimate_measures_the_error() {
    use crate::linear::zero_check::Quadratic;
    let sys = uniform_chain(6, true);
    let an = Analysis::new(sys.clone()).unwrap();
    let z = an.zeros(0, 2).unwrap();
    let z = z.zero_set().unwrap();
    assert_eq!(z.zeros.len(), 2 * sys.dof() - 2);
    assert!(z.uncertain().is_empty(), "{:?}", z.uncertain());
    // R₂(s) = [[P(s), b], [cᵀ, 0]] as a quadratic in μ = s/γ, γ = sqrt(‖K‖/‖M‖).
    let n = sys.dof();
    let g = (sys.k().norm() / sys.m().norm()).sqrt();
    let (b, (cq, _)) = (sys.input_column(0).unwrap(), sys.output_rows(2).unwrap());
    let mut a2 = DMatrix::zeros(n + 1, n + 1);
    let mut a1 = DMatrix::zeros(n + 1, n + 1);
    let mut a0 = DMatrix::zeros(n + 1, n + 1);
    a2.view_mut((0, 0), (n, n)).copy_from(&(sys.m() * (g * g)));
    a1.view_mut((0, 0), (n, n)).copy_from(&(sys.d() * g));
    a0.view_mut((0, 0), (n, n)).copy_from(sys.k());
    let scale = sys.k().norm();
    for i in 0..n {
        a0[(i, n)] = b[i] * scale / b.norm();
        a0[(n, i)] = cq[i] * scale / cq.norm();
    }
    let q = Quadratic::new(a2, a1, a0);
    for (zero, est) in z.zeros.iter().zip(&z.errors).take(4) {
        assert!(*est <= 1e-7, "{zero}: {est:e}");
        let (_, on) = q.refine_dense(*zero / g, 0.0);
        assert!(on <= 1e-7, "{zero}: on {on:e}");
        let off = *zero * (1.0 + 1e-6) / g;
        let (_, e) = q.refine_dense(off, 0.0);
        // An upper-bound-like estimate: never below the actual error, at most a few hundred
        // times above it (the factor ‖R′x‖‖y‖/|yᴴR′x| of the non-normal Rosenbrock matrix).
        assert!(
            (1e-6..1e-3).contains(&e),
            "{zero}: at 1e-6 off the estimate is {e:e}"
        );
        assert!(
            e > 10.0 * on,
            "{zero}: does not discriminate: {on:e} vs {e:e}"
        );
    }
}

/// A deflection output (the relative angle of the first joint) does not see the rigid
/// mode: the zero at the origin that implies is exactly 0, double (undamped rigid mode), not
/// a ±1e-6 pair.
#[test]
fn structural_zeros_at_the_origin_are_exact() {
    let sys = uniform_chain(6, false);
    let n = sys.dof();
    // Output: q₁ − q₀ (a joint deflection); the chain's first coordinate is the hub angle.
    let mut cq = DMatrix::zeros(1, n);
    cq[(0, 0)] = -1.0;
    cq[(0, 1)] = 1.0;
    let sys = super::models::with_position_output(&sys, cq);
    let an = Analysis::new(sys).unwrap();
    let z = an.zeros(0, 0).unwrap();
    let z = z.zero_set().unwrap();
    let at_origin = z
        .zeros
        .iter()
        .filter(|z| z.re == 0.0 && z.im == 0.0)
        .count();
    let near = z.zeros.iter().filter(|z| z.norm() < 1e-3).count();
    assert_eq!(at_origin, near, "{:?}", z.zeros);
    assert!(at_origin >= 2, "{:?}", &z.zeros[..4]);
    assert_eq!(z.zeros.len(), 2 * n - 2);
}
