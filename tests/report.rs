//! `flexdyn report` in a real browser: the page is rendered by headless Chromium (Debian's
//! `chromium`), and the DOM it dumps after the load event is checked — no console error and
//! no blocked request (both caught twice: by the page's own recorder script into
//! `data-errors`, and by Chromium's console log on stderr), every figure laid out with a
//! non-empty box, and the tables' poles and zeros equal to `analyze --json` to the seven
//! significant digits printed.
//!
//! Without `chromium` on PATH the browser tests are skipped with a note, unless
//! `FLEXDYN_REQUIRE_CHROMIUM` is set (`.ci/run` sets it after installing the package).

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_flexdyn");

fn chromium() -> Option<PathBuf> {
    let found = std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join("chromium"))
            .find(|p| p.is_file())
    });
    if found.is_none() {
        assert!(
            std::env::var_os("FLEXDYN_REQUIRE_CHROMIUM").is_none(),
            "FLEXDYN_REQUIRE_CHROMIUM is set but `chromium` is not on PATH"
        );
        eprintln!(
            "note: chromium not found: browser test skipped (set FLEXDYN_REQUIRE_CHROMIUM to require it)"
        );
    }
    found
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexdyn_report_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// The DOM after load and Chromium's stderr (its console log with `--enable-logging`).
fn render(chromium: &Path, page: &Path, profile: &Path) -> (String, String) {
    let url = format!("file://{}", page.canonicalize().expect("page").display());
    let out = Command::new(chromium)
        .args([
            "--headless",
            "--disable-gpu",
            "--no-sandbox",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--window-size=1200,2000",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .expect("run chromium");
    assert!(out.status.success(), "chromium failed: {out:?}");
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!("{name}=\"");
    let i = tag.find(&key)? + key.len();
    Some(&tag[i..i + tag[i..].find('"')?])
}

/// Every problem the page or the browser reported.
fn problems(dom: &str, stderr: &str) -> Vec<String> {
    let mut p: Vec<String> = stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE"))
        .map(str::to_string)
        .collect();
    let html = &dom[dom.find("<html").unwrap_or(0)..];
    let root = &html[..html.find('>').unwrap_or(html.len())];
    match attr(root, "data-errors") {
        Some("[]") => {}
        Some(e) => p.push(format!("page recorded errors: {e}")),
        None => p.push("the recorder script did not run (no data-errors)".into()),
    }
    p
}

/// The text of each row's cells of the table whose opening tag contains `marker`.
fn table(dom: &str, marker: &str) -> Vec<Vec<String>> {
    let start = dom
        .find(&format!("<table {marker}"))
        .unwrap_or_else(|| panic!("no table {marker}"));
    let body = &dom[start..start + dom[start..].find("</table>").expect("table end")];
    let body = &body[body.find("<tbody>").expect("tbody")..];
    body.split("<tr>")
        .skip(1)
        .map(|row| {
            row.split("<td")
                .skip(1)
                .map(|c| {
                    let c = &c[c.find('>').expect("cell") + 1..];
                    c[..c.find("</td>").expect("cell end")].to_string()
                })
                .collect()
        })
        .collect()
}

/// A number printed with seven significant digits agrees with the JSON's.
fn printed(cell: &str, v: f64) -> bool {
    let p: f64 = cell.parse().unwrap_or(f64::NAN);
    (p - v).abs() <= 5.0001e-7 * v.abs()
}

fn run(args: &[&str]) -> std::process::Output {
    let out = Command::new(BIN).args(args).output().expect("run flexdyn");
    assert!(
        out.status.success(),
        "flexdyn {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn report_loads_in_chromium_with_its_numbers() {
    let Some(chromium) = chromium() else { return };
    let dir = scratch("seed");
    let page = dir.join("seed_arm.html");
    let file = "examples/seed_arm.flex";
    run(&["report", file, "-o", page.to_str().expect("utf-8")]);
    let html = std::fs::read_to_string(&page).expect("page");
    // Self-contained: nothing fetched from anywhere (the CSP also forbids it in the browser).
    for bad in ["http://", "https://", "<link", " src="] {
        let hits: Vec<&str> = html
            .match_indices(bad)
            .map(|(i, _)| &html[i.saturating_sub(30)..(i + 40).min(html.len())])
            .filter(|ctx| !ctx.contains("http://www.w3.org/2000/svg"))
            .collect();
        assert!(hits.is_empty(), "{bad}: {hits:?}");
    }
    let (dom, stderr) = render(&chromium, &page, &dir.join("profile"));
    let p = problems(&dom, &stderr);
    assert!(p.is_empty(), "{p:#?}");

    // Every figure laid out, with a box of non-zero size.
    let figures = html.matches("<figure>").count();
    assert!(figures >= 6, "{figures} figures");
    let loaded = dom.find("data-loaded=\"").map(|i| &dom[i + 13..]);
    let loaded: usize = loaded
        .and_then(|s| s[..s.find('"')?].parse().ok())
        .expect("data-loaded");
    assert_eq!(loaded, figures);
    let boxes: Vec<Vec<f64>> = dom
        .match_indices("<figure data-box=\"")
        .map(|(i, m)| {
            let s = &dom[i + m.len()..];
            s[..s.find('"').expect("box")]
                .split(' ')
                .map(|v| v.parse().expect("number"))
                .collect()
        })
        .collect();
    assert_eq!(boxes.len(), figures, "a figure without a box");
    for b in &boxes {
        assert!(b[2] > 100.0 && b[3] > 100.0, "empty figure box {b:?}");
    }

    // The tables hold the JSON's numbers.
    let json = run(&["analyze", file, "--json"]);
    let j: serde_json::Value = serde_json::from_slice(&json.stdout).expect("json");
    let pair = |v: &serde_json::Value| -> Vec<[f64; 2]> {
        v.as_array()
            .expect("array")
            .iter()
            .map(|c| [c[0].as_f64().expect("re"), c[1].as_f64().expect("im")])
            .collect()
    };
    let check = |rows: &[Vec<String>], want: &[[f64; 2]], what: &str| {
        assert_eq!(rows.len(), want.len(), "{what}: rows");
        for (r, w) in rows.iter().zip(want) {
            assert!(
                printed(&r[1], w[0]) && printed(&r[2], w[1]),
                "{what}: {r:?} against {w:?}"
            );
        }
    };
    check(
        &table(&dom, "data-kind=\"poles\""),
        &pair(&j["poles"]),
        "poles",
    );
    let transfer = j["transfer"].as_array().expect("transfer");
    assert!(transfer.len() >= 2);
    for t in transfer {
        let (i, o) = (
            t["input"].as_str().expect("input"),
            t["output"].as_str().expect("output"),
        );
        let marker = format!("data-kind=\"zeros\" data-input=\"{i}\" data-output=\"{o}\"");
        let rows = table(&dom, &marker);
        check(&rows, &pair(&t["zeros"]), &marker);
        // Right half-plane zeros are named so.
        for r in &rows {
            let re: f64 = r[1].parse().expect("re");
            assert_eq!(r[4].starts_with("right"), re > 0.0, "{r:?}");
        }
    }
    let modes = table(&dom, "data-kind=\"modes\"");
    let jm = j["modes"].as_array().expect("modes");
    assert_eq!(modes.len(), jm.len());
    for (r, m) in modes.iter().zip(jm) {
        assert!(printed(&r[1], m["frequency"].as_f64().expect("f")), "{r:?}");
        assert!(
            printed(&r[3], m["damping_ratio"].as_f64().expect("z")),
            "{r:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The harness catches what it is there to catch: a console error and a script error are
/// each caught by both routes (the page's recorder and Chromium's console log).
#[test]
fn the_browser_check_can_fail() {
    let Some(chromium) = chromium() else { return };
    let dir = scratch("bad");
    let page = dir.join("bad.html");
    std::fs::write(
        &page,
        "<!DOCTYPE html><html><head><script>document.documentElement.setAttribute('data-errors','[]');\
         window.addEventListener('error',function(e){document.documentElement.setAttribute('data-errors','[\"'+e.message+'\"]')});\
         </script></head><body><script>console.error('boom'); nosuch();</script></body></html>",
    )
    .expect("write");
    let (dom, stderr) = render(&chromium, &page, &dir.join("profile"));
    let p = problems(&dom, &stderr);
    assert!(p.iter().any(|l| l.contains("boom")), "{p:#?}");
    assert!(p.iter().any(|l| l.contains("nosuch")), "{p:#?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Without `-o` the page is the file's stem with `.html`, in the working directory.
#[test]
fn default_output_is_the_stem() {
    let dir = scratch("default");
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/seed_rigid.flex");
    let out = Command::new(BIN)
        .current_dir(&dir)
        .args(["report", src.to_str().expect("utf-8")])
        .output()
        .expect("run");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let html = std::fs::read_to_string(dir.join("seed_rigid.html")).expect("seed_rigid.html");
    assert!(html.starts_with("<!DOCTYPE html>") && html.contains("name=\"viewport\""));
    assert!(html.contains("@media print"));
    // No temporary left beside it.
    let left: Vec<_> = std::fs::read_dir(&dir)
        .expect("dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert_eq!(left.len(), 1, "{left:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
