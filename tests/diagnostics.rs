//! Bad input: every kind of mistake gives a located, specific diagnostic (insta snapshots of
//! the rendered text), and the command exits 2 with it on stderr.

use std::path::Path;
use std::process::Command;

fn render(path: &Path) -> String {
    let bytes = std::fs::read(path).expect("fixture readable");
    let name = format!(
        "bad/{}",
        path.file_name().and_then(|n| n.to_str()).unwrap_or("?")
    );
    match flexdyn::dsl::load_bytes(&name, &bytes) {
        Ok(_) => panic!("{name} checked clean, but it is a bad-input fixture"),
        Err(e) => e.render(),
    }
}

#[test]
fn bad_inputs_render_located_diagnostics() {
    insta::glob!("bad/*.flex", |path| {
        let text = render(path);
        if let Err(why) = carets_under_columns(&text) {
            panic!("{}: {why}\n{text}", path.display());
        }
        insta::assert_snapshot!(text);
    });
}

#[test]
fn at_least_fifteen_kinds_of_bad_input() {
    let n = std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad"))
        .expect("tests/bad")
        .filter(|e| {
            e.as_ref()
                .is_ok_and(|e| e.path().extension().is_some_and(|x| x == "flex"))
        })
        .count();
    assert!(n >= 15, "only {n} fixtures");
}

/// Every `--> FILE:LINE:COL` of a rendering quotes source line LINE and puts a caret `^`
/// under column COL (counted in characters after the `LINE | ` gutter). Returns how many
/// locations were checked (at least one).
fn carets_under_columns(err: &str) -> Result<usize, String> {
    let lines: Vec<&str> = err.lines().collect();
    let mut checked = 0;
    for (i, l) in lines.iter().enumerate() {
        let Some((_, location)) = l.split_once("--> ") else {
            continue;
        };
        let mut parts = location.rsplitn(3, ':');
        let (Some(col), Some(line)) = (parts.next(), parts.next()) else {
            return Err(format!("`{location}` is not FILE:LINE:COL"));
        };
        let col: usize = col.parse().map_err(|_| format!("column in `{location}`"))?;
        let line = line.trim().to_string();
        // This diagnostic's lines: up to the next `error`/`warning` header.
        let end = lines[i + 1..]
            .iter()
            .position(|l| l.starts_with("error") || l.starts_with("warning"))
            .map_or(lines.len(), |p| i + 1 + p);
        let found = (i + 1..end.saturating_sub(1)).any(|j| {
            let Some((gutter, _)) = lines[j].split_once(" |") else {
                return false;
            };
            // `LINE | text`: the text starts 3 characters after the line number.
            gutter.trim() == line
                && lines[j + 1]
                    .chars()
                    .nth(gutter.chars().count() + 3 + col - 1)
                    == Some('^')
        });
        if !found {
            return Err(format!("no caret under line {line}, column {col}"));
        }
        checked += 1;
    }
    if checked == 0 {
        return Err("no `--> FILE:LINE:COL` location".into());
    }
    Ok(checked)
}

#[test]
fn the_caret_check_can_fail() {
    let good = "error: x\n  --> a.flex:2:5\n  |\n2 | abcdefg\n  |     ^ here\n";
    assert_eq!(carets_under_columns(good), Ok(1));
    assert!(carets_under_columns(&good.replace("    ^", "   ^")).is_err());
    assert!(carets_under_columns(&good.replace("a.flex:2:5", "a.flex:3:5")).is_err());
    assert!(carets_under_columns("error: x | y ^").is_err());
}

#[test]
fn check_exits_2_with_file_line_col_on_stderr() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad");
    for entry in std::fs::read_dir(&dir).expect("tests/bad") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|x| x != "flex") {
            continue;
        }
        let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
            .arg("check")
            .arg(&path)
            .output()
            .expect("run flexdyn");
        assert_eq!(out.status.code(), Some(2), "{}", path.display());
        assert!(out.stdout.is_empty(), "no summary for a bad model");
        let err = String::from_utf8_lossy(&out.stderr);
        let located = format!("{}:", path.display());
        assert!(err.contains(&located), "{}: {err}", path.display());
        if let Err(why) = carets_under_columns(&err) {
            panic!("{}: {why}\n{err}", path.display());
        }
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn every_example_checks_clean() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("examples") {
        let path = entry.expect("entry").path();
        if path.extension().is_none_or(|x| x != "flex") {
            continue;
        }
        n += 1;
        let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
            .arg("check")
            .arg(&path)
            .output()
            .expect("run flexdyn");
        assert!(
            out.status.success(),
            "{}: {}",
            path.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        let s = String::from_utf8_lossy(&out.stdout);
        assert!(s.contains("degrees of freedom"), "{s}");
    }
    assert!(n >= 8, "examples: {n}");
}

#[test]
fn fit_without_its_data_file_exits_2() {
    let seed = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/seed_arm.flex");
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(["fit"])
        .arg(&seed)
        .args(["--data", "x.csv"])
        .output()
        .expect("run flexdyn");
    assert_eq!(out.status.code(), Some(2));
    assert!(out.stdout.is_empty());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read x.csv"));
}

#[test]
fn missing_file_and_bad_arguments_exit_2() {
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(["check", "does/not/exist.flex"])
        .output()
        .expect("run flexdyn");
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot read"));
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .args(["check"])
        .output()
        .expect("run flexdyn");
    assert_eq!(out.status.code(), Some(2));
}
