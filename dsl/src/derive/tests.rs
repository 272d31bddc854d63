//! Derivation tests against independent computations: the seed's hand-derived matrices
//! (eq. 3.15), the geometry assembled numerically, and Lagrange's equations applied to T
//! by symbolic differentiation.

// Index loops mirror the formulas' subscripts.

use super::*;
use crate::sym::Env;

const SEED: &str = include_str!("../../../examples/seed_arm.flex");

fn model(src: &str) -> Model {
    crate::load_str("t.flex", src)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

fn seed(joints: &str) -> Model {
    model(&SEED.replace("lumped(joints = 3)", joints))
}

fn num(m: &Model, e: &[Vec<Expr>]) -> Vec<Vec<f64>> {
    let p = m.param_values();
    let env = Env {
        params: &p,
        q: &[],
        qd: &[],
        t: 0.0,
    };
    e.iter()
        .map(|r| r.iter().map(|x| x.eval(&env)).collect())
        .collect()
}

fn close(a: &[Vec<f64>], b: &[Vec<f64>], tol: f64) {
    assert_eq!(a.len(), b.len());
    for (ra, rb) in a.iter().zip(b) {
        for (x, y) in ra.iter().zip(rb) {
            assert!(
                (x - y).abs() <= tol * (1.0 + y.abs()),
                "{x} vs {y}\n{a:?}\n{b:?}"
            );
        }
    }
}

// The seed's values (reference-values.md).
const L: f64 = 1.61;
const MB: f64 = 2.1735;
const MC: f64 = 6.1;
const IR: f64 = 0.37568;
const EI: f64 = 77.0;
const CR: f64 = 2.56;
const C: f64 = 0.0128;

#[test]
fn one_joint_matches_seed_eq_3_15() {
    let m = seed("lumped(joints = 1)");
    let lin = derive(&m).expect("derives").linearize();
    let (m1, m2) = (MB / 2.0, MB / 2.0);
    let l2 = L * L / 4.0;
    let mass = vec![
        vec![IR + l2 * (m1 / 4.0 + m2 + MC), l2 * (m2 / 2.0 + MC)],
        vec![l2 * (m2 / 2.0 + MC), l2 * (m2 / 4.0 + MC)],
    ];
    let k = EI / L;
    close(&num(&m, &lin.mass), &mass, 1e-14);
    close(&num(&m, &lin.stiffness), &[vec![k, -k], vec![-k, k]], 1e-14);
    close(
        &num(&m, &lin.damping),
        &[vec![CR + C, -C], vec![-C, C]],
        1e-14,
    );
    close(&num(&m, &lin.input), &[vec![1.0], vec![0.0]], 0.0);
}

/// M, K, D assembled numerically from the part geometry, independently of the derivation:
/// absolute part angles, masses at part centres, a payload at the tip.
fn by_hand(cuts: &[f64], rotary: bool, local: bool) -> [Vec<Vec<f64>>; 3] {
    let mut b = vec![0.0];
    b.extend_from_slice(cuts);
    b.push(L);
    let lens: Vec<f64> = b.windows(2).map(|w| w[1] - w[0]).collect();
    let n = lens.len();
    let mut m = vec![vec![0.0; n]; n];
    m[0][0] += IR;
    // Each point mass at Σ_{j<k} L_j e_j + (L_k/2) e_k: M_ij += m a_i a_j.
    let mut point = |mass: f64, a: &[f64]| {
        for i in 0..n {
            for j in 0..n {
                m[i][j] += mass * a[i] * a[j];
            }
        }
    };
    for k in 0..n {
        let mut a = vec![0.0; n];
        a[..k].copy_from_slice(&lens[..k]);
        a[k] = lens[k] / 2.0;
        point(MB * lens[k] / L, &a);
    }
    point(MC, &lens);
    if rotary {
        for k in 0..n {
            m[k][k] += MB * lens[k] / L * lens[k] * lens[k] / 12.0;
        }
    }
    let mut kk = vec![vec![0.0; n]; n];
    let mut d = vec![vec![0.0; n]; n];
    d[0][0] += CR;
    for j in 0..n - 1 {
        let k = if local {
            EI / ((lens[j] + lens[j + 1]) / 2.0)
        } else {
            (n - 1) as f64 * EI / L
        };
        for (x, y, s) in [
            (j, j, 1.0),
            (j + 1, j + 1, 1.0),
            (j, j + 1, -1.0),
            (j + 1, j, -1.0),
        ] {
            kk[x][y] += s * k;
            d[x][y] += s * C;
        }
    }
    [m, kk, d]
}

#[test]
fn midpoints_layouts_match_the_geometry() {
    for (joints, cuts) in [
        (1, vec![L / 2.0]),
        (2, vec![L / 4.0, 3.0 * L / 4.0]),
        (3, vec![L / 8.0, L / 2.0, 7.0 * L / 8.0]),
        (
            4,
            vec![L / 16.0, 5.0 * L / 16.0, 11.0 * L / 16.0, 15.0 * L / 16.0],
        ),
    ] {
        let m = seed(&format!("lumped(joints = {joints})"));
        let lin = derive(&m).expect("derives").linearize();
        let [mm, k, d] = by_hand(&cuts, false, false);
        close(&num(&m, &lin.mass), &mm, 1e-13);
        close(&num(&m, &lin.stiffness), &k, 1e-13);
        close(&num(&m, &lin.damping), &d, 1e-13);
    }
}

#[test]
fn uniform_local_explicit_and_rotary_layouts_match_the_geometry() {
    let n = 7;
    let cuts: Vec<f64> = (1..=n).map(|k| L * k as f64 / (n + 1) as f64).collect();
    let m = seed(&format!(
        "lumped(joints = {n}, layout = uniform, stiffness = local)"
    ));
    let lin = derive(&m).expect("derives").linearize();
    let [mm, k, d] = by_hand(&cuts, false, true);
    close(&num(&m, &lin.mass), &mm, 1e-13);
    close(&num(&m, &lin.stiffness), &k, 1e-13);
    close(&num(&m, &lin.damping), &d, 1e-13);

    let m = seed("lumped(joints at [0.3 [m], 0.9 [m]], rotary_inertia = true)");
    let lin = derive(&m).expect("derives").linearize();
    let [mm, k, _] = by_hand(&[0.3, 0.9], true, false);
    close(&num(&m, &lin.mass), &mm, 1e-13);
    close(&num(&m, &lin.stiffness), &k, 1e-13);
}

/// The kinetic energy from the Cartesian velocities of every mass, differentiated twice,
/// gives the structured M(q) — for the seed's arm and the two-link robot.
#[test]
fn mass_matrix_equals_the_hessian_of_the_cartesian_kinetic_energy() {
    for m in [
        seed("lumped(joints = 3)"),
        model(include_str!("../../../examples/two_link.flex")),
    ] {
        let d = derive(&m).expect("derives");
        let t = d.kinetic_energy_cartesian();
        let mm = d.mass_matrix();
        let p = m.param_values();
        let n = d.dof();
        let q: Vec<f64> = (0..n).map(|i| 0.37 * i as f64 - 0.8).collect();
        let env = Env {
            params: &p,
            q: &q,
            qd: &vec![0.0; n],
            t: 0.0,
        };
        for i in 0..n {
            for j in 0..n {
                let h = t.diff(Var::Rate(i as u32)).diff(Var::Rate(j as u32));
                let (a, b) = (h.eval(&env), mm[i][j].eval(&env));
                assert!(
                    (a - b).abs() < 1e-12 * (1.0 + a.abs()),
                    "M[{i}][{j}]: {a} vs {b}"
                );
            }
        }
    }
}

/// Lagrange's equations by brute force on T: M_ij = ∂²T/∂q̇_i∂q̇_j, and
/// h = d/dt(∂T/∂q̇)|_{q̈=0} − ∂T/∂q.
#[test]
fn mass_matrix_and_velocity_terms_follow_from_the_kinetic_energy() {
    let m = seed("lumped(joints = 2)");
    let d = derive(&m).expect("derives");
    let n = d.dof();
    // From the Cartesian velocities, so that neither M nor h is assumed.
    let t = d.kinetic_energy_cartesian();
    let mm = d.mass_matrix();
    for i in 0..n {
        for j in 0..n {
            let dd = t.diff(Var::Rate(i as u32)).diff(Var::Rate(j as u32));
            // The engine's angle-addition rewrite makes the two canonical forms identical.
            assert_eq!(dd, mm[i][j], "M[{i}][{j}]");
        }
    }
    let h = d.velocity_terms();
    let p = m.param_values();
    let q = [0.3, -0.7, 1.1];
    let qd = [0.9, -1.3, 0.4];
    let env = Env {
        params: &p,
        q: &q,
        qd: &qd,
        t: 0.0,
    };
    for i in 0..n {
        let dt_dqd = t.diff(Var::Rate(i as u32));
        // d/dt with q̈ = 0: Σ_k ∂/∂q_k · q̇_k
        let ddt: Expr = (0..n)
            .map(|k| dt_dqd.diff(Var::Coord(k as u32)) * Expr::rate(k as u32))
            .sum();
        let lagrange = ddt - t.diff(Var::Coord(i as u32));
        let (a, b) = (lagrange.eval(&env), h[i].eval(&env));
        assert!(
            (a - b).abs() < 1e-12 * (1.0 + a.abs()),
            "h[{i}]: {a} vs {b}"
        );
    }
}

#[test]
fn nonlinear_equations_reduce_to_the_linear_ones_at_rest() {
    let m = seed("lumped(joints = 2)");
    let d = derive(&m).expect("derives");
    let lin = d.linearize();
    let p = m.param_values();
    let rest = Env {
        params: &p,
        q: &[0.0; 3],
        qd: &[0.0; 3],
        t: 0.0,
    };
    let mq: Vec<Vec<f64>> = d
        .mass_matrix()
        .iter()
        .map(|r| r.iter().map(|x| x.eval(&rest)).collect())
        .collect();
    close(&mq, &num(&m, &lin.mass), 1e-15);
    // h is quadratic in q̇: it and its gradient in q̇ vanish at rest.
    for hi in d.velocity_terms() {
        assert_eq!(hi.eval(&rest), 0.0);
        for k in 0..3 {
            assert_eq!(hi.diff(Var::Rate(k)).eval(&rest), 0.0);
        }
    }
}

#[test]
fn tip_position_output_is_the_sum_of_part_projections() {
    let src = SEED.replace(
        "output load_angle = blade.tip.slope",
        "output load_angle = blade.tip.slope\noutput tip = blade.tip.position\noutput bend = blade.joint(2).deflection.rate",
    );
    let m = model(&src);
    let lin = derive(&m).expect("derives").linearize();
    let cq = num(&m, &lin.cq);
    let cv = num(&m, &lin.cv);
    assert_eq!(cq[0], vec![1.0, 0.0, 0.0, 0.0]);
    assert_eq!(cq[1], vec![0.0, 0.0, 0.0, 1.0]);
    close(
        &[cq[2].clone()],
        &[vec![L / 8.0, 3.0 * L / 8.0, 3.0 * L / 8.0, L / 8.0]],
        1e-15,
    );
    assert_eq!(cv[3], vec![0.0, -1.0, 1.0, 0.0]);
    assert!(cq[3].iter().all(|&x| x == 0.0));
}

#[test]
fn geared_elastic_actuator_follows_seed_eq_6_4() {
    let m = model(include_str!("../../../examples/harmonic_drive.flex"));
    let d = derive(&m).expect("derives");
    assert_eq!(d.coords[0], "motor.rotor");
    let lin = d.linearize();
    let mm = num(&m, &lin.mass);
    let k = num(&m, &lin.stiffness);
    let dd = num(&m, &lin.damping);
    let (ir, cr, ke, n) = (5.87e-5, 0.0004, 3400.0, 80.0);
    // Ir θr'' + cr θr' + (Ke/n²)(θr − n θ1) = Tm
    assert!((mm[0][0] - ir).abs() < 1e-18);
    assert!(mm[0][1..].iter().all(|&x| x == 0.0));
    assert!((dd[0][0] - cr).abs() < 1e-18);
    assert!((k[0][0] - ke / (n * n)).abs() < 1e-12);
    assert!((k[0][1] + ke / n).abs() < 1e-12);
    assert!((k[1][1] - (ke + 3.0 * 77.0 / L)).abs() < 1e-9);
    assert_eq!(num(&m, &lin.input)[0], vec![1.0]);
    // Ts = Ke (θr/n − θ1)
    let ts = &num(&m, &lin.cq)[1];
    assert!((ts[0] - ke / n).abs() < 1e-12 && (ts[1] + ke).abs() < 1e-9);
}

#[test]
fn two_link_chain_couples_through_the_elbow() {
    let m = model(include_str!("../../../examples/two_link.flex"));
    let d = derive(&m).expect("derives");
    assert_eq!(d.dof(), 6);
    let lin = d.linearize();
    let b = num(&m, &lin.input);
    // The elbow torque acts between the upper arm's last part and the forearm's first.
    assert_eq!(
        b.iter().map(|r| r[1]).collect::<Vec<_>>(),
        vec![0.0, 0.0, -1.0, 1.0, 0.0, 0.0]
    );
    assert_eq!(
        b.iter().map(|r| r[0]).collect::<Vec<_>>(),
        vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    );
    let mm = num(&m, &lin.mass);
    for i in 0..6 {
        for j in 0..6 {
            assert!((mm[i][j] - mm[j][i]).abs() < 1e-15);
        }
    }
    // The elbow angle output is relative: θ_fore,1 − θ_upper,3.
    assert_eq!(num(&m, &lin.cq)[1], vec![0.0, 0.0, -1.0, 1.0, 0.0, 0.0]);
}

#[test]
fn gravity_at_horizontal_rest_is_not_an_equilibrium() {
    let src = SEED.replace("chain = ground", "gravity = 9.81 [m/s^2]\nchain = ground");
    let m = model(&src);
    let d = derive(&m).expect("derives");
    // q = 0 is horizontal: gravity pulls, so rest is not an equilibrium.
    let g0 = num(&m, &[d.gravity_at_rest()]);
    assert!(g0[0].iter().all(|&x| x > 0.0));
}
