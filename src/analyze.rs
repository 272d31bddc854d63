//! Rendering stage for `flexdyn analyze`: the linear analysis as a report, the stable JSON
//! schema, and Bode plots.

use crate::pipeline::{Failure, NumericModel};
use crate::summary::fmt_num;
use flexdyn_runtime::linear::{Analysis, C64, SecondOrder, SisoZeros};
use nalgebra::DMatrix;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

/// `analyze --json`, the stable schema of shared/spec/flex-language.md (plus
/// `undamped_frequencies`, the natural frequencies of (K, M)).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub model: String,
    pub method: String,
    pub dof: usize,
    pub coordinates: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mass: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stiffness: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub damping: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub state_space: Option<StateSpaceJson>,
    pub poles: Vec<[f64; 2]>,
    pub modes: Vec<ModeJson>,
    pub undamped_frequencies: Vec<f64>,
    pub transfer: Vec<TransferJson>,
    /// What was left out and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
pub struct StateSpaceJson {
    pub A: Vec<Vec<f64>>,
    pub B: Vec<Vec<f64>>,
    pub C: Vec<Vec<f64>>,
    pub D: Vec<Vec<f64>>,
    pub inputs: Vec<String>,
    pub outputs: Vec<String>,
}

#[derive(Clone, Copy, Debug, Serialize)]
pub struct ModeJson {
    pub frequency: f64,
    pub damping_ratio: f64,
}

#[derive(Clone, Debug, Serialize)]
pub struct TransferJson {
    pub input: String,
    pub output: String,
    pub zeros: Vec<[f64; 2]>,
    /// Estimated relative error of each zero (same order as `zeros`; 0 for a structural
    /// zero). Empty for the exact solution, whose zeros are certified roots.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub zero_errors: Vec<f64>,
    pub gain: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub numerator: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub denominator: Option<Vec<f64>>,
}

pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn pair(c: &C64) -> [f64; 2] {
    [c.re, c.im]
}

/// Run the linear analysis of a numeric model and collect the report.
pub fn analyze(name: &str, method: &str, nm: &NumericModel) -> Result<(Report, Analysis), Failure> {
    let sys = SecondOrder::new(
        nm.m.clone(),
        nm.d.clone(),
        nm.k.clone(),
        nm.b.clone(),
        nm.cq.clone(),
        nm.cv.clone(),
    )?;
    let ss = sys.state_space()?;
    let an = Analysis::new(sys)?;
    let mut transfer = Vec::new();
    let mut notes = Vec::new();
    for (j, input) in nm.inputs.iter().enumerate() {
        for (i, output) in nm.outputs.iter().enumerate() {
            // One pair's failure (an overflow, a failed decomposition) is reported for that
            // pair; the others still stand.
            let zeros = match an.zeros(j, i) {
                Ok(z) => z,
                Err(e) => {
                    notes.push(format!("{input} → {output}: no zeros: {e}"));
                    continue;
                }
            };
            // The runtime refines every zero and estimates its error; none is dropped.
            // Uncertain ones are named here, and the polynomials are always given.
            let (zs, errors, gain) = match &zeros {
                SisoZeros::NoTransfer => (Vec::new(), Vec::new(), 0.0),
                SisoZeros::Zeros(z) => {
                    for (zero, e) in z.uncertain() {
                        notes.push(format!(
                            "{input} → {output}: zero {} is uncertain (estimated relative \
                             error {e:.1e})",
                            complex_list(&[pair(&zero)]).join("")
                        ));
                    }
                    (z.zeros.clone(), z.errors.clone(), z.gain)
                }
            };
            // Polynomials overflow f64 for very high degrees; then they are left out.
            let (numerator, denominator) = match an.siso(j, i) {
                Ok(s) => (
                    Some(s.transfer_function.numerator.coefficients().to_vec()),
                    Some(s.transfer_function.denominator.coefficients().to_vec()),
                ),
                Err(_) => (None, None),
            };
            transfer.push(TransferJson {
                input: input.clone(),
                output: output.clone(),
                zeros: zs.iter().map(pair).collect(),
                zero_errors: errors,
                gain,
                numerator,
                denominator,
            });
        }
    }
    let modes = an
        .modes()
        .iter()
        .filter(|m| m.oscillatory)
        .map(|m| ModeJson {
            frequency: m.natural_frequency,
            damping_ratio: m.damping_ratio.unwrap_or(0.0),
        })
        .collect();
    let report = Report {
        model: name.to_string(),
        method: method.to_string(),
        dof: nm.coords.len(),
        coordinates: nm.coords.clone(),
        mass: Some(rows(&nm.m)),
        stiffness: Some(rows(&nm.k)),
        damping: Some(rows(&nm.d)),
        state_space: Some(StateSpaceJson {
            A: rows(&ss.a),
            B: rows(&ss.b),
            C: rows(&ss.c),
            D: rows(&ss.d),
            inputs: nm.inputs.clone(),
            outputs: nm.outputs.clone(),
        }),
        poles: an.poles().iter().map(pair).collect(),
        modes,
        undamped_frequencies: an.modal().frequencies.iter().copied().collect(),
        transfer,
        notes,
    };
    Ok((report, an))
}

/// Seven significant digits, as the seed prints its tables.
fn g7(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e9).contains(&a) {
        let digits = (7 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.6e}")
    }
}

/// Ten significant digits, for polynomial coefficients (the seed prints up to 15).
fn g10(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e12).contains(&a) {
        let digits = (10 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.9e}")
    }
}

fn complex_list(v: &[[f64; 2]]) -> Vec<String> {
    // Pairs are exactly conjugate and adjacent: print each once as a ± b i.
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let [re, im] = v[i];
        // A real part below rounding of the magnitude prints as 0 (the JSON keeps it).
        let re = if re.abs() <= 1e-13 * im.abs() {
            0.0
        } else {
            re
        };
        if im != 0.0 && i + 1 < v.len() && v[i + 1][1] == -im {
            out.push(format!("{} ± {}i", g7(re), g7(im.abs())));
            i += 2;
        } else {
            out.push(
                g7(re)
                    + &if im != 0.0 {
                        format!(" {:+}i", im)
                    } else {
                        String::new()
                    },
            );
            i += 1;
        }
    }
    out
}

fn matrix_text(s: &mut String, name: &str, m: &[Vec<f64>]) {
    let _ = writeln!(s, "  {name}");
    for r in m {
        let cells: Vec<String> = r.iter().map(|x| format!("{:>14}", g7(*x))).collect();
        let _ = writeln!(s, "    {}", cells.join(" "));
    }
}

/// The report laid out like the seed's Table 3.1.
pub fn text(r: &Report) -> String {
    let mut s = String::new();
    if r.state_space.is_none() {
        let _ = writeln!(
            s,
            "model {} — exact solution of the Euler–Bernoulli link (transcendental; undamped: \
             friction and damping are not in it)",
            r.model
        );
    } else {
        let _ = writeln!(
            s,
            "model {} — method {}, {} degrees of freedom",
            r.model, r.method, r.dof
        );
        let _ = writeln!(s, "coordinates: {}", r.coordinates.join(", "));
    }
    if r.dof <= 8 && r.state_space.is_some() {
        let _ = writeln!(s, "\nlinearised about rest: M q'' + D q' + K q = B u");
        for (name, m) in [("M", &r.mass), ("K", &r.stiffness), ("D", &r.damping)] {
            if let Some(m) = m {
                matrix_text(&mut s, name, m);
            }
        }
        if let Some(ss) = &r.state_space {
            let n = r.dof;
            matrix_text(&mut s, "A (lower rows: -M⁻¹K, -M⁻¹D)", &ss.A[n..]);
            let b: Vec<Vec<f64>> = ss.B[n..].to_vec();
            matrix_text(&mut s, "B (lower rows: M⁻¹B)", &b);
        }
    }
    let _ = writeln!(s, "\npoles (shared by every input/output pair)");
    for p in complex_list(&r.poles) {
        let _ = writeln!(s, "  {p}");
    }
    let _ = writeln!(
        s,
        "\nmodes                 frequency (rad/s)   damping ratio"
    );
    for m in &r.modes {
        let _ = writeln!(
            s,
            "                      {:>17}   {:>13}",
            g7(m.frequency),
            g7(m.damping_ratio)
        );
    }
    let und: Vec<String> = r.undamped_frequencies.iter().map(|w| fmt_num(*w)).collect();
    let _ = writeln!(
        s,
        "undamped natural frequencies (K, M): {} rad/s",
        und.join(", ")
    );
    for n in &r.notes {
        let _ = writeln!(s, "\nnote: {n}");
    }
    for t in &r.transfer {
        let _ = writeln!(s, "\n{} → {}", t.input, t.output);
        let z = complex_list(&t.zeros);
        let _ = writeln!(
            s,
            "  zeros ({}): {}",
            t.zeros.len(),
            if z.is_empty() {
                "none".to_string()
            } else {
                z.join(", ")
            }
        );
        if r.method == "exact" {
            let _ = writeln!(s, "  rigid-body gain (s² G(s) as s → 0): {}", g7(t.gain));
        } else {
            let _ = writeln!(s, "  gain (leading numerator coefficient): {}", g7(t.gain));
        }
        let poly = |c: &Option<Vec<f64>>| {
            c.as_ref().map_or(
                "(overflows f64; see the zeros and poles)".to_string(),
                |c| c.iter().map(|x| g10(*x)).collect::<Vec<_>>().join(", "),
            )
        };
        if r.state_space.is_some() {
            let _ = writeln!(
                s,
                "  numerator χ   (ascending powers of s): [{}]",
                poly(&t.numerator)
            );
            let _ = writeln!(
                s,
                "  denominator γ (ascending, monic):      [{}]",
                poly(&t.denominator)
            );
        }
    }
    s
}

pub use crate::output::{write_atomic, write_file};

/// Bode plots (magnitude and phase against log frequency), one SVG per input/output pair,
/// poles and zeros marked at their natural frequencies. Returns the files written.
pub fn bode_plots(
    dir: &Path,
    r: &Report,
    an: &Analysis,
) -> Result<Vec<std::path::PathBuf>, Failure> {
    let mut written = Vec::new();
    let Some(ss) = &r.state_space else {
        return Ok(written);
    };
    for t in &r.transfer {
        let (Some(j), Some(i)) = (
            ss.inputs.iter().position(|n| *n == t.input),
            ss.outputs.iter().position(|n| *n == t.output),
        ) else {
            continue;
        };
        {
            let marks: Vec<[f64; 2]> = r.poles.iter().chain(&t.zeros).copied().collect();
            let (lo, hi) = span(&marks);
            let bode = flexdyn_runtime::linear::bode(an.system(), j, i, lo, hi, 600)?;
            let svg = crate::plot::bode_svg(
                &format!("{}: {} → {}", r.model, t.input, t.output),
                &bode.omega,
                &bode.magnitude_db(),
                &bode.phase_deg(),
                &r.poles,
                &t.zeros,
            )
            .map_err(Failure::Numeric)?;
            written.push(write_file(
                dir,
                &format!("bode_{}_{}.svg", t.input, t.output),
                &svg,
            )?);
        }
    }
    Ok(written)
}

/// Magnitude (dB) and unwrapped phase (degrees) of a response sampled on a grid.
fn magnitude_phase(g: &[C64]) -> (Vec<f64>, Vec<f64>) {
    let mag = g.iter().map(|z| 20.0 * z.norm().log10()).collect();
    let mut phase = Vec::with_capacity(g.len());
    let mut prev = 0.0;
    for (i, z) in g.iter().enumerate() {
        let mut p = z.arg();
        if i > 0 {
            // Unwrap: keep consecutive differences within (−π, π].
            while p - prev > std::f64::consts::PI {
                p -= 2.0 * std::f64::consts::PI;
            }
            while p - prev <= -std::f64::consts::PI {
                p += 2.0 * std::f64::consts::PI;
            }
        }
        prev = p;
        phase.push(p.to_degrees());
    }
    (mag, phase)
}

/// Log-spaced frequencies spanning a decade beyond the marked poles and zeros.
pub fn grid(marks: &[[f64; 2]], points: usize) -> Vec<f64> {
    let (lo, hi) = span(marks);
    (0..points)
        .map(|k| lo * (hi / lo).powf(k as f64 / (points - 1) as f64))
        .collect()
}

/// A frequency range spanning a decade beyond the natural frequencies of the marks.
pub fn span(marks: &[[f64; 2]]) -> (f64, f64) {
    let (lo, hi) = marks
        .iter()
        .map(|[a, b]| a.hypot(*b))
        .filter(|w| *w > 1e-9)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), w| {
            (lo.min(w), hi.max(w))
        });
    if lo.is_finite() && hi > 0.0 {
        (lo / 10.0, hi * 10.0)
    } else {
        (0.1, 1000.0)
    }
}

/// Bode plots of the exact solution, evaluated from its closed form (no truncation).
pub fn exact_bode_plots(
    dir: &Path,
    model: &flexdyn_dsl::Model,
    r: &Report,
) -> Result<Vec<std::path::PathBuf>, Failure> {
    let beam = crate::exact_model::exact_beam(model)?;
    let mut written = Vec::new();
    for t in &r.transfer {
        {
            let Some(o) = model.outputs.iter().find(|o| o.name == t.output) else {
                continue;
            };
            let marks: Vec<[f64; 2]> = r.poles.iter().chain(&t.zeros).copied().collect();
            // Stay off the poles themselves, where the response is infinite.
            let omega: Vec<f64> = grid(&marks, 601)
                .into_iter()
                .filter(|w| r.poles.iter().all(|p| (p[1].abs() - w).abs() > 1e-9 * w))
                .collect();
            let g: Vec<C64> = omega
                .iter()
                .map(|w| crate::exact_model::exact_response(&beam, &o.signal, *w))
                .collect::<Result<_, _>>()?;
            let (mag, phase) = magnitude_phase(&g);
            let svg = crate::plot::bode_svg(
                &format!("{} (exact): {} → {}", r.model, t.input, t.output),
                &omega,
                &mag,
                &phase,
                &r.poles,
                &t.zeros,
            )
            .map_err(Failure::Numeric)?;
            written.push(write_file(
                dir,
                &format!("bode_exact_{}_{}.svg", t.input, t.output),
                &svg,
            )?);
        }
    }
    Ok(written)
}
