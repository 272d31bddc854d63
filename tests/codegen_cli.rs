//! `flexdyn codegen`: prints exactly what the macro's generator produces; model errors are the
//! located diagnostics on stderr with exit code 2.

use std::path::Path;
use std::process::Command;

fn run(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("runs")
}

#[test]
fn prints_the_generated_code() {
    for file in [
        "examples/seed_arm.flex",
        "examples/seed_ritz.flex",
        "examples/seed_elements.flex",
        "examples/seed_modes.flex",
    ] {
        let out = run(&["codegen", file]);
        assert!(
            out.status.success(),
            "{file}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(file);
        let text = std::fs::read_to_string(path).expect("model");
        let l = flexdyn::dsl::load_str(file, &text).expect("loads");
        let want = flexdyn::dsl::codegen::generate_pretty(&l.model, &l.source).expect("generates");
        assert_eq!(String::from_utf8_lossy(&out.stdout), want, "{file}");
    }
}

#[test]
fn stats_list_every_function() {
    let out = run(&["codegen", "--stats", "examples/uniform10.flex"]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for f in ["mass_matrix", "h", "stiffness_matrix", "outputs", "total"] {
        assert!(
            text.lines().any(|l| l.split_whitespace().next() == Some(f)),
            "{f} missing:\n{text}"
        );
    }
}

#[test]
fn model_errors_exit_2_with_located_diagnostics() {
    let out = run(&["codegen", "tests/ui/models/undefined_name.flex"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("tests/ui/models/undefined_name.flex:9:12"),
        "{err}"
    );
    assert!(err.contains("unknown name `rhoo`"), "{err}");
    assert!(out.stdout.is_empty());
    let out = run(&["codegen", "tests/ui/models/ritz_elastic_reducer.flex"]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("tests/ui/models/ritz_elastic_reducer.flex:16:17"),
        "{err}"
    );
    assert!(err.contains("internal elasticity (`stiffness`)"), "{err}");
    assert!(out.stdout.is_empty());
    // A chain with continuous links generates (issue 15): its sizes and coordinates, and the
    // file it assembles at run time.
    let out = run(&["codegen", "examples/two_link_arm.flex"]);
    assert_eq!(out.status.code(), Some(0));
    let code = String::from_utf8_lossy(&out.stdout);
    assert!(code.contains("pub const DOF: usize = 19;"), "{code}");
    assert!(code.contains("\"fore.angle\""), "{code}");
    assert!(
        code.contains("::flexdyn::generated::assembled(SOURCE_NAME, SOURCE"),
        "{code}"
    );
}
