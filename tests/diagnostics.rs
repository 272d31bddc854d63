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

/// `flexdyn check` of a file written to a fresh scratch folder: exit code, stdout, stderr.
fn check_text(name: &str, bytes: &[u8]) -> (Option<i32>, String, String) {
    let dir = std::env::temp_dir().join(format!("flexdyn-diag-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write model");
    let out = Command::new(env!("CARGO_BIN_EXE_flexdyn"))
        .arg("check")
        .arg(&path)
        .output()
        .expect("run flexdyn");
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn nine_mistakes_are_all_reported_by_one_check() {
    let src =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad/nine_mistakes.flex"))
            .expect("fixture");
    let (code, out, err) = check_text("nine.flex", &src);
    assert_eq!(code, Some(2), "{err}");
    assert!(out.is_empty());
    assert!(err.contains("nine.flex: 9 errors found"), "{err}");
    // Each numbered comment is the line of one located error, with a caret.
    let text = String::from_utf8_lossy(&src);
    for (i, line) in text.lines().enumerate() {
        if let Some((_, c)) = line.split_once("# ")
            && c.starts_with(char::is_numeric)
        {
            assert!(
                err.contains(&format!("nine.flex:{}:", i + 1)),
                "line {}: {err}",
                i + 1
            );
        }
    }
    assert_eq!(carets_under_columns(&err), Ok(9), "{err}");
}

#[test]
fn a_byte_order_mark_and_control_characters_are_handled_end_to_end() {
    // Every example still checks clean with a byte-order mark in front (issue 11, item 9).
    let seed = std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/seed_arm.flex"))
        .expect("seed_arm.flex");
    let (code, out, err) = check_text("bom.flex", &[b"\xef\xbb\xbf".as_slice(), &seed].concat());
    assert_eq!(code, Some(0), "{err}");
    assert!(out.contains("degrees of freedom"), "{out}");

    // Raw escape sequences from the file never reach the terminal (item 13), and the
    // offending character has a caret under its escaped form.
    let (code, _, err) = check_text(
        "esc.flex",
        "model m\nparam mc = 6.1 \u{1b}]0;title\u{7}\u{1b}[2J [kg]\n".as_bytes(),
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(!err.chars().any(|c| c.is_control() && c != '\n'), "{err:?}");
    assert!(err.contains("esc.flex:2:16"), "{err}");
    // The first diagnostic's caret is under the escaped ESC (columns after it shift in the
    // quoted text, so the column check of `carets_under_columns` does not apply).
    let lines: Vec<&str> = err.lines().collect();
    let at = lines
        .iter()
        .position(|l| l.starts_with("2 | "))
        .expect("quoted line");
    let caret = lines[at + 1].find('^').expect("caret");
    assert_eq!(lines[at].get(caret..caret + 6), Some("\\u{1b}"), "{err}");
    // A NUL gets a caret too.
    let (code, _, err) = check_text("nul.flex", b"model m\nparam a = 1 \0\n");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("\\u{0}") && !err.contains('\0'), "{err:?}");
    assert!(carets_under_columns(&err).is_ok(), "{err}");
}

#[test]
fn many_errors_are_capped_and_counted_end_to_end() {
    // 5,000 lines of garbage (issue 11, item 10): 50 shown, the rest counted, exit 2.
    let src = format!("model m\n{}", "@@ garbage line\n".repeat(5_000));
    let (code, _, err) = check_text("garbage.flex", src.as_bytes());
    assert_eq!(code, Some(2));
    assert!(
        err.contains("… and 4950 more errors (only the first 50 are shown)"),
        "{err}"
    );
    assert!(
        err.ends_with("garbage.flex: 5000 errors found\n"),
        "{}",
        &err[err.len() - 200..]
    );
    assert!(err.len() < 50 * 400, "{} bytes", err.len());
}

#[test]
fn a_chain_of_60000_parameters_checks_end_to_end() {
    // Issue 11, item 1: each parameter defined by the next, 60,000 deep, on the binary's
    // main thread: resolved without recursion, and closed into a cycle, one short error.
    let n = 60_000;
    let mut src = String::from("model m\n");
    for i in 1..n {
        src.push_str(&format!("param c{i} = c{}\n", i + 1));
    }
    let arm = "link blade { length = c1; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = lumped(joints = 2) }\n\
               actuator motor { inertia = 1 [kg*m^2] }\nchain = ground, motor, blade\n";
    let open = format!("{src}param c{n} = 2 [m]\n{arm}");
    let (code, out, err) = check_text("chain.flex", open.as_bytes());
    assert_eq!(code, Some(0), "{}", &err[..err.len().min(2000)]);
    assert!(out.contains("degrees of freedom"), "{out}");
    let closed = format!("{src}param c{n} = c1\n{arm}");
    let (code, _, err) = check_text("cycle.flex", closed.as_bytes());
    assert_eq!(code, Some(2));
    assert!(
        err.contains("(60000 parameters)"),
        "{}",
        &err[..err.len().min(2000)]
    );
    assert!(err.contains("cycle.flex:2:7"), "{err}");
    assert!(err.len() < 2_000, "{} bytes", err.len());
}
