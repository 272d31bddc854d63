//! Rendering stage for `flexdyn report`: one self-contained HTML page — the model summary,
//! the analysis (tables of poles, modes and zeros per pair, Bode and pole–zero maps), the
//! method comparison of a single-link model and every experiment's simulation — from the
//! library's results, figures inline, no network requests.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use flexdyn::Error as Failure;
use flexdyn::analyze::Report;
use flexdyn_dsl::Model;

use super::analyze::g7;

/// The page's style: readable on a phone (fluid figures, tables that scroll sideways in
/// their own box) and printable (no backgrounds, figures not split across pages).
const CSS: &str = r#"
:root { color-scheme: light; }
body { font-family: "DejaVu Sans", Arial, Helvetica, sans-serif; margin: 0 auto; max-width: 1000px;
       padding: 0 14px 40px; line-height: 1.45; color: #1b1b1b; background: #fff; }
h1 { font-size: 1.6em; margin: 0.8em 0 0.2em; }
h2 { font-size: 1.3em; border-bottom: 1px solid #ccc; padding-bottom: 0.2em; margin-top: 1.8em; }
h3 { font-size: 1.08em; margin-top: 1.4em; }
pre { background: #f6f6f6; padding: 10px; overflow-x: auto; font-size: 0.85em; }
.scroll { overflow-x: auto; -webkit-overflow-scrolling: touch; margin: 0.6em 0; }
table { border-collapse: collapse; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; white-space: nowrap; }
th { background: #f0f0f0; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
figure { margin: 1em 0; }
figure svg { width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85em; color: #555; }
nav a { margin-right: 0.8em; }
.note { color: #6a4b00; }
@media print {
  body { max-width: none; padding: 0; }
  nav { display: none; }
  pre, th { background: none; }
  figure, table { break-inside: avoid; page-break-inside: avoid; }
  .scroll { overflow: visible; }
  h2 { break-before: auto; break-after: avoid; }
}
"#;

/// Records every script error, console error and blocked request into `data-errors` of the
/// root element and, after load, each figure's bounding box into its `data-box`: what a
/// headless browser's DOM dump shows to the test that checks the page (tests/report.rs).
const SCRIPT: &str = r#"
(function () {
  var root = document.documentElement, errors = [];
  function record(m) { errors.push(String(m)); root.setAttribute('data-errors', JSON.stringify(errors)); }
  root.setAttribute('data-errors', '[]');
  window.addEventListener('error', function (e) { record(e.message || ('cannot load ' + (e.target && (e.target.src || e.target.href)))); }, true);
  window.addEventListener('unhandledrejection', function (e) { record(e.reason); });
  document.addEventListener('securitypolicyviolation', function (e) { record('blocked ' + e.blockedURI); });
  var error = console.error;
  console.error = function () { record(Array.prototype.slice.call(arguments).join(' ')); error.apply(console, arguments); };
  window.addEventListener('load', function () {
    var figs = document.querySelectorAll('figure');
    for (var i = 0; i < figs.length; i++) {
      var svg = figs[i].querySelector('svg'), r = (svg || figs[i]).getBoundingClientRect();
      figs[i].setAttribute('data-box', [r.left, r.top, r.width, r.height].map(function (v) { return v.toFixed(1); }).join(' '));
    }
    root.setAttribute('data-loaded', String(figs.length));
  });
})();
"#;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A table: header cells, then rows of (text, numeric?) cells.
fn table(o: &mut String, attrs: &str, head: &[&str], rows: &[Vec<(String, bool)>]) {
    let _ = write!(o, "<div class=\"scroll\"><table {attrs}><thead><tr>");
    for h in head {
        let _ = write!(o, "<th>{}</th>", esc(h));
    }
    o.push_str("</tr></thead><tbody>");
    for r in rows {
        o.push_str("<tr>");
        for (c, num) in r {
            if *num {
                let _ = write!(o, "<td class=\"num\">{}</td>", esc(c));
            } else {
                let _ = write!(o, "<td>{}</td>", esc(c));
            }
        }
        o.push_str("</tr>");
    }
    o.push_str("</tbody></table></div>\n");
}

fn figure(o: &mut String, svg: &str, caption: &str) {
    // The SVG's own XML prologue-free root element goes in as is.
    let _ = writeln!(
        o,
        "<figure>{}<figcaption>{}</figcaption></figure>",
        svg.trim(),
        esc(caption)
    );
}

fn n(v: f64) -> (String, bool) {
    (g7(v), true)
}

fn t(s: impl Into<String>) -> (String, bool) {
    (s.into(), false)
}

fn anchor(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

/// The analysis section: poles, modes, undamped frequencies, each pair's zeros, figures.
fn analysis(o: &mut String, model: &Model, notes: &mut Vec<String>) -> Result<(), Failure> {
    o.push_str("<h2 id=\"analysis\">Analysis</h2>\n");
    if model.inputs.is_empty() || model.outputs.is_empty() {
        notes.push("the model has no input or no output: no transfer functions to analyse".into());
        o.push_str("<p class=\"note\">No input or no output: nothing to analyse.</p>\n");
        return Ok(());
    }
    let label = flexdyn::pipeline::method_label(model);
    let (nm, op) = flexdyn::pose::linear_model_posed(model, None)?;
    let (r, an): (Report, _) = flexdyn::analyze::analyze(&model.name, &label, &nm)?;
    let about = match &op {
        Some(op) => format!(
            "Linearised about the static equilibrium held at rest under gravity (holding torques {})",
            esc(&op
                .holding
                .iter()
                .map(|(n, t)| format!("{n} = {t:.4e} N·m"))
                .collect::<Vec<_>>()
                .join(", "))
        ),
        None => "Linearised about rest".to_string(),
    };
    let _ = writeln!(
        o,
        "<p>Method <code>{}</code>, {} degrees of freedom (coordinates {}). {about}; \
         complex numbers in 1/s (real part) and rad/s (imaginary part), seven significant digits. \
         The same numbers as <code>flexdyn analyze --json</code>.</p>",
        esc(&r.method),
        r.dof,
        esc(&r.coordinates.join(", "))
    );
    o.push_str("<h3>Poles</h3>\n");
    let rows: Vec<Vec<(String, bool)>> = r
        .poles
        .iter()
        .enumerate()
        .map(|(k, [re, im])| {
            let w = re.hypot(*im);
            // A pole at the origin has no damping ratio.
            let zeta = if w > 0.0 { n(-re / w) } else { t("—") };
            vec![t(format!("{}", k + 1)), n(*re), n(*im), n(w), zeta]
        })
        .collect();
    table(
        o,
        "data-kind=\"poles\"",
        &[
            "#",
            "Re λ (1/s)",
            "Im λ (rad/s)",
            "|λ| (rad/s)",
            "ζ = −Re λ/|λ|",
        ],
        &rows,
    );
    o.push_str("<h3>Modes</h3>\n");
    let rows: Vec<Vec<(String, bool)>> = r
        .modes
        .iter()
        .enumerate()
        .map(|(k, m)| {
            let und = r.undamped_frequencies.iter().filter(|w| **w > 1e-9).nth(k);
            vec![
                t(format!("{}", k + 1)),
                n(m.frequency),
                n(m.frequency / (2.0 * std::f64::consts::PI)),
                n(m.damping_ratio),
                und.map_or(t("—"), |w| n(*w)),
            ]
        })
        .collect();
    table(
        o,
        "data-kind=\"modes\"",
        &[
            "mode",
            "natural frequency |λ| (rad/s)",
            "(Hz)",
            "damping ratio ζ",
            "undamped ω of (K, M) (rad/s)",
        ],
        &rows,
    );
    let curves = flexdyn::analyze::bode_curves(&r, &an)?;
    let figs = super::analyze::figures(model, &r, &curves, false)?;
    for tr in &r.transfer {
        let _ = writeln!(
            o,
            "<h3 id=\"pair-{}\">{} → {}</h3>",
            anchor(&format!("{}-{}", tr.input, tr.output)),
            esc(&tr.input),
            esc(&tr.output)
        );
        let _ = writeln!(
            o,
            "<p>{} zeros; gain (leading numerator coefficient) {}; response in {}.</p>",
            tr.zeros.len(),
            esc(&g7(tr.gain)),
            esc(&super::units::transfer(model, &tr.input, &tr.output))
        );
        let rows: Vec<Vec<(String, bool)>> = tr
            .zeros
            .iter()
            .enumerate()
            .map(|(k, [re, im])| {
                let side = if *re > 0.0 {
                    "right (non-minimum phase)"
                } else {
                    "left"
                };
                let err = tr
                    .zero_errors
                    .get(k)
                    .map_or(t("—"), |e| (format!("{e:.1e}"), true));
                vec![
                    t(format!("{}", k + 1)),
                    n(*re),
                    n(*im),
                    n(re.hypot(*im)),
                    t(side),
                    err,
                ]
            })
            .collect();
        table(
            o,
            &format!(
                "data-kind=\"zeros\" data-input=\"{}\" data-output=\"{}\"",
                esc(&tr.input),
                esc(&tr.output)
            ),
            &[
                "#",
                "Re z (1/s)",
                "Im z (rad/s)",
                "|z| (rad/s)",
                "half-plane",
                "est. rel. error",
            ],
            &rows,
        );
        for kind in ["bode", "pz"] {
            let name = format!("{kind}_{}_{}.svg", tr.input, tr.output);
            if let Some((_, svg)) = figs.iter().find(|(f, _)| *f == name) {
                let cap = if kind == "bode" {
                    "Bode plot: magnitude and phase against frequency; poles ×, zeros ○ (□ right half-plane) at their natural frequencies."
                } else {
                    "Pole–zero map."
                };
                figure(o, svg, cap);
            }
        }
    }
    for note in &r.notes {
        notes.push(format!("analysis: {note}"));
    }
    Ok(())
}

fn comparison(o: &mut String, model: &Model, notes: &mut Vec<String>) {
    o.push_str("<h2 id=\"compare\">Comparison of methods</h2>\n");
    let flexible = model
        .links
        .iter()
        .filter(|l| l.method != flexdyn_dsl::model::Discretization::Rigid)
        .count();
    if model.links.len() != 1 || flexible != 1 {
        let why =
            "the comparison against the exact solution is made for a model with one flexible link";
        let _ = writeln!(o, "<p class=\"note\">Not made: {why}.</p>");
        notes.push(format!("compare: not made ({why})"));
        return;
    }
    match flexdyn::compare::compare(model) {
        Ok(c) => {
            let _ = writeln!(o, "<pre>{}</pre>", esc(&super::compare::text(&c)));
            match super::compare::figures(model, &c) {
                Ok(figs) => {
                    for (name, svg) in figs.iter().filter(|(f, _)| {
                        f == "convergence.svg" || f == "bode_overlay_colocated.svg"
                    }) {
                        let cap = if name == "convergence.svg" {
                            "Relative error of the natural frequencies against degrees of freedom."
                        } else {
                            "Colocated Bode magnitude: each method's highest order against the exact solution."
                        };
                        figure(o, svg, cap);
                    }
                }
                Err(e) => notes.push(format!("compare: no figures: {e}")),
            }
        }
        Err(e) => {
            let _ = writeln!(
                o,
                "<p class=\"note\">Not made: {}.</p>",
                esc(&e.to_string())
            );
            notes.push(format!("compare: {e}"));
        }
    }
}

fn simulations(o: &mut String, model: &Model, notes: &mut Vec<String>) -> Result<(), Failure> {
    o.push_str("<h2 id=\"simulations\">Simulations</h2>\n");
    if model.experiments.is_empty() {
        o.push_str("<p>The file has no experiment.</p>\n");
        return Ok(());
    }
    for e in &model.experiments {
        let _ = writeln!(
            o,
            "<h3 id=\"exp-{}\">experiment {}</h3>",
            anchor(&e.name),
            esc(&e.name)
        );
        let settings = flexdyn::simulate::Settings {
            experiment: Some(e.name.clone()),
            ..Default::default()
        };
        let run = match flexdyn::simulate::run(model, &settings, &mut |_| {}, None) {
            Ok(r) => r,
            Err(err) => {
                let _ = writeln!(o, "<p class=\"note\">Failed: {}</p>", esc(&err.to_string()));
                notes.push(format!("experiment {}: {err}", e.name));
                continue;
            }
        };
        let _ = writeln!(o, "<pre>{}</pre>", esc(&super::simulate::summary(&run)));
        for note in &run.notes {
            notes.push(format!("experiment {}: {note}", e.name));
        }
        for (name, svg) in run.outputs.iter().zip(super::simulate::svgs(&run, model)?) {
            figure(
                o,
                &svg,
                &format!(
                    "{name} against time ({} run), inputs beneath.",
                    run.mode.label()
                ),
            );
        }
    }
    Ok(())
}

/// The whole page.
pub fn html(model: &Model, file: &str) -> Result<String, Failure> {
    let mut notes: Vec<String> = Vec::new();
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<h1>{}</h1>\n<p>Report of <code>{}</code> by flexdyn {}. Every number and figure is \
         computed from the file; SI units throughout.</p>",
        esc(&model.name),
        esc(file),
        env!("CARGO_PKG_VERSION")
    );
    body.push_str(
        "<nav><a href=\"#model\">model</a><a href=\"#analysis\">analysis</a>\
         <a href=\"#compare\">comparison</a><a href=\"#simulations\">simulations</a>\
         <a href=\"#notes\">notes</a></nav>\n",
    );
    body.push_str("<h2 id=\"model\">Model</h2>\n");
    let _ = writeln!(
        body,
        "<pre>{}</pre>",
        esc(&super::summary::summary(model, file))
    );
    analysis(&mut body, model, &mut notes)?;
    comparison(&mut body, model, &mut notes);
    simulations(&mut body, model, &mut notes)?;
    notes.push(
        "sweeps and fits: the language has no statement that names a sweep or a fit (they are \
         command-line studies: `flexdyn sweep`, `flexdyn fit`), so this report has none"
            .into(),
    );
    body.push_str("<h2 id=\"notes\">Notes</h2>\n<ul>\n");
    for n in &notes {
        let _ = writeln!(body, "<li>{}</li>", esc(n));
    }
    body.push_str("</ul>\n");
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'; script-src 'unsafe-inline'; img-src data:\">\n\
         <title>{} — flexdyn report</title>\n<style>{CSS}</style>\n<script>{SCRIPT}</script>\n</head>\n<body>\n{body}</body>\n</html>\n",
        esc(&model.name)
    ))
}

/// The default output: the model file's stem with `.html`, in the current directory.
pub fn default_output(file: &Path) -> PathBuf {
    let stem = file
        .file_stem()
        .map_or_else(|| "report".into(), |s| s.to_string_lossy().into_owned());
    PathBuf::from(format!("{stem}.html"))
}

/// `flexdyn report FILE [-o OUT.html]`: the page, rendered whole before anything is written,
/// then written through the project's writer (atomically: never half a page).
pub fn command(l: &flexdyn::Loaded, file: &Path, out: Option<&Path>) -> Result<PathBuf, Failure> {
    let page = html(&l.model, &l.source.name)?;
    let out = out.map_or_else(|| default_output(file), Path::to_path_buf);
    if out.file_name().is_none() {
        return Err(Failure::Usage(format!(
            "-o {}: not a file name",
            out.display()
        )));
    }
    let mut files = super::output::Outputs::new();
    files.stage(&out, page);
    files.commit()?;
    Ok(out)
}
