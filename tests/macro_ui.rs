//! Compile-fail tests of `flexdyn::model!` (trybuild): misuse of the macro and errors in the
//! model file are compile errors at the macro call, each naming what is wrong — for the model,
//! `file:line:col` and the message, every error at once.

use std::path::{Path, PathBuf};

/// trybuild compiles the cases in `<target>/tests/trybuild/flexdyn/`, which is then the
/// CARGO_MANIFEST_DIR the macro resolves paths against; the fixtures go there.
fn trybuild_project_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .or_else(|| {
            // The test binary is <target>/<profile>/deps/…; cargo marks <target> with
            // CACHEDIR.TAG.
            std::env::current_exe().ok().and_then(|exe| {
                exe.ancestors()
                    .find(|d| d.join("CACHEDIR.TAG").is_file())
                    .map(Path::to_path_buf)
            })
        })
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target"));
    let target = if target.is_absolute() {
        target
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join(target)
    };
    target.join("tests").join("trybuild").join("flexdyn")
}

#[test]
fn macro_misuse_and_model_errors_fail_to_compile() {
    let models = trybuild_project_dir().join("models");
    std::fs::create_dir_all(&models).expect("trybuild project directory");
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/ui/models");
    for entry in std::fs::read_dir(&fixtures).expect("tests/ui/models") {
        let path = entry.expect("fixture").path();
        if let Some(name) = path.file_name() {
            std::fs::copy(&path, models.join(name)).expect("copy fixture");
        }
    }
    let t = trybuild::TestCases::new();
    t.compile_fail("tests/ui/*.rs");
}
