//! Chains with continuous links (issue 15): the floating-frame assembly of `flexdyn::chain`
//! against the single-link assembly of the language (one link), against the symbolic
//! Lagrangian of lumped chains (no continuous link: a second, independent implementation of
//! the same kinematics), and the convergence of every method on a two-link arm at a pose.
// The references use nalgebra's own decompositions (the checked wrappers are under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::chain;
use flexdyn::pipeline::NumericModel;
use flexdyn::pose::Pose;
use nalgebra::DMatrix;

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("t.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

fn close(what: &str, a: &DMatrix<f64>, b: &DMatrix<f64>, tol: f64) {
    assert_eq!(a.shape(), b.shape(), "{what}");
    let scale = b.amax().max(1e-300);
    let gap = (a - b).amax();
    assert!(
        gap <= tol * scale,
        "{what}: off by {gap:.3e} of {scale:.3e}\n{a}\n{b}"
    );
}

fn same_model(a: &NumericModel, b: &NumericModel, tol: f64) {
    for (what, x, y) in [
        ("M", &a.m, &b.m),
        ("K", &a.k, &b.k),
        ("D", &a.d, &b.d),
        ("B", &a.b, &b.b),
        ("Cq", &a.cq, &b.cq),
        ("Cv", &a.cv, &b.cv),
    ] {
        close(what, x, y, tol);
    }
}

/// One continuous link: the chain's floating frame (invariants, Jacobians, Gᵀ𝕄G) gives
/// the matrices of the single-link assembly — ritz with a payload's rotary inertia and a
/// gear, and cubic elements — to rounding. Modal damping differs by design: a chain damps
/// each link's own modes (clamped at its root, without what it carries: the link's block of
/// D is M_eeΦ diag(2ζω)ΦᵀM_ee with the bare link's M_ee, K_ee), where a single link's model
/// damps the modes of the whole hub–beam–payload system; without `modal_damping` the two D
/// agree too.
#[test]
fn one_continuous_link_is_the_single_link_assembly() {
    let ritz = |damping: &str, payload: &str| {
        load(&format!(
            "model r\nparam l = 0.9 [m]\n\
             link arm {{ length = l; density = 1.1 [kg/m]; EI = 30 [N*m^2]; discretize = ritz(degree = 7)\n{damping} }}\n\
             actuator hub {{ inertia = 0.002 [kg*m^2]; viscous = 0.01 [N*m*s/rad]; gear = 20 }}\n\
             {payload}\n\
             chain = ground, hub, arm{}\ninput u = hub.torque\noutput y = hub.angle\n\
             output tip = arm.tip.position\noutput slope = arm.tip.slope.rate\n",
            if payload.is_empty() { "" } else { ", p" }
        ))
    };
    let elements = include_str!("../examples/seed_elements.flex");
    for m in [
        ritz("", "payload p { mass = 0.4 [kg]; inertia = 0.01 [kg*m^2] }"),
        load(&elements.replace("modal_damping = [0.01]", "")),
    ] {
        let single = flexdyn::pipeline::linear_model(&m).expect("single-link assembly");
        let floating = chain::linear_model(&m, None).expect("chain assembly");
        same_model(&floating, &single, 1e-12);
    }
    // With modal damping: the link's own clamped modes get exactly the ratios written (no
    // payload here, so the elastic block of M is the link's own M_ee).
    let zeta = [0.02, 0.01];
    let m = ritz("modal_damping = [0.02, 0.01]", "");
    let floating = chain::linear_model(&m, None).expect("chain assembly");
    let e = floating.m.nrows() - 1;
    let (mee, kee, dee) = (
        floating.m.view((1, 1), (e, e)).into_owned(),
        floating.k.view((1, 1), (e, e)).into_owned(),
        floating.d.view((1, 1), (e, e)).into_owned(),
    );
    // Clamped modes by Cholesky: L⁻¹ K L⁻ᵀ = V Ω² Vᵀ, Φ = L⁻ᵀ V (mass-normalised).
    let l = mee.clone().cholesky().expect("M_ee").l();
    let li = l.clone().try_inverse().expect("L");
    let eig = (&li * &kee * li.transpose()).symmetric_eigen();
    let mut order: Vec<usize> = (0..e).collect();
    order.sort_by(|a, b| eig.eigenvalues[*a].total_cmp(&eig.eigenvalues[*b]));
    for (k, &i) in order.iter().enumerate() {
        let phi = li.transpose() * eig.eigenvectors.column(i);
        let w = eig.eigenvalues[i].sqrt();
        let want = 2.0 * zeta.get(k).copied().unwrap_or(zeta[1]) * w;
        let got = (phi.transpose() * &dee * &phi)[0];
        assert!(
            (got - want).abs() <= 1e-9 * want,
            "mode {k}: 2ζω = {want}, ΦᵀDΦ = {got}"
        );
    }
}

/// A chain without continuous links goes through the symbolic Lagrangian everywhere else;
/// here the floating-frame code assembles it too (rigid parts, point masses, rotors, a geared
/// elastic elbow with its rotor coordinate) and must give the same linear model at a pose.
#[test]
fn lumped_chains_agree_with_the_symbolic_derivation_at_a_pose() {
    let src = include_str!("../examples/two_link.flex").replace(
        "actuator elbow    { inertia = 0.02 [kg*m^2]; viscous = 0.2 [N*m*s/rad]; mass = 1.2 [kg] }",
        "actuator elbow { inertia = 2e-5 [kg*m^2]; viscous = 0.001 [N*m*s/rad]; mass = 1.2 [kg]\n\
         gear = 30; stiffness = 900 [N*m/rad] }",
    );
    let model = load(&src);
    assert!(model.actuators[1].has_rotor_coordinate());
    let pose = Pose::parse("shoulder = 0.4, elbow = -70 [deg]", &model).expect("pose");
    let (symbolic, op) = flexdyn::pose::equilibrium(&model, &pose).expect("symbolic");
    let floating = chain::linear_model(&model, Some(&op.q)).expect("floating frame");
    same_model(&floating, &symbolic, 1e-12);
    // And the pose itself: the relaxed coordinates are the symbolic equilibrium's.
    let relaxed = chain::Chain::new(&model)
        .expect("chain")
        .relaxed(&model, &|a| {
            pose.joints.iter().find(|j| j.0 == a).map_or(0.0, |j| j.1)
        });
    assert_eq!(relaxed.len(), op.q.len());
    for (a, b) in relaxed.iter().zip(&op.q) {
        assert!((a - b).abs() < 1e-12, "{relaxed:?} vs {:?}", op.q);
    }
}

fn two_link(forearm: &str) -> flexdyn::dsl::Model {
    let src = include_str!("../examples/two_link.flex");
    let i = src.find("link fore {").expect("fore");
    let j = i + src[i..].find('}').expect("end");
    let fore = format!(
        "link fore {{\n    length = l2\n    density = rho\n    EI = EI2\n    discretize = {forearm}\n}}"
    );
    load(&format!("{}{}{}", &src[..i], fore, &src[j + 1..]))
}

fn frequencies(m: &flexdyn::dsl::Model, at: &str) -> Vec<f64> {
    let pose = Pose::parse(at, m).expect("pose");
    let (nm, _) = flexdyn::pose::linear_model_at(m, &pose).expect("linear model");
    let r = flexdyn::analyze::analyze(&m.name, "chain", &nm)
        .expect("analysis")
        .0;
    r.undamped_frequencies
        .iter()
        .copied()
        .filter(|w| *w > 1e-6)
        .take(3)
        .collect()
}

/// A two-link arm (upper arm lumped, forearm by each method) at a pose: M(q) is symmetric
/// positive definite at random poses, and the first three flexible frequencies of elements
/// and ritz agree — elements:16 and ritz:12 to 3e-6 (the h⁴ error of elements:16 on the third),
/// elements:8 to 5e-5 — while the lumped forearm converges to them at first order (40 joints:
/// within 3 %, and closer than 10 joints).
#[test]
fn every_method_on_the_forearm_converges_to_the_same_frequencies() {
    let at = "shoulder = 0.2, elbow = 60 [deg]";
    let e16 = frequencies(&two_link("elements(16)"), at);
    let r12 = frequencies(&two_link("ritz(degree = 12)"), at);
    let e8 = frequencies(&two_link("elements(8)"), at);
    let l10 = frequencies(
        &two_link("lumped(joints = 10, layout = uniform, stiffness = local)"),
        at,
    );
    let l40 = frequencies(
        &two_link("lumped(joints = 40, layout = uniform, stiffness = local)"),
        at,
    );
    assert_eq!(e16.len(), 3);
    for k in 0..3 {
        let rel = |x: &[f64]| (x[k] - r12[k]).abs() / r12[k];
        assert!(
            rel(&e16) < 3e-6,
            "mode {k}: elements:16 {} ritz:12 {}",
            e16[k],
            r12[k]
        );
        assert!(
            rel(&e8) < 5e-5,
            "mode {k}: elements:8 {} ritz:12 {}",
            e8[k],
            r12[k]
        );
        assert!(
            rel(&l40) < 3e-2,
            "mode {k}: lumped:40 {} ritz:12 {}",
            l40[k],
            r12[k]
        );
        assert!(
            rel(&l40) <= rel(&l10),
            "mode {k}: lumped:40 {} lumped:10 {}",
            l40[k],
            l10[k]
        );
    }
    // M(q) symmetric positive definite at random poses.
    let m = two_link("elements(6)");
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    for _ in 0..10 {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let a = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0;
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let b = ((seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 6.0;
        let pose = Pose::parse(&format!("shoulder = {a}, elbow = {b}"), &m).expect("pose");
        let (nm, _) = flexdyn::pose::linear_model_at(&m, &pose).expect("model");
        close("Mᵀ", &nm.m.transpose(), &nm.m, 1e-15);
        let lowest = nm.m.clone().symmetric_eigen().eigenvalues.min();
        assert!(
            lowest > 0.0,
            "M not positive definite at ({a}, {b}): {lowest}"
        );
    }
}

/// h(q, q̇) of the floating-frame chain: for a lumped chain it is the symbolic derivation's
/// Σ C_ij sin(q_i − q_j) q̇_j² (rigid parts: Kane's bias accelerations), and with a
/// continuous forearm it is Lagrange's h_i = Σ_jk (∂M_ij/∂q_k − ½ ∂M_jk/∂q_i) q̇_j q̇_k with
/// ∂M/∂q by central differences of M(q) (step 1e-5: truncation ~1e-10, tolerance 1e-7 of
/// |M|·|q̇|²), at random states with deflections.
#[test]
fn velocity_terms_are_lagranges() {
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    // Lumped: against the symbolic derivation.
    let lumped = load(include_str!("../examples/two_link.flex"));
    let d = flexdyn::dsl::derive::derive(&lumped).expect("derive");
    let hs = d.velocity_terms();
    let c = chain::Chain::new(&lumped).expect("chain");
    let params = lumped.param_values();
    for _ in 0..5 {
        let q: Vec<f64> = (0..c.dof()).map(|_| 3.0 * rnd()).collect();
        let qd: Vec<f64> = (0..c.dof()).map(|_| 5.0 * rnd()).collect();
        let snap = c.at(&lumped, &q, &qd).expect("at");
        let env = flexdyn::dsl::sym::Env {
            params: &params,
            q: &q,
            qd: &qd,
            t: 0.0,
        };
        let scale = snap.linear.m.amax() * qd.iter().map(|v| v * v).sum::<f64>();
        for i in 0..c.dof() {
            let want = hs[i].eval(&env);
            assert!(
                (snap.h[i] - want).abs() <= 1e-12 * scale,
                "h[{i}] = {} vs {want}",
                snap.h[i]
            );
        }
    }
    // Continuous links: against the Christoffel form from M(q) — a continuous forearm, and
    // both links continuous (the upper link's foreshortened tip carrying the forearm).
    for m in [
        two_link("elements(3)"),
        load(&both_links("elements(3)", "ritz(degree = 4)")),
        load(&both_links("modes(2)", "elements(2)")),
    ] {
        let c = chain::Chain::new(&m).expect("chain");
        let n = c.dof();
        for _ in 0..3 {
            let q: Vec<f64> = (0..n)
                .map(|i| {
                    let elastic = [".w", ".s", ".q", ".mode"];
                    if elastic.iter().any(|e| c.coords[i].contains(e)) {
                        0.05 * rnd()
                    } else {
                        3.0 * rnd()
                    }
                })
                .collect();
            let qd: Vec<f64> = (0..n).map(|_| 4.0 * rnd()).collect();
            let snap = c.at(&m, &q, &qd).expect("at");
            let step = 1e-5;
            let dm: Vec<DMatrix<f64>> = (0..n)
                .map(|k| {
                    let (mut a, mut b) = (q.clone(), q.clone());
                    a[k] += step;
                    b[k] -= step;
                    let ma = c.at(&m, &a, &qd).expect("at").linear.m;
                    let mb = c.at(&m, &b, &qd).expect("at").linear.m;
                    (ma - mb) / (2.0 * step)
                })
                .collect();
            let scale = snap.linear.m.amax() * qd.iter().map(|v| v * v).sum::<f64>();
            for i in 0..n {
                let mut want = 0.0;
                for j in 0..n {
                    for k in 0..n {
                        want += (dm[k][(i, j)] - 0.5 * dm[i][(j, k)]) * qd[j] * qd[k];
                    }
                }
                assert!(
                    (snap.h[i] - want).abs() <= 1e-7 * scale,
                    "h[{i}] = {} vs {want} ({})",
                    snap.h[i],
                    c.coords[i]
                );
            }
        }
    }
}

/// The two-link arm with a continuous forearm, undamped and unforced, set spinning (shoulder
/// at 3 rad/s, elbow at −8 rad/s relative): its energy ½q̇ᵀM(q)q̇ + ½qᵀKq is conserved by the
/// nonlinear run to 1e-6 relative over 1 s (integrator rtol 1e-8), while the elbow turns by
/// several radians.
#[test]
fn the_undamped_chain_conserves_energy_in_a_large_motion() {
    let src = include_str!("../examples/two_link.flex");
    let i = src.find("link fore {").expect("fore");
    let j = i + src[i..].find('}').expect("end");
    let src = format!(
        "{}link fore {{\n    length = l2\n    density = rho\n    EI = EI2\n    discretize = elements(4)\n}}{}",
        &src[..i],
        &src[j + 1..]
    )
    .replace("viscous = 1.0 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
    .replace("viscous = 0.2 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
    .replace("    joint_damping = 0.01 [N*m*s/rad]\n", "")
    .replace(
        "    tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0\n    tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
        "    duration = 1 [s]\n    tau1 = 0\n    tau2 = 0\n    initial shoulder.angle.rate = 3 [rad/s]\n    initial elbow.angle.rate = -8 [rad/s]",
    )
    .replace("    duration = 1.5 [s]\n", "");
    let m = load(&src);
    let c = chain::Chain::new(&m).expect("chain");
    let mut energies = Vec::new();
    let mut elbow: Vec<f64> = Vec::new();
    let mut observe = |_t: f64, q: &[f64], qd: &[f64]| {
        let s = c.at(&m, q, &vec![0.0; q.len()]).expect("at");
        let (qv, qdv) = (
            nalgebra::DVector::from_column_slice(q),
            nalgebra::DVector::from_column_slice(qd),
        );
        let e = 0.5 * (qdv.transpose() * &s.linear.m * &qdv)[0]
            + 0.5 * (qv.transpose() * &s.linear.k * &qv)[0];
        energies.push(e);
    };
    let settings = flexdyn::simulate::Settings {
        mode: Some(flexdyn::simulate::Mode::Nonlinear),
        ..Default::default()
    };
    let run = flexdyn::simulate::run(&m, &settings, &mut |_| {}, Some(&mut observe))
        .unwrap_or_else(|e| panic!("{e}"));
    elbow.extend(run.record.y[1].iter());
    let e0 = energies[0];
    assert!(e0 > 0.1, "the arm moves: E = {e0}");
    let drift = energies.iter().fold(0.0f64, |a, e| a.max((e - e0).abs())) / e0;
    assert!(drift < 1e-6, "energy drifts by {drift:.2e} of {e0}");
    let turned = elbow.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(turned > 2.0, "the elbow turns by {turned} rad");
}

fn under_gravity(forearm: &str, ei: Option<f64>) -> flexdyn::dsl::Model {
    let mut src = String::new();
    let base = include_str!("../examples/two_link.flex");
    let i = base.find("link fore {").expect("fore");
    let j = i + base[i..].find('}').expect("end");
    src.push_str(&base[..i]);
    src.push_str(&format!(
        "link fore {{\n    length = l2\n    density = rho\n    EI = EI2\n    discretize = {forearm}\n}}"
    ));
    src.push_str(&base[j + 1..]);
    let mut src = src.replace(
        "chain = ground, shoulder, upper, elbow, fore, gripper",
        "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
    );
    if let Some(ei) = ei {
        src = src
            .replace(
                "param EI1 = 120 [N*m^2]",
                &format!("param EI1 = {ei} [N*m^2]"),
            )
            .replace(
                "param EI2 = 60 [N*m^2]",
                &format!("param EI2 = {ei} [N*m^2]"),
            );
    }
    load(&src)
}

/// Gravity on a chain with continuous links: ∂V_g/∂q is the gradient of V_g (central
/// differences at random deflected states, 1e-7); held horizontal, a nearly rigid arm
/// (EI = 1e8 N·m²) needs the weights' moments, τ₁ = g[m_u l₁/2 + (m_e + m_f + m_g) l₁ +
/// m_f l₂/2 + m_g l₂] and τ₂ = g(m_f l₂/2 + m_g l₂), to 1e-6; hanging, it needs nothing.
#[test]
fn gravity_on_a_chain_with_continuous_links() {
    let m = under_gravity("elements(4)", None);
    let c = chain::Chain::new(&m).expect("chain");
    let n = c.dof();
    let mut seed = 0x1234_5678_9abc_def1u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let zero = vec![0.0; n];
    for _ in 0..3 {
        let q: Vec<f64> = (0..n)
            .map(|i| {
                if c.coords[i].starts_with("fore.") && i > 3 {
                    0.05 * rnd()
                } else {
                    3.0 * rnd()
                }
            })
            .collect();
        let s = c.at(&m, &q, &zero).expect("at");
        let scale = s.gravity.amax();
        for i in 0..n {
            let h = 1e-6;
            let (mut up, mut down) = (q.clone(), q.clone());
            up[i] += h;
            down[i] -= h;
            let d = (c.at(&m, &up, &zero).expect("at").potential
                - c.at(&m, &down, &zero).expect("at").potential)
                / (2.0 * h);
            assert!(
                (d - s.gravity[i]).abs() <= 1e-7 * scale,
                "∂V/∂q[{i}] = {d} vs {}",
                s.gravity[i]
            );
        }
    }
    let stiff = under_gravity("elements(4)", Some(1e8));
    let (_, op) = flexdyn::pose::linear_model_posed(&stiff, None).expect("held");
    let op = op.expect("an operating point");
    let g = 9.81;
    let (l1, l2, rho) = (0.8, 0.6, 1.35);
    let (mu, me, mf, mg) = (rho * l1, 1.2, rho * l2, 0.5);
    let t1 = g * (mu * l1 / 2.0 + (me + mf + mg) * l1 + mf * l2 / 2.0 + mg * l2);
    let t2 = g * (mf * l2 / 2.0 + mg * l2);
    assert!(
        (op.holding[0].1 - t1).abs() <= 1e-6 * t1,
        "{:?} vs {t1}",
        op.holding
    );
    assert!(
        (op.holding[1].1 - t2).abs() <= 1e-6 * t2,
        "{:?} vs {t2}",
        op.holding
    );
    let pose = Pose::parse("shoulder = -90 [deg]", &m).expect("pose");
    let (_, hanging) = flexdyn::pose::linear_model_at(&m, &pose).expect("hanging");
    for (name, t) in &hanging.holding {
        assert!(t.abs() < 1e-9, "holding {name} = {t}");
    }
}

/// Released from rest held horizontal with no torque, the undamped arm with a continuous
/// forearm falls and swings under gravity: T + ½qᵀKq + V_g stays constant to 1e-6 of the
/// energy exchanged.
#[test]
fn the_falling_chain_conserves_energy() {
    let base = include_str!("../examples/two_link.flex");
    let i = base.find("link fore {").expect("fore");
    let j = i + base[i..].find('}').expect("end");
    let src = format!(
        "{}link fore {{\n    length = l2\n    density = rho\n    EI = EI2\n    discretize = elements(3)\n}}{}",
        &base[..i],
        &base[j + 1..]
    )
    .replace(
        "chain = ground, shoulder, upper, elbow, fore, gripper",
        "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
    )
    .replace("viscous = 1.0 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
    .replace("viscous = 0.2 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
    .replace("    joint_damping = 0.01 [N*m*s/rad]\n", "")
    .replace(
        "    tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0\n    tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
        "    tau1 = 0\n    tau2 = 0",
    )
    .replace("duration = 1.5 [s]", "duration = 0.6 [s]");
    let m = load(&src);
    let c = chain::Chain::new(&m).expect("chain");
    let mut energies = Vec::new();
    let mut lowest = 0.0f64;
    let mut observe = |_t: f64, q: &[f64], qd: &[f64]| {
        lowest = lowest.min(q[0]);
        let s = c.at(&m, q, &vec![0.0; q.len()]).expect("at");
        let (qv, qdv) = (
            nalgebra::DVector::from_column_slice(q),
            nalgebra::DVector::from_column_slice(qd),
        );
        energies.push(
            0.5 * (qdv.transpose() * &s.linear.m * &qdv)[0]
                + 0.5 * (qv.transpose() * &s.linear.k * &qv)[0]
                + s.potential,
        );
    };
    let settings = flexdyn::simulate::Settings {
        mode: Some(flexdyn::simulate::Mode::Nonlinear),
        ..Default::default()
    };
    flexdyn::simulate::run(&m, &settings, &mut |_| {}, Some(&mut observe))
        .unwrap_or_else(|e| panic!("{e}"));
    let e0 = energies[0];
    let low = energies.iter().fold(f64::INFINITY, |a, e| a.min(*e));
    let high = energies.iter().fold(f64::NEG_INFINITY, |a, e| a.max(*e));
    // The potential it falls through, for scale: the weights' drop of a few cm at least.
    let s0 = c
        .at(&m, &vec![0.0; c.dof()], &vec![0.0; c.dof()])
        .expect("at");
    let scale = s0.gravity.amax();
    assert!(
        high - low <= 1e-6 * scale,
        "energy from {low} to {high} (E0 {e0}, scale {scale})"
    );
    assert!(
        lowest < -0.3,
        "the arm falls: the shoulder reaches only {lowest} rad"
    );
}

/// `simulate --at` on a chain with continuous links under gravity: started from the static
/// equilibrium with the holding torques and no disturbance, the nonlinear run stays there
/// (every output within 1e-7 of its start), above the horizontal as well as below it, and the
/// linear run about a stable pose reports the equilibrium's outputs y* throughout.
#[test]
fn a_held_chain_stays_at_its_equilibrium() {
    let held = |at: &str, mode: flexdyn::simulate::Mode| {
        let z = under_gravity_quiet("elements(4)");
        let settings = flexdyn::simulate::Settings {
            mode: Some(mode),
            at: Some(Pose::parse(at, &z).expect("pose")),
            ..Default::default()
        };
        flexdyn::simulate::run(&z, &settings, &mut |_| {}, None).unwrap_or_else(|e| panic!("{e}"))
    };
    for (at, mode) in [
        (
            "shoulder=0.3, elbow=-40 [deg]",
            flexdyn::simulate::Mode::Nonlinear,
        ),
        (
            "shoulder=-60 [deg], elbow=20 [deg]",
            flexdyn::simulate::Mode::Nonlinear,
        ),
        (
            "shoulder=-60 [deg], elbow=20 [deg]",
            flexdyn::simulate::Mode::Linear,
        ),
    ] {
        let run = held(at, mode);
        for (name, y) in run.outputs.iter().zip(&run.record.y) {
            let drift = y.iter().fold(0.0f64, |a, v| a.max((v - y[0]).abs()));
            assert!(drift < 1e-7, "{at} {mode:?}: {name} drifts by {drift}");
        }
        assert!(
            run.record.u[0].iter().all(|u| *u != 0.0),
            "{at}: the shoulder holds a torque"
        );
    }
}

fn under_gravity_quiet(forearm: &str) -> flexdyn::dsl::Model {
    let base = include_str!("../examples/two_link.flex");
    let i = base.find("link fore {").expect("fore");
    let j = i + base[i..].find('}').expect("end");
    let src = format!(
        "{}link fore {{\n    length = l2\n    density = rho\n    EI = EI2\n    discretize = {forearm}\n}}{}",
        &base[..i],
        &base[j + 1..]
    )
    .replace(
        "chain = ground, shoulder, upper, elbow, fore, gripper",
        "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
    )
    .replace(
        "    tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0\n    tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
        "    tau1 = 0\n    tau2 = 0",
    )
    .replace("duration = 1.5 [s]", "duration = 0.4 [s]");
    load(&src)
}

/// examples/two_link.flex with each link's discretisation replaced (no joint damping, no
/// lumped-only output).
fn both_links(upper: &str, fore: &str) -> String {
    let mut src = include_str!("../examples/two_link.flex").replace("output bend", "# output bend");
    for (name, length, ei, method) in [("upper", "l1", "EI1", upper), ("fore", "l2", "EI2", fore)] {
        let i = src.find(&format!("link {name} {{")).expect("link");
        let j = i + src[i..].find('}').expect("end");
        src = format!(
            "{}link {name} {{\n    length = {length}\n    density = rho\n    EI = {ei}\n    discretize = {method}\n}}{}",
            &src[..i],
            &src[j + 1..]
        );
    }
    src
}

/// `modes(N)` on both links of the two-link arm (each link's clamped–free eigenfunctions with
/// what it carries lumped at its tip): at a pose, the first three flexible frequencies
/// converge to those of ritz:12 and elements:16 (which agree to 3e-6, the test above). They
/// are Rayleigh–Ritz bounds: never below the reference (beyond its own 3e-6), the error
/// never grows with N, and modes:8 is within 1e-6 (the third frequency: 0.29 at N = 2,
/// 1.6e-3 at 3, 8.9e-5 at 4, 2.9e-6 at 6, 2.9e-7 at 8). Mixed methods (upper arm modes:6,
/// forearm ritz:12) agree too, within 5e-6 of ritz:12 on both.
#[test]
fn modes_links_converge_with_the_other_methods() {
    let at = "shoulder = 0.2, elbow = 60 [deg]";
    // The natural frequencies of (K, M) at the pose only (no transfer functions: fast).
    let freq = |u: &str, f: &str| {
        let m = load(&both_links(u, f));
        let pose = Pose::parse(at, &m).expect("pose");
        let (nm, _) = flexdyn::pose::linear_model_at(&m, &pose).expect("linear model");
        flexdyn_runtime::modal::natural_frequencies(&nm.m, &nm.k)
            .expect("frequencies")
            .into_iter()
            .filter(|w| *w > 1e-6)
            .take(3)
            .collect::<Vec<f64>>()
    };
    let r12 = freq("ritz(degree = 12)", "ritz(degree = 12)");
    let e16 = freq("elements(16)", "elements(16)");
    assert_eq!(r12.len(), 3);
    let rel = |x: &[f64], k: usize| (x[k] - r12[k]) / r12[k];
    for k in 0..3 {
        assert!(rel(&e16, k).abs() < 3e-6, "mode {k}: {e16:?} vs {r12:?}");
    }
    let mut previous = [f64::INFINITY; 3];
    for n in [2, 3, 4, 6, 8] {
        let m = format!("modes({n})");
        let w = freq(&m, &m);
        for k in 0..3 {
            let e = rel(&w, k);
            assert!(e > -3e-6, "{m}, mode {k}: {} below {}", w[k], r12[k]);
            assert!(e <= previous[k] + 1e-9, "{m}, mode {k}: error {e:.2e} grew");
            previous[k] = e;
        }
    }
    assert!(previous.iter().all(|e| *e < 1e-6), "modes(8): {previous:?}");
    let mixed = freq("modes(6)", "ritz(degree = 12)");
    for k in 0..3 {
        assert!(rel(&mixed, k).abs() < 5e-6, "mixed, mode {k}: {mixed:?}");
    }
}

/// One `modes(N)` link in the floating-frame assembly (the chain code's basis: clamped at
/// the root, the payload at the tip; the rotor on the rigid angle): its flexible frequencies
/// converge to the exact poles of the hub–beam–payload system (`ExactBeam`, an independent
/// transcendental solution) — 6 modes to 1e-6 on the first three, 12 to 1e-8.
#[test]
fn a_modes_link_in_the_floating_frame_converges_to_the_exact_poles() {
    let (ir, rho, l, ei, mc, jc) = (0.05, 1.1, 0.9, 30.0, 0.4, 0.01);
    let exact = flexdyn_runtime::exact::ExactBeam::new(ir, rho, l, ei, mc)
        .and_then(|b| b.with_payload_inertia(jc))
        .and_then(|b| b.pole_frequencies(3))
        .expect("exact poles");
    for (n, tol) in [(6, 1e-6), (12, 1e-8)] {
        let m = load(&format!(
            "model r\nlink arm {{ length = {l} [m]; density = {rho} [kg/m]; EI = {ei} [N*m^2]; discretize = modes({n}) }}\n\
             actuator hub {{ inertia = {ir} [kg*m^2] }}\n\
             payload p {{ mass = {mc} [kg]; inertia = {jc} [kg*m^2] }}\n\
             chain = ground, hub, arm, p\ninput u = hub.torque\noutput y = hub.angle\n"
        ));
        let nm = chain::linear_model(&m, None).expect("chain assembly");
        let w = flexdyn_runtime::modal::natural_frequencies(&nm.m, &nm.k).expect("frequencies");
        let w: Vec<f64> = w.into_iter().filter(|w| *w > 1e-6).collect();
        for k in 0..3 {
            let e = (w[k] - exact[k]).abs() / exact[k];
            assert!(
                e < tol,
                "modes({n}), mode {k}: {} vs exact {}",
                w[k],
                exact[k]
            );
        }
    }
}

/// modes(N) links: M(q) symmetric positive definite at random poses with random
/// deflections (coordinates of the floating frames directly, not only equilibria).
#[test]
fn modes_links_have_a_positive_definite_mass_matrix() {
    let m = load(&both_links("modes(3)", "modes(4)"));
    let c = chain::Chain::new(&m).expect("chain");
    let n = c.dof();
    let mut seed = 0x51f1_5e11_a5a5_0f0fu64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..20 {
        let q: Vec<f64> = (0..n)
            .map(|i| {
                if c.coords[i].contains(".mode") {
                    0.05 * rnd()
                } else {
                    3.0 * rnd()
                }
            })
            .collect();
        let mm = c.at(&m, &q, &vec![0.0; n]).expect("at").linear.m;
        close("Mᵀ", &mm.transpose(), &mm, 1e-15);
        let lowest = mm.symmetric_eigen().eigenvalues.min();
        assert!(lowest > 0.0, "M not positive definite at {q:?}: {lowest}");
    }
}

/// The undamped, unforced two-link arm with modes(3) on both links, set spinning: its energy
/// ½q̇ᵀM(q)q̇ + ½qᵀKq is conserved by the nonlinear run to 1e-6 relative over 1 s
/// (integrator rtol 1e-8) while the elbow turns by more than 2 rad.
#[test]
fn modes_links_conserve_energy_in_a_large_motion() {
    let src = both_links("modes(3)", "modes(3)")
        .replace("viscous = 1.0 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
        .replace("viscous = 0.2 [N*m*s/rad]", "viscous = 0 [N*m*s/rad]")
        .replace(
            "    tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0\n    tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
            "    tau1 = 0\n    tau2 = 0\n    initial shoulder.angle.rate = 3 [rad/s]\n    initial elbow.angle.rate = -8 [rad/s]",
        )
        .replace("duration = 1.5 [s]", "duration = 1 [s]");
    let m = load(&src);
    let c = chain::Chain::new(&m).expect("chain");
    let mut energies = Vec::new();
    let mut strain = 0.0f64;
    let mut observe = |_t: f64, q: &[f64], qd: &[f64]| {
        let s = c.at(&m, q, &vec![0.0; q.len()]).expect("at");
        let (qv, qdv) = (
            nalgebra::DVector::from_column_slice(q),
            nalgebra::DVector::from_column_slice(qd),
        );
        let v = 0.5 * (qv.transpose() * &s.linear.k * &qv)[0];
        strain = strain.max(v);
        energies.push(0.5 * (qdv.transpose() * &s.linear.m * &qdv)[0] + v);
    };
    let settings = flexdyn::simulate::Settings {
        mode: Some(flexdyn::simulate::Mode::Nonlinear),
        ..Default::default()
    };
    let run = flexdyn::simulate::run(&m, &settings, &mut |_| {}, Some(&mut observe))
        .unwrap_or_else(|e| panic!("{e}"));
    let e0 = energies[0];
    assert!(e0 > 0.1, "the arm moves: E = {e0}");
    let drift = energies.iter().fold(0.0f64, |a, e| a.max((e - e0).abs())) / e0;
    assert!(drift < 1e-6, "energy drifts by {drift:.2e} of {e0}");
    let turned = run.record.y[1].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(turned > 2.0, "the elbow turns by {turned} rad");
    // The links bend: the strain energy exchanged (5.7e-4 of E) is 100 times the tolerance.
    assert!(
        strain > 1e-4 * e0,
        "strain energy at most {strain:e} of {e0:e}"
    );
}

/// examples/two_link_arm.flex (lumped upper arm, elements forearm, geared elastic elbow, under
/// gravity), against hand calculations that share nothing with the chain code:
/// * held horizontal, the static sag: the upper arm's 4 joints (k = EI₁/0.14 m, at 0.14 …
///   0.56 m) under the moments of its own weight, the tip load (elbow, forearm, gripper) and
///   the forearm's weight moment M₀; the reducer's twist M₀/Ke; the forearm a cantilever
///   under its weight and the gripper's. Tip deflections to 1e-3 (measured 1e-4: the hand
///   values ignore the deflected geometry);
/// * hanging, no holding torque and no deflection (1e-9), and the two pendulum frequencies
///   of the rigid double pendulum with the same masses, the reflected rotor n²Ir and the
///   lumped upper arm's inertia, det(K_g − ω²M) = 0: to 2e-3 (measured 5e-5 and 1.0e-3, the
///   elastic reducer and links lowering the second).
#[test]
fn the_two_link_arm_example_sags_and_hangs_as_by_hand() {
    let m = load(include_str!("../examples/two_link_arm.flex"));
    let (g, l1, l2, ei1, ei2, ke) = (9.81, 0.7, 0.5, 600.0, 90.0, 1500.0);
    let (mu, me, mf, mg, jg, ir, n, is): (f64, f64, f64, f64, f64, f64, f64, f64) =
        (1.6 * l1, 0.9, 1.0 * l2, 0.4, 0.002, 3e-5, 60.0, 0.3);
    // Held horizontal.
    let (_, held) = flexdyn::pose::linear_model_at(&m, &Pose::parse("shoulder = 0", &m).unwrap())
        .expect("held horizontal");
    let (wu, tip_load, m0) = (
        mu / l1 * g,
        (me + mf + mg) * g,
        g * (mf * l2 / 2.0 + mg * l2),
    );
    let moment = |x: f64| wu * (l1 - x).powi(2) / 2.0 + tip_load * (l1 - x) + m0;
    let k = ei1 / 0.14;
    let joints = [0.14, 0.28, 0.42, 0.56];
    let upper: f64 = joints.iter().map(|&x| moment(x) / k * (l1 - x)).sum();
    let slope: f64 = joints.iter().map(|&x| moment(x) / k).sum::<f64>() + m0 / ke;
    let fore = upper
        + slope * l2
        + mf / l2 * g * l2.powi(4) / (8.0 * ei2)
        + mg * g * l2.powi(3) / (3.0 * ei2);
    let dy = |name: &str| {
        held.tip_displacement
            .iter()
            .find(|t| t.0 == name)
            .map(|t| -t.2)
            .expect("tip")
    };
    for (name, want) in [("upper", upper), ("fore", fore)] {
        let got = dy(name);
        assert!(
            (got - want).abs() < 1e-3 * want,
            "{name}: sags {got} m, by hand {want} m"
        );
    }
    // Hanging.
    let (nm, hanging) =
        flexdyn::pose::linear_model_at(&m, &Pose::parse("shoulder = -90 [deg]", &m).unwrap())
            .expect("hanging");
    for (name, t) in &hanging.holding {
        assert!(t.abs() < 1e-9, "holding {name} = {t}");
    }
    for (name, dx, dy) in &hanging.tip_displacement {
        assert!(
            dx.abs() < 1e-9 && dy.abs() < 1e-9,
            "{name} moves by ({dx}, {dy})"
        );
    }
    let iu: f64 = [0.07, 0.21, 0.35, 0.49, 0.63]
        .iter()
        .map(|x| mu / 5.0 * x * x)
        .sum();
    let m11 = is + iu + (me + mf + mg) * l1 * l1 + ir * (1.0 - n).powi(2);
    let m22 = mf * l2 * l2 / 3.0 + mg * l2 * l2 + jg + ir * n * n;
    let m12 = (mf * l2 / 2.0 + mg * l2) * l1 + ir * n * (1.0 - n);
    let (k11, k22) = (g * (mu * l1 / 2.0 + (me + mf + mg) * l1), m0);
    // det([k11 − ω²m11, −ω²m12; −ω²m12, k22 − ω²m22]) = 0, a quadratic in ω².
    let (a, b, c) = (m11 * m22 - m12 * m12, -(k11 * m22 + k22 * m11), k11 * k22);
    let disc = (b * b - 4.0 * a * c).sqrt();
    let pendulum = [
        ((-b - disc) / (2.0 * a)).sqrt(),
        ((-b + disc) / (2.0 * a)).sqrt(),
    ];
    let w = flexdyn_runtime::modal::natural_frequencies(&nm.m, &nm.k).expect("frequencies");
    for (k, want) in pendulum.iter().enumerate() {
        assert!(
            (w[k] - want).abs() < 2e-3 * want,
            "pendulum mode {k}: {} vs {want}",
            w[k]
        );
    }
    assert!(w[2] > 20.0 * w[1], "the elastic modes lie far above: {w:?}");
}

/// `--method modes:3` on examples/two_link.flex: every link becomes a `modes` link, and the
/// file's `bend = upper.joint(1).deflection`, which only a lumped upper arm has, is a located
/// error (exit 2, at the output's path) rather than a failure at evaluation; without it the
/// chain assembles.
#[test]
fn a_joint_deflection_of_a_continuous_link_is_a_located_error() {
    let src = include_str!("../examples/two_link.flex");
    let m = load(src);
    let modes: flexdyn::Method = "modes:3".parse().expect("method");
    let applied = modes.apply(&m).expect("apply").model;
    let err = chain::Chain::new(&applied).expect_err("bend is a lumped output");
    assert_eq!(err.exit_code(), 2);
    let flexdyn::Error::Model(d) = err else {
        panic!("not located: {err}")
    };
    assert_eq!(d.0.len(), 1);
    let at = d.0[0].span;
    assert_eq!(&src[at.start..at.end], "upper.joint(1).deflection");
    assert!(d.0[0].message.contains("`bend`") && d.0[0].message.contains("modes:3"));
    let without = modes
        .apply(&load(&src.replace("output bend", "# output bend")))
        .expect("apply")
        .model;
    let c = chain::Chain::new(&without).expect("chain");
    assert!(
        c.coords.iter().any(|n| n == "upper.mode3"),
        "{:?}",
        c.coords
    );
}

/// A small motion about a held pose under gravity, with continuous links (upper arm modes(3),
/// forearm elements(3)): the nonlinear run from the equilibrium at (−60°, 25°) and the linear
/// run about it differ, in both joint angles, by a gap that shrinks as ε² with the
/// disturbance ε (halving ε divides it by 3 … 5; measured 3.9) and stays below 1e-3 of the
/// motion (measured 5.7e-4 of 9.2e-4 rad).
#[test]
fn a_small_motion_of_continuous_links_follows_the_linearisation() {
    use flexdyn::simulate::Mode;
    let model = |eps: f64| {
        load(
            &both_links("modes(3)", "elements(3)")
                .replace(
                    "chain = ground, shoulder, upper, elbow, fore, gripper",
                    "chain = ground, shoulder, upper, elbow, fore, gripper\ngravity = 9.81 [m/s^2]",
                )
                .replace(
                    "tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0",
                    &format!("tau1 = if t < 0.1 then {eps} else 0"),
                )
                .replace(
                    "tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0",
                    &format!("tau2 = {eps} * sin(2 * pi * t / 0.3 [s])"),
                )
                .replace("duration = 1.5 [s]", "duration = 0.4 [s]"),
        )
    };
    let run = |m: &flexdyn::dsl::Model, mode: Mode| {
        let settings = flexdyn::simulate::Settings {
            mode: Some(mode),
            at: Some(Pose::parse("shoulder=-60 [deg], elbow=25 [deg]", m).expect("pose")),
            ..Default::default()
        };
        flexdyn::simulate::run(m, &settings, &mut |_| {}, None).unwrap_or_else(|e| panic!("{e}"))
    };
    let gap = |eps: f64| {
        let m = model(eps);
        let (nl, li) = (run(&m, Mode::Nonlinear), run(&m, Mode::Linear));
        let (mut motion, mut diff) = (0.0f64, 0.0f64);
        for i in 0..2 {
            for k in 0..nl.record.t.len() {
                motion = motion.max((li.record.y[i][k] - li.record.y[i][0]).abs());
                diff = diff.max((nl.record.y[i][k] - li.record.y[i][k]).abs());
            }
        }
        (motion, diff)
    };
    let (m1, d1) = gap(0.02);
    let (_, d2) = gap(0.01);
    assert!(m1 > 1e-4, "the disturbance moves the arm: {m1}");
    assert!(d1 < 1e-3 * m1, "gap {d1} against motion {m1}");
    let ratio = d1 / d2;
    assert!(
        (3.0..5.0).contains(&ratio),
        "gap ratio {ratio} ({d1} / {d2})"
    );
}

/// The reference's samples (t, q1, q2) from `tests/reference/two_link_swing_exudyn.csv`.
fn exudyn_swing() -> Vec<[f64; 3]> {
    include_str!("reference/two_link_swing_exudyn.csv")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('t'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().expect("number")).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// The swing's torques: +4 N·m on both joints to 0.6 s, −4 N·m after.
struct BangBang;

impl flexdyn::runtime::sim::Inputs for BangBang {
    fn count(&self) -> usize {
        2
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        out.fill(if t < 0.6 { 4.0 } else { -4.0 });
    }
    fn switches(&self, t0: f64, t1: f64) -> Vec<f64> {
        if t0 < 0.6 && 0.6 < t1 {
            vec![0.6]
        } else {
            Vec::new()
        }
    }
    fn constant_near(&self, _t: f64) -> bool {
        true
    }
}

/// max |Δq1|, max |Δq2| of a nonlinear run of the swing with `elements(N)` per link against
/// the Exudyn reference's 121 samples (SDIRK4 at rtol 1e-6, atol 1e-8, position norm).
fn swing_against_exudyn(elements: usize) -> (f64, f64) {
    use flexdyn::runtime::sim;
    let src = include_str!("models/two_link_swing_elements.flex")
        .replace("elements(8)", &format!("elements({elements})"));
    let m = load(&src);
    let mech = chain::ChainMechanics::new(&m).expect("chain");
    let n = chain::Chain::new(&m).expect("chain").dof();
    // As `simulate` runs such chains: SDIRK4 at its default tolerances, position error norm.
    let options = sim::nonlinear::NonlinearOptions {
        norm: sim::sdirk::ErrorNorm::Positions,
        max_wall: None,
        ..Default::default()
    };
    let zero = vec![0.0; n];
    let grid = sim::Grid {
        dt: 0.01,
        count: 121,
    };
    let rec = sim::nonlinear::run(
        &mech,
        &[],
        &BangBang,
        &zero,
        &zero,
        grid,
        options,
        &mut |_| {},
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let (i1, i2) = (
        m.outputs.iter().position(|o| o.name == "q1").expect("q1"),
        m.outputs.iter().position(|o| o.name == "q2").expect("q2"),
    );
    let reference = exudyn_swing();
    assert_eq!(reference.len(), 121);
    let (mut d1, mut d2) = (0.0f64, 0.0f64);
    for (k, [t, q1, q2]) in reference.into_iter().enumerate() {
        assert!((rec.t[k] - t).abs() < 1e-9, "sample {k} at {} s", rec.t[k]);
        d1 = d1.max((rec.y[i1][k] - q1).abs());
        d2 = d2.max((rec.y[i2][k] - q2).abs());
    }
    let turned = rec.y[i2].iter().fold(0.0f64, |a, v| a.max(v.abs()));
    assert!(turned > 2.0, "the elbow turns by {turned} rad");
    (d1, d2)
}

/// Issue 15's comparison against an independent flexible-multibody simulation: the two-link
/// swing of `tests/models/two_link_swing_elements.flex` (elements(8) per link, nonlinear)
/// against Exudyn's geometrically exact ANCF cables (16 elements per link, converged to
/// ~1e-5 / 5e-5 rad; `tests/reference/two_link_swing_exudyn.py`) at its 121 samples over
/// 1.2 s: within 3e-4 rad in both joint angles (measured 5.1e-5 and 2.7e-4; without the links'
/// foreshortening 2.2e-3 and 5.0e-3). The chain's own mechanics (`ChainMechanics`) as
/// `simulate` runs chains with continuous links: SDIRK4 with the position error norm (Radau5
/// at rtol 1e-5 … 1e-7 gives the same figures to 1e-7 rad). It is the criterion
/// itself, so it runs with the suite although it takes some 4 s in the test profile.
#[test]
fn the_swing_by_elements_8_agrees_with_exudyn() {
    let (d1, d2) = swing_against_exudyn(8);
    eprintln!("elements(8) vs Exudyn: max |dq1| {d1:.2e}, max |dq2| {d2:.2e} rad");
    assert!(d1 < 3e-4 && d2 < 3e-4, "off by {d1:.2e} / {d2:.2e} rad");
}

/// The same swing with elements(4) per link (1 s): 5.3e-5 rad on the shoulder and 5.8e-4 on
/// the elbow from Exudyn (the elbow, measured from the upper link's tip tangent, carries the
/// coarser discretisation); without foreshortening 2.2e-3 and 5.2e-3 (measured).
#[test]
fn the_swing_by_elements_4_follows_exudyn() {
    let (d1, d2) = swing_against_exudyn(4);
    assert!(d1 < 1e-4 && d2 < 7e-4, "off by {d1:.2e} / {d2:.2e} rad");
}

/// The foreshortening's centrifugal stiffening, against the rotating-cantilever result: a
/// uniform link (ρ = l = EI = 1; elements(12), ritz(degree = 12), modes(8)) whose root turns at a constant rate Ω (the
/// root angle prescribed), linearised in its floating frame about η = 0, θ̇ = Ω: the
/// deflection's stiffness is K_ee + ∂h_η/∂η = K_ee + Ω²(D − M_ee). Bending in the plane of
/// rotation obeys EI w'''' − (T w')' − ρΩ²w = ρω²w with the centrifugal tension
/// T(x) = ρΩ²(l² − x²)/2, so its frequencies are λ² = λ_flap² − Ω² with λ_flap those of the
/// flapwise rotating cantilever (the same equation without −ρΩ²w), tabulated by Hodges and
/// Rutkowski (AIAA J. 19, 1981) and Wright et al. (J. Appl. Mech. 49, 1982) in units of
/// √(EI/ρl⁴): Ω = 1: 3.6816, 22.1810; Ω = 5: 6.4495, 25.4461; Ω = 10: 11.2023, 33.6404
/// (reproduced to 1e-4 by an independent Ritz solution of the flapwise problem, x² … x¹¹).
/// Without the term the first frequency at Ω = 10 would be imaginary (λ² = 3.516² − 100).
/// Tolerance 2e-4 relative: the table's five digits, amplified by λ_flap²/λ² ≤ 5.
#[test]
fn a_spinning_link_is_stiffened_as_the_rotating_cantilever() {
    for method in ["elements(12)", "ritz(degree = 12)", "modes(8)"] {
        spinning_link(method);
    }
}

fn spinning_link(method: &str) {
    let m = load(&format!(
        "model spin\nlink beam {{ length = 1 [m]; density = 1 [kg/m]; EI = 1 [N*m^2]; \
         discretize = {method} }}\nactuator hub {{ inertia = 0.1 [kg*m^2] }}\n\
         chain = ground, hub, beam\ninput tau = hub.torque\noutput a = hub.angle\n"
    ));
    let c = chain::Chain::new(&m).expect("chain");
    let n = c.dof();
    for (omega, table) in [
        (1.0, [3.6816, 22.1810]),
        (5.0, [6.4495, 25.4461]),
        (10.0, [11.2023, 33.6404]),
    ] {
        let mut q = vec![0.0; n];
        q[0] = 0.7;
        let mut qd = vec![0.0; n];
        qd[0] = omega;
        let w = frame_frequencies(&c, &m, &q, &qd);
        for (i, flap) in table.iter().enumerate() {
            let want = (flap * flap - omega * omega).sqrt();
            let got = w[i];
            assert!(
                (got / want - 1.0).abs() < 2e-4,
                "{method}, Ω = {omega}: mode {} at {got} rad/s, rotating cantilever {want}",
                i + 1
            );
        }
    }
}

/// The frequencies of a single continuous link's deflection with its root angle held,
/// linearised at (q, q̇) in its floating frame: M_ee and K_ee + ∂(h + g)_η/∂η (central
/// differences of the exact h and ∂V_g/∂q), in rad/s, ascending.
fn frame_frequencies(c: &chain::Chain, m: &flexdyn::dsl::Model, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let e = c.dof() - 1;
    let s0 = c.at(m, q, qd).expect("at");
    let mass = s0.linear.m.view((1, 1), (e, e)).into_owned();
    let mut k = s0.linear.k.view((1, 1), (e, e)).into_owned();
    let step = 1e-6;
    for j in 0..e {
        let (mut up, mut down) = (q.to_vec(), q.to_vec());
        up[1 + j] += step;
        down[1 + j] -= step;
        let (su, sd) = (
            c.at(m, &up, qd).expect("at"),
            c.at(m, &down, qd).expect("at"),
        );
        let (fu, fd) = (&su.h + &su.gravity, &sd.h + &sd.gravity);
        for i in 0..e {
            k[(i, j)] += (fu[1 + i] - fd[1 + i]) / (2.0 * step);
        }
    }
    let asym = (&k - k.transpose()).amax() / k.amax();
    assert!(asym < 1e-8, "the frame's stiffness is symmetric: {asym:e}");
    let l = mass.cholesky().expect("M_ee positive definite").l();
    let li = l.try_inverse().expect("L");
    let a = &li * &k * li.transpose();
    let mut w: Vec<f64> = a
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .map(|v| v.sqrt())
        .collect();
    w.sort_by(f64::total_cmp);
    w
}

/// Gravity's geometric stiffness through the foreshortening, on a link hanging from a held
/// root (ρ = l = EI = 1, g = 20; elements(24), ritz(degree = 12), modes(8); root angle −90°, an equilibrium with η = 0): its tension
/// T(x) = ρg(l − x) gives EI w'''' − (T w')' = ρω²w, whose first two frequencies are 6.597772
/// and 25.644658 rad/s (an independent Ritz solution of that equation, shifted-Legendre w'' of
/// degree < 12, 16 and 20 agreeing to 1e-8; 3.516015 and 22.034492 without the tension).
/// The stiffness is ∂g/∂q by differences of the exact gradient, as `flexdyn::pose` takes it
/// at an equilibrium. Measured: elements(24) 1e-7 and 9e-7 (elements(12): 2e-6 and 1.4e-5, the
/// h⁴ of cubic elements), ritz(degree = 12) 6e-9, modes(8) 9e-6; tolerance 2e-5 relative.
#[test]
fn a_hanging_link_is_stiffened_by_its_weight() {
    for method in ["elements(24)", "ritz(degree = 12)", "modes(8)"] {
        let m = load(&format!(
            "model hang\nlink beam {{ length = 1 [m]; density = 1 [kg/m]; EI = 1 [N*m^2]; \
             discretize = {method} }}\nactuator hub {{ inertia = 0.1 [kg*m^2] }}\n\
             chain = ground, hub, beam\ngravity = 20 [m/s^2]\ninput tau = hub.torque\n\
             output a = hub.angle\n"
        ));
        let c = chain::Chain::new(&m).expect("chain");
        let rest = vec![0.0; c.dof()];
        let mut q = rest.clone();
        q[0] = -std::f64::consts::FRAC_PI_2;
        let s = c.at(&m, &q, &rest).expect("at");
        assert!(
            s.gravity.amax() < 1e-12,
            "hanging is an equilibrium: {}",
            s.gravity
        );
        let w = frame_frequencies(&c, &m, &q, &rest);
        for (got, want) in w.iter().zip([6.597772, 25.644658]) {
            assert!(
                (got / want - 1.0).abs() < 2e-5,
                "{method}: {got} rad/s, the hanging beam's {want}"
            );
        }
    }
}

/// The nonlinear integrator's assembly (`ChainMechanics` through `Chain::equations`: no
/// allocation, each body's Jacobian by its nonzero columns, the masses at a tip summed before
/// their rank-2 update, K, D, B by their nonzeros) against the full snapshot `Chain::at`, a
/// second implementation of the same equations, at 20 random states of each model: M(q),
/// h + ∂V_g/∂q and f = B u − h − ∂V_g/∂q − D q̇ − K q within 1e-13 of their largest
/// entries (rounding of sums taken in another order), and `mass` alone the same M. The models:
/// the elements(8) swing (no gravity), the two-link arm example (a lumped upper link, an
/// elastic reducer's rotor coordinate, a payload's inertia, gravity, modal damping), and the
/// swing under gravity with a modes(4) upper link and a ritz(degree = 5) forearm.
#[test]
fn the_integrators_assembly_is_the_snapshots() {
    use flexdyn::runtime::sim::nonlinear::Mechanics;
    let swing = include_str!("models/two_link_swing_elements.flex");
    let mixed =
        swing
            .replacen("elements(8)", "modes(4)", 1)
            .replacen("elements(8)", "ritz(degree = 5)", 1)
            + "gravity = 9.81 [m/s^2]\n";
    let models = [
        load(swing),
        load(include_str!("../examples/two_link_arm.flex")),
        load(&mixed),
    ];
    let mut seed = 0x9E37_79B9_7F4A_7C15u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for m in &models {
        let c = chain::Chain::new(m).expect("chain");
        let mech = chain::ChainMechanics::new(m).expect("chain");
        let n = c.dof();
        let angle = |i: usize| {
            let name = &c.coords[i];
            name.ends_with(".angle") || name.ends_with(".rotor") || name.contains(".part")
        };
        let mut work = chain::Work::default();
        for _ in 0..20 {
            let q: Vec<f64> = (0..n)
                .map(|i| if angle(i) { 3.0 * rnd() } else { 0.02 * rnd() })
                .collect();
            let qd: Vec<f64> = (0..n)
                .map(|i| if angle(i) { 5.0 * rnd() } else { 0.5 * rnd() })
                .collect();
            let u: Vec<f64> = (0..m.inputs.len()).map(|_| 4.0 * rnd()).collect();
            let s = c.at(m, &q, &qd).expect("at");
            let lin = &s.linear;
            let mut mm = DMatrix::zeros(n, n);
            let mut hg = vec![0.0; n];
            c.equations(m, &q, Some(&qd), &mut work, mm.as_mut_slice(), &mut hg);
            close("M", &mm, &lin.m, 1e-13);
            let want_hg = &s.h + &s.gravity;
            close(
                "h + ∂V_g/∂q",
                &DMatrix::from_column_slice(n, 1, &hg),
                &DMatrix::from_column_slice(n, 1, want_hg.as_slice()),
                1e-13,
            );
            let (qv, qdv) = (
                nalgebra::DVector::from_column_slice(&q),
                nalgebra::DVector::from_column_slice(&qd),
            );
            let want_f = &lin.b * nalgebra::DVector::from_column_slice(&u)
                - want_hg
                - &lin.d * qdv
                - &lin.k * qv;
            let mut f = vec![0.0; n];
            mech.mass_forces(&q, &qd, &u, &mut mm, &mut f);
            close("M", &mm, &lin.m, 1e-13);
            close(
                "f",
                &DMatrix::from_column_slice(n, 1, &f),
                &DMatrix::from_column_slice(n, 1, want_f.as_slice()),
                1e-13,
            );
            let mut f_alone = vec![0.0; n];
            mech.forces(&q, &qd, &u, &mut f_alone);
            assert_eq!(f, f_alone, "forces alone");
            let mut m_alone = DMatrix::zeros(n, n);
            mech.mass(&q, &mut m_alone);
            assert_eq!(mm, m_alone, "mass alone");
        }
    }
}
