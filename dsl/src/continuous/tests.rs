//! Continuous-link assembly against independent data: the textbook Hermite element
//! matrices, integrals worked by hand, and a manual assembly of two elements. Convergence to
//! the exact solution is tested in the workspace's `tests/continuous.rs` (it needs the
//! runtime).

use super::*;
use crate::sym::Env;

const RITZ: &str = include_str!("../../../examples/seed_ritz.flex");
const ELEMENTS: &str = include_str!("../../../examples/seed_elements.flex");

fn model(src: &str) -> Model {
    crate::load_str("t.flex", src)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

fn num(m: &Model, e: &[Vec<Expr>]) -> Vec<Vec<f64>> {
    let p = m.param_values();
    let env = Env {
        params: &p,
        ..Env::default()
    };
    e.iter()
        .map(|r| r.iter().map(|x| x.eval(&env)).collect())
        .collect()
}

fn close(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(b) {
        assert_eq!(ra.len(), rb.len());
        for (x, y) in ra.iter().zip(rb) {
            assert!(
                (x - y).abs() <= tol * (1.0 + y.abs()),
                "{x} vs {y}\n{a:?}\n{b:?}"
            );
        }
    }
}

fn err(src: &str) -> Diagnostic {
    match linear_continuous(&model(src)) {
        Ok(_) => panic!("expected an error"),
        Err(d) => d,
    }
}

// The seed's values.
const L: f64 = 1.61;
const RHO: f64 = 1.35;
const EI: f64 = 77.0;
const IR: f64 = 0.37568;
const MC: f64 = 6.1;
const CR: f64 = 2.56;

#[test]
fn hermite_element_is_the_textbook_one() {
    let (rho, ei, h) = (Expr::param(0), Expr::param(1), Expr::param(2));
    let (m, k) = element_matrices(&rho, &ei, &h);
    // Przemieniecki / any FE text: consistent mass and bending stiffness, (w1, s1, w2, s2).
    let r = |n: i64, p: i64| Expr::integer(n) * h.powi(p);
    let mass = [
        [r(156, 0), r(22, 1), r(54, 0), r(-13, 1)],
        [r(22, 1), r(4, 2), r(13, 1), r(-3, 2)],
        [r(54, 0), r(13, 1), r(156, 0), r(-22, 1)],
        [r(-13, 1), r(-3, 2), r(-22, 1), r(4, 2)],
    ];
    let stiff = [
        [r(12, 0), r(6, 1), r(-12, 0), r(6, 1)],
        [r(6, 1), r(4, 2), r(-6, 1), r(2, 2)],
        [r(-12, 0), r(-6, 1), r(12, 0), r(-6, 1)],
        [r(6, 1), r(2, 2), r(-6, 1), r(4, 2)],
    ];
    for a in 0..4 {
        for b in 0..4 {
            let want_m = &rho * &h * Expr::rational(1, 420) * &mass[a][b];
            let want_k = &ei / h.powi(3) * &stiff[a][b];
            assert_eq!(m[a][b], want_m, "mass[{a}][{b}]");
            assert_eq!(k[a][b], want_k, "stiffness[{a}][{b}]");
        }
    }
}

/// elements(2), assembled by hand from the textbook matrices and the first moments
/// ∫ρxφ dx of the Hermite functions on each element.
#[test]
fn two_elements_assemble_like_the_hand_assembly() {
    let m = model(&ELEMENTS.replace("elements(8)", "elements(2)"));
    let c = linear_continuous(&m).unwrap();
    assert_eq!(
        c.coords,
        [
            "motor.angle",
            "blade.w1",
            "blade.s1",
            "blade.w2",
            "blade.s2"
        ]
    );
    let h = L / 2.0;
    let me = |a: usize, b: usize| {
        let t = [
            [156.0, 22.0 * h, 54.0, -13.0 * h],
            [22.0 * h, 4.0 * h * h, 13.0 * h, -3.0 * h * h],
            [54.0, 13.0 * h, 156.0, -22.0 * h],
            [-13.0 * h, -3.0 * h * h, -22.0 * h, 4.0 * h * h],
        ];
        RHO * h / 420.0 * t[a][b]
    };
    let ke = |a: usize, b: usize| {
        let t = [
            [12.0, 6.0 * h, -12.0, 6.0 * h],
            [6.0 * h, 4.0 * h * h, -6.0 * h, 2.0 * h * h],
            [-12.0, -6.0 * h, 12.0, -6.0 * h],
            [6.0 * h, 2.0 * h * h, -6.0 * h, 4.0 * h * h],
        ];
        EI / (h * h * h) * t[a][b]
    };
    // ∫₀ʰ (x₀ + s) Nₐ(s) ds with N = (H₁, hH₂, H₃, hH₄): x₀(h/2, h²/12, h/2, −h²/12)
    // + (3h²/20, h³/30, 7h²/20, −h³/20).
    let first = |x0: f64| {
        [
            x0 * h / 2.0 + 3.0 * h * h / 20.0,
            x0 * h * h / 12.0 + h * h * h / 30.0,
            x0 * h / 2.0 + 7.0 * h * h / 20.0,
            -x0 * h * h / 12.0 - h * h * h / 20.0,
        ]
    };
    let mut mm = vec![vec![0.0; 5]; 5];
    let mut kk = vec![vec![0.0; 5]; 5];
    // Element 1: local (w0, s0, w1, s1), node 0 clamped → local 2, 3 = global 1, 2.
    // Element 2: local (w1, s1, w2, s2) = global 1, 2, 3, 4.
    let maps: [[Option<usize>; 4]; 2] = [
        [None, None, Some(1), Some(2)],
        [Some(1), Some(2), Some(3), Some(4)],
    ];
    for (e, map) in maps.iter().enumerate() {
        let fm = first(e as f64 * h);
        for a in 0..4 {
            let Some(ga) = map[a] else { continue };
            mm[0][ga] += RHO * fm[a];
            mm[ga][0] += RHO * fm[a];
            for (b, gb) in map.iter().enumerate() {
                let Some(gb) = *gb else { continue };
                mm[ga][gb] += me(a, b);
                kk[ga][gb] += ke(a, b);
            }
        }
    }
    mm[0][0] = IR + RHO * L.powi(3) / 3.0 + MC * L * L;
    mm[0][3] += MC * L;
    mm[3][0] += MC * L;
    mm[3][3] += MC;
    close(&num(&m, &c.linear.mass), &mm, 1e-13);
    close(&num(&m, &c.linear.stiffness), &kk, 1e-13);
    let mut d = vec![vec![0.0; 5]; 5];
    d[0][0] = CR;
    close(&num(&m, &c.linear.damping), &d, 1e-15);
    close(
        &num(&m, &c.linear.input),
        &[vec![1.0], vec![0.0], vec![0.0], vec![0.0], vec![0.0]],
        0.0,
    );
    // rotor, tip position, tip slope.
    close(
        &num(&m, &c.linear.cq),
        &[
            vec![1.0, 0.0, 0.0, 0.0, 0.0],
            vec![L, 0.0, 0.0, 1.0, 0.0],
            vec![1.0, 0.0, 0.0, 0.0, 1.0],
        ],
        1e-15,
    );
    assert_eq!(c.modal_damping, [0.01; 4]);
}

/// ritz(degree = 2) has the single shape φ = ξ²/2 (φ'' = 1); by hand: ∫ξφ = 1/8,
/// ∫φ² = 1/20, ∫φ''² = 1, φ(1) = 1/2, φ'(1) = 1 — and the payload's Jc enters through φ'(1).
#[test]
fn quadratic_ritz_by_hand() {
    let src = RITZ.replace("degree = 5", "degree = 2").replace(
        "payload load { mass = mc }",
        "payload load { mass = mc; inertia = 0.2 }",
    );
    let m = model(&src);
    let c = linear_continuous(&m).unwrap();
    assert_eq!(c.coords, ["motor.angle", "blade.q1"]);
    let jc = 0.2;
    let it = IR + RHO * L.powi(3) / 3.0 + MC * L * L + jc;
    let m01 = RHO * L * L / 8.0 + MC * L / 2.0 + jc / L;
    let m11 = RHO * L / 20.0 + MC / 4.0 + jc / (L * L);
    close(
        &num(&m, &c.linear.mass),
        &[vec![it, m01], vec![m01, m11]],
        1e-14,
    );
    close(
        &num(&m, &c.linear.stiffness),
        &[vec![0.0, 0.0], vec![0.0, EI / L.powi(3)]],
        1e-14,
    );
    close(
        &num(&m, &c.linear.cq),
        &[vec![1.0, 0.0], vec![L, 0.5], vec![1.0, 1.0 / L]],
        1e-15,
    );
}

/// ritz(degree = 3, moment_free_tip = true) has the single shape φ = ξ²/2 − ξ³/6
/// (φ'' = 1 − ξ); by hand: ∫ξφ = 11/120, ∫φ² = 11/420, ∫φ''² = 1/3, φ(1) = 1/3, φ'(1) = 1/2.
#[test]
fn cubic_moment_free_ritz_by_hand() {
    let m = model(&RITZ.replace("degree = 5", "degree = 3, moment_free_tip = true"));
    let c = linear_continuous(&m).unwrap();
    assert_eq!(c.coords, ["motor.angle", "blade.q1"]);
    let it = IR + RHO * L.powi(3) / 3.0 + MC * L * L;
    let m01 = RHO * L * L * 11.0 / 120.0 + MC * L / 3.0;
    let m11 = RHO * L * 11.0 / 420.0 + MC / 9.0;
    close(
        &num(&m, &c.linear.mass),
        &[vec![it, m01], vec![m01, m11]],
        1e-14,
    );
    close(
        &num(&m, &c.linear.stiffness),
        &[vec![0.0, 0.0], vec![0.0, EI / (3.0 * L.powi(3))]],
        1e-14,
    );
    close(
        &num(&m, &c.linear.cq),
        &[
            vec![1.0, 0.0],
            vec![L, 1.0 / 3.0],
            vec![1.0, 1.0 / (2.0 * L)],
        ],
        1e-15,
    );
}

/// The entries are exact expressions: rational × ρ lᵏ, EI/lᵏ — no decimals from quadrature.
#[test]
fn ritz_entries_are_exact_in_the_parameters() {
    let m = model(RITZ);
    let c = linear_continuous(&m).unwrap();
    let (l, ei) = (Expr::param(0), Expr::param(4));
    // The Legendre basis makes K diagonal: EI/l³ · 1/(2n+1); the moment-free Jacobi
    // basis EI/l³ · 1/(2n+3).
    let mft = model(&RITZ.replace("degree = 5", "degree = 5, moment_free_tip = true"));
    let c_mft = linear_continuous(&mft).unwrap();
    for (c, shift, shapes) in [(&c, 1, 4), (&c_mft, 3, 3)] {
        assert_eq!(c.coords.len(), 1 + shapes);
        for (j, row) in c.linear.stiffness.iter().enumerate().skip(1) {
            for (k, e) in row.iter().enumerate() {
                let want = if j == k {
                    &ei / l.powi(3) * Expr::rational(1, 2 * (j as i64 - 1) + shift)
                } else {
                    Expr::zero()
                };
                assert_eq!(*e, want, "K[{j}][{k}]");
            }
        }
    }
    // Degree 30 works and stays exact.
    let m30 = model(&RITZ.replace("degree = 5", "degree = 30"));
    let c30 = linear_continuous(&m30).unwrap();
    assert_eq!(c30.coords.len(), 30);
    assert!(
        c30.linear.mass[29][29]
            .free_vars()
            .iter()
            .all(|v| matches!(v, crate::sym::Var::Param(_)))
    );
}

#[test]
fn shapes_x2_x3_x4_are_exact_monomial_integrals() {
    let src = RITZ.replace("ritz(degree = 5)", "ritz(shapes = [x^2, x^3, x^4])");
    let m = model(&src);
    let c = linear_continuous(&m).unwrap();
    assert!(c.quadrature.is_none());
    assert_eq!(
        c.coords,
        ["motor.angle", "blade.q1", "blade.q2", "blade.q3"]
    );
    let mass = num(&m, &c.linear.mass);
    let stiff = num(&m, &c.linear.stiffness);
    for a in 2..=4 {
        for b in 2..=4 {
            let (i, j) = (a - 1, b - 1);
            let p = (a + b) as i32;
            let want_m = RHO * L.powi(p + 1) / f64::from(p + 1) + MC * L.powi(p);
            let want_k = EI * f64::from((a * (a - 1) * b * (b - 1)) as i32) * L.powi(p - 3)
                / f64::from(p - 3);
            assert!((mass[i][j] - want_m).abs() < 1e-13 * want_m, "M[{i}][{j}]");
            assert!((stiff[i][j] - want_k).abs() < 1e-13 * want_k, "K[{i}][{j}]");
        }
        let want = RHO * L.powi(a as i32 + 2) / (a as f64 + 2.0) + MC * L.powi(a as i32 + 1);
        assert!((mass[0][a - 1] - want).abs() < 1e-13 * want);
    }
}

#[test]
fn non_polynomial_shape_by_quadrature() {
    let src = RITZ.replace(
        "ritz(degree = 5)",
        "ritz(shapes = [1 - cos(pi*x/(2*l)), x^2])",
    );
    let m = model(&src);
    let c = linear_continuous(&m).unwrap();
    let q = c.quadrature.clone().expect("quadrature was used");
    assert!(q.error_estimate <= 1e-13, "{q:?}");
    assert_eq!(q.frozen, [m.param_index("l").unwrap()]);
    // φ = 1 − cos(πx/2l): ∫φ² = l(3/2 − 4/π), ∫φ''² = (π/2l)⁴ l/2, ∫xφ = l²(1/2 − 2/π + 4/π²),
    // ∫φ·x² = l³(1/3 − 2/π + 16/π³) (worked by hand).
    let pi = std::f64::consts::PI;
    let mass = num(&m, &c.linear.mass);
    let stiff = num(&m, &c.linear.stiffness);
    let m11 = RHO * L * (1.5 - 4.0 / pi) + MC;
    let k11 = EI * (pi / (2.0 * L)).powi(4) * L / 2.0;
    let m01 = RHO * L * L * (0.5 - 2.0 / pi + 4.0 / (pi * pi)) + MC * L;
    let m12 = RHO * L.powi(3) * (1.0 / 3.0 - 2.0 / pi + 16.0 / pi.powi(3)) + MC * L * L;
    for (got, want) in [
        (mass[1][1], m11),
        (stiff[1][1], k11),
        (mass[0][1], m01),
        (mass[1][2], m12),
    ] {
        assert!((got - want).abs() < 1e-12 * want.abs(), "{got} vs {want}");
    }
    // The polynomial-polynomial entry stays symbolic and exact.
    let l = Expr::param(0);
    assert!(c.linear.stiffness[2][2] == Expr::integer(4) * Expr::param(4) * &l);
}

#[test]
fn dependent_shapes_are_refused() {
    let d = err(&RITZ.replace(
        "ritz(degree = 5)",
        "ritz(shapes = [x^2, x^3, 2*x^2 - x^3/l])",
    ));
    assert!(
        d.message
            .contains("shape function 3 is a linear combination"),
        "{}",
        d.message
    );
    assert!(!d.message.contains("rounding"));
    let d = err(&RITZ.replace(
        "ritz(degree = 5)",
        "ritz(shapes = [1 - cos(pi*x/(2*l)), 2 - 2*cos(pi*x/(2*l))])",
    ));
    assert!(d.message.contains("shape function 2"), "{}", d.message);
    assert!(d.message.contains("rounding"));
}

#[test]
fn gear_payload_inertia_and_rates() {
    let src = ELEMENTS
        .replace("elements(8)", "elements(1)")
        .replace(
            "actuator motor { inertia = Ir; viscous = cr }",
            "actuator motor { inertia = Ir; viscous = cr; gear = 3 }",
        )
        .replace(
            "payload load { mass = mc }",
            "payload load { mass = mc; inertia = 0.2 }",
        )
        .replace(
            "output tip    = blade.tip.position",
            "output tip = blade.tip.position.rate",
        );
    let m = model(&src);
    let c = linear_continuous(&m).unwrap();
    let mass = num(&m, &c.linear.mass);
    let h = L;
    let jc = 0.2;
    assert!((mass[0][0] - (9.0 * IR + RHO * L.powi(3) / 3.0 + MC * L * L + jc)).abs() < 1e-12);
    // θ–s₁ couples through ∫ρxφ (= ∫₀ʰ ρ s·hH₄(s/h) ds = −ρh³/20) and Jc.
    let want = -RHO * h.powi(3) / 20.0 + jc;
    assert!((mass[0][2] - want).abs() < 1e-13);
    assert!((mass[2][2] - (RHO * h / 420.0 * 4.0 * h * h + jc)).abs() < 1e-13);
    assert!((num(&m, &c.linear.damping)[0][0] - 9.0 * CR).abs() < 1e-12);
    assert_eq!(num(&m, &c.linear.input)[0][0], 3.0);
    let cv = num(&m, &c.linear.cv);
    assert_eq!(cv[1], [L, 1.0, 0.0]);
    assert_eq!(num(&m, &c.linear.cq)[1], [0.0, 0.0, 0.0]);
    let bv = beam_values(&m).unwrap();
    assert_eq!(
        (bv.ir, bv.cr, bv.gear, bv.jc),
        (9.0 * IR, 9.0 * CR, 3.0, jc)
    );
    assert_eq!(bv.outputs[1], (BeamSignal::TipPosition, true));
}

#[test]
fn gravity_gradient_at_rest() {
    let src = RITZ
        .replace("degree = 5", "degree = 3, moment_free_tip = true")
        .replace("chain = ground", "gravity = 9.81\nchain = ground");
    let m = model(&src);
    let c = linear_continuous(&m).unwrap();
    let g = num(&m, std::slice::from_ref(&c.gravity_at_rest));
    // ∫ρφ = ρl(1/6 − 1/24) = ρl/8 for φ = ξ²/2 − ξ³/6, φ(1) = 1/3.
    close(
        &g,
        &[vec![
            9.81 * (RHO * L * L / 2.0 + MC * L),
            9.81 * (RHO * L / 8.0 + MC / 3.0),
        ]],
        1e-14,
    );
}

#[test]
fn modal_damping_ratios_expand() {
    assert_eq!(expand_ratios(&[0.01, 0.02], 4), [0.01, 0.02, 0.02, 0.02]);
    assert_eq!(expand_ratios(&[], 2), [0.0, 0.0]);
    assert_eq!(expand_ratios(&[0.1, 0.2, 0.3], 2), [0.1, 0.2]);
    let m = model(&RITZ.replace("modal_damping = [0.01]\n", ""));
    assert_eq!(linear_continuous(&m).unwrap().modal_damping, [0.0; 4]);
}

#[test]
fn out_of_scope_models_are_located_errors() {
    let two = include_str!("../../../examples/two_link.flex")
        .replace("lumped(joints = 2, layout = uniform)", "elements(2)")
        .replace("    joint_damping = 0.01 [N*m*s/rad]\n", "")
        .replace("output bend = upper.joint(1).deflection\n", "");
    let d = err(&two);
    assert!(d.message.contains("single-link chain"), "{}", d.message);
    let src = ELEMENTS.replace(
        "actuator motor { inertia = Ir; viscous = cr }",
        "actuator motor { inertia = Ir; viscous = cr; stiffness = 3400 }",
    );
    let d = err(&src);
    assert!(d.message.contains("internal elasticity"), "{}", d.message);
    assert_eq!(&src[d.span.start..d.span.end], "3400");
    let d = err(&ELEMENTS.replace("elements(8)", "modes(3)"));
    assert!(d.message.contains("modes(N)"), "{}", d.message);
    let d = err(&ELEMENTS
        .replace("elements(8)", "lumped(joints = 2)")
        .replace("    modal_damping = [0.01]\n", ""));
    assert!(d.message.contains("continuous"), "{}", d.message);
}

#[test]
fn lumped_only_outputs_are_refused() {
    let m = model(&ELEMENTS.replace("elements(8)", "elements(2)"));
    let mut m2 = m.clone();
    m2.outputs[0].signal = Signal::JointDeflection(0, 0);
    let d = linear_continuous(&m2).unwrap_err();
    assert!(
        d.message.contains("not available for elements"),
        "{}",
        d.message
    );
    assert_eq!(d.span, m.outputs[0].span);
}
