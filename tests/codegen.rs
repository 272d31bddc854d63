//! Generated code against independent routes: the matrices `dsl::derive` gives, evaluated by
//! the expression interpreter (`Expr::eval`, which shares nothing with the code generator
//! but the derivation), at the file's values and at random configurations; the linear model
//! the command line builds (`flexdyn::pipeline::linear_model`) for every example and method,
//! at the file's values and at changed parameters; and the seed's printed poles
//! (reference-values.md, table 3.1).
// The references here are computed independently of the runtime, with nalgebra's own
// decompositions (the checked wrappers of runtime::linalg are what is under test).
#![allow(clippy::disallowed_methods)]

use flexdyn::dsl::derive::{Derived, derive};
use flexdyn::dsl::sym::{Env, Expr};
use flexdyn::nalgebra::{DMatrix, SVector};
use flexdyn::runtime::model::{MechanicalModel, ModelError};

flexdyn::model!("examples/seed_arm.flex");
flexdyn::model!("examples/seed_arm_friction.flex");
flexdyn::model!("examples/seed_arm_pd.flex");
flexdyn::model!("examples/two_link.flex");
flexdyn::model!("examples/harmonic_drive.flex");
flexdyn::model!("examples/seed_rigid.flex");
flexdyn::model!("examples/uniform10.flex");
flexdyn::model!("examples/seed_lumped_uniform.flex");
flexdyn::model!("tests/models/hanging.flex");
flexdyn::model!("examples/seed_ritz.flex");
flexdyn::model!("examples/seed_ritz_shapes.flex");
flexdyn::model!("examples/seed_elements.flex");
flexdyn::model!("examples/seed_modes.flex");
flexdyn::model!("tests/ui/models/ritz_cosine.flex");
flexdyn::model!("tests/ui/models/modes_gear.flex");
flexdyn::model!("examples/two_link_arm.flex");

fn derived(path: &str) -> (flexdyn::dsl::Model, Derived) {
    let full = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path);
    let bytes = std::fs::read(&full).expect("model file");
    let l = flexdyn::dsl::load_bytes(path, &bytes).unwrap_or_else(|e| panic!("{}", e.render()));
    let d = derive(&l.model).expect("derives");
    (l.model, d)
}

/// Evaluate symbolic entries at the file's parameters and the given q, q̇.
fn eval(m: &flexdyn::dsl::Model, e: &[Vec<Expr>], q: &[f64], qd: &[f64]) -> DMatrix<f64> {
    let p = m.param_values();
    let env = Env {
        params: &p,
        q,
        qd,
        t: 0.0,
    };
    let (r, c) = (e.len(), e.first().map_or(0, Vec::len));
    DMatrix::from_fn(r, c, |i, j| e[i][j].eval(&env))
}

fn column(v: Vec<Expr>) -> Vec<Vec<Expr>> {
    v.into_iter().map(|e| vec![e]).collect()
}

/// Entry by entry, relative to the largest entry of the expected matrix.
fn assert_close(what: &str, got: &DMatrix<f64>, want: &DMatrix<f64>, tol: f64) {
    assert_eq!(got.shape(), want.shape(), "{what}: shape");
    let scale = want.iter().fold(0.0f64, |a, x| a.max(x.abs())).max(1e-300);
    for (g, w) in got.iter().zip(want.iter()) {
        assert!(
            (g - w).abs() <= tol * scale,
            "{what}: {g} vs {w} (scale {scale})\ngot {got}\nwant {want}"
        );
    }
}

/// A small deterministic generator (no dependency): uniform in [-a, a].
struct Lcg(u64);

impl Lcg {
    fn next(&mut self, a: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let u = (self.0 >> 11) as f64 / (1u64 << 53) as f64;
        a * (2.0 * u - 1.0)
    }
    fn vec(&mut self, n: usize, a: f64) -> Vec<f64> {
        (0..n).map(|_| self.next(a)).collect()
    }
}

/// The trait's matrices (generated code) against derive + `Expr::eval`, at rest and at
/// random configurations; the nonlinear terms against the derived expressions at q, q̇.
fn check_model(path: &str, model: &dyn MechanicalModel) {
    let (m, d) = derived(path);
    let n = d.dof();
    assert_eq!(model.dof(), n, "{path}");
    assert_eq!(model.coordinates(), d.coords.as_slice(), "{path}");
    let lin = d.linearize();
    let z = vec![0.0; n];
    let tol = 1e-12;
    assert_close("M(0)", &model.mass(&z), &eval(&m, &lin.mass, &z, &z), tol);
    assert_close(
        "K",
        &model.stiffness(),
        &eval(&m, &d.stiffness, &z, &z),
        tol,
    );
    assert_close("D", &model.damping(), &eval(&m, &d.damping, &z, &z), tol);
    assert_close("B", &model.input(), &eval(&m, &d.input, &z, &z), tol);
    assert_close(
        "Cq",
        &model.output_position(),
        &eval(&m, &lin.cq, &z, &z),
        tol,
    );
    assert_close("Cv", &model.output_rate(), &eval(&m, &lin.cv, &z, &z), tol);
    let k_lin = model.stiffness() + model.gravity_stiffness();
    assert_close("K + Kg", &k_lin, &eval(&m, &lin.stiffness, &z, &z), tol);
    let mut rng = Lcg(0x5eed ^ n as u64);
    let mq = d.mass_matrix();
    let (h, g) = (column(d.velocity_terms()), column(d.gravity_forces()));
    let y = column(d.outputs.clone());
    for _ in 0..20 {
        let q = rng.vec(n, 3.0);
        let qd = rng.vec(n, 5.0);
        assert_close("M(q)", &model.mass(&q), &eval(&m, &mq, &q, &qd), tol);
        let hv = DMatrix::from_column_slice(n, 1, model.velocity_terms(&q, &qd).as_slice());
        assert_close("h(q, qd)", &hv, &eval(&m, &h, &q, &qd), tol);
        let gv = DMatrix::from_column_slice(n, 1, model.gravity(&q).as_slice());
        assert_close("gravity(q)", &gv, &eval(&m, &g, &q, &qd), tol);
        let ny = d.outputs.len();
        let yv = DMatrix::from_column_slice(ny, 1, model.output(&q, &qd).as_slice());
        assert_close("y(q, qd)", &yv, &eval(&m, &y, &q, &qd), tol);
        let a = rng.vec(n, 50.0);
        check_tangent(path, model, &q, &qd, &a);
    }
}

/// The generated `nonlinear_tangent` against central differences of the generated M, h and
/// gravity (themselves checked against the derivation above): ∂(M a + h + g)/∂q and ∂h/∂q̇,
/// step 1e-5, to 1e-7 of the largest entry (the differences' truncation, ~1e-10, and
/// rounding, ~1e-11, are far below).
fn check_tangent(path: &str, model: &dyn MechanicalModel, q: &[f64], qd: &[f64], a: &[f64]) {
    let n = q.len();
    let (kq, kv) = model
        .nonlinear_tangent(q, qd, a)
        .unwrap_or_else(|| panic!("{path}: a lumped chain's module has its tangents"));
    let r = |q: &[f64], qd: &[f64]| {
        model.mass(q) * flexdyn::nalgebra::DVector::from_column_slice(a)
            + model.velocity_terms(q, qd)
            + model.gravity(q)
    };
    let step = 1e-5;
    let mut want_q = DMatrix::zeros(n, n);
    let mut want_v = DMatrix::zeros(n, n);
    for k in 0..n {
        let (mut qp, mut qm) = (q.to_vec(), q.to_vec());
        qp[k] += step;
        qm[k] -= step;
        want_q.set_column(k, &((r(&qp, qd) - r(&qm, qd)) / (2.0 * step)));
        let (mut vp, mut vm) = (qd.to_vec(), qd.to_vec());
        vp[k] += step;
        vm[k] -= step;
        let dh = (model.velocity_terms(q, &vp) - model.velocity_terms(q, &vm)) / (2.0 * step);
        want_v.set_column(k, &dh);
    }
    assert_close(&format!("{path}: ∂r/∂q"), &kq, &want_q, 1e-7);
    assert_close(&format!("{path}: ∂h/∂q̇"), &kv, &want_v, 1e-7);
}

/// The stiff integrator takes a generated module's tangents: the two-link swing from the
/// generated module against the same module with `nonlinear_tangent` hidden (its Newton
/// matrix then by differences) — the same motion to the tolerance, in fewer evaluations (a
/// refresh costs one tangent instead of 2n + 1 evaluations).
#[test]
fn generated_tangents_drive_the_nonlinear_integrator() {
    use flexdyn::runtime::sim::experiment::{Experiment, Laws};
    use flexdyn::simulate::{Mode, run_mechanical};

    /// Every method of the module but its tangents.
    struct Differenced(two_link::Params);
    impl MechanicalModel for Differenced {
        fn name(&self) -> &str {
            self.0.name()
        }
        fn dof(&self) -> usize {
            self.0.dof()
        }
        fn coordinates(&self) -> &[&str] {
            self.0.coordinates()
        }
        fn inputs(&self) -> &[&str] {
            self.0.inputs()
        }
        fn outputs(&self) -> &[&str] {
            MechanicalModel::outputs(&self.0)
        }
        fn mass(&self, q: &[f64]) -> DMatrix<f64> {
            self.0.mass(q)
        }
        fn velocity_terms(&self, q: &[f64], qd: &[f64]) -> flexdyn::nalgebra::DVector<f64> {
            self.0.velocity_terms(q, qd)
        }
        fn gravity(&self, q: &[f64]) -> flexdyn::nalgebra::DVector<f64> {
            MechanicalModel::gravity(&self.0, q)
        }
        fn stiffness(&self) -> DMatrix<f64> {
            self.0.stiffness()
        }
        fn gravity_stiffness(&self) -> DMatrix<f64> {
            self.0.gravity_stiffness()
        }
        fn damping(&self) -> DMatrix<f64> {
            self.0.damping()
        }
        fn input(&self) -> DMatrix<f64> {
            self.0.input()
        }
        fn output_position(&self) -> DMatrix<f64> {
            self.0.output_position()
        }
        fn output_rate(&self) -> DMatrix<f64> {
            self.0.output_rate()
        }
        fn output(&self, q: &[f64], qd: &[f64]) -> flexdyn::nalgebra::DVector<f64> {
            self.0.output(q, qd)
        }
    }

    let p = two_link::Params::default();
    let swing = two_link::experiments::Swing(p);
    let run = |model: &dyn MechanicalModel| {
        run_mechanical(
            model,
            &Laws(&swing),
            swing.grid(),
            Mode::Nonlinear,
            None,
            None,
            &mut |_| {},
            None,
        )
        .expect("swing")
    };
    let with = run(&p);
    let without = run(&Differenced(p));
    let d = record_difference(&with, &without);
    assert!(d <= 1e-5, "the runs differ by {d:e} of each output's peak");
    let n = p.dof();
    assert!(
        with.stats.evaluations + 2 * n <= without.stats.evaluations,
        "evaluations with the tangents {} against {} by differences",
        with.stats.evaluations,
        without.stats.evaluations
    );
}

#[test]
fn generated_matrices_equal_derive_and_eval() {
    check_model("examples/seed_arm.flex", &seed_arm::Params::default());
    check_model("examples/two_link.flex", &two_link::Params::default());
    check_model(
        "examples/harmonic_drive.flex",
        &harmonic_drive::Params::default(),
    );
    check_model("examples/seed_rigid.flex", &seed_rigid::Params::default());
    check_model("examples/uniform10.flex", &uniform10::Params::default());
    check_model(
        "examples/seed_lumped_uniform.flex",
        &seed_lumped_uniform::Params::default(),
    );
    check_model("tests/models/hanging.flex", &hanging::Params::default());
}

#[test]
fn fixed_size_functions_agree_with_the_trait() {
    let p = seed_arm::Params::default();
    let q = SVector::<f64, { seed_arm::DOF }>::new(0.3, -0.2, 0.7, 1.1);
    let m = seed_arm::mass_matrix(&p, &q);
    let via_trait = p.mass(q.as_slice());
    assert_eq!(m.as_slice(), via_trait.as_slice());
    // M is symmetric and positive definite away from rest too.
    assert_eq!(m, m.transpose());
    assert!(m.cholesky().is_some());
}

#[test]
fn params_default_to_the_file_and_derived_ones_follow_the_fields() {
    let p = seed_arm::Params::default();
    assert_eq!((p.l, p.e, p.h, p.rho), (1.61, 0.005, 0.1, 2700.0));
    assert_eq!((p.EI, p.Ir, p.mc, p.cr), (77.0, 0.37568, 6.1, 2.56));
    let mut u = uniform10::Params::default();
    // m_b = ρ·h·l·e = 2.1735 kg (reference-values.md).
    assert!((u.mb() - 2.1735).abs() < 1e-12);
    assert!((u.c() - 0.0128).abs() < 1e-15);
    u.l *= 2.0;
    assert!((u.mb() - 2.0 * 2.1735).abs() < 1e-12);
    // The same file with l = 3.22 m, derived and evaluated by the interpreter.
    let text = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/uniform10.flex"),
    )
    .expect("model file");
    let longer = flexdyn::dsl::load_str("u.flex", &text.replace("1.61 [m]", "3.22 [m]"))
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let d = derive(&longer.model).expect("derives");
    let z = vec![0.0; d.dof()];
    let want = eval(&longer.model, &d.linearize().mass, &z, &z);
    assert_close("M(0), l doubled", &u.mass(&z), &want, 1e-12);
    // A keyword of Rust as a parameter name (`as`) is a raw identifier.
    let hd = harmonic_drive::Params::default();
    assert_eq!(hd.r#as, 0.056);
    assert_eq!(hd.n, 80.0);
}

#[test]
fn names_and_sizes() {
    assert_eq!(seed_arm::NAME, "seed_arm");
    assert_eq!(seed_arm::DOF, 4);
    assert_eq!(seed_arm::NX, 8);
    assert_eq!(
        seed_arm::COORDINATES,
        ["motor.angle", "blade.part2", "blade.part3", "blade.part4"]
    );
    assert_eq!(seed_arm::INPUTS, ["torque"]);
    assert_eq!(seed_arm::OUTPUTS, ["rotor", "load_angle"]);
    assert_eq!(two_link::NU, 2);
    assert_eq!(uniform10::DOF, 11);
    assert_eq!(harmonic_drive::COORDINATES[0], "motor.rotor");
}

/// Table 3.1 of the seed, 3 joints: −2.84403 ± 250.02982i, −0.74609 ± 55.64809i,
/// −2.64794 ± 17.55971i, −0.142457, 0.
#[test]
fn seed_arm_poles_match_the_seed() {
    let p = seed_arm::Params::default();
    let poles = p.poles().expect("poles");
    let want = [
        (-2.84403, -250.02982),
        (-0.74609, -55.64809),
        (-2.64794, -17.55971),
        (-0.142457, 0.0),
        (0.0, 0.0),
        (-2.64794, 17.55971),
        (-0.74609, 55.64809),
        (-2.84403, 250.02982),
    ];
    assert_eq!(poles.len(), want.len());
    for (re, im) in want {
        let near = poles.iter().any(|p| {
            (p.re - re).abs() < 2e-5 * (1.0 + re.abs())
                && (p.im - im).abs() < 2e-5 * (1.0 + im.abs())
        });
        assert!(near, "pole {re} {im}i not among {poles:?}");
    }
    // The fixed-size state space (M⁻¹ by Cholesky inverse) is the trait's (the runtime's
    // linear analysis, by Cholesky solves), to rounding.
    let ss = seed_arm::state_space(&p).expect("state space");
    let (fixed, dynamic) = (ss.to_dynamic(), p.state_space().expect("state space"));
    assert_close("seed_arm A", &fixed.a, &dynamic.a, 1e-12);
    assert_close("seed_arm B", &fixed.b, &dynamic.b, 1e-12);
    assert_close("seed_arm C", &fixed.c, &dynamic.c, 0.0);
    // Lower rows of B for 3 joints (reference-values.md): 2.6311, −1.5798, 1.2313, −1.6031.
    for (i, b) in [2.6311, -1.5798, 1.2313, -1.6031].iter().enumerate() {
        assert!(
            (ss.B[(4 + i, 0)] - b).abs() < 1e-4,
            "B[{}] = {}",
            4 + i,
            ss.B[(4 + i, 0)]
        );
    }
}

#[test]
fn gravity_out_of_equilibrium_is_refused_and_accelerations_follow_newton() {
    let p = hanging::Params::default();
    assert!(matches!(
        hanging::state_space(&p),
        Err(ModelError::NotAnEquilibrium { .. })
    ));
    assert!(matches!(
        p.state_space(),
        Err(ModelError::NotAnEquilibrium { .. })
    ));
    // Hanging straight down (q = −π/2 for both) is an equilibrium: no acceleration.
    let down = [-std::f64::consts::FRAC_PI_2; 2];
    let a = p
        .acceleration(&down, &[0.0; 2], &[0.0])
        .expect("acceleration");
    assert!(a.iter().all(|x| x.abs() < 1e-12), "{a}");
    // Horizontal, at rest: the torque gravity exerts on the motor axis makes the arm fall
    // (negative angular acceleration).
    let a = p
        .acceleration(&[0.0; 2], &[0.0; 2], &[0.0])
        .expect("acceleration");
    assert!(a[0] < 0.0, "{a}");
    // A derived parameter named like a trait method: the method call is the parameter, the
    // trait's matrix stays reachable by path.
    assert!((p.damping() - 40f64.sqrt() / 100.0).abs() < 1e-15);
    assert_eq!(MechanicalModel::damping(&p).shape(), (2, 2));
    // Wrong lengths: an error, and NaN (not a panic) from the required methods.
    assert!(p.acceleration(&[0.0], &[0.0; 2], &[0.0]).is_err());
    assert!(p.mass(&[0.0]).iter().any(|x| x.is_nan()));
}

fn load_text(name: &str, text: &str) -> flexdyn::dsl::Model {
    flexdyn::dsl::load_str(name, text)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

fn file_text(path: &str) -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
        .expect("model file")
}

/// max |got − want| / max |want| over a matrix (0 for two zero matrices).
fn relative_error(what: &str, got: &DMatrix<f64>, want: &DMatrix<f64>) -> f64 {
    assert_eq!(got.shape(), want.shape(), "{what}: shape");
    let scale = want.iter().fold(0.0f64, |a, x| a.max(x.abs()));
    let err = got
        .iter()
        .zip(want.iter())
        .fold(0.0f64, |a, (g, w)| a.max((g - w).abs()));
    if scale == 0.0 { err } else { err / scale }
}

/// The generated model's linearisation against `pipeline::linear_model` of the same file (or
/// text): coordinates, M(0), D, K + Kg, B, Cq, Cv, each to `tol` relative to its largest
/// entry. Returns the largest relative error found and the matrix it is in.
fn check_against_pipeline(
    what: &str,
    model: &flexdyn::dsl::Model,
    generated: &dyn MechanicalModel,
    tol: f64,
) -> (f64, &'static str) {
    let nm = flexdyn::pipeline::linear_model(model)
        .unwrap_or_else(|e| panic!("{what}: the pipeline fails: {e}"));
    assert_eq!(generated.coordinates(), nm.coords.as_slice(), "{what}");
    assert_eq!(generated.inputs(), nm.inputs.as_slice(), "{what}");
    assert_eq!(generated.outputs(), nm.outputs.as_slice(), "{what}");
    let z = vec![0.0; nm.coords.len()];
    let pairs = [
        ("M", generated.mass(&z), &nm.m),
        ("D", generated.damping(), &nm.d),
        (
            "K",
            generated.stiffness() + generated.gravity_stiffness(),
            &nm.k,
        ),
        ("B", generated.input(), &nm.b),
        ("Cq", generated.output_position(), &nm.cq),
        ("Cv", generated.output_rate(), &nm.cv),
    ];
    let mut worst = (0.0f64, "none");
    for (name, got, want) in pairs {
        let e = relative_error(name, &got, want);
        assert!(
            e <= tol,
            "{what}: {name} differs by {e:e} relative (tolerance {tol:e})\ngot {got}\nwant {want}"
        );
        if e > worst.0 {
            worst = (e, name);
        }
    }
    worst
}

/// Every example (each with its own method) and the two continuous fixtures against the
/// command line's linear model: 1e-12 relative, 1e-10 for assumed modes.
#[test]
fn generated_linear_models_equal_the_pipeline_for_every_example() {
    let cases: [(&str, &dyn MechanicalModel, f64); 15] = [
        (
            "examples/seed_arm.flex",
            &seed_arm::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_arm_friction.flex",
            &seed_arm_friction::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_arm_pd.flex",
            &seed_arm_pd::Params::default(),
            1e-12,
        ),
        (
            "examples/two_link.flex",
            &two_link::Params::default(),
            1e-12,
        ),
        (
            "examples/harmonic_drive.flex",
            &harmonic_drive::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_rigid.flex",
            &seed_rigid::Params::default(),
            1e-12,
        ),
        (
            "examples/uniform10.flex",
            &uniform10::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_lumped_uniform.flex",
            &seed_lumped_uniform::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_ritz.flex",
            &seed_ritz::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_ritz_shapes.flex",
            &seed_ritz_shapes::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_elements.flex",
            &seed_elements::Params::default(),
            1e-12,
        ),
        (
            "examples/seed_modes.flex",
            &seed_modes::Params::default(),
            1e-10,
        ),
        (
            "tests/ui/models/ritz_cosine.flex",
            &ritz_cosine::Params::default(),
            1e-12,
        ),
        (
            "tests/ui/models/modes_gear.flex",
            &modes_gear::Params::default(),
            1e-10,
        ),
        (
            "tests/models/hanging.flex",
            &hanging::Params::default(),
            1e-12,
        ),
    ];
    let mut seen = std::collections::BTreeSet::new();
    for (path, generated, tol) in cases {
        let model = load_text(path, &file_text(path));
        if path.starts_with("tests/models/hanging") {
            // Gravity holds rest out of equilibrium: the pipeline refuses to linearise.
            assert!(flexdyn::pipeline::linear_model(&model).is_err());
            continue;
        }
        // The continuous fixtures carry gravity too: the pipeline refuses to linearise about a
        // horizontal rest under gravity, and the linear matrices do not depend on gravity, so
        // compare against the same model without it.
        let model = if model.gravity_value() != 0.0 {
            assert!(flexdyn::pipeline::linear_model(&model).is_err(), "{path}");
            load_text(path, &file_text(path).replace("gravity = 9.81 [m/s^2]", ""))
        } else {
            model
        };
        let (e, name) = check_against_pipeline(path, &model, generated, tol);
        println!("{path}: largest relative difference {e:.1e} (in {name})");
        seen.insert(path.to_string());
    }
    // Every example is covered.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    for entry in std::fs::read_dir(dir).expect("examples") {
        let path = entry.expect("entry").path();
        if path.extension().is_some_and(|e| e == "flex") {
            let name = format!(
                "examples/{}",
                path.file_name().and_then(|n| n.to_str()).unwrap_or("?")
            );
            // A chain with continuous links: `generated_chain_equals_the_command_line_chain`.
            if name == "examples/two_link_arm.flex" {
                continue;
            }
            assert!(seen.contains(&name), "{name} is not compared");
        }
    }
}

/// The generated functions follow `Params`: changed fields give the pipeline's model of the
/// file with those values written in (ritz, user shapes, elements, modes).
#[test]
fn continuous_models_follow_changed_parameters() {
    let edit = |path: &str| {
        file_text(path)
            .replace("param l   = 1.61 [m]", "param l   = 1.3 [m]")
            .replace("param EI  = 77 [N*m^2]", "param EI  = 95 [N*m^2]")
            .replace("param mc  = 6.1 [kg]", "param mc  = 2.5 [kg]")
            .replace(
                "param cr  = 2.56 [N*m*s/rad]",
                "param cr  = 1.5 [N*m*s/rad]",
            )
    };
    let ritz = seed_ritz::Params {
        l: 1.3,
        EI: 95.0,
        mc: 2.5,
        cr: 1.5,
        ..Default::default()
    };
    let shapes = seed_ritz_shapes::Params {
        l: 1.3,
        EI: 95.0,
        mc: 2.5,
        cr: 1.5,
        ..Default::default()
    };
    let elements = seed_elements::Params {
        l: 1.3,
        EI: 95.0,
        mc: 2.5,
        cr: 1.5,
        ..Default::default()
    };
    let modes = seed_modes::Params {
        l: 1.3,
        EI: 95.0,
        mc: 2.5,
        cr: 1.5,
        ..Default::default()
    };
    let cases: [(&str, &dyn MechanicalModel, f64); 4] = [
        ("examples/seed_ritz.flex", &ritz, 1e-12),
        ("examples/seed_ritz_shapes.flex", &shapes, 1e-12),
        ("examples/seed_elements.flex", &elements, 1e-12),
        ("examples/seed_modes.flex", &modes, 1e-10),
    ];
    for (path, generated, tol) in cases {
        let text = edit(path);
        assert_ne!(text, file_text(path));
        let model = load_text(path, &text);
        let (e, name) = check_against_pipeline(path, &model, generated, tol);
        println!("{path} at l = 1.3, EI = 95, mc = 2.5, cr = 1.5: {e:.1e} (in {name})");
        // And the model at the file's values is a different one.
        let default = load_text(path, &file_text(path));
        let nm = flexdyn::pipeline::linear_model(&default).expect("linear model");
        assert!(relative_error("K", &generated.stiffness(), &nm.k) > 1e-3);
    }
    // A parameter that is a damping ratio, and a gear: modes_gear with ζ₁ = 0.05, n = 2.
    let p = modes_gear::Params {
        zeta: 0.05,
        n: 2.0,
        ..Default::default()
    };
    let text = file_text("tests/ui/models/modes_gear.flex")
        .replace("param zeta = 0.02", "param zeta = 0.05")
        .replace("param n    = 3", "param n    = 2")
        // The pipeline does not linearise about a horizontal rest under gravity.
        .replace("gravity = 9.81 [m/s^2]", "");
    let model = load_text("modes_gear.flex", &text);
    check_against_pipeline("modes_gear, ζ₁ = 0.05, n = 2", &model, &p, 1e-10);
    assert_eq!(
        modes_gear::modal_damping_ratios(&p).as_slice(),
        [0.05, 0.03, 0.03, 0.03]
    );
}

/// Non-polynomial shapes: the quadrature entries keep the file's value of `l` (documented as
/// frozen), the symbolic ones follow it; gravity is the constant force of the linear model.
#[test]
fn quadrature_entries_are_frozen_and_gravity_is_constant() {
    let p = ritz_cosine::Params::default();
    let longer = ritz_cosine::Params { l: 1.5, ..p };
    let (k0, k1) = (
        ritz_cosine::stiffness_matrix(&p),
        ritz_cosine::stiffness_matrix(&longer),
    );
    // ∫EI φ₁''φₖ'' (φ₁ the cosine) are quadrature sums at l = 1.2: unchanged; the integrals of
    // two polynomial shapes are exact and symbolic, and follow l, as M_θθ = n²Ir + ρl³/3 + … does.
    assert_eq!(k0.row(1), k1.row(1));
    assert!(k1[(2, 2)] < k0[(2, 2)]);
    let q0 = SVector::<f64, { ritz_cosine::DOF }>::zeros();
    assert!(
        ritz_cosine::mass_matrix(&longer, &q0)[(0, 0)] > ritz_cosine::mass_matrix(&p, &q0)[(0, 0)]
    );
    // Gravity: the derivation's ∂V_g/∂q at rest, whatever q.
    let path = "tests/ui/models/ritz_cosine.flex";
    let model = load_text(path, &file_text(path));
    let c = flexdyn::dsl::continuous::linear_continuous(&model).expect("derives");
    let want = eval(&model, &column(c.gravity_at_rest.clone()), &[], &[]);
    let q = SVector::<f64, { ritz_cosine::DOF }>::new(0.3, -0.1, 0.2, 0.05);
    let got = ritz_cosine::gravity(&p, &q);
    assert_close(
        "gravity",
        &DMatrix::from_column_slice(ritz_cosine::DOF, 1, got.as_slice()),
        &want,
        1e-12,
    );
    assert!(got[0] > 0.0);
    assert!(matches!(
        ritz_cosine::state_space(&p),
        Err(ModelError::NotAnEquilibrium { .. })
    ));
    // The assumed-modes fixture has gravity too: g(ρl²/2 + mc l) on the rigid mode.
    let m = modes_gear::Params::default();
    let g = modes_gear::gravity(&m, &SVector::zeros());
    let want0 = 9.81 * (1.35 * 1.2 * 1.2 / 2.0 + 0.4 * 1.2);
    assert!((g[0] - want0).abs() < 1e-12 * want0, "{g}");
    assert!(g.iter().skip(1).all(|x| x.is_finite() && *x != 0.0), "{g}");
    // Outputs of a linear model: y = Cq q + Cv q̇.
    let qd = SVector::<f64, { ritz_cosine::DOF }>::new(1.0, 0.5, -0.25, 2.0);
    let y = ritz_cosine::outputs(&p, &q, &qd);
    let lin =
        ritz_cosine::output_position_matrix(&p) * q + ritz_cosine::output_rate_matrix(&p) * qd;
    assert!((y - lin).norm() <= 1e-12 * lin.norm(), "{y} vs {lin}");
}

/// `linear_model` is cached per thread by the bits of the fields: the same result as the
/// uncached computation, recomputed when a field changes; the fixed-size state space is the
/// trait's; failures are errors (and NaN in the infallible functions), not panics.
#[test]
fn linear_model_cache_state_space_and_failures() {
    let p = seed_modes::Params::default();
    let a = seed_modes::linear_model(&p).expect("assumed modes");
    assert_eq!(
        a,
        seed_modes::linear_model_uncached(&p).expect("assumed modes")
    );
    assert_eq!(a, seed_modes::linear_model(&p).expect("cached"));
    let stiffer = seed_modes::Params { EI: 100.0, ..p };
    let b = seed_modes::linear_model(&stiffer).expect("assumed modes");
    assert_ne!(a.K, b.K);
    assert_eq!(
        b,
        seed_modes::linear_model_uncached(&stiffer).expect("assumed modes")
    );
    assert_eq!(a, seed_modes::linear_model(&p).expect("recomputed"));
    // Another thread computes its own.
    let other = std::thread::spawn(move || seed_modes::linear_model(&stiffer))
        .join()
        .expect("thread");
    assert_eq!(other.expect("assumed modes"), b);

    for (name, ss, dynamic) in [
        (
            "seed_modes",
            seed_modes::state_space(&p).map(|s| s.to_dynamic()),
            p.state_space(),
        ),
        (
            "seed_elements",
            seed_elements::state_space(&Default::default()).map(|s| s.to_dynamic()),
            seed_elements::Params::default().state_space(),
        ),
    ] {
        let (ss, dynamic) = (ss.expect(name), dynamic.expect(name));
        assert_close(&format!("{name} A"), &ss.a, &dynamic.a, 1e-12);
        assert_close(&format!("{name} B"), &ss.b, &dynamic.b, 1e-12);
    }

    // Not physical: an error from state_space and linear_model, NaN elsewhere.
    let bad = seed_modes::Params { EI: -1.0, ..p };
    assert!(matches!(
        seed_modes::state_space(&bad),
        Err(ModelError::Modal(_))
    ));
    assert!(seed_modes::linear_model(&bad).is_err());
    assert!(bad.stiffness().iter().all(|x| x.is_nan()));
    assert!(bad.poles().is_err());
    let bad = seed_ritz::Params {
        rho: -2700.0,
        ..Default::default()
    };
    assert!(matches!(
        seed_ritz::state_space(&bad),
        Err(ModelError::Modal(_))
    ));
    assert!(seed_ritz::damping_matrix(&bad).iter().all(|x| x.is_nan()));
}

/// Sizes and names of the continuous modules; the seed's chapter-IV poles from generated
/// assumed modes equal the command line's.
#[test]
fn continuous_names_sizes_and_poles() {
    // ritz(degree = 5): the rotation and the four quintic shapes with w(0) = w'(0) = 0.
    assert_eq!(seed_ritz::DOF, 5);
    assert_eq!(seed_ritz::FLEXIBLE, 4);
    assert_eq!(seed_elements::DOF, 17);
    assert_eq!(seed_elements::COORDINATES[1..3], ["blade.w1", "blade.s1"]);
    assert_eq!(
        seed_modes::COORDINATES,
        ["blade.rigid", "blade.mode1", "blade.mode2", "blade.mode3"]
    );
    assert_eq!(seed_modes::OUTPUTS, ["rotor", "tip", "load_angle"]);
    let bp = seed_modes::beam_params(&Default::default());
    assert_eq!(
        (bp.ir, bp.l, bp.ei, bp.mc, bp.gear),
        (0.37568, 1.61, 77.0, 6.1, 1.0)
    );
    assert!((bp.rho - 2700.0 * 0.1 * 0.005).abs() < 1e-12);
    let g = modes_gear::beam_params(&Default::default());
    assert!((g.ir - 9.0 * 0.01).abs() < 1e-15 && (g.cr - 9.0 * 0.05).abs() < 1e-15);
    assert_eq!((g.jc, g.gear), (0.002, 3.0));

    let path = "examples/seed_modes.flex";
    let model = load_text(path, &file_text(path));
    let nm = flexdyn::pipeline::linear_model(&model).expect("linear model");
    let so = flexdyn::runtime::linear::SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
        .expect("second-order model");
    // An independent path: plain eigenvalues of A (the generated model's poles come from the
    // structured analysis of its own matrices).
    let mut want =
        flexdyn::runtime::linear::eig::eigenvalues(&so.state_space().expect("state space").a, "A")
            .expect("poles");
    flexdyn::runtime::linear::sort_canonical(&mut want);
    let got = seed_modes::Params::default().poles().expect("poles");
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).norm() <= 1e-9 * (1.0 + w.norm()), "{g} vs {w}");
    }
}

/// The largest difference between two records, relative to each output's peak.
fn record_difference(a: &flexdyn::runtime::sim::Record, b: &flexdyn::runtime::sim::Record) -> f64 {
    assert_eq!(a.t, b.t, "sample times");
    let mut worst = 0.0f64;
    for (x, y) in a.y.iter().chain(&a.u).zip(b.y.iter().chain(&b.u)) {
        let peak = y.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        let d = x
            .iter()
            .zip(y)
            .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
        worst = worst.max(d / peak);
    }
    worst
}

/// A generated experiment simulated from generated code is the file's run: the bang-bang
/// (switch times found by scanning the generated switching functions, propagated exactly)
/// to 1e-9, and the PD loop (integrated from the generated law at rtol 1e-10) to 1e-5 of
/// the file's run (the affine law, propagated exactly as A + B F C).
#[test]
fn generated_experiments_run_as_the_file_does() {
    use flexdyn::runtime::sim::experiment::Experiment;
    use flexdyn::simulate::{self, Mode};
    let file = |path: &str| load_text(path, &file_text(path));
    // The generated default mode is the command's for the same file.
    for (path, generated) in [
        ("examples/seed_arm.flex", seed_arm::LINEAR_BY_DEFAULT),
        ("examples/seed_arm_pd.flex", seed_arm_pd::LINEAR_BY_DEFAULT),
        ("examples/two_link.flex", two_link::LINEAR_BY_DEFAULT),
        (
            "examples/harmonic_drive.flex",
            harmonic_drive::LINEAR_BY_DEFAULT,
        ),
    ] {
        let m = file(path);
        assert_eq!(
            generated,
            simulate::default_mode(&m) == Mode::Linear,
            "{path}"
        );
    }
    assert_eq!(
        (
            simulate::default_mode(&file("examples/seed_arm.flex")),
            simulate::default_mode(&file("examples/two_link.flex"))
        ),
        (Mode::Linear, Mode::Nonlinear)
    );

    let p = seed_arm::Params::default();
    let bang = seed_arm::experiments::BangBang(p);
    assert_eq!((bang.name(), bang.grid().count), ("bang_bang", 2001));
    let generated = simulate::run_generated(&p, &bang, Mode::Linear).expect("generated run");
    let cli = simulate::run(
        &file("examples/seed_arm.flex"),
        &Default::default(),
        &mut |_| {},
        None,
    )
    .expect("file run");
    let d = record_difference(&generated, &cli.record);
    assert!(d <= 1e-9, "bang-bang differs by {d:e}");

    let p = seed_arm_pd::Params::default();
    let hold = seed_arm_pd::experiments::Hold(p);
    assert!(hold.reads_outputs() && !hold.piecewise_constant());
    let tol = flexdyn::runtime::sim::ode::Tolerances {
        rtol: 1e-10,
        atol: 1e-12,
    };
    let generated = simulate::run_mechanical(
        &p,
        &flexdyn::runtime::sim::experiment::Laws(&hold),
        hold.grid(),
        Mode::Linear,
        Some(tol),
        None,
        &mut |_| {},
        None,
    )
    .expect("generated closed loop");
    let settings = simulate::Settings {
        experiment: Some("hold".into()),
        ..Default::default()
    };
    let cli = simulate::run(
        &file("examples/seed_arm_pd.flex"),
        &settings,
        &mut |_| {},
        None,
    )
    .expect("file run");
    let d = record_difference(&generated, &cli.record);
    // Measured 1.04e-6 (largest on the rate output and the torque).
    assert!(d <= 1e-5, "PD loop differs by {d:e}");
}

/// A pseudo-random number in [−1, 1) (xorshift; the tests need spread, not quality).
fn unit(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// A chain with continuous links (issue 15; `examples/two_link_arm.flex`: a lumped upper arm,
/// an elements(6) forearm, an elastic geared elbow, gravity): the generated module is the
/// command line's floating-frame chain (`flexdyn::chain`) — its coordinates, M(q), h(q, q̇),
/// ∂V_g/∂q and y(q, q̇) at random poses and rates, the linear matrices, and the same at
/// changed `Params` against the file with those values written in and loaded afresh (so that
/// re-evaluating the fields at new values is checked against the front end's own evaluation).
/// Tolerance 1e-13 of each matrix's largest entry (the same assembly, different call paths).
#[test]
fn generated_chain_equals_the_command_line_chain() {
    use flexdyn::chain::{Chain, linear_model};
    let path = "examples/two_link_arm.flex";
    let check = |what: &str, text: &str, p: &two_link_arm::Params| {
        let model = load_text(path, text);
        let chain = Chain::new(&model).expect("chain");
        assert_eq!(two_link_arm::COORDINATES.as_slice(), chain.coords, "{what}");
        let n = two_link_arm::DOF;
        let zero = vec![0.0; n];
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for trial in 0..4 {
            let q: Vec<f64> = (0..n).map(|_| 0.8 * unit(&mut state)).collect();
            let qd: Vec<f64> = (0..n).map(|_| 3.0 * unit(&mut state)).collect();
            let at = chain.at(&model, &q, &qd).expect("snapshot");
            let rest_rates = chain.at(&model, &q, &zero).expect("snapshot");
            let (qs, qds) = (
                SVector::from_column_slice(&q),
                SVector::from_column_slice(&qd),
            );
            let dm = |m: &[f64], r: usize| DMatrix::from_column_slice(r, m.len() / r, m);
            let what = format!("{what}, pose {trial}");
            assert_close(
                &format!("{what}: M"),
                &dm(two_link_arm::mass_matrix(p, &qs).as_slice(), n),
                &at.linear.m,
                1e-13,
            );
            assert_close(
                &format!("{what}: h"),
                &dm(two_link_arm::h(p, &qs, &qds).as_slice(), n),
                &dm(at.h.as_slice(), n),
                1e-13,
            );
            assert_close(
                &format!("{what}: gravity"),
                &dm(two_link_arm::gravity(p, &qs).as_slice(), n),
                &dm(rest_rates.gravity.as_slice(), n),
                1e-13,
            );
            assert_close(
                &format!("{what}: y"),
                &dm(
                    two_link_arm::outputs(p, &qs, &qds).as_slice(),
                    two_link_arm::NY,
                ),
                &dm(at.y.as_slice(), two_link_arm::NY),
                1e-13,
            );
        }
        let nm = linear_model(&model, None).expect("linear model");
        let dyn_of = |m: &[f64], r: usize| DMatrix::from_column_slice(r, m.len() / r, m);
        for (name, got, want) in [
            (
                "K",
                dyn_of(two_link_arm::stiffness_matrix(p).as_slice(), n),
                &nm.k,
            ),
            (
                "D",
                dyn_of(two_link_arm::damping_matrix(p).as_slice(), n),
                &nm.d,
            ),
            (
                "B",
                dyn_of(two_link_arm::input_matrix(p).as_slice(), n),
                &nm.b,
            ),
            (
                "Cq",
                dyn_of(
                    two_link_arm::output_position_matrix(p).as_slice(),
                    two_link_arm::NY,
                ),
                &nm.cq,
            ),
            (
                "Cv",
                dyn_of(
                    two_link_arm::output_rate_matrix(p).as_slice(),
                    two_link_arm::NY,
                ),
                &nm.cv,
            ),
        ] {
            assert_close(&format!("{what}: {name}"), &got, want, 1e-13);
        }
    };
    let text = file_text(path);
    let p = two_link_arm::Params::default();
    check("the file's values", &text, &p);
    // Gravity holds the horizontal rest out of equilibrium, as on the command line.
    assert!(
        matches!(
            two_link_arm::state_space(&p),
            Err(ModelError::NotAnEquilibrium { .. })
        ),
        "{:?}",
        two_link_arm::state_space(&p).map(|_| ())
    );
    let edited = text
        .replace("param l2  = 0.5 [m]", "param l2  = 0.6 [m]")
        .replace("param EI2 = 90 [N*m^2]", "param EI2 = 120 [N*m^2]")
        .replace("param mg  = 0.4 [kg]", "param mg  = 0.7 [kg]")
        .replace("param g0  = 9.81 [m/s^2]", "param g0  = 0 [m/s^2]");
    assert_ne!(edited, text);
    let changed = two_link_arm::Params {
        l2: 0.6,
        EI2: 120.0,
        mg: 0.7,
        g0: 0.0,
        ..p
    };
    check("changed parameters", &edited, &changed);
    // Without gravity rest is an equilibrium: the generated state space has the command
    // line's poles (the analysis of the edited file), to 1e-9 relative.
    two_link_arm::state_space(&changed).expect("state space");
    let got = MechanicalModel::poles(&changed).expect("poles");
    let report = flexdyn::analyze::analyze_model(&load_text(path, &edited)).expect("analysis");
    assert_eq!(got.len(), report.poles.len());
    for want in &report.poles {
        let nearest = got
            .iter()
            .map(|z| ((z.re - want[0]).powi(2) + (z.im - want[1]).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        let size = want[0].hypot(want[1]).max(1.0);
        assert!(
            nearest <= 1e-9 * size,
            "pole {want:?} missing: nearest at {nearest:e}"
        );
    }
    // A field that breaks a rule at the new values: the error says which, matrices are NaN.
    let bad = two_link_arm::Params { EI2: -1.0, ..p };
    match two_link_arm::state_space(&bad) {
        Err(ModelError::Assembly(m)) => assert!(m.contains("EI of link `fore`"), "{m}"),
        other => panic!("{:?}", other.map(|_| ())),
    }
    let q0 = SVector::<f64, { two_link_arm::DOF }>::zeros();
    assert!(
        two_link_arm::mass_matrix(&bad, &q0)
            .iter()
            .all(|x| x.is_nan())
    );
}

/// The generated chain simulated by the runtime (`flexdyn::simulate::run_mechanical`, through
/// the `MechanicalModel` impl, position error norm) against the command line's mechanics of the
/// same file (`flexdyn::chain::ChainMechanics`), under the same PD law on both joints from
/// rest, 0.3 s: the joint angles agree to 1e-6 rad (the integrator's tolerance; the two routes
/// differ only by rounding in how f is formed).
#[test]
fn generated_chain_simulates_as_the_command_line() {
    use flexdyn::runtime::sim::{Feedback, Grid, nonlinear};
    let path = "examples/two_link_arm.flex";
    let model = load_text(path, &file_text(path));
    let p = two_link_arm::Params::default();
    let (q1, q2, w1, w2) = (0, 1, 2, 3);
    assert_eq!(&two_link_arm::OUTPUTS[..4], &["q1", "q2", "w1", "w2"]);
    let law = Feedback::new(two_link_arm::NU, |_t: f64, y: &[f64], u: &mut [f64]| {
        u[0] = 300.0 * (0.4 - y[q1]) - 35.0 * y[w1];
        u[1] = (60.0 * (-0.6 - y[q2]) - 5.0 * y[w2]) / 60.0;
    });
    let grid = Grid {
        dt: 0.005,
        count: 61,
    };
    let generated = flexdyn::simulate::run_mechanical(
        &p,
        &law,
        grid,
        flexdyn::simulate::Mode::Nonlinear,
        None,
        None,
        &mut |_| {},
        None,
    )
    .expect("generated run");
    let mech = flexdyn::chain::ChainMechanics::new(&model).expect("mechanics");
    let rest = vec![0.0; two_link_arm::DOF];
    let options = nonlinear::NonlinearOptions {
        norm: flexdyn::runtime::sim::sdirk::ErrorNorm::Positions,
        ..Default::default()
    };
    let cli = nonlinear::run(
        &mech,
        &[],
        &law,
        &rest,
        &rest,
        grid,
        options,
        &mut |_| {},
        None,
    )
    .expect("command-line run");
    let mut worst = 0.0f64;
    for out in [q1, q2] {
        for (a, b) in generated.y[out].iter().zip(&cli.y[out]) {
            worst = worst.max((a - b).abs());
        }
    }
    // The arm moved (the shoulder turned by more than 0.1 rad), and both routes agree.
    let moved = cli.y[q1].iter().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(moved > 0.1, "{moved}");
    assert!(worst <= 1e-6, "the runs differ by {worst:e} rad");
}
