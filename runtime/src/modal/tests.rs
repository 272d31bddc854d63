//! Checks of the modal tools against computations that share no code with them: the
//! Lagrangian matrices integrated from the mode shapes by quadrature, the exact poles and
//! frequency response, and the damping ratios of the state matrix's eigenvalues.

use super::*;
use crate::exact::{C64, GaussLegendre};
use nalgebra::DVector;

const IR: f64 = 0.37568;
const RHO: f64 = 1.35;
const L: f64 = 1.61;
const EI: f64 = 77.0;
const MC: f64 = 6.1;

fn seed(cr: f64) -> BeamParams {
    BeamParams {
        ir: IR,
        cr,
        rho: RHO,
        l: L,
        ei: EI,
        mc: MC,
        jc: 0.0,
        gear: 1.0,
    }
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// Poles of M q̈ + D q̇ + K q = 0 from A = [[0, I], [−M⁻¹K, −M⁻¹D]]: (|λ|, −Re λ/|λ|) of the
/// pairs with Im λ > 0, by increasing |λ|.
pub(crate) fn damped_modes(
    m: &DMatrix<f64>,
    k: &DMatrix<f64>,
    d: &DMatrix<f64>,
) -> Vec<(f64, f64)> {
    let n = m.nrows();
    let minv = m.clone().try_inverse().expect("invertible M");
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, n), (n, n))
        .copy_from(&DMatrix::identity(n, n));
    a.view_mut((n, 0), (n, n)).copy_from(&(-&minv * k));
    a.view_mut((n, n), (n, n)).copy_from(&(-&minv * d));
    let mut out: Vec<(f64, f64)> = a
        .complex_eigenvalues()
        .iter()
        .filter(|z| z.im > 1e-6)
        .map(|z| (z.norm(), -z.re / z.norm()))
        .collect();
    out.sort_by(|x, y| x.0.total_cmp(&y.0));
    out
}

/// The hub–beam–payload free frequencies from the 4×4 boundary-condition determinant,
/// written out here and sharing no code with `exact` (which built the assumed modes):
/// y = A cos βx + B sin βx + C e^{−βx} + D e^{β(x−l)} (every entry O(1) at large βl), rows
/// y(0) = 0, Ir ω² y'(0) + EI y''(0) = 0, EI y''(l) − Jc ω² y'(l) = 0,
/// EI y'''(l) + mc ω² y(l) = 0, each divided by EI βᵏ and by its largest coefficient;
/// ω² = EI β⁴/ρ. Roots by a sign-change scan in λ = βl from 0.3 (above the rigid root at 0)
/// with step π/40 — far below the spacing ≈ π of the roots — and bisection to rounding.
fn determinant_frequencies(p: &BeamParams, n: usize) -> Vec<f64> {
    let det = |lambda: f64| {
        let b = lambda / p.l;
        let e = (-lambda).exp();
        let (s, c) = lambda.sin_cos();
        let hub = p.ir * b.powi(3) / p.rho;
        let rot = p.jc * b.powi(3) / p.rho;
        let mass = p.mc * b / p.rho;
        #[rustfmt::skip]
        let m = nalgebra::Matrix4::new(
            1.0, 0.0, 1.0, e,
            -1.0 / (1.0 + hub), hub / (1.0 + hub), (1.0 - hub) / (1.0 + hub), e,
            (-c + rot * s) / (1.0 + rot), (-s - rot * c) / (1.0 + rot), e, (1.0 - rot) / (1.0 + rot),
            (s + mass * c) / (1.0 + mass), (-c + mass * s) / (1.0 + mass),
            e * (mass - 1.0) / (1.0 + mass), 1.0,
        );
        m.determinant()
    };
    let step = std::f64::consts::PI / 40.0;
    let mut out = Vec::new();
    let (mut a, mut fa) = (0.3, det(0.3));
    while out.len() < n {
        let b = a + step;
        let fb = det(b);
        if fa * fb <= 0.0 {
            let (mut lo, mut hi, mut flo) = (a, b, fa);
            while hi - lo > 4.0 * f64::EPSILON * hi {
                let mid = 0.5 * (lo + hi);
                let fm = det(mid);
                if fm * flo > 0.0 {
                    (lo, flo) = (mid, fm);
                } else {
                    hi = mid;
                }
            }
            let beta = 0.5 * (lo + hi) / p.l;
            out.push(beta * beta * (p.ei / p.rho).sqrt());
        }
        (a, fa) = (b, fb);
    }
    out
}

#[test]
fn assumed_mode_frequencies_are_the_determinant_roots() {
    let with_jc = BeamParams {
        jc: 0.05,
        ..seed(2.56)
    };
    for params in [seed(2.56), with_jc] {
        let reference = determinant_frequencies(&params, 20);
        for n in [1, 2, 3, 5, 10, 20] {
            let am = assumed_modes(&params, n).unwrap();
            let w = natural_frequencies(&am.mass, &am.stiffness).unwrap();
            assert_eq!(w.len(), n + 1);
            assert_eq!(w[0], 0.0, "the rigid mode");
            for (k, (a, b)) in w[1..].iter().zip(&reference).enumerate() {
                assert!(
                    rel(*a, *b) < 1e-9,
                    "jc={} N={n} mode {}: {a} vs {b}",
                    params.jc,
                    k + 1
                );
            }
        }
    }
    // The determinant itself, against the mpmath roots of tests/reference (40 digits, the
    // cosh/sinh form): the seed's arm with Jc = 0.05 kg·m².
    let with_jc = determinant_frequencies(
        &BeamParams {
            jc: 0.05,
            ..seed(0.0)
        },
        4,
    );
    for (a, b) in with_jc.iter().zip([
        17.114_939_473_716_5,
        44.286_037_297_714,
        97.238_168_362_213_8,
        194.692_683_627_913,
    ]) {
        assert!(rel(*a, b) < 1e-12, "{a} vs mpmath {b}");
    }
    // The seed's chapter IV values (its bisection limits them to ~2e-6, reference-values.md).
    let am = assumed_modes(&seed(0.0), 3).unwrap();
    let w = natural_frequencies(&am.mass, &am.stiffness).unwrap();
    for (a, b) in w[1..].iter().zip([17.50942188, 51.67329338, 148.36715]) {
        assert!(rel(*a, b) < 3e-6, "{a} vs seed {b}");
    }
}

/// The modal matrices equal the Lagrangian's, integrated from the shapes by quadrature:
/// M_jk = Ir θⱼθₖ + ∫ρ yⱼyₖ + mc yⱼ(l)yₖ(l), K_jk = ∫EI yⱼ''yₖ'', D = cr θⱼθₖ.
#[test]
fn modal_matrices_are_the_lagrangian_of_the_shapes() {
    let am = assumed_modes(&seed(2.56), 6).unwrap();
    let k = am.modes.len();
    let gl = GaussLegendre::new(60).unwrap();
    let it = am.total_inertia;
    let w2max = am.stiffness.max();
    for i in 0..k {
        for j in 0..k {
            let (a, b) = (&am.modes[i], &am.modes[j]);
            let rho_int = gl.integrate(
                |x| a.displacement(x).unwrap() * b.displacement(x).unwrap(),
                0.0,
                L,
                8,
            );
            let m = IR * a.hub_slope * b.hub_slope
                + RHO * rho_int
                + MC * a.tip_displacement * b.tip_displacement;
            let kk = EI
                * gl.integrate(
                    |x| a.derivatives(x).unwrap()[2] * b.derivatives(x).unwrap()[2],
                    0.0,
                    L,
                    8,
                );
            assert!((m - am.mass[(i, j)]).abs() < 1e-9 * it, "M[{i}][{j}] {m}");
            assert!(
                (kk - am.stiffness[(i, j)]).abs() < 1e-9 * w2max,
                "K[{i}][{j}] {kk}"
            );
            assert!((2.56 * a.hub_slope * b.hub_slope - am.damping[(i, j)]).abs() < 1e-12);
        }
        assert_eq!(am.input[(i, 0)], am.modes[i].hub_slope);
        let d = am.modes[i].derivatives(L).unwrap();
        assert!((d[0] - am.tip_position[(0, i)]).abs() < 1e-12);
        assert!((d[1] - am.tip_slope[(0, i)]).abs() < 1e-12);
    }
}

/// Σₖ cₖ bₖ/(I_T(s² + ωₖ²)) converges to the exact transfer functions (no damping).
#[test]
fn modal_transfer_functions_converge_to_the_exact_ones() {
    let beam = ExactBeam::new(IR, RHO, L, EI, MC).unwrap();
    let am = assumed_modes(&seed(0.0), 20).unwrap();
    for w in [3.0, 30.0, 100.0] {
        let s = C64::new(0.0, w);
        let exact = beam.response(s).unwrap();
        let modal = |row: &DMatrix<f64>| -> C64 {
            (0..am.modes.len())
                .map(|k| {
                    let w2 = am.stiffness[(k, k)] / am.mass[(k, k)];
                    C64::new(row[(0, k)] * am.input[(k, 0)] / am.mass[(k, k)], 0.0) / (s * s + w2)
                })
                .sum()
        };
        for (got, want, tol) in [
            (modal(&am.rotor_angle), exact.rotor_angle, 1e-5),
            (modal(&am.tip_position), exact.tip_position, 1e-6),
            (modal(&am.tip_slope), exact.tip_slope, 1e-4),
        ] {
            assert!(
                (got - want).norm() < tol * want.norm(),
                "ω={w}: {got} vs {want}"
            );
        }
    }
}

#[test]
fn modal_damping_gives_the_requested_ratios() {
    let am = assumed_modes(&seed(0.0), 6).unwrap();
    let zeta = [0.01, 0.03, 0.05];
    let d = modal_damping(&am.mass, &am.stiffness, &am.damping, &zeta).unwrap();
    let modes = damped_modes(&am.mass, &am.stiffness, &d);
    assert_eq!(modes.len(), 6);
    let w = natural_frequencies(&am.mass, &am.stiffness).unwrap();
    for (k, (wn, z)) in modes.iter().enumerate() {
        let want = zeta[k.min(2)]; // the last ratio repeats
        assert!(
            (z - want).abs() < 1e-9,
            "mode {}: ζ = {z}, want {want}",
            k + 1
        );
        assert!(rel(*wn, w[k + 1]) < 1e-9);
    }
    // The rigid mode stays undamped: the η₀ row and column of D are untouched.
    assert!(d.row(0).iter().all(|v| *v == 0.0));
}

/// A coupled system (rigid coordinate coupled by mass to the elastic ones), as ritz and
/// elements produce: the ratios still come out exactly.
#[test]
fn modal_damping_on_a_coupled_system() {
    let m = DMatrix::from_row_slice(
        4,
        4,
        &[
            9.0, 1.0, 0.5, 0.2, 1.0, 2.0, 0.3, 0.1, 0.5, 0.3, 1.5, 0.4, 0.2, 0.1, 0.4, 1.0,
        ],
    );
    let mut k = DMatrix::zeros(4, 4);
    k.view_mut((1, 1), (3, 3))
        .copy_from(&DMatrix::from_row_slice(
            3,
            3,
            &[300.0, -100.0, 0.0, -100.0, 200.0, -50.0, 0.0, -50.0, 5000.0],
        ));
    let zeta = [0.02, 0.07, 0.001];
    let d = modal_damping(&m, &k, &DMatrix::zeros(4, 4), &zeta).unwrap();
    let got = damped_modes(&m, &k, &d);
    assert_eq!(got.len(), 3);
    for (g, z) in got.iter().zip(zeta) {
        assert!((g.1 - z).abs() < 1e-9, "{got:?}");
    }
    // Added damping is symmetric and does not touch the rigid-body motion.
    assert!((&d - d.transpose()).amax() < 1e-12);
    let rigid = DVector::from_vec(vec![1.0, 0.0, 0.0, 0.0]);
    assert!((&d * rigid).amax() < 1e-12);
}

#[test]
fn typed_errors() {
    let m = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
    let k = DMatrix::identity(2, 2);
    assert_eq!(
        natural_frequencies(&m, &k),
        Err(ModalError::MassNotPositiveDefinite)
    );
    let z = DMatrix::zeros(2, 2);
    assert!(matches!(
        modal_damping(&DMatrix::identity(3, 3), &k, &z, &[0.1]),
        Err(ModalError::Dimension(_))
    ));
    assert_eq!(
        modal_damping(&k, &k, &z, &[-0.1]),
        Err(ModalError::InvalidRatio(-0.1))
    );
    let neg = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    assert!(matches!(
        natural_frequencies(&k, &neg),
        Err(ModalError::StiffnessIndefinite(_))
    ));
    let nan = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, f64::NAN, 1.0]);
    assert_eq!(
        natural_frequencies(&nan, &k),
        Err(ModalError::NonFinite("mass"))
    );
    assert!(
        assumed_modes(
            &BeamParams {
                ei: -1.0,
                ..seed(0.0)
            },
            2
        )
        .is_err()
    );
}

/// The seed arm by lumped(joints = 3) (motor angle and three part angles, absolute, SI):
/// the M the pipeline assembles for examples/seed_arm.flex (seven digits) and K = k·(path
/// Laplacian), k = EI/(l/3) = 143.4783 N·m/rad; plus `ks` to ground on the motor angle.
fn seed_lumped(ks: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = DMatrix::from_row_slice(
        4,
        4,
        &[
            0.7025169, 0.9227408, 0.8237069, 0.2525614, //
            0.9227408, 2.693947, 2.471121, 0.7576842, //
            0.8237069, 2.471121, 2.396845, 0.7576842, //
            0.2525614, 0.7576842, 0.7576842, 0.2498105,
        ],
    );
    let k = 143.4783;
    let mut kk = DMatrix::from_row_slice(
        4,
        4,
        &[
            k,
            -k,
            0.0,
            0.0, //
            -k,
            2.0 * k,
            -k,
            0.0, //
            0.0,
            -k,
            2.0 * k,
            -k, //
            0.0,
            0.0,
            -k,
            k,
        ],
    );
    kk[(0, 0)] += ks;
    (m, kk)
}

/// The same arm in grams and millimetres, its part angles replaced by the arc lengths
/// sᵢ = rᵢθᵢ (mm) of the part tips: q = T⁻¹q′, M′ = 1e9·T⁻¹MT⁻¹, K′ = 1e9·T⁻¹KT⁻¹ with
/// T = diag(1, 537, 1073, 1610) (energy in g·mm²/s² = 1e-9 J). Its entries span 1e5…1e11.
fn in_mm_and_g(a: &DMatrix<f64>) -> DMatrix<f64> {
    let t = [1.0, 537.0, 1073.0, 1610.0];
    DMatrix::from_fn(4, 4, |i, j| 1e9 * a[(i, j)] / (t[i] * t[j]))
}

fn second_order(m: &DMatrix<f64>, k: &DMatrix<f64>) -> crate::linear::SecondOrder {
    let mut b = DMatrix::zeros(4, 1);
    b[(0, 0)] = 1.0;
    crate::linear::SecondOrder::new(
        m.clone(),
        DMatrix::zeros(4, 4),
        k.clone(),
        b.clone(),
        b.transpose(),
        DMatrix::zeros(1, 4),
    )
    .unwrap()
}

#[test]
fn the_rigid_mode_rule_does_not_depend_on_units() {
    // Free rotor: one rigid mode, along (1, 1, 1, 1), in SI and in mm/g/arc lengths; the
    // flexible frequencies are invariant under the change of units and coordinates (to the
    // conditioning of the transformed pencil, 1e-12 relative).
    let (m, k) = seed_lumped(0.0);
    let (m2, k2) = (in_mm_and_g(&m), in_mm_and_g(&k));
    for kk in [&k, &k2] {
        assert_eq!(rigid_modes(kk).unwrap().count(), 1);
    }
    let w = natural_frequencies(&m, &k).unwrap();
    let w2 = natural_frequencies(&m2, &k2).unwrap();
    assert_eq!((w[0], w2[0]), (0.0, 0.0));
    for i in 1..4 {
        assert!(w[i] > 1.0 && rel(w2[i], w[i]) < 1e-12, "{w:?} vs {w2:?}");
    }
    for (mm, kk) in [(&m, &k), (&m2, &k2)] {
        let modal = crate::linear::modal_analysis(&second_order(mm, kk)).unwrap();
        assert_eq!(modal.rigid_modes, 1);
        assert!(rel(modal.frequencies[1], w[1]) < 1e-12);
    }

    // A shoulder spring ks = 1e-10·k to ground: no rigid mode, in either units, and the slow
    // mode is the rotor swinging on it as a rigid body, ω₀² = ks/(1ᵀM1) to O(ks/k) = 1e-10
    // (K[0][0] = k + ks holds ks to 1e-6). ω₀²/ω_max² = 2e-14: the former (K, M) rule,
    // ω² ≤ 1e-12·max ω², took this mode for a rigid one and gave it no modal damping.
    let ks = 1e-10 * 143.4783;
    let (m, k) = seed_lumped(ks);
    let (m2, k2) = (in_mm_and_g(&m), in_mm_and_g(&k));
    let ones = DVector::from_element(4, 1.0);
    let slow = (ks / ones.dot(&(&m * &ones))).sqrt();
    for (mm, kk) in [(&m, &k), (&m2, &k2)] {
        assert_eq!(rigid_modes(kk).unwrap().count(), 0);
        let w = natural_frequencies(mm, kk).unwrap();
        assert!(rel(w[0], slow) < 1e-5, "{} vs {slow}", w[0]);
        let modal = crate::linear::modal_analysis(&second_order(mm, kk)).unwrap();
        assert_eq!(modal.rigid_modes, 0);
        assert!(
            rel(modal.frequencies[0], slow) < 1e-5,
            "{} vs {slow}",
            modal.frequencies[0]
        );
        // Modal damping reaches the slow mode too (it is flexible): ζ = 0.01 on every mode.
        // (Poles by the structured linear path: the companion form's ε·ω_max² error is 1e-3
        // of this slow pole's real part.)
        let d = modal_damping(mm, kk, &DMatrix::zeros(4, 4), &[0.01]).unwrap();
        let mut sys = second_order(mm, kk);
        sys = crate::linear::SecondOrder::new(
            sys.m().clone(),
            d,
            sys.k().clone(),
            sys.b().clone(),
            sys.cq().clone(),
            sys.cv().clone(),
        )
        .unwrap();
        let an = crate::linear::Analysis::new(sys).unwrap();
        let modes = crate::linear::modes_from_poles(an.poles());
        assert_eq!(modes.len(), 4);
        // ζ to 1e-5 relative on the slow mode (what K resolves of ks), 1e-9 on the others.
        for (i, mode) in modes.iter().enumerate() {
            let zeta = mode.damping_ratio.unwrap();
            let tol = if i == 0 { 1e-7 } else { 1e-11 };
            assert!((zeta - 0.01).abs() < tol, "{modes:?}");
        }
        assert!(rel(modes[0].natural_frequency, slow) < 1e-5);
    }
}
