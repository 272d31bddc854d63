//! Generated code against independent routes: the matrices `dsl::derive` gives, evaluated by
//! the expression interpreter (`Expr::eval`, which shares nothing with the code generator
//! but the derivation), at the file's values and at random configurations; and the seed's
//! printed poles (reference-values.md, table 3.1).

use flexdyn::dsl::derive::{Derived, derive};
use flexdyn::dsl::sym::{Env, Expr};
use flexdyn::nalgebra::{DMatrix, SVector};
use flexdyn::runtime::model::{MechanicalModel, ModelError};

flexdyn::model!("examples/seed_arm.flex");
flexdyn::model!("examples/two_link.flex");
flexdyn::model!("examples/harmonic_drive.flex");
flexdyn::model!("examples/seed_rigid.flex");
flexdyn::model!("examples/uniform10.flex");
flexdyn::model!("examples/seed_lumped_uniform.flex");
flexdyn::model!("tests/models/hanging.flex");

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
    }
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
    // The fixed-size state space is the trait's, exactly.
    let ss = seed_arm::state_space(&p).expect("state space");
    assert_eq!(ss.to_dynamic(), p.state_space().expect("state space"));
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
