//! What the user sees is what was computed: `compare` keeps every family when one output is
//! lumped-only, its lumped rows follow the file's layout and stiffness, the seed's chapter V
//! line belongs to the seed's arm only; `analyze` of a model without pairs gives its modes,
//! `--method rigid` works, an overdamped mode stays in the modes table, and a model of two
//! differently discretised links is labelled with both.

use flexdyn::compare::{LUMPED_SEED_FAMILY, compare, findings, is_seed_arm};
use std::process::Command;

fn seed_with(edit: impl Fn(String) -> String) -> String {
    edit(include_str!("../examples/seed_arm.flex").to_string())
}

fn load(text: &str) -> flexdyn::Model {
    flexdyn::load_str("t.flex", text).expect("model loads")
}

fn run(args: &[&str], text: &str) -> (bool, String, String) {
    let dir = std::env::temp_dir().join(format!(
        "flexdyn-honest-{}-{}",
        std::process::id(),
        args.join("_").len() + text.len()
    ));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let file = dir.join("m.flex");
    std::fs::write(&file, text).expect("write model");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_flexdyn"));
    cmd.arg(args[0]).arg(&file).args(&args[1..]);
    let out = cmd.output().expect("flexdyn runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn a_lumped_only_output_keeps_every_family_and_is_marked_missing() {
    let text = seed_with(|s| {
        s.replace(
            "output load_angle = blade.tip.slope",
            "output load_angle = blade.tip.slope\noutput bend = blade.joint(1).deflection",
        )
    });
    let plain = compare(&load(include_str!("../examples/seed_arm.flex"))).expect("compare");
    let c = compare(&load(&text)).expect("compare");
    for fam in ["lumped", "modes", "ritz", "elements"] {
        let rows: Vec<_> = c.rows.iter().filter(|r| r.family == fam).collect();
        assert!(!rows.is_empty(), "family {fam} was dropped: {:?}", c.notes);
        for r in rows {
            let missing = !r.unavailable_outputs.is_empty();
            assert_eq!(
                missing,
                fam != "lumped",
                "{}: {:?}",
                r.method,
                r.unavailable_outputs
            );
            // The same poles and colocated zeros as without the extra output.
            let p = plain
                .rows
                .iter()
                .find(|p| p.method == r.method)
                .expect("same row");
            assert_eq!(p.frequencies, r.frequencies, "{}", r.method);
            assert_eq!(p.zeros, r.zeros, "{}", r.method);
        }
    }
    let (ok, out, _) = run(&["compare"], &text);
    assert!(ok);
    assert!(out.contains("(no bend)"), "{out}");
}

#[test]
fn lumped_rows_follow_the_file_and_the_seed_rule_is_its_own_family() {
    let uniform = load(include_str!("../examples/seed_lumped_uniform.flex"));
    let c = compare(&uniform).expect("compare");
    let file_rows: Vec<_> = c.rows.iter().filter(|r| r.family == "lumped").collect();
    let seed_rows: Vec<_> = c
        .rows
        .iter()
        .filter(|r| r.family == LUMPED_SEED_FAMILY)
        .collect();
    assert_eq!(file_rows.len(), 6);
    assert_eq!(seed_rows.len(), 6);
    // The file's row at its own order equals `analyze` of the file (uniform, local stiffness),
    // derived independently of compare: same model, same first frequency.
    let own = flexdyn::pipeline::linear_model(&uniform.clone().with_method(
        &flexdyn::dsl::model::Discretization::Lumped {
            joints: 6,
            layout: flexdyn::dsl::model::Layout::Uniform,
            positions: Vec::new(),
            stiffness: flexdyn::dsl::model::StiffnessRule::Local,
            rotary_inertia: false,
        },
    ))
    .expect("uniform lumped:6");
    let (rep, _) = flexdyn::analyze::analyze("u", "lumped:6", &own).expect("analysis");
    let w1 = rep
        .undamped_frequencies
        .iter()
        .copied()
        .find(|w| *w > 0.0)
        .expect("ω1");
    assert!((file_rows[5].frequencies[0] - w1).abs() < 1e-9 * w1);
    // And it differs from the seed's rule at the same order (a different model).
    assert!((seed_rows[5].frequencies[0] - w1).abs() > 1e-6 * w1);
    // The summary speaks of both families, from their rows.
    let f = findings(&c);
    assert!(f.iter().any(|l| l.starts_with("lumped (the seed")), "{f:?}");
    assert!(f.iter().any(|l| l.starts_with(LUMPED_SEED_FAMILY)), "{f:?}");
}

#[test]
fn the_seed_chapter_v_line_is_for_the_seed_arm_only() {
    let seed = compare(&load(include_str!("../examples/seed_arm.flex"))).expect("compare");
    assert!(is_seed_arm(&seed));
    let longer = seed_with(|s| s.replace("param l   = 1.61 [m]", "param l   = 2.4 [m]"));
    assert!(!is_seed_arm(&compare(&load(&longer)).expect("compare")));
    let (ok, out, _) = run(&["compare"], &longer);
    assert!(ok);
    assert!(!out.contains("chapter V"), "{out}");
    assert!(!out.contains("errs by"), "{out}");
}

#[test]
fn analyze_without_pairs_prints_the_modes() {
    let text = seed_with(|s| {
        s.replace("input  torque = motor.torque\n", "")
            .replace("output rotor  = motor.angle\n", "")
            .replace("output load_angle = blade.tip.slope\n", "")
            .replace(
                "    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0\n",
                "",
            )
    });
    let (ok, out, err) = run(&["analyze", "--json"], &text);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["transfer"].as_array().map(Vec::len), Some(0));
    // Three joints: three flexible modes, lightly damped; the same as with the pairs.
    let with = run(
        &["analyze", "--json"],
        include_str!("../examples/seed_arm.flex"),
    );
    let w: serde_json::Value = serde_json::from_str(&with.1).expect("json");
    assert_eq!(v["modes"], w["modes"]);
    assert_eq!(v["modes"].as_array().map(Vec::len), Some(3));
}

#[test]
fn method_rigid_is_the_rigid_arm() {
    let (ok, out, err) = run(
        &["analyze", "--method", "rigid", "--json"],
        include_str!("../examples/seed_arm.flex"),
    );
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(v["method"], "rigid");
    assert_eq!(v["dof"], 1);
    // Rigid hub, beam and payload: I = Ir + m l²/3 + mc l², pole −cr/I (and 0).
    let (l, m, mc, ir, cr) = (1.61, 2700.0 * 0.1 * 0.005 * 1.61, 6.1, 0.37568, 2.56);
    let inertia = ir + m * l * l / 3.0 + mc * l * l;
    let poles: Vec<f64> = v["poles"]
        .as_array()
        .expect("poles")
        .iter()
        .map(|p| p[0].as_f64().expect("re"))
        .collect();
    assert!(
        poles
            .iter()
            .any(|p| (p + cr / inertia).abs() < 1e-9 * cr / inertia),
        "{poles:?}"
    );
    assert!(err.contains("joint or modal damping is left out"), "{err}");
}

#[test]
fn an_overdamped_flexible_mode_stays_in_the_modes_table() {
    // One joint damped far beyond critical: its mode becomes two real poles.
    let text = seed_with(|s| {
        s.replace("joints = 3", "joints = 1").replace(
            "joint_damping = 0.005 * cr",
            "joint_damping = 400 [N*m*s/rad]",
        )
    });
    let (ok, out, err) = run(&["analyze", "--json"], &text);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let modes = v["modes"].as_array().expect("modes");
    assert_eq!(modes.len(), 1, "{modes:?}");
    let zeta = modes[0]["damping_ratio"].as_f64().expect("ζ");
    assert!(zeta > 1.0, "{zeta}");
    // The pair it stands for: two real poles whose product is ω² and whose sum is −2ζω.
    let w = modes[0]["frequency"].as_f64().expect("ω");
    let real: Vec<f64> = v["poles"]
        .as_array()
        .expect("poles")
        .iter()
        .filter(|p| p[1].as_f64() == Some(0.0))
        .map(|p| p[0].as_f64().expect("re"))
        .filter(|re| *re < 0.0)
        .collect();
    let found = real.iter().enumerate().any(|(i, a)| {
        real[i + 1..].iter().any(|b| {
            ((a * b).sqrt() - w).abs() < 1e-9 * w && (-(a + b) / (2.0 * w) - zeta).abs() < 1e-9
        })
    });
    assert!(found, "{real:?} vs ω {w}, ζ {zeta}");
    let (_, text_out, _) = run(&["analyze"], &text);
    assert!(text_out.contains("overdamped"), "{text_out}");

    // Poles near 1e300 (rotor friction 1e300 N·m·s/rad): the pair's product overflows, its
    // frequency √|a|·√|b| and ratio do not.
    let huge = seed_with(|s| s.replace("param cr  = 2.56", "param cr  = 1e300"));
    let (ok, out, err) = run(&["analyze", "--json"], &huge);
    assert!(ok, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("json");
    let modes = v["modes"].as_array().expect("modes");
    assert!(!modes.is_empty(), "{out}");
    for m in modes {
        let (w, z) = (m["frequency"].as_f64(), m["damping_ratio"].as_f64());
        assert!(
            w.is_some_and(f64::is_finite) && z.is_some_and(|z| z > 1.0),
            "{m}"
        );
    }
}

#[test]
fn two_discretisations_are_both_in_the_label() {
    let text = include_str!("../examples/two_link.flex");
    assert_eq!(flexdyn::pipeline::method_label(&load(text)), "lumped:2");
    let mixed = text.replacen("joints = 2", "joints = 3", 1);
    assert_eq!(
        flexdyn::pipeline::method_label(&load(&mixed)),
        "lumped:3 + lumped:2"
    );
}
