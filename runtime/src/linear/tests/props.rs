//! Property tests on random mechanical systems.

use nalgebra::{DMatrix, DVector};
use proptest::prelude::*;

use crate::linear::poles::damping_in_modes;
use crate::linear::zeros::{rosenbrock2_relative_sigma_min, siso_zeros_via_zero_dynamics};
use crate::linear::*;

/// `(n, M, D, K, b, c)`.
type RandomSystem = (
    usize,
    DMatrix<f64>,
    DMatrix<f64>,
    DMatrix<f64>,
    DVector<f64>,
    DVector<f64>,
);

/// Random `n`, SPD `M = GGᵀ + αI`, PSD `K = HHᵀ` (`H` is `n×r`, `r ∈ {n−1, n}`, so a
/// rigid mode appears half the time), PSD `D = EEᵀ/4` or 0, input column `b`.
fn system(damped: bool) -> impl Strategy<Value = RandomSystem> {
    (2usize..=6).prop_flat_map(move |n| {
        let entries = prop::collection::vec(-1.0f64..1.0, n * n);
        (
            Just(n),
            entries.clone(),
            entries.clone(),
            entries,
            0.1f64..1.0,
            prop::bool::ANY,
            prop::collection::vec(-1.0f64..1.0, n),
            prop::collection::vec(-1.0f64..1.0, n),
        )
            .prop_filter_map(
                "non-degenerate b, c",
                move |(n, g, h, e, alpha, rigid, b, c)| {
                    let g = DMatrix::from_vec(n, n, g);
                    let mut h = DMatrix::from_vec(n, n, h);
                    if rigid {
                        h.column_mut(n - 1).fill(0.0);
                    }
                    let e = DMatrix::from_vec(n, n, e);
                    let m = &g * g.transpose() + DMatrix::identity(n, n) * alpha;
                    let k = &h * h.transpose() * 10.0;
                    let d = if damped {
                        &e * e.transpose() * 0.25
                    } else {
                        DMatrix::zeros(n, n)
                    };
                    let b = DVector::from_vec(b);
                    let c = DVector::from_vec(c);
                    (b.norm() > 0.1 && c.norm() > 0.1).then_some((n, m, d, k, b, c))
                },
            )
    })
}

fn model(
    m: DMatrix<f64>,
    d: DMatrix<f64>,
    k: DMatrix<f64>,
    b: &DVector<f64>,
    c: &DVector<f64>,
) -> SecondOrder {
    let n = m.nrows();
    let bm = DMatrix::from_column_slice(n, 1, b.as_slice());
    // Output 0: colocated position bᵀq; output 1: position cᵀq; output 2: mixed.
    let mut cq = DMatrix::zeros(3, n);
    let mut cv = DMatrix::zeros(3, n);
    cq.set_row(0, &b.transpose());
    cq.set_row(1, &c.transpose());
    cq.set_row(2, &c.transpose());
    cv.set_row(2, &(b.transpose() * 0.3));
    SecondOrder::new(m, d, k, bm, cq, cv).expect("valid random model")
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Undamped, colocated: poles ±iω_i, zeros ±iζ_j, and
    /// `ω₁ ≤ ζ₁ ≤ ω₂ ≤ … ≤ ζ_{n−1} ≤ ω_n` (Cauchy interlacing of the constrained pencil).
    #[test]
    fn colocated_zeros_interlace_poles((n, m, d, k, b, c) in system(false)) {
        let an = Analysis::new(model(m, d, k, &b, &c)).unwrap();
        let omega = an.modal().frequencies.clone();
        let wmax = omega.max().max(1.0);
        let tol = 1e-9 * wmax;
        for p in an.poles() {
            prop_assert_eq!(p.re, 0.0);
        }
        let z = an.zeros(0, 0).unwrap();
        let z = z.zero_set().unwrap();
        prop_assert_eq!(z.method, ZeroMethod::ConstrainedColocated);
        prop_assert_eq!(z.zeros.len(), 2 * n - 2);
        let mut zeta: Vec<f64> = z.zeros.iter().filter(|x| x.im >= 0.0).map(|x| x.im).collect();
        prop_assert!(z.zeros.iter().all(|x| x.re == 0.0));
        zeta.sort_by(f64::total_cmp);
        prop_assert_eq!(zeta.len(), n - 1);
        for j in 0..n - 1 {
            prop_assert!(omega[j] - tol <= zeta[j] && zeta[j] <= omega[j + 1] + tol,
                "ω = {:?}, ζ = {:?}", omega.as_slice(), zeta);
        }
        // High-frequency gain bᵀM⁻¹b > 0 for a colocated pair.
        prop_assert!(z.gain > 0.0);
    }

    /// Damped, all output kinds: the structured zeros (constrained dynamics) agree with the
    /// state-space zero dynamics, their count is 2n − r, and each passes the Rosenbrock check.
    #[test]
    fn structured_zeros_agree_with_zero_dynamics((n, m, d, k, b, c) in system(true)) {
        let sys = model(m, d, k, &b, &c);
        let an = Analysis::new(sys.clone()).unwrap();
        let dm = damping_in_modes(an.modal(), sys.d());
        for out in 0..3 {
            let z = an.zeros(0, out).unwrap();
            let z = z.zero_set().unwrap();
            prop_assert_eq!(z.zeros.len(), 2 * n - z.relative_degree);
            let (other, gain, r) = siso_zeros_via_zero_dynamics(&sys, an.modal(), &dm, 0, out)
                .unwrap()
                .unwrap();
            prop_assert_eq!(r, z.relative_degree);
            prop_assert!((gain - z.gain).abs() <= 1e-10 * gain.abs());
            let scale = z.zeros.iter().map(|x| x.norm()).fold(1.0, f64::max);
            for zero in &z.zeros {
                let nearest = other.iter().map(|o| (o - zero).norm()).fold(f64::INFINITY, f64::min);
                prop_assert!(nearest <= 1e-6 * scale, "out {}: zero {} unmatched in {:?}", out, zero, other);
                let rs = rosenbrock2_relative_sigma_min(&sys, 0, out, *zero).unwrap();
                prop_assert!(rs <= 1e-9, "out {}: zero {}: {:e}", out, zero, rs);
            }
        }
    }
}
