//! Errors, edge cases and the small kernels.

use std::f64::consts::PI;

use nalgebra::{DMatrix, dmatrix};

use super::models::beam;
use crate::linear::eig::{eig2x2, eigenvalues};
use crate::linear::zeros::rosenbrock2_relative_sigma_min;
use crate::linear::*;

fn two_dof(m: DMatrix<f64>, d: DMatrix<f64>, k: DMatrix<f64>) -> Result<SecondOrder> {
    SecondOrder::new(
        m,
        d,
        k,
        dmatrix![1.0; 0.0],
        dmatrix![1.0, 0.0; 0.0, 1.0],
        DMatrix::zeros(2, 2),
    )
}

#[test]
fn rejects_bad_shapes_non_finite_and_asymmetric_input() {
    let i2 = DMatrix::<f64>::identity(2, 2);
    let e = SecondOrder::new(
        i2.clone(),
        DMatrix::zeros(3, 3),
        i2.clone(),
        dmatrix![1.0; 0.0],
        dmatrix![1.0, 0.0],
        dmatrix![0.0, 0.0],
    );
    assert!(matches!(e, Err(LinearError::Shape { name: "D", .. })));
    let mut k = i2.clone();
    k[(1, 0)] = f64::NAN;
    let e = two_dof(i2.clone(), DMatrix::zeros(2, 2), k);
    assert_eq!(
        e,
        Err(LinearError::NonFinite {
            name: "K",
            row: 1,
            col: 0
        })
    );
    let e = two_dof(i2.clone(), dmatrix![1.0, 0.1; 0.0, 1.0], i2.clone());
    assert!(matches!(
        e,
        Err(LinearError::NotSymmetric { name: "D", .. })
    ));
    // Within the tolerance: accepted and symmetrised.
    let sys = two_dof(i2.clone(), dmatrix![1.0, 0.1; 0.1 + 1e-13, 1.0], i2.clone()).unwrap();
    assert_eq!(sys.d()[(0, 1)], sys.d()[(1, 0)]);
    assert!(matches!(
        SecondOrder::new(
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 0),
            DMatrix::zeros(0, 1),
            DMatrix::zeros(1, 0),
            DMatrix::zeros(1, 0)
        ),
        Err(LinearError::Empty)
    ));
}

#[test]
fn singular_or_indefinite_mass_is_an_error() {
    let z = DMatrix::zeros(2, 2);
    let k = DMatrix::identity(2, 2);
    let e = two_dof(dmatrix![1.0, 1.0; 1.0, 1.0], z.clone(), k.clone());
    assert!(matches!(e, Err(LinearError::SingularMass { pivot: 1, .. })));
    let e = two_dof(dmatrix![1.0, 0.0; 0.0, -1.0], z.clone(), k.clone());
    assert!(matches!(e, Err(LinearError::SingularMass { pivot: 1, .. })));
    // Numerically singular: pivot 1e-14 relative.
    let e = two_dof(dmatrix![1.0, 1.0; 1.0, 1.0 + 1e-14], z, k);
    assert!(matches!(e, Err(LinearError::SingularMass { .. })));
}

#[test]
fn negative_stiffness_is_an_error_tiny_negative_is_a_rigid_mode() {
    let m = DMatrix::identity(2, 2);
    let z = DMatrix::zeros(2, 2);
    let sys = two_dof(m.clone(), z.clone(), dmatrix![1.0, 0.0; 0.0, -1e-3]).unwrap();
    assert!(matches!(
        modal_analysis(&sys),
        Err(LinearError::NotSemidefinite { .. })
    ));
    assert!(matches!(
        Analysis::new(sys),
        Err(LinearError::NotSemidefinite { .. })
    ));
    let sys = two_dof(m, z, dmatrix![1.0, 0.0; 0.0, -1e-17]).unwrap();
    let modal = modal_analysis(&sys).unwrap();
    assert_eq!(modal.rigid_modes, 1);
    assert_eq!(modal.eigenvalues[0], 0.0);
    assert_eq!(modal.frequencies[1], 1.0);
}

#[test]
fn index_errors() {
    let sys = beam(1, true);
    assert!(matches!(
        siso_zeros(&sys, 1, 0),
        Err(LinearError::IndexOutOfRange { what: "input", .. })
    ));
    assert!(matches!(
        frequency_response(&sys, 0, 9, 1.0),
        Err(LinearError::IndexOutOfRange { what: "output", .. })
    ));
}

/// Two uncoupled oscillators, input on the first, output on the second: no transfer.
#[test]
fn uncoupled_output_reports_no_transfer() {
    let m = DMatrix::identity(2, 2);
    let d = dmatrix![0.1, 0.0; 0.0, 0.2];
    let k = dmatrix![4.0, 0.0; 0.0, 9.0];
    let sys = two_dof(m, d, k).unwrap();
    assert_eq!(siso_zeros(&sys, 0, 1).unwrap(), SisoZeros::NoTransfer);
    let an = Analysis::new(sys).unwrap();
    let s = an.siso(0, 1).unwrap();
    assert_eq!(s.zeros, SisoZeros::NoTransfer);
    assert_eq!(s.transfer_function.numerator, Polynomial::zero());
    assert_eq!(s.transfer_function.denominator.degree(), 4);
    // A zero input column or output row is no transfer as well.
    let z = an.zeros(0, 0).unwrap();
    assert!(z.zero_set().is_some());
}

/// A position output with `c M⁻¹ b = 0` exactly (so `WᵀMT` is singular) falls back to the
/// state-space zero dynamics: a lumped chain (diagonal `M`, so `M⁻¹b ∥ e₀` exactly) observed
/// at its last mass, with a damper from the first to the last, so
/// `C A² B = −c M⁻¹DM⁻¹b = −d₀₂/(m₀m₂) ≠ 0` and the relative degree is 3.
#[test]
fn singular_projected_mass_falls_back_to_zero_dynamics() {
    let sys = SecondOrder::new(
        DMatrix::from_diagonal(&nalgebra::dvector![1.0, 2.0, 0.5]),
        dmatrix![0.3, -0.1, -0.2; -0.1, 0.4, -0.1; -0.2, -0.1, 0.3],
        dmatrix![3.0, -2.0, 0.0; -2.0, 3.0, -1.0; 0.0, -1.0, 1.0],
        dmatrix![1.0; 0.0; 0.0],
        dmatrix![0.0, 0.0, 1.0],
        DMatrix::zeros(1, 3),
    )
    .unwrap();
    let n = sys.dof();
    let z = siso_zeros(&sys, 0, 0).unwrap();
    let z = z.zero_set().unwrap();
    assert_eq!(z.method, ZeroMethod::ZeroDynamics);
    assert_eq!(z.output, Output::Position);
    assert_eq!(z.relative_degree, 3);
    assert_eq!(z.zeros.len(), 2 * n - 3);
    for &zero in &z.zeros {
        let r = rosenbrock2_relative_sigma_min(&sys, 0, 0, zero).unwrap();
        assert!(r <= 1e-12, "{zero}: {r:e}");
    }
    // The high-frequency gain is C A² B = −d₀₂/(m₀m₂) = 0.4.
    let ss = sys.state_space().unwrap();
    let cab = (ss.c.row(0) * &ss.a * &ss.a * ss.b.column(0))[(0, 0)];
    assert!((cab - 0.4).abs() <= 1e-15, "{cab}");
    assert!(
        (z.gain - cab).abs() <= 1e-9 * cab.abs(),
        "{} vs {cab}",
        z.gain
    );
}

/// `c` made orthogonal to the computed `M⁻¹b` of a damped beam: `c M⁻¹ b` is then of the
/// order of rounding (here −4.0e-14 against `‖c‖‖M⁻¹b‖` = 19.9), but not zero for these
/// matrices, and the refined gain resolves it (its bound is 1.3e-27): relative degree 2,
/// `2n − 2` zeros. As `g → 0` one zero escapes to `≈ −m₂/g`; the others are those of the
/// relative-degree-3 zero dynamics (the forced state-space path takes `g` as 0), and
/// `g·(−z_∞)` is the relative-degree-3 gain `C A² B` — so the polynomials `g·Π(s − zᵢ)` and
/// `C A² B·Π'(s − zᵢ)` agree below the escaped zero, as the transfer function requires.
/// (The shift-and-invert eigenvalue alone put it at 1.3e13, estimate 2.2; the trace
/// identity of `zeros::escaped_zero` gives 6.89e14, estimate 3.5e-14.)
#[test]
fn rounding_level_gain_keeps_relative_degree_two_with_an_escaped_zero() {
    let (sys, rel) = orthogonal_output(true);
    let n = sys.dof();
    let z = siso_zeros(&sys, 0, 0).unwrap();
    let z = z.zero_set().unwrap();
    assert_eq!(z.method, ZeroMethod::ConstrainedQuadratic);
    assert_eq!(z.relative_degree, 2);
    assert_eq!(z.zeros.len(), 2 * n - 2);
    assert!(z.gain.abs() < 1e-12 * rel, "{}", z.gain);
    let escaped = *z.zeros.last().unwrap();
    let (rd3, gain3) = forced_zero_dynamics(&sys, 3);
    agree_below(&z.zeros[..2 * n - 3], &z.errors, &rd3);
    assert!(escaped.im == 0.0 && escaped.norm() > 1e6 * rd3[2 * n - 4].norm());
    let ss = sys.state_space().unwrap();
    let cab = (ss.c.row(0) * &ss.a * &ss.a * ss.b.column(0))[(0, 0)];
    let implied = -z.gain * escaped.re;
    assert!(
        (implied - cab).abs() <= 1e-6 * cab.abs() && (gain3 - cab).abs() <= 1e-9 * cab.abs(),
        "g·(−z) = {implied} vs C A² B = {cab} (zero dynamics: {gain3})"
    );
    let est = *z.errors.last().unwrap();
    assert!(est <= 1e-6, "escaped zero {escaped}: estimate {est:e}");
}

/// The same undamped: the zeros come in `±` pairs and a pair escapes, `z² ≈ −m₃/g`
/// (`m₃ = C A³ B = −c M⁻¹KM⁻¹b`), given by the second power sum (`zeros::escaped_pair`);
/// the others are the relative-degree-4 zero dynamics' and `−g z²` is `C A³ B`.
#[test]
fn rounding_level_gain_undamped_keeps_an_escaped_pair() {
    let (sys, rel) = orthogonal_output(false);
    let n = sys.dof();
    let z = siso_zeros(&sys, 0, 0).unwrap();
    let z = z.zero_set().unwrap();
    assert_eq!((z.relative_degree, z.zeros.len()), (2, 2 * n - 2));
    assert!(z.gain.abs() < 1e-12 * rel, "{}", z.gain);
    let (rd4, gain4) = forced_zero_dynamics(&sys, 4);
    agree_below(&z.zeros[..2 * n - 4], &z.errors, &rd4);
    let (lo, hi) = (z.zeros[2 * n - 4], z.zeros[2 * n - 3]);
    assert_eq!(lo, -hi, "an exact ± pair");
    assert!(hi.norm() > 1e3 * rd4[2 * n - 5].norm(), "{hi}");
    let ss = sys.state_space().unwrap();
    let a3 = &ss.a * &ss.a * &ss.a;
    let cab = (ss.c.row(0) * a3 * ss.b.column(0))[(0, 0)];
    let implied = -z.gain * (hi * hi).re;
    assert!(
        (implied - cab).abs() <= 1e-6 * cab.abs() && (gain4 - cab).abs() <= 1e-9 * cab.abs(),
        "−g·z² = {implied} vs C A³ B = {cab} (zero dynamics: {gain4})"
    );
    assert!(
        z.errors[2 * n - 3] <= 1e-6,
        "{hi}: {:e}",
        z.errors[2 * n - 3]
    );
}

/// The 3-joint beam (damped or not) observed through `c` made orthogonal to its computed
/// `M⁻¹b`; and `‖c‖‖M⁻¹b‖`.
fn orthogonal_output(damped: bool) -> (SecondOrder, f64) {
    let sys = beam(3, damped);
    let n = sys.dof();
    let x = sys.solve_mass(sys.b()).unwrap();
    let x = x.column(0);
    let mut c = nalgebra::DVector::from_fn(n, |i, _| 1.0 + i as f64);
    c -= x * (c.dot(&x) / x.norm_squared());
    let mut cq = DMatrix::zeros(1, n);
    cq.set_row(0, &c.transpose());
    let rel = c.norm() * x.norm();
    let sys = super::models::with_position_output(&sys, cq);
    (sys, rel)
}

/// Zeros and gain of pair (0, 0) by the state-space zero dynamics (which take the
/// rounding-level `c M⁻¹ b` as 0), checked to have relative degree `r`.
fn forced_zero_dynamics(sys: &SecondOrder, r: usize) -> (Vec<C64>, f64) {
    let an = Analysis::new(sys.clone()).unwrap();
    let dm = crate::linear::poles::damping_in_modes(an.modal(), sys.d());
    let (zeros, gain, got) =
        crate::linear::zeros::siso_zeros_via_zero_dynamics(sys, an.modal(), &dm, 0, 0)
            .unwrap()
            .unwrap();
    assert_eq!((got, zeros.len()), (r, 2 * sys.dof() - r));
    (zeros, gain)
}

/// Each of `want` has a zero among `got` within 1e-9 relative, whose estimate is ≤ 1e-8.
fn agree_below(got: &[C64], errors: &[f64], want: &[C64]) {
    for w in want {
        let (k, g) = got
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - w).norm().total_cmp(&(b.1 - w).norm()))
            .unwrap();
        let err = (g - w).norm() / w.norm();
        assert!(err <= 1e-9, "{g} vs zero dynamics {w} ({err:e})");
        assert!(errors[k] <= 1e-8, "{g}: estimate {:e}", errors[k]);
    }
}

#[test]
fn single_dof() {
    let sys = SecondOrder::new(
        dmatrix![2.0],
        dmatrix![0.4],
        dmatrix![8.0],
        dmatrix![3.0],
        dmatrix![5.0],
        dmatrix![0.0],
    )
    .unwrap();
    let an = Analysis::new(sys).unwrap();
    // s² + 0.2 s + 4: −0.1 ± i sqrt(3.99).
    let p = an.poles();
    assert_eq!(p.len(), 2);
    assert!((p[1] - C64::new(-0.1, 3.99f64.sqrt())).norm() < 1e-15);
    let s = an.siso(0, 0).unwrap();
    let z = s.zeros.zero_set().unwrap();
    assert!(z.zeros.is_empty());
    assert!((z.gain - 7.5).abs() < 1e-14);
    assert_eq!(s.transfer_function.numerator.coefficients(), &[z.gain]);
    let den = s.transfer_function.denominator.coefficients();
    assert!((den[0] - 4.0).abs() < 1e-14 && (den[1] - 0.2).abs() < 1e-15 && den[2] == 1.0);
}

#[test]
fn overdamped_and_critical_quadratics() {
    use crate::linear::poles::quadratic_roots;
    let (a, b) = quadratic_roots(10.0, 3.0); // s² + 10 s + 9 = (s + 1)(s + 9)
    assert_eq!((a, b), (C64::new(-9.0, 0.0), C64::new(-1.0, 0.0)));
    let (a, b) = quadratic_roots(1e8, 1.0); // small root −1e-8 without cancellation
    assert!((b.re + 1e-8).abs() < 1e-22 && a.re < -9.9e7);
    let (a, b) = quadratic_roots(0.0, 2.0);
    assert_eq!((a, b), (C64::new(0.0, 2.0), C64::new(0.0, -2.0)));
}

#[test]
fn general_eigenvalues() {
    let (a, b) = eig2x2(1.0, 2.0, -3.0, 1.0);
    assert_eq!(a, b.conj());
    assert!((a - C64::new(1.0, 6f64.sqrt())).norm() < 1e-15);
    let (a, b) = eig2x2(1.0, 1e-20, 1.0, 1.0 + 1e-10);
    assert!(a.im == 0.0 && b.im == 0.0);
    // Companion of (s − 1)(s − 2)(s² + 2s + 5) = s⁴ − s³ + s² − 11s + 10.
    let a = dmatrix![
        0.0, 1.0, 0.0, 0.0;
        0.0, 0.0, 1.0, 0.0;
        0.0, 0.0, 0.0, 1.0;
        -10.0, 11.0, -1.0, 1.0
    ];
    let ev = eigenvalues(&a, "test").unwrap();
    let expected = [
        C64::new(1.0, 0.0),
        C64::new(2.0, 0.0),
        C64::new(-1.0, -2.0),
        C64::new(-1.0, 2.0),
    ];
    assert_eq!(ev.len(), 4);
    for (e, x) in ev.iter().zip(&expected) {
        assert!((e - x).norm() < 1e-12, "{ev:?}");
    }
    assert_eq!(ev[2], ev[3].conj());
    // Isolated eigenvalues (zero off-diagonal column) are exact.
    let a = dmatrix![3.0, 1.0; 0.0, -2.0];
    assert_eq!(
        eigenvalues(&a, "t").unwrap(),
        vec![C64::new(-2.0, 0.0), C64::new(3.0, 0.0)]
    );
    let mut bad = a.clone();
    bad[(0, 1)] = f64::INFINITY;
    assert!(matches!(
        eigenvalues(&bad, "t"),
        Err(LinearError::NonFinite { .. })
    ));
}

#[test]
fn polynomials() {
    let roots = [
        C64::new(-1.0, 2.0),
        C64::new(3.0, 0.0),
        C64::new(-1.0, -2.0),
    ];
    // 2 (s − 3)(s² + 2s + 5) = 2s³ − 2s² − 2s − 30
    let p = Polynomial::from_roots(&roots, 2.0).unwrap();
    assert_eq!(p.coefficients(), &[-30.0, -2.0, -2.0, 2.0]);
    assert_eq!(p.degree(), 3);
    assert_eq!(p.eval(C64::new(3.0, 0.0)), C64::new(0.0, 0.0));
    let e = Polynomial::from_roots(&[C64::new(1.0, 1.0), C64::new(1.0, -1.0 + 1e-15)], 1.0);
    assert!(matches!(
        e,
        Err(LinearError::NotConjugateClosed { index: 0, .. })
    ));
    let big = vec![C64::new(-1e200, 0.0); 3];
    assert!(matches!(
        Polynomial::from_roots(&big, 1.0),
        Err(LinearError::NonFiniteResult { .. })
    ));
}

#[test]
fn frequency_response_and_bode() {
    let sys = beam(2, true);
    // Rigid mode: the dynamic stiffness is singular at ω = 0.
    assert_eq!(
        frequency_response(&sys, 0, 0, 0.0),
        Err(LinearError::SingularFrequency { omega: 0.0 })
    );
    let b = bode(&sys, 0, 1, 0.1, 1000.0, 400).unwrap();
    assert_eq!(b.omega.len(), 400);
    assert!((b.omega[0] - 0.1).abs() < 1e-15 && (b.omega[399] - 1000.0).abs() < 1e-9);
    // Unwrapped: no jumps of more than π between neighbours.
    for w in b.phase.windows(2) {
        assert!((w[1] - w[0]).abs() <= PI);
    }
    // The unwrapped phase equals arg g + Σ arg(iω − z) − Σ arg(iω − p), each factor's
    // argument being continuous along the axis (no root on it except the rigid pole, whose
    // factor arg(iω) = π/2 is constant).
    let an = Analysis::new(sys.clone()).unwrap();
    let z = an.zeros(0, 1).unwrap().zero_set().unwrap().clone();
    let expected: Vec<f64> = b
        .omega
        .iter()
        .map(|&w| {
            let s = C64::new(0.0, w);
            let mut ph = if z.gain < 0.0 { PI } else { 0.0 };
            ph += z.zeros.iter().map(|&q| (s - q).arg()).sum::<f64>();
            ph -= an.poles().iter().map(|&p| (s - p).arg()).sum::<f64>();
            ph
        })
        .collect();
    let offset = b.phase[0] - expected[0];
    assert!(((offset / (2.0 * PI)).round() * 2.0 * PI - offset).abs() < 1e-9);
    for (k, (p, e)) in b.phase.iter().zip(&expected).enumerate() {
        assert!(
            (p - e - offset).abs() < 1e-9,
            "ω = {}: {p} vs {e}",
            b.omega[k]
        );
    }
    // One integrator (rotor with friction) at low frequency, s⁻² at high frequency.
    let low = -90.0 - (0.1f64 / 0.142_596).atan().to_degrees();
    assert!((b.phase_deg()[0] - low).abs() < 0.5, "{}", b.phase_deg()[0]);
    let change = b.phase_deg()[399] - b.phase_deg()[0];
    assert!((change + 415.0).abs() < 2.0, "{change}");
    assert!(b.magnitude_db()[0] > b.magnitude_db()[399]);
    assert!(matches!(
        bode(&sys, 0, 0, 0.0, 1.0, 10),
        Err(LinearError::InvalidGrid { .. })
    ));
    assert!(matches!(
        bode(&sys, 0, 0, 2.0, 1.0, 10),
        Err(LinearError::InvalidGrid { .. })
    ));
}

#[test]
fn error_messages_are_informative() {
    let e = LinearError::SingularMass {
        name: "mass",
        pivot: 3,
        value: 1e-20,
        tolerance: 1e-12,
    };
    assert!(e.to_string().contains("pivot 3"));
    let e = LinearError::DecompositionFailed {
        what: "Schur",
        dim: 4,
        max_iter: 300,
    };
    assert_eq!(
        e.to_string(),
        "Schur of a 4x4 matrix did not converge within 300 iterations"
    );
}

#[test]
fn quadratics_with_huge_coefficients_do_not_overflow() {
    use crate::linear::poles::quadratic_roots;
    // s² + 1e300 s + 4 = 0: roots −1e300 and −4e-300 (product 4, sum −1e300), not −∞.
    let (a, b) = quadratic_roots(1e300, 2.0);
    assert!((a.re + 1e300).abs() <= 1e285 && a.im == 0.0, "{a}");
    assert!((b.re + 4e-300).abs() <= 1e-314 && b.im == 0.0, "{b}");
    // s² + 1e300 s + 1e304 (ω = 1e152, ω² overflows nothing but (d/2)² does): r₂ = −1e4.
    let (a, b) = quadratic_roots(1e300, 1e152);
    assert!((a.re + 1e300).abs() <= 1e285, "{a}");
    assert!((b.re + 1e4).abs() <= 1e-11, "{b}");
    // Underdamped with ω = 1e200 (ω² overflows): −d/2 ± i·ω·√(1 − (d/2ω)²).
    let (a, _) = quadratic_roots(1e199, 1e200);
    assert!((a.re + 5e198).abs() <= 1e184, "{a}");
    assert!(
        (a.im - 1e200 * (1.0 - 0.0025f64).sqrt()).abs() <= 1e186,
        "{a}"
    );
}

/// Reused zeros are exactly the computed ones: along a sequence of models where the rotor
/// inertia and friction change (entries the constrained quadratics of pairs with the input
/// on the rotor never read), then the joint stiffness (which they do), every pair's zeros
/// from [`Analysis::zeros_reusing`] equal a fresh [`Analysis::zeros`] bit for bit, the
/// first changes are served from the reuse and the stiffness change is not.
#[test]
fn reused_zeros_equal_computed_ones_and_follow_a_stiffness_change() {
    let base = beam(3, true);
    let with = |ir: f64, cr: f64, stiff: f64| {
        let (mut m, mut d, mut k) = (base.m().clone(), base.d().clone(), base.k().clone());
        m[(0, 0)] *= ir;
        d[(0, 0)] *= cr;
        k *= stiff;
        let (b, cq, cv) = (base.b().clone(), base.cq().clone(), base.cv().clone());
        Analysis::new(SecondOrder::new(m, d, k, b, cq, cv).expect("model")).expect("analysis")
    };
    let mut reuse = ZeroReuse::default();
    let mut stiff_zeros = None;
    for (step, (ir, cr, stiff)) in [
        (1.0, 1.0, 1.0),
        (10.0, 1.0, 1.0),
        (10.0, 7.0, 1.0),
        (10.0, 7.0, 1.5),
    ]
    .into_iter()
    .enumerate()
    {
        let an = with(ir, cr, stiff);
        let before = reuse.reused();
        // Outputs 0–3 are position and rate outputs (the structured path that reuses);
        // output 4 is mixed (zero dynamics, never reused).
        for out in 0..5 {
            let fresh = an.zeros(0, out).expect("zeros");
            let got = an.zeros_reusing(0, out, &mut reuse).expect("zeros");
            assert_eq!(got, fresh, "step {step}, output {out}");
            if out == 1 {
                stiff_zeros = Some(got);
            }
        }
        let served = reuse.reused() - before;
        assert_eq!(
            served,
            if step == 1 || step == 2 { 4 } else { 0 },
            "step {step}"
        );
    }
    // The stiffer model's zeros did move (the reuse did not hand back stale ones).
    let soft = with(10.0, 7.0, 1.0).zeros(0, 1).expect("zeros");
    assert_ne!(stiff_zeros, Some(soft));
}
