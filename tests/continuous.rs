//! The continuous discretisations (ritz, elements, assumed modes) against the exact
//! hub–beam–payload solution: Rayleigh–Ritz bounds from above, convergence, equal spans
//! giving equal frequencies, modal damping, and the seed's chapter V error reproduced.
//!
//! Run with `--nocapture` to see the convergence tables.
// The references here are computed independently of the runtime, with nalgebra's own
// decompositions (the checked wrappers of runtime::linalg are what is under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::dsl::continuous::{Continuous, beam_values, linear_continuous};
use flexdyn::dsl::sym::{Env, Expr};
use flexdyn::dsl::{Model, load_str};
use flexdyn::nalgebra::DMatrix;
use flexdyn::runtime::exact::ExactBeam;
use flexdyn::runtime::modal::{
    BeamParams, ModalOutput, assumed_modes, modal_damping, natural_frequencies,
};

const RITZ: &str = include_str!("../examples/seed_ritz.flex");
const ELEMENTS: &str = include_str!("../examples/seed_elements.flex");
const MODES: &str = include_str!("../examples/seed_modes.flex");

const IR: f64 = 0.37568;
const RHO: f64 = 1.35;
const L: f64 = 1.61;
const EI: f64 = 77.0;
const MC: f64 = 6.1;

fn model(src: &str) -> Model {
    load_str("t.flex", src)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

fn matrix(m: &Model, e: &[Vec<Expr>]) -> DMatrix<f64> {
    let p = m.param_values();
    let env = Env {
        params: &p,
        ..Env::default()
    };
    DMatrix::from_fn(e.len(), e.first().map_or(0, Vec::len), |i, j| {
        e[i][j].eval(&env)
    })
}

fn derive(src: &str) -> (Model, Continuous) {
    let m = model(src);
    let c = linear_continuous(&m).unwrap_or_else(|d| panic!("{}", d.message));
    (m, c)
}

/// Flexible natural frequencies (rad/s) of a model, ascending (the rigid mode dropped).
fn frequencies(src: &str) -> Vec<f64> {
    let (m, c) = derive(src);
    let w = natural_frequencies(
        &matrix(&m, &c.linear.mass),
        &matrix(&m, &c.linear.stiffness),
    )
    .expect("frequencies");
    assert_eq!(w[0], 0.0, "the rigid mode comes first");
    assert!(w[1] > 0.0);
    w[1..].to_vec()
}

fn exact(k: usize) -> Vec<f64> {
    ExactBeam::new(IR, RHO, L, EI, MC)
        .and_then(|b| b.pole_frequencies(k))
        .expect("exact poles")
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

fn sci(v: &[f64]) -> String {
    v.iter()
        .map(|e| format!("{e:.3e}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn ritz(d: usize) -> String {
    RITZ.replace("degree = 5", &format!("degree = {d}"))
}

/// The seed's chapter V basis: w''(l) = 0 imposed as well.
fn ritz_moment_free(d: usize) -> String {
    RITZ.replace(
        "degree = 5",
        &format!("degree = {d}, moment_free_tip = true"),
    )
}

fn elements(n: usize) -> String {
    ELEMENTS.replace("elements(8)", &format!("elements({n})"))
}

fn shapes(list: &str) -> String {
    RITZ.replace("ritz(degree = 5)", &format!("ritz(shapes = [{list}])"))
}

/// Rayleigh–Ritz: each frequency is an upper bound of the exact one (a subspace of the
/// admissible functions), falls as the subspace grows (the spaces are nested), and tends to
/// the exact value. The errors are printed for D = 2 … 12.
#[test]
fn ritz_degree_bounds_and_converges_from_above() {
    let ex = exact(6);
    let mut prev: Option<Vec<f64>> = None;
    eprintln!("ritz(degree = D): relative error of the first flexible frequencies");
    for d in 2..=12 {
        let w = frequencies(&ritz(d));
        assert_eq!(w.len(), d - 1);
        let shown = w.len().min(3);
        let errs: Vec<f64> = (0..shown).map(|k| rel(w[k], ex[k])).collect();
        eprintln!("  D = {d:2}: {}", sci(&errs));
        for (k, wk) in w.iter().enumerate().take(6) {
            assert!(
                *wk >= ex[k] * (1.0 - 1e-12),
                "D={d} mode {k}: {wk} < {}",
                ex[k]
            );
        }
        if let Some(p) = &prev {
            for (k, (a, b)) in w.iter().zip(p).enumerate() {
                assert!(*a <= b * (1.0 + 1e-12), "D={d} mode {k} rose: {a} > {b}");
            }
        }
        prev = Some(w);
    }
    let w = prev.expect("ran");
    assert!(
        rel(w[0], ex[0]) < 1e-12,
        "D=12 first mode {}",
        rel(w[0], ex[0])
    );
    assert!(rel(w[1], ex[1]) < 1e-9);
    assert!(rel(w[2], ex[2]) < 1e-6);
    // The largest degree the language allows stays well conditioned (the Jacobi basis).
    for d in [14, 16, 20, 24, 28, 30] {
        let w = frequencies(&ritz(d));
        eprintln!(
            "  D = {d:2}: {}",
            sci(&(0..6).map(|k| rel(w[k], ex[k])).collect::<Vec<_>>())
        );
    }
    let w = frequencies(&ritz(30));
    for k in 0..6 {
        assert!(
            rel(w[k], ex[k]).abs() < 1e-12,
            "D=30 mode {k}: {}",
            rel(w[k], ex[k])
        );
    }
}

/// The seed's chapter V: one quintic element with six Hermite-type parameters
/// (w, w', w'' at both ends; w(0) = 0 and w''(l) = 0 imposed), θ = q₂ = w'(0), and the
/// kinetic energy written with ẇ + xθ̇ — the rotation enters twice, once through x θ and once
/// through φ₂ q₂ (its m₂₂ = ∫ρ(φ₂ + x)² + mc l² + Ir). That reproduces the seed's poles
/// 25.18, 67.83, 157.18 rad/s to the printed digits, i.e. errors of +43.8%, +31.3%, +5.9%
/// against the exact 17.509, 51.673, 148.367 (the seed prints "38%, 20%, 6%"). With the
/// rotation counted once (θ its own coordinate, w = φ₃q₃ + φ₄q₄ + φ₅q₅, which satisfy
/// w(0) = w'(0) = w''(l) = 0), the same shapes span exactly
/// ritz(degree = 5, moment_free_tip = true): 17.510, 51.775, 150.802 rad/s, errors +3.9e-5,
/// +2.0e-3, +1.6e-2, above the exact values.
#[test]
fn seed_chapter_v_counts_the_rotation_twice() {
    // Polynomials in x as coefficient vectors (f64; degree ≤ 10, exact to rounding).
    type P = Vec<f64>;
    let mul = |a: &P, b: &P| {
        if a.is_empty() || b.is_empty() {
            return Vec::new();
        }
        let mut c = vec![0.0; a.len() + b.len() - 1];
        for (i, x) in a.iter().enumerate() {
            for (j, y) in b.iter().enumerate() {
                c[i + j] += x * y;
            }
        }
        c
    };
    let d = |a: &P| -> P {
        a.iter()
            .enumerate()
            .skip(1)
            .map(|(k, c)| k as f64 * c)
            .collect()
    };
    let int = |a: &P| -> f64 {
        a.iter()
            .enumerate()
            .map(|(k, c)| c * L.powi(k as i32 + 1) / (k as f64 + 1.0))
            .sum()
    };
    let at = |a: &P| -> f64 {
        a.iter()
            .enumerate()
            .map(|(k, c)| c * L.powi(k as i32))
            .sum()
    };
    let l = L;
    // Eq. 5.31 with eq. 5.29's misprint (16 q₄/l⁵ → 6 q₄/l⁵) corrected, and φ₅'s sign as in
    // 5.31 (5.30 prints +4x³/l²).
    let phi2 = vec![
        0.0,
        1.0,
        0.0,
        -6.0 / l.powi(2),
        8.0 / l.powi(3),
        -3.0 / l.powi(4),
    ];
    let phi3 = vec![0.0, 0.0, 0.5, -1.5 / l, 1.5 / l.powi(2), -0.5 / l.powi(3)];
    let phi4 = vec![
        0.0,
        0.0,
        0.0,
        10.0 / l.powi(3),
        -15.0 / l.powi(4),
        6.0 / l.powi(5),
    ];
    let phi5 = vec![
        0.0,
        0.0,
        0.0,
        -4.0 / l.powi(2),
        7.0 / l.powi(3),
        -3.0 / l.powi(4),
    ];
    let x = vec![0.0, 1.0];
    let mut psi2 = phi2.clone();
    psi2[1] += 1.0; // φ₂ + x: the seed's double rotation
    let build = |mass_shapes: &[&P], stiff_shapes: &[&P], rotor: usize| {
        let n = mass_shapes.len();
        let mut m = DMatrix::from_fn(n, n, |i, j| {
            RHO * int(&mul(mass_shapes[i], mass_shapes[j]))
                + MC * at(mass_shapes[i]) * at(mass_shapes[j])
        });
        m[(rotor, rotor)] += IR;
        let k = DMatrix::from_fn(n, n, |i, j| {
            EI * int(&mul(&d(&d(stiff_shapes[i])), &d(&d(stiff_shapes[j]))))
        });
        natural_frequencies(&m, &k).expect("frequencies")
    };
    // The seed's: coordinates (q₂ = θ, q₃, q₄, q₅).
    let seed = build(
        &[&psi2, &phi3, &phi4, &phi5],
        &[&phi2, &phi3, &phi4, &phi5],
        0,
    );
    // K has no zero row here (φ₂'' ≠ 0): the rigid mode is found as the zero eigenvalue.
    assert!(seed[0] < 1e-6);
    for (got, printed) in seed[1..].iter().zip([25.18, 67.83, 157.18]) {
        assert!(
            (got - printed).abs() < 0.006,
            "seed's formulation: {got} vs {printed}"
        );
    }
    // Counted once: (θ, q₃, q₄, q₅) with y = xθ + w.
    let right = build(
        &[&x, &phi3, &phi4, &phi5],
        &[&vec![0.0], &phi3, &phi4, &phi5],
        0,
    );
    let ours = frequencies(&ritz_moment_free(5));
    let ex = exact(3);
    for k in 0..3 {
        assert!(
            rel(right[k + 1], ours[k]).abs() < 1e-10,
            "{right:?} vs {ours:?}"
        );
        assert!(ours[k] > ex[k]);
    }
    eprintln!(
        "seed's formulation: {:.2?} (errors {:.1?}%), corrected: {:.2?} (errors {})",
        &seed[1..],
        seed[1..]
            .iter()
            .zip(&ex)
            .map(|(a, b)| 100.0 * rel(*a, *b))
            .collect::<Vec<_>>(),
        ours,
        sci(&ours
            .iter()
            .zip(&ex)
            .map(|(a, b)| rel(*a, *b))
            .collect::<Vec<_>>())
    );
}

/// Cubic Hermite elements with consistent mass: conforming, so frequencies are upper bounds;
/// they fall as N grows (checked for every N = 1 … 16) at the O(h⁴) rate of cubic elements
/// (error(8)/error(16) ≈ 16).
///
/// elements(16) is within 1e-5 of exact for the first two modes (8.7e-8, 2.5e-6) but not
/// the third (2.6e-5): that is the method, not the code — the classical estimate for cubic
/// Hermite elements with consistent mass, Δω/ω ≈ (βh)⁴/1440 with βh = λ₃/16 = 0.446, gives
/// 2.8e-5. 1e-5 on the third mode needs N ≥ 21.
#[test]
fn elements_bound_and_converge_from_above() {
    let ex = exact(3);
    let mut all: Vec<Vec<f64>> = Vec::new();
    eprintln!("elements(N): relative error of the first three flexible frequencies");
    for n in 1..=16 {
        let w = frequencies(&elements(n));
        assert_eq!(w.len(), 2 * n);
        let shown = w.len().min(3);
        let errs: Vec<f64> = (0..shown).map(|k| rel(w[k], ex[k])).collect();
        eprintln!("  N = {n:2}: {}", sci(&errs));
        for k in 0..shown {
            assert!(w[k] >= ex[k] * (1.0 - 1e-12), "N={n} mode {k} below exact");
            if let Some(p) = all.last()
                && k < p.len()
            {
                assert!(w[k] <= p[k] * (1.0 + 1e-12), "N={n} mode {k} rose");
            }
        }
        all.push(w);
    }
    let err = |n: usize, k: usize| rel(all[n - 1][k], ex[k]);
    for k in 0..3 {
        let ratio = err(8, k) / err(16, k);
        assert!(
            (14.0..18.0).contains(&ratio),
            "mode {k}: error ratio {ratio}"
        );
    }
    assert!(err(16, 0) < 1e-5 && err(16, 1) < 1e-5);
    assert!(err(16, 2) < 3e-5);
    let w = frequencies(&elements(21));
    assert!(rel(w[2], ex[2]) < 1e-5);
}

/// Same span, same frequencies — whatever basis or method spells it.
#[test]
fn equal_spans_give_equal_frequencies() {
    // The degree-5 space {w(0) = w'(0) = w''(l) = 0} written as user shapes.
    let a = frequencies(&ritz_moment_free(5));
    let b = frequencies(&shapes("x^3 - 3*l*x^2, x^4 - 2*l*x^3, x^5 - 5*l*x^4/3"));
    // The same span in a nearly collinear basis (every shape dominated by its x² term): the
    // matrices are exact, but their f64 values and the eigensolver lose digits to the
    // basis's condition number, so only 1e-8 here (and 2e-13 above).
    let b2 = frequencies(&shapes("x^3 - 3*l*x^2, x^4 - 6*l^2*x^2, x^5 - 10*l^3*x^2"));
    for k in 0..3 {
        assert!(rel(b2[k], a[k]).abs() < 1e-8, "{a:?} vs {b2:?}");
    }
    // [x², x³, x⁴] and another basis of the same span; ritz(degree = 4) spans it too.
    let c = frequencies(&shapes("x^2, x^3, x^4"));
    let d = frequencies(&shapes("x^2 + x^3/l, x^3 + 2*x^4/l, x^4"));
    let r4 = frequencies(&ritz(4));
    let ex = exact(3);
    for k in 0..3 {
        assert!(rel(a[k], b[k]).abs() < 1e-10, "{a:?} vs {b:?}");
        assert!(rel(c[k], d[k]).abs() < 1e-10, "{c:?} vs {d:?}");
        assert!(rel(c[k], r4[k]).abs() < 1e-10, "{c:?} vs {r4:?}");
        assert!(c[k] >= ex[k], "shapes are Ritz bounds too");
    }
    // One cubic element spans {x², x³}: the same as ritz(shapes = [x^2, x^3]).
    let e = frequencies(&elements(1));
    let f = frequencies(&shapes("x^2, x^3"));
    for k in 0..2 {
        assert!(rel(e[k], f[k]).abs() < 1e-10, "{e:?} vs {f:?}");
    }
}

/// A non-polynomial shape goes through quadrature; one that equals x² numerically (but is
/// not a polynomial symbolically) reproduces the exact integration to rounding.
#[test]
fn quadrature_shapes() {
    let with_z = |list: &str| shapes(list).replace("param cr", "param z = 0\nparam cr");
    let exact_poly = frequencies(&with_z("x^2, x^3"));
    let (_, c) = derive(&with_z("x^2*cos(z*x), x^3"));
    let q = c.quadrature.expect("quadrature");
    assert!(q.error_estimate < 1e-13, "{q:?}");
    let quad = frequencies(&with_z("x^2*cos(z*x), x^3"));
    for k in 0..2 {
        assert!(
            rel(quad[k], exact_poly[k]).abs() < 1e-12,
            "{quad:?} vs {exact_poly:?}"
        );
    }
    // 1 − cos(πx/2l): a one-term Ritz bound above the exact first frequency.
    let w = frequencies(&shapes("1 - cos(pi*x/(2*l))"));
    let ex = exact(2);
    assert!(w[0] > ex[0] && rel(w[0], ex[0]) < 0.1, "{w:?} vs {ex:?}");
    // With a polynomial added the bound improves and stays above.
    let w2 = frequencies(&shapes("1 - cos(pi*x/(2*l)), x^3 - 3*l*x^2"));
    assert!(w2[0] > ex[0] && w2[0] < w[0]);
}

fn damped_ratios(m: &DMatrix<f64>, k: &DMatrix<f64>, d: &DMatrix<f64>) -> Vec<(f64, f64)> {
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

/// With no rotor friction, the damping ratios of the poles are the `modal_damping` written
/// in the file (the last repeated), for ritz, elements and assumed modes alike.
#[test]
fn modal_damping_ratios_are_what_the_file_says() {
    let no_friction = |s: &str| {
        s.replace("viscous = cr", "viscous = 0")
            .replace(
                "modal_damping = [0.01, 0.01, 0.01]",
                "modal_damping = [0.01, 0.02, 0.05]",
            )
            .replace(
                "modal_damping = [0.01]",
                "modal_damping = [0.01, 0.02, 0.05]",
            )
    };
    for src in [no_friction(&ritz(8)), no_friction(&elements(4))] {
        let (m, c) = derive(&src);
        assert_eq!(c.modal_damping.len(), c.coords.len() - 1);
        assert_eq!(&c.modal_damping[..4], &[0.01, 0.02, 0.05, 0.05]);
        let (mm, kk, dd) = (
            matrix(&m, &c.linear.mass),
            matrix(&m, &c.linear.stiffness),
            matrix(&m, &c.linear.damping),
        );
        assert_eq!(dd.amax(), 0.0);
        let d = modal_damping(&mm, &kk, &dd, &c.modal_damping).unwrap();
        let got = damped_ratios(&mm, &kk, &d);
        let w = natural_frequencies(&mm, &kk).unwrap();
        assert_eq!(got.len(), c.modal_damping.len());
        for (k, ((wn, z), want)) in got.iter().zip(&c.modal_damping).enumerate().take(6) {
            assert!(
                (z - want).abs() < 1e-9,
                "{}: mode {k} ζ = {z}",
                c.method.label()
            );
            assert!(rel(*wn, w[k + 1]).abs() < 1e-9);
        }
    }
    // modes(3) through the file: beam_values → assumed_modes.
    let m = model(&no_friction(MODES));
    let bv = beam_values(&m).unwrap();
    let am = assumed_modes(
        &BeamParams {
            ir: bv.ir,
            cr: bv.cr,
            rho: bv.rho,
            l: bv.length,
            ei: bv.ei,
            mc: bv.mc,
            jc: bv.jc,
            gear: bv.gear,
        },
        3,
    )
    .unwrap();
    let d = modal_damping(&am.mass, &am.stiffness, &am.damping, &bv.modal_damping).unwrap();
    let got = damped_ratios(&am.mass, &am.stiffness, &d);
    for ((_, z), want) in got.iter().zip([0.01, 0.02, 0.05]) {
        assert!((z - want).abs() < 1e-9);
    }
}

/// The output rows measure the same things in both coordinate systems: on the rigid
/// rotation (θ = 1 for elements, η₀ = 1 for assumed modes) the rotor angle is 1, the tip
/// position l and the tip slope 1.
#[test]
fn output_rows_agree_on_the_rigid_mode() {
    let (m, c) = derive(&elements(4));
    let cq = matrix(&m, &c.linear.cq);
    // Rigid rotation θ = 1, w = 0: rotor 1, tip position l, tip slope 1.
    assert_eq!(cq.column(0).as_slice(), &[1.0, L, 1.0]);
    let bv = beam_values(&model(MODES)).unwrap();
    let am = assumed_modes(
        &BeamParams {
            ir: bv.ir,
            cr: bv.cr,
            rho: bv.rho,
            l: bv.length,
            ei: bv.ei,
            mc: bv.mc,
            jc: bv.jc,
            gear: bv.gear,
        },
        3,
    )
    .unwrap();
    let outs: Vec<(ModalOutput, bool)> = bv
        .outputs
        .iter()
        .map(|(s, r)| {
            use flexdyn::dsl::continuous::BeamSignal as S;
            let o = match s {
                S::RotorAngle => ModalOutput::RotorAngle,
                S::TipPosition => ModalOutput::TipPosition,
                S::TipSlope => ModalOutput::TipSlope,
            };
            (o, *r)
        })
        .collect();
    let (acq, _) = am.output_matrices(&outs);
    assert!((acq[(0, 0)] - 1.0).abs() < 1e-15);
    assert!((acq[(1, 0)] - L).abs() < 1e-15);
    assert!((acq[(2, 0)] - 1.0).abs() < 1e-15);
}

/// With payload rotary inertia Jc the exact tip moment is EI y''(l) = −Jc ÿ'(l) ≠ 0.
/// Elements and `ritz(degree = D)` (free w''(l)) converge to the exact poles with Jc at their
/// usual rates; `ritz(degree = D, moment_free_tip = true)` imposes w''(l) = 0, which the exact
/// modes now violate: it stays an upper bound and still converges (a point condition on w''
/// does not close the energy space), but only algebraically — 4e-3 at D = 12, 1.4e-3 at
/// D = 20 on the first mode, against 1e-15 for the free basis. (tests/ritz_payload_inertia.rs
/// checks the free basis against external references at a smaller Jc.)
#[test]
fn payload_inertia_elements_and_ritz_converge_moment_free_tip_is_slow() {
    let jc = 0.5;
    let with_jc = |s: &str| {
        s.replace(
            "payload load { mass = mc }",
            &format!("payload load {{ mass = mc; inertia = {jc} }}"),
        )
    };
    let ex = ExactBeam::new(IR, RHO, L, EI, MC)
        .and_then(|b| b.with_payload_inertia(jc))
        .and_then(|b| b.pole_frequencies(3))
        .expect("exact poles");
    let e = frequencies(&with_jc(&elements(24)));
    for k in 0..3 {
        assert!(
            e[k] >= ex[k] && rel(e[k], ex[k]) < 2e-5,
            "mode {k}: {} vs {}",
            e[k],
            ex[k]
        );
    }
    let free = frequencies(&with_jc(&ritz(12)));
    let r12 = frequencies(&with_jc(&ritz_moment_free(12)));
    let r20 = frequencies(&with_jc(&ritz_moment_free(20)));
    eprintln!(
        "Jc = {jc}: elements(24) {}, ritz(12) {}, moment-free ritz(12) {}, ritz(20) {}",
        sci(&(0..3).map(|k| rel(e[k], ex[k])).collect::<Vec<_>>()),
        sci(&(0..3).map(|k| rel(free[k], ex[k])).collect::<Vec<_>>()),
        sci(&(0..3).map(|k| rel(r12[k], ex[k])).collect::<Vec<_>>()),
        sci(&(0..3).map(|k| rel(r20[k], ex[k])).collect::<Vec<_>>()),
    );
    for k in 0..3 {
        assert!(free[k] >= ex[k] * (1.0 - 1e-12) && rel(free[k], ex[k]) < 1e-9);
        assert!(r20[k] >= ex[k] && r20[k] < r12[k]);
    }
    assert!(
        rel(r20[0], ex[0]) > 1e-4,
        "the constraint slows ritz(degree, moment_free_tip) down"
    );
}
