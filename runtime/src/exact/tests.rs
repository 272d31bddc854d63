//! Cross-checks of the exact stage against the dissertation's data, classical
//! limits and computations that share no code with the implementation.

use super::*;
use nalgebra::Matrix4;
use proptest::prelude::*;

/// The dissertation's test arm.
fn seed() -> ExactBeam {
    ExactBeam::new(0.37568, 1.35, 1.61, 77.0, 6.1).unwrap()
}

/// Unit beam with given nondimensional ε, η (ρ = l = EI = 1).
fn unit(eps: f64, eta: f64) -> ExactBeam {
    ExactBeam::new(eps, 1.0, 1.0, 1.0, eta).unwrap()
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

fn c(re: f64, im: f64) -> C64 {
    C64::new(re, im)
}

/// Independent characteristic determinant: the raw 4×4 BVP matrix in the
/// classical basis (sin, cos, sinh, cosh of λξ), with rows Y(0), hub, moment,
/// shear — no expansion, no scaling, no shared code.
fn raw_determinant(nd: &Nondimensional, lam: f64) -> f64 {
    let d = |xi: f64| -> [[f64; 4]; 4] {
        let (s, co) = (lam * xi).sin_cos();
        let (sh, ch) = ((lam * xi).sinh(), (lam * xi).cosh());
        let l = lam;
        [
            [s, co, sh, ch],
            [l * co, -l * s, l * ch, l * sh],
            [-l * l * s, -l * l * co, l * l * sh, l * l * ch],
            [
                -l.powi(3) * co,
                l.powi(3) * s,
                l.powi(3) * ch,
                l.powi(3) * sh,
            ],
        ]
    };
    let (d0, d1) = (d(0.0), d(1.0));
    let l4 = lam.powi(4);
    let mut m = Matrix4::zeros();
    for j in 0..4 {
        m[(0, j)] = d0[0][j];
        m[(1, j)] = nd.epsilon * l4 * d0[1][j] + d0[2][j];
        m[(2, j)] = d1[2][j] - nd.kappa * l4 * d1[1][j];
        m[(3, j)] = d1[3][j] + nd.eta * l4 * d1[0][j];
    }
    m.determinant()
}

fn bisect<F: Fn(f64) -> f64>(f: F, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    assert!(fa * f(b) < 0.0, "no bracket");
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (f(m) < 0.0) == (fa < 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

// ---------------------------------------------------------------- dissertation

#[test]
fn seed_nondimensionals_and_total_inertia() {
    let b = seed();
    let nd = b.nondimensional().unwrap();
    assert!(rel(nd.epsilon, 0.37568 / (1.35 * 1.61f64.powi(3))) < 1e-15);
    assert!(rel(nd.eta, 6.1 / (1.35 * 1.61)) < 1e-15);
    assert!((b.total_inertia().unwrap() - 18.065_466_45).abs() < 1e-8);
}

#[test]
fn seed_poles_match_dissertation() {
    let b = seed();
    let lam = b.pole_lambdas(3).unwrap();
    let om = b.pole_frequencies(3).unwrap();
    let printed_lam = [2.451_447_18, 4.211_330_13, 7.136_011_05];
    for (x, p) in lam.iter().zip(printed_lam) {
        // The printed values sit below ours by 2.6e-7, 5.5e-7, 8.6e-7: all of one
        // sign and < 1e-6, the signature of a bisection stopped at width 1e-6.
        assert!(rel(*x, p) < 1.5e-7, "{x} vs {p}");
        assert!(*x > p && x - p < 1e-6);
    }
    // ω ∝ λ², so the printed ω inherit twice the λ offset.
    assert!(rel(om[0], 17.509_421_88) < 2.5e-7, "{}", om[0]);
    assert!(rel(om[2], 148.367_15) < 3e-7, "{}", om[2]);
    // Printed ω2 = 51.67329338 disagrees with the printed λ2 itself:
    // λ2²√(EI/ρl⁴) = 51.6731933… (digits transposed), so only ~2e-6 is possible.
    let w = b.frequency_scale().unwrap();
    assert!(rel(printed_lam[1].powi(2) * w, 51.673_293_38) > 1.5e-6);
    assert!(rel(om[1], 51.673_293_38) < 2e-6, "{}", om[1]);
    assert!(rel(om[1], printed_lam[1].powi(2) * w) < 3e-7);
}

#[test]
fn seed_poles_verified_by_raw_determinant() {
    let b = seed();
    let nd = b.nondimensional().unwrap();
    for x in b.pole_lambdas(3).unwrap() {
        let r = bisect(|l| raw_determinant(&nd, l), x - 1e-4, x + 1e-4);
        assert!(rel(x, r) < 1e-9, "{x} vs {r}");
    }
}

#[test]
fn brief_formula_equals_twice_cosh_times_scaled_function() {
    let b = seed();
    let nd = b.nondimensional().unwrap();
    let (eps, eta) = (nd.epsilon, nd.eta);
    for lam in [0.5f64, 2.0, 3.3, 6.0] {
        let (s, co, sh, ch) = (lam.sin(), lam.cos(), lam.sinh(), lam.cosh());
        let d = 2.0
            * (s * ch - co * sh
                + 2.0 * eta * lam * s * sh
                + eps * lam.powi(3) * (1.0 + co * ch + eta * lam * (co * sh - s * ch)));
        let ours = 2.0 * ch * b.characteristic_scaled(lam).unwrap();
        assert!((d - ours).abs() < 1e-12 * d.abs().max(1.0), "{d} vs {ours}");
    }
}

#[test]
fn roots_are_within_4_ulp_of_the_sign_change() {
    let b = seed();
    let nd = b.nondimensional().unwrap();
    for x in b.pole_lambdas(20).unwrap() {
        let mut lo = x;
        let mut hi = x;
        for _ in 0..4 {
            lo = lo.next_down();
            hi = hi.next_up();
        }
        let (fl, fh) = (
            characteristic::pole_function(&nd, lo),
            characteristic::pole_function(&nd, hi),
        );
        assert!(fl * fh <= 0.0, "λ={x}: f({lo})={fl}, f({hi})={fh}");
    }
}

#[test]
fn twenty_poles_counted_interlaced_and_asymptotic() {
    let b = seed();
    let p = b.pole_lambdas(20).unwrap();
    let z = b.colocated_zero_lambdas(20).unwrap();
    for k in 0..20 {
        // Exact count just below / above each root: no miss, no duplicate.
        assert_eq!(b.count_poles_below(p[k] * (1.0 - 1e-12)).unwrap(), k);
        assert_eq!(b.count_poles_below(p[k] * (1.0 + 1e-12)).unwrap(), k + 1);
        assert_eq!(
            b.count_colocated_zeros_below(z[k] * (1.0 + 1e-12)).unwrap(),
            k + 1
        );
        // Colocated interlacing 0 < z1 < p1 < z2 < p2 < …
        assert!(z[k] < p[k]);
        if k + 1 < 20 {
            assert!(p[k] < z[k + 1]);
        }
    }
    // Large-λ asymptotics: F ≈ ελ³·ηλ(cos λ − sin λ) cosh λ ⇒ tan λ = 1, λ ≈ (k + ¼)π.
    let last = p[19];
    assert!(
        (last - (19.0 + 0.25) * std::f64::consts::PI).abs() < 0.05,
        "{last}"
    );
}

#[test]
fn uncounted_generic_scan_agrees_with_certified_roots() {
    let b = seed();
    let nd = b.nondimensional().unwrap();
    let f = |x: f64| characteristic::pole_function(&nd, x) / characteristic::pole_scale(&nd, x);
    let generic = first_roots(f, 20).unwrap();
    assert_eq!(generic, b.pole_lambdas(20).unwrap());
}

// ------------------------------------------------------------------- limits

#[test]
fn pinned_free_limit() {
    // ε = 0, η = 0: sin λ cosh λ − cos λ sinh λ = 0, i.e. tan λ = tanh λ.
    let p = unit(0.0, 0.0).pole_lambdas(3).unwrap();
    let exact = [
        3.926_602_312_047_919,
        7.068_582_745_628_732,
        10.210_176_122_813_03,
    ];
    for (x, e) in p.iter().zip(exact) {
        assert!(rel(*x, e) < 1e-13, "{x} vs {e}");
        assert!(((x.tan() - x.tanh()) / x.tan()).abs() < 1e-12);
    }
}

#[test]
fn clamped_free_limit() {
    // η = 0, ε → ∞: 1 + cos λ cosh λ = 0.
    let exact = [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ];
    let b = unit(1e12, 0.0);
    for (x, e) in b.pole_lambdas(3).unwrap().iter().zip(exact) {
        assert!(rel(*x, e) < 1e-10, "{x} vs {e}");
    }
    for (x, e) in b.colocated_zero_lambdas(3).unwrap().iter().zip(exact) {
        assert!(rel(*x, e) < 1e-13, "{x} vs {e}");
    }
}

#[test]
fn heavy_hub_poles_tend_to_colocated_zeros() {
    let b = ExactBeam { ir: 1e8, ..seed() };
    let p = b.pole_lambdas(8).unwrap();
    let z = b.colocated_zero_lambdas(8).unwrap();
    for (x, y) in p.iter().zip(&z) {
        assert!(rel(*x, *y) < 1e-6, "{x} vs {y}");
    }
    // The colocated zeros do not depend on Ir at all.
    let z0 = seed().colocated_zero_lambdas(8).unwrap();
    for (x, y) in z.iter().zip(&z0) {
        assert!(x == y);
    }
}

#[test]
fn heavy_payload_first_root_below_one() {
    // Large η puts λ₁ < 1 (series branch everywhere); verify by the raw determinant.
    let b = unit(5.0, 50.0);
    let nd = b.nondimensional().unwrap();
    let p = b.pole_lambdas(3).unwrap();
    assert!(p[0] < 1.0, "{}", p[0]);
    for x in &p {
        let r = bisect(
            |l| raw_determinant(&nd, l),
            x * (1.0 - 1e-5),
            x * (1.0 + 1e-5),
        );
        assert!(rel(*x, r) < 1e-9, "{x} vs {r}");
    }
}

#[test]
fn rotary_inertia_roots_verified_by_raw_determinant() {
    let b = seed().with_payload_inertia(0.05).unwrap();
    let nd = b.nondimensional().unwrap();
    for x in b.pole_lambdas(3).unwrap() {
        let r = bisect(|l| raw_determinant(&nd, l), x - 1e-4, x + 1e-4);
        assert!(rel(x, r) < 1e-9, "{x} vs {r}");
    }
    // Colocated zeros with κ: raw determinant with the hub clamped (ε → ∞ row).
    let nd_clamped = Nondimensional {
        epsilon: 1e14,
        ..nd
    };
    for x in b.colocated_zero_lambdas(3).unwrap() {
        let r = bisect(|l| raw_determinant(&nd_clamped, l), x - 1e-4, x + 1e-4);
        assert!(rel(x, r) < 1e-9, "{x} vs {r}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn interlacing_for_random_parameters(
        eps in 1e-3f64..1e3,
        eta in 0.0f64..20.0,
        kappa in 0.0f64..0.5,
    ) {
        let b = unit(eps, eta).with_payload_inertia(kappa).unwrap();
        let p = b.pole_lambdas(8).unwrap();
        let z = b.colocated_zero_lambdas(8).unwrap();
        for k in 0..8 {
            prop_assert!(z[k] < p[k]);
            if k + 1 < 8 {
                prop_assert!(p[k] < z[k + 1]);
            }
        }
    }

    #[test]
    fn response_is_conjugate_symmetric(re in -50.0f64..50.0, im in 0.1f64..500.0) {
        let b = seed();
        let g = b.response(c(re, im)).unwrap();
        let gc = b.response(c(re, -im)).unwrap();
        for (x, y) in [(g.rotor_angle, gc.rotor_angle), (g.tip_position, gc.tip_position),
                       (g.tip_slope, gc.tip_slope)] {
            prop_assert!((x - y.conj()).norm() <= 1e-12 * x.norm());
        }
    }
}

// ---------------------------------------------------------------- tip zeros

#[test]
fn tip_zeros_solve_sin_plus_sinh() {
    let b = seed();
    let mus = b.tip_zero_mus(10).unwrap();
    let rot = C64::from_polar(1.0, std::f64::consts::FRAC_PI_4);
    for m in &mus {
        let z = rot * *m;
        let f = z.sin() + z.sinh();
        assert!(f.norm() < 1e-14 * z.sinh().norm(), "{m}: {f}");
        // λ⁴ = −μ⁴: s² = (EI/ρl⁴)μ⁴ > 0.
        let l4 = z.powi(4);
        assert!(l4.im.abs() < 1e-12 * l4.norm() && l4.re < 0.0);
    }
    assert!(rel(mus[0] / std::f64::consts::SQRT_2, 2.365_020_372_431_352) < 1e-14);
}

#[test]
fn tip_zeros_are_all_on_the_diagonals_argument_principle() {
    // Zeros of sin z + sinh z inside |z| = R: winding number of f on the circle.
    let mus = seed().tip_zero_mus(12).unwrap();
    for r in [10.0, 20.0, 30.0, 45.0] {
        let n = 100_000;
        let mut total = 0.0;
        let f = |t: f64| {
            let z = C64::from_polar(r, t);
            z.sin() + z.sinh()
        };
        let mut prev = f(0.0);
        for i in 1..=n {
            let cur = f(2.0 * std::f64::consts::PI * i as f64 / n as f64);
            let d = (cur / prev).arg();
            // Steps well below π keep the winding count unambiguous.
            assert!(d.abs() < 1.0, "undersampled");
            total += d;
            prev = cur;
        }
        let winding = (total / (2.0 * std::f64::consts::PI)).round() as usize;
        let on_diagonals = 1 + 4 * mus.iter().filter(|&&m| m < r).count();
        assert_eq!(winding, on_diagonals, "R = {r}");
    }
}

#[test]
fn tip_zeros_are_zeros_of_the_exact_response() {
    let b = seed();
    for s in b.tip_zeros(6).unwrap() {
        for sign in [1.0, -1.0] {
            let at = b.tip_position_response(c(sign * s, 0.0)).unwrap().norm();
            let near = b
                .tip_position_response(c(sign * s * 1.01, 0.0))
                .unwrap()
                .norm();
            assert!(at < 1e-9 * near, "σ={s}: {at} vs {near}");
        }
    }
}

/// The seed's arm with a payload rotary inertia J_c = 0.05 kg·m² (κ = 0.0089).
fn seed_jc() -> ExactBeam {
    seed().with_payload_inertia(0.05).unwrap()
}

/// |G(s)| at the zero against |G| 1 % further out: the tip response must vanish there.
fn assert_tip_response_vanishes(b: &ExactBeam, s: C64) {
    let at = b.tip_position_response(s).unwrap().norm();
    let near = b.tip_position_response(s * 1.01).unwrap().norm();
    assert!(at < 1e-9 * near, "s = {s}: {at} vs {near}");
}

#[test]
fn tip_zeros_with_rotary_inertia_are_zeros_of_the_exact_response() {
    // The response is the 4×4 BVP solved at s (response.rs), not the function T.
    for b in [seed_jc(), seed().with_payload_inertia(2.0).unwrap()] {
        let pairs = b.tip_zero_pairs(8).unwrap();
        let imaginary: Vec<f64> = pairs
            .iter()
            .filter_map(|p| match p {
                TipZeroPair::Imaginary(w) => Some(*w),
                TipZeroPair::Real(_) => None,
            })
            .collect();
        assert_eq!(imaginary.len(), 1, "{pairs:?}");
        assert!(pairs.windows(2).all(|w| w[0].modulus() < w[1].modulus()));
        for p in &pairs {
            match *p {
                TipZeroPair::Real(x) => {
                    assert_tip_response_vanishes(&b, c(x, 0.0));
                    assert_tip_response_vanishes(&b, c(-x, 0.0));
                }
                TipZeroPair::Imaginary(w) => {
                    assert_tip_response_vanishes(&b, c(0.0, w));
                    assert_tip_response_vanishes(&b, c(0.0, -w));
                }
            }
        }
    }
}

#[test]
fn tip_zero_count_agrees_with_a_brute_force_winding() {
    // Winding of T on the full circle by 200 000 plain samples, sharing nothing with the
    // quarter-arc counter but the formula for T: 1 (λ = 0) + 4 per pair inside.
    for kappa in [0.0, 0.05 / (1.35 * 1.61f64.powi(3)), 0.36, 3.0] {
        let b = unit(1.0, 1.0).with_payload_inertia(kappa).unwrap();
        let pairs = b.tip_zero_pairs(7).unwrap();
        let w = b.frequency_scale().unwrap();
        let moduli: Vec<f64> = pairs.iter().map(|p| (p.modulus() / w).sqrt()).collect();
        for r in [3.0, 7.5, 12.0, 20.0] {
            let t = |th: f64| {
                let z = C64::from_polar(r, th);
                z.sin() + z.sinh() + kappa * z.powi(3) * (z.cos() - z.cosh())
            };
            let n = 200_000;
            let mut total = 0.0;
            let mut prev = t(0.0);
            for i in 1..=n {
                let cur = t(2.0 * std::f64::consts::PI * i as f64 / n as f64);
                let d = (cur / prev).arg();
                assert!(d.abs() < 1.0, "undersampled");
                total += d;
                prev = cur;
            }
            let winding = (total / (2.0 * std::f64::consts::PI)).round() as usize;
            let counted = characteristic::count_tip_zeros_inside(kappa, r).unwrap();
            let on_axes = moduli.iter().filter(|&&m| m < r).count();
            assert_eq!(winding, 1 + 4 * counted, "κ = {kappa}, r = {r}");
            assert_eq!(counted, on_axes, "κ = {kappa}, r = {r}");
        }
    }
}

#[test]
fn small_rotary_inertia_recovers_the_plain_tip_zeros() {
    // κ → 0: the real pairs tend to those of sin λ + sinh λ, and the imaginary pair goes
    // to infinity along κλ³ = p(λ) → 1, i.e. λ = κ^(−1/3) up to terms in e^(−λ).
    let plain = seed().tip_zeros(6).unwrap();
    let b = seed().with_payload_inertia(1e-9).unwrap();
    for (x, y) in b.tip_zeros(6).unwrap().iter().zip(&plain) {
        assert!(rel(*x, *y) < 1e-6, "{x} vs {y}");
    }
    let kappa = b.nondimensional().unwrap().kappa;
    let lam = b.tip_imaginary_zero_lambda().unwrap().unwrap();
    assert!(rel(lam, kappa.powf(-1.0 / 3.0)) < 1e-12, "{lam}");
    assert_eq!(seed().tip_imaginary_zero_lambda().unwrap(), None);
}

#[test]
fn tip_zeros_with_rotary_inertia_are_the_raw_determinant_roots() {
    // The 3×3 tip determinant in the classical basis (sin, sinh, cos − cosh of λξ, which
    // satisfy Y(0) = 0), rows Y(1), Y'''(1), Y''(1) − κλ⁴Y'(1), in complex arithmetic at
    // λ = μe^{iπ/4} and at the real root: no expansion shared with the code.
    let b = seed_jc();
    let kappa = b.nondimensional().unwrap().kappa;
    let det = |lam: C64| {
        let (s, co, sh, ch) = (lam.sin(), lam.cos(), lam.sinh(), lam.cosh());
        // Derivatives n = 0..3 at ξ = 1 of the three basis functions.
        let d = [
            [s, sh, co - ch],
            [lam * co, lam * ch, -lam * (s + sh)],
            [-lam * lam * s, lam * lam * sh, -lam * lam * (co + ch)],
            [-lam.powi(3) * co, lam.powi(3) * ch, lam.powi(3) * (s - sh)],
        ];
        let moment = [0, 1, 2].map(|j| d[2][j] - kappa * lam.powi(4) * d[1][j]);
        let rows = [d[0], d[3], moment];
        let m = nalgebra::Matrix3::from_fn(|i, j| rows[i][j]);
        m.determinant() / (ch * ch * (1.0 + kappa * lam.norm().powi(3)))
    };
    let rot = C64::from_polar(1.0, std::f64::consts::FRAC_PI_4);
    // The raw determinant cancels terms of size e^{2u} (the B² terms): its rounding grows
    // ~500-fold per root, so only the lowest two are checked here (all six against the
    // 40-digit determinant in tests/exact_payload_inertia.rs).
    for m in b.tip_zero_mus(2).unwrap() {
        let near = det(rot * (m * 1.001)).norm();
        assert!(det(rot * m).norm() < 1e-8 * near, "μ = {m}");
    }
    let x = b.tip_imaginary_zero_lambda().unwrap().unwrap();
    let near = det(c(x * 1.001, 0.0)).norm();
    assert!(det(c(x, 0.0)).norm() < 1e-9 * near, "λ = {x}");
}

// ------------------------------------------------------- frequency response

#[test]
fn response_low_frequency_is_rigid_body() {
    let b = seed();
    let it = b.total_inertia().unwrap();
    let s = c(0.0, 1e-4);
    let g = b.response(s).unwrap();
    let rigid = (s * s * it).inv();
    assert!((g.rotor_angle - rigid).norm() < 1e-6 * rigid.norm());
    assert!((g.tip_position - rigid * b.l).norm() < 1e-6 * rigid.norm() * b.l);
    assert!((g.tip_slope - rigid).norm() < 1e-6 * rigid.norm());
}

#[test]
fn series_and_exponential_bases_agree() {
    let nd = seed().nondimensional().unwrap();
    for (mag, arg) in [
        (0.5, 0.3),
        (1.0, -2.0),
        (2.0, 1.0),
        (0.9, std::f64::consts::PI),
    ] {
        let sigma = C64::from_polar(mag, arg);
        let a = response::solve_series(&nd, sigma).unwrap();
        let e = response::solve_exponential(&nd, sigma).unwrap();
        for (x, y) in a.iter().zip(&e) {
            assert!((x - y).norm() < 1e-12 * x.norm(), "{x} vs {y}");
        }
    }
}

#[test]
fn response_vanishes_at_colocated_zeros_and_blows_up_at_poles() {
    let b = seed();
    for z in b.colocated_zero_frequencies(8).unwrap() {
        let at = b.rotor_angle_response(c(0.0, z)).unwrap().norm();
        let near = b.rotor_angle_response(c(0.0, 1.01 * z)).unwrap().norm();
        assert!(at < 1e-9 * near, "ω={z}: {at} vs {near}");
    }
    // Colocated residues are positive: G(iω) = Σ θ_k²/(I_T(ω_k² − ω²)) jumps
    // from +∞ to −∞ across each pole; a flip within ±1e-12 relative locates the
    // pole of the exact response to that accuracy.
    for w in b.pole_frequencies(20).unwrap() {
        let below = b.rotor_angle_response(c(0.0, w * (1.0 - 1e-12))).unwrap();
        let above = b.rotor_angle_response(c(0.0, w * (1.0 + 1e-12))).unwrap();
        assert!(below.re > 0.0 && above.re < 0.0, "ω={w}: {below} {above}");
        let near = b.rotor_angle_response(c(0.0, 1.02 * w)).unwrap().norm();
        assert!(below.norm() > 1e6 * near, "ω={w}");
    }
}

#[test]
fn response_at_zero_and_bad_s_are_errors() {
    let b = seed();
    assert!(matches!(
        b.response(c(0.0, 0.0)),
        Err(ExactError::Singular { .. })
    ));
    assert!(matches!(
        b.response(c(f64::NAN, 1.0)),
        Err(ExactError::InvalidParameter { .. })
    ));
    assert!(matches!(
        b.response(c(1e200, 1.0)),
        Err(ExactError::NonFinite(_))
    ));
}

#[test]
fn response_is_finite_far_out() {
    let b = seed();
    for s in [c(0.0, 1e7), c(3e5, 2e6), c(-1e6, 1.0), c(1e-9, 1e-9)] {
        let g = b.response(s).unwrap();
        for z in [g.rotor_angle, g.tip_position, g.tip_slope] {
            assert!(z.re.is_finite() && z.im.is_finite());
        }
    }
}

#[test]
fn response_matches_modal_expansion() {
    // G(s) = Σ_k θ_k·out_k / (I_T (s² + ω_k²)), rigid mode included; 60 modes.
    let b = seed();
    let it = b.total_inertia().unwrap();
    let modes = b.modes(60).unwrap();
    for s in [
        c(0.0, 10.0),
        c(0.0, 30.0),
        c(0.0, 100.0),
        c(5.0, 20.0),
        c(0.0, 400.0),
    ] {
        let g = b.response(s).unwrap();
        let mut sum = [C64::new(0.0, 0.0); 3];
        for m in &modes {
            let d = (s * s + m.omega * m.omega) * it;
            sum[0] += m.hub_slope * m.hub_slope / d;
            sum[1] += m.hub_slope * m.tip_displacement / d;
            sum[2] += m.hub_slope * m.tip_slope / d;
        }
        assert!(
            (g.rotor_angle - sum[0]).norm() < 1e-8 * g.rotor_angle.norm(),
            "θ at {s}"
        );
        assert!(
            (g.tip_position - sum[1]).norm() < 1e-7 * g.tip_position.norm(),
            "y at {s}"
        );
        assert!(
            (g.tip_slope - sum[2]).norm() < 1e-5 * g.tip_slope.norm(),
            "y' at {s}"
        );
    }
}

// -------------------------------------------------------------------- modes

#[test]
fn seed_normalisation_constants_match_dissertation() {
    let m = seed().modes(3).unwrap();
    let printed = [1.8912, 3.1696, 2.9715];
    for (mode, p) in m[1..].iter().zip(printed) {
        assert!((mode.normalization_constant - p).abs() < 5e-5, "{mode:?}");
        assert!((mode.classical[1] + mode.classical[3]).abs() < 1e-14);
        assert!(mode.hub_slope < 0.0);
        // Hub equation: C4 = −Ir ω² θ / (2 EI β²).
        let b = seed();
        let beta = mode.lambda / b.l;
        let c4 = -b.ir * mode.omega.powi(2) * mode.hub_slope / (2.0 * b.ei * beta * beta);
        assert!(rel(c4, mode.normalization_constant) < 1e-12);
    }
}

#[test]
fn mode_boundary_values_match_shape() {
    let b = seed();
    for m in b.modes(10).unwrap() {
        let d0 = m.derivatives(0.0).unwrap();
        let d1 = m.derivatives(b.l).unwrap();
        let scale = m
            .tip_displacement
            .abs()
            .max(m.hub_slope.abs() * b.l)
            .max(m.tip_slope.abs() * b.l)
            .max(1.0);
        assert!(d0[0].abs() < 1e-13 * scale);
        assert!((d0[1] - m.hub_slope).abs() < 1e-14 * scale);
        assert!((d1[0] - m.tip_displacement).abs() < 1e-14 * scale);
        assert!((d1[1] - m.tip_slope).abs() < 1e-14 * scale);
        // Shape in the classical basis agrees at a mid point (small λ only: the
        // classical form cancels badly for large λ, which is why it is not used).
        if m.index >= 1 && m.lambda < 8.0 {
            let x = 0.37 * b.l;
            let bx = m.lambda * x / b.l;
            let cl = m.classical;
            let y = cl[0] * bx.sin() + cl[1] * bx.cos() + cl[2] * bx.sinh() + cl[3] * bx.cosh();
            assert!((y - m.displacement(x).unwrap()).abs() < 1e-12 * scale);
        }
    }
    assert!(b.modes(1).unwrap()[0].derivatives(2.0 * b.l).is_err());
}

/// Mass and stiffness matrices by composite Gauss–Legendre (independent of the
/// closed-form normalisation identity).
fn quadrature_matrices(b: &ExactBeam, modes: &[Mode]) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let gl = GaussLegendre::new(24).unwrap();
    let n = modes.len();
    let mut mass = vec![vec![0.0; n]; n];
    let mut stiff = vec![vec![0.0; n]; n];
    for i in 0..n {
        for j in 0..n {
            let (mi, mj) = (&modes[i], &modes[j]);
            let int_y = gl.integrate(
                |x| mi.displacement(x).unwrap() * mj.displacement(x).unwrap(),
                0.0,
                b.l,
                48,
            );
            let int_k = gl.integrate(
                |x| mi.derivatives(x).unwrap()[2] * mj.derivatives(x).unwrap()[2],
                0.0,
                b.l,
                48,
            );
            mass[i][j] = b.ir * mi.hub_slope * mj.hub_slope
                + b.rho * int_y
                + b.mc * mi.tip_displacement * mj.tip_displacement
                + b.jc * mi.tip_slope * mj.tip_slope;
            stiff[i][j] = b.ei * int_k;
        }
    }
    (mass, stiff)
}

fn check_orthonormal(b: &ExactBeam, k: usize) {
    let it = b.total_inertia().unwrap();
    let modes = b.modes(k).unwrap();
    let (mass, stiff) = quadrature_matrices(b, &modes);
    for i in 0..modes.len() {
        for j in 0..modes.len() {
            let w2 = modes[i].omega.powi(2);
            let (em, ek) = if i == j { (it, w2 * it) } else { (0.0, 0.0) };
            assert!(
                (mass[i][j] - em).abs() < 1e-10 * it,
                "M[{i}][{j}] = {}",
                mass[i][j]
            );
            let kscale = it * modes[i].omega.max(modes[j].omega).powi(2).max(1.0);
            assert!(
                (stiff[i][j] - ek).abs() < 1e-9 * kscale,
                "K[{i}][{j}] = {}",
                stiff[i][j]
            );
        }
    }
}

#[test]
fn seed_modes_are_orthonormal_by_quadrature() {
    check_orthonormal(&seed(), 12);
}

#[test]
fn rotary_inertia_modes_are_orthonormal_by_quadrature() {
    check_orthonormal(&seed().with_payload_inertia(0.05).unwrap(), 8);
}

#[test]
fn heavy_payload_modes_are_orthonormal_by_quadrature() {
    // λ₁ < 1 exercises the Krylov-basis modes and the quadrature normalisation.
    check_orthonormal(&unit(5.0, 50.0), 6);
}

#[test]
fn massless_hub_modes_are_orthonormal_by_quadrature() {
    check_orthonormal(&unit(0.0, 0.0), 6);
}

/// Clamped modes: orthonormal by quadrature to I_c = ρl³/3 + mc l² + J_c, with the
/// boundary conditions Y(0) = Y'(0) = 0, EI y''(l) = J_c ω² y'(l), EI y'''(l) = −mc ω² y(l)
/// (from the shape's own derivatives), on both bases (λ < 1 with the heavy payload).
fn check_clamped(b: &ExactBeam, k: usize) {
    let ic = b.rho * b.l.powi(3) / 3.0 + b.mc * b.l * b.l + b.jc;
    let modes = b.clamped_modes(k).unwrap();
    assert_eq!(modes.len(), k);
    let (mass, stiff) = quadrature_matrices(b, &modes);
    for i in 0..k {
        let m = &modes[i];
        assert_eq!(m.hub_slope, 0.0);
        assert!(m.tip_displacement > 0.0);
        let (d0, d1) = (m.derivatives(0.0).unwrap(), m.derivatives(b.l).unwrap());
        let w2 = m.omega * m.omega;
        // Each condition against the size of its own terms.
        let amp = m.tip_displacement.abs().max(m.tip_slope.abs() * b.l);
        assert!(d0[0].abs() < 1e-12 * amp, "Y(0) = {}", d0[0]);
        assert!(d0[1].abs() * b.l < 1e-10 * amp, "Y'(0) = {}", d0[1]);
        let moment = (b.ei * d1[2])
            .abs()
            .max(b.jc * w2 * d1[1].abs())
            .max(b.ei * amp / (b.l * b.l));
        assert!(
            (b.ei * d1[2] - b.jc * w2 * d1[1]).abs() < 1e-10 * moment,
            "mode {i}: EI y'' = {}, Jc w2 y' = {}",
            b.ei * d1[2],
            b.jc * w2 * d1[1]
        );
        let shear = (b.ei * d1[3])
            .abs()
            .max(b.mc * w2 * d1[0].abs())
            .max(b.ei * amp / b.l.powi(3));
        assert!((b.ei * d1[3] + b.mc * w2 * d1[0]).abs() < 1e-10 * shear);
        for j in 0..k {
            let (em, ek) = if i == j { (ic, w2 * ic) } else { (0.0, 0.0) };
            assert!(
                (mass[i][j] - em).abs() < 1e-10 * ic,
                "M[{i}][{j}] = {}",
                mass[i][j]
            );
            let kscale = ic * m.omega.max(modes[j].omega).powi(2);
            assert!((stiff[i][j] - ek).abs() < 1e-9 * kscale, "K[{i}][{j}]");
        }
    }
    // The frequencies are the colocated zeros (which do not depend on the hub).
    let z = b.colocated_zero_frequencies(k).unwrap();
    for (m, w) in modes.iter().zip(&z) {
        assert_eq!(m.omega, *w);
    }
}

#[test]
fn clamped_modes_are_orthonormal_and_satisfy_their_boundary_conditions() {
    check_clamped(&seed().with_payload_inertia(0.05).unwrap(), 8);
    check_clamped(&unit(5.0, 50.0), 4);
    assert!(unit(5.0, 50.0).clamped_modes(1).unwrap()[0].lambda < 1.0);
}

/// Without a payload the clamped modes are the textbook clamped–free shapes
/// cosh βx − cos βx − σ(sinh βx − sin βx), σ = (cosh λ + cos λ)/(sinh λ + sin λ), at
/// 1 + cos λ cosh λ = 0, up to their normalisation.
#[test]
fn clamped_modes_without_payload_are_the_textbook_shapes() {
    let b = unit(0.3, 0.0);
    let exact = [
        1.875_104_068_711_961,
        4.694_091_132_974_175,
        7.854_757_438_237_613,
    ];
    for (m, lam) in b.clamped_modes(3).unwrap().iter().zip(exact) {
        assert!(rel(m.lambda, lam) < 1e-13);
        let sigma = (lam.cosh() + lam.cos()) / (lam.sinh() + lam.sin());
        let phi = |x: f64| {
            let t: f64 = lam * x;
            t.cosh() - t.cos() - sigma * (t.sinh() - t.sin())
        };
        let ratio = m.tip_displacement / phi(1.0);
        for x in [0.1, 0.37, 0.5, 0.81] {
            let y = m.displacement(x).unwrap();
            assert!((y - ratio * phi(x)).abs() < 1e-12 * ratio.abs(), "x = {x}");
        }
    }
}

// ------------------------------------------------------------------- errors

#[test]
fn invalid_parameters_are_typed_errors() {
    assert!(matches!(
        ExactBeam::new(0.3, -1.0, 1.0, 1.0, 0.0),
        Err(ExactError::InvalidParameter { name: "rho", .. })
    ));
    assert!(ExactBeam::new(f64::NAN, 1.0, 1.0, 1.0, 0.0).is_err());
    assert!(seed().with_payload_inertia(-1.0).is_err());
    let bad = ExactBeam { l: 0.0, ..seed() };
    assert!(bad.pole_lambdas(3).is_err());
    assert!(seed().characteristic_scaled(f64::INFINITY).is_err());
    assert!(seed().pole_lambdas(0).unwrap().is_empty());
}

#[test]
fn frequency_scale_is_finite_where_ei_over_rho_l4_overflows() {
    // l = 1e-9 m, EI = 1e300 N·m²: EI/ρl⁴ = 7e335 overflows, √(EI/ρl⁴) = 8.6e167 does not.
    // Checked in logarithms: 2 ln w + ln ρ + 4 ln l − ln EI = 0.
    let b = ExactBeam::new(0.37568, 1.35, 1e-9, 1e300, 6.1).unwrap();
    let w = b.frequency_scale().unwrap();
    let residual = 2.0 * w.ln() + 1.35f64.ln() + 4.0 * 1e-9f64.ln() - 1e300f64.ln();
    assert!(residual.abs() < 1e-12, "{w:e}: {residual:e}");
    let om = b.pole_frequencies(3).unwrap();
    assert!(om.iter().all(|x| x.is_finite() && *x > 1e160), "{om:?}");
    assert!(om.windows(2).all(|p| p[0] < p[1]), "{om:?}");
    // Past the range of f64 it is an error, not ∞.
    let b = ExactBeam::new(0.37568, 1e-300, 1e-160, 1e300, 6.1);
    assert!(b.and_then(|b| b.frequency_scale()).is_err());
}

#[test]
fn tip_zeros_are_certified_over_nine_decades_of_rotary_inertia() {
    // κ from 1e-6 (the imaginary pair far above, λ ≈ 100) to 1e3 (the imaginary pair the
    // lowest): every call's argument-principle count agrees with the roots on the axes,
    // one imaginary pair among them exactly when it is low enough, in ascending order.
    for i in 0..=45 {
        let kappa = 10f64.powf(-6.0 + 0.2 * f64::from(i));
        for eta in [0.0, 1.0, 10.0] {
            let b = unit(1.0, eta).with_payload_inertia(kappa).unwrap();
            let lam = b.tip_imaginary_zero_lambda().unwrap().unwrap();
            for k in [1, 5, 30] {
                let pairs = b
                    .tip_zero_pairs(k)
                    .unwrap_or_else(|e| panic!("κ={kappa}: {e}"));
                assert_eq!(pairs.len(), k);
                assert!(pairs.windows(2).all(|w| w[0].modulus() < w[1].modulus()));
                let imaginary = pairs
                    .iter()
                    .filter(|p| matches!(p, TipZeroPair::Imaginary(_)))
                    .count();
                // Below the k-th pair's |λ| exactly when λ of the imaginary root is.
                let top = (pairs[k - 1].modulus() / b.frequency_scale().unwrap()).sqrt();
                assert_eq!(imaginary, usize::from(lam <= top), "κ={kappa} k={k}");
            }
        }
    }
}

// ---------------------------------------------------------- tip-slope zeros

#[test]
fn tip_slope_zeros_are_zeros_of_the_exact_response() {
    // The seed's ±4.0867 (issue 10's lowest non-minimum-phase tip-slope pair) and the rest.
    for b in [seed(), seed_jc(), unit(1.0, 0.0)] {
        let z = b.tip_slope_zeros(8).unwrap();
        assert!(z.windows(2).all(|w| w[0] < w[1]));
        for s in z {
            for sign in [1.0, -1.0] {
                let at = b.tip_slope_response(c(sign * s, 0.0)).unwrap().norm();
                let near = b
                    .tip_slope_response(c(sign * s * 1.01, 0.0))
                    .unwrap()
                    .norm();
                assert!(at < 1e-9 * near, "σ={s}: {at} vs {near}");
            }
        }
    }
    assert!((seed().tip_slope_zeros(1).unwrap()[0] - 4.0867).abs() < 1e-4);
}

#[test]
fn tip_slope_zeros_without_payload_are_odd_multiples_of_half_pi() {
    // η = 0: Sl = cos λ + cosh λ, on the diagonal 2 cos u cosh u: u_k = (k − ½)π exactly.
    let mus = unit(1.0, 0.0).tip_slope_zero_mus(10).unwrap();
    for (k, m) in mus.iter().enumerate() {
        let u = (k as f64 + 0.5) * std::f64::consts::PI;
        assert!(rel(*m, std::f64::consts::SQRT_2 * u) < 1e-14, "{m}");
    }
}

#[test]
fn tip_slope_count_agrees_with_a_brute_force_winding() {
    // Full circle, 200 000 plain samples: Sl has no zero at 0, so the winding is 4 per pair.
    for eta in [0.0, 1.0, 4.52, 50.0] {
        let b = unit(1.0, eta);
        let mus = b.tip_slope_zero_mus(8).unwrap();
        for r in [2.0, 6.5, 11.0, 19.0] {
            let t = |th: f64| {
                let z = C64::from_polar(r, th);
                z.cos() + z.cosh() + eta * z * (z.sinh() - z.sin())
            };
            let n = 200_000;
            let mut total = 0.0;
            let mut prev = t(0.0);
            for i in 1..=n {
                let cur = t(2.0 * std::f64::consts::PI * i as f64 / n as f64);
                let d = (cur / prev).arg();
                assert!(d.abs() < 1.0, "undersampled");
                total += d;
                prev = cur;
            }
            let winding = (total / (2.0 * std::f64::consts::PI)).round() as usize;
            let counted = characteristic::count_slope_zeros_inside(eta, r).unwrap();
            let on_diagonal = mus.iter().filter(|&&m| m < r).count();
            assert_eq!(winding, 4 * counted, "η = {eta}, r = {r}");
            assert_eq!(counted, on_diagonal, "η = {eta}, r = {r}");
        }
    }
}
