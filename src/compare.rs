//! Study stage for `flexdyn compare`: every discretisation at rising orders against the
//! exact solution — errors of the free frequencies and of the colocated zeros, degrees of
//! freedom, time taken — with a convergence plot and Bode overlays.

use crate::analyze::{analyze, grid, write_file};
use crate::exact_model::{exact_beam, exact_response};
use crate::pipeline::{Failure, NumericModel, linear_model};
use flexdyn_dsl::model::{Discretization, Layout, Model, Signal, StiffnessRule};
use flexdyn_runtime::exact::C64;
use flexdyn_runtime::linear::SecondOrder;
use nalgebra::DMatrix;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The seed's chapter V poles for one quintic element (rad/s), as printed — from a wrong
/// formulation (shared/spec/reference-values.md).
pub const SEED_CHAPTER_V: [f64; 3] = [25.18, 67.83, 157.18];

/// How many flexible frequencies and colocated zeros are compared.
pub const COMPARED: usize = 3;

#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub method: String,
    pub family: String,
    pub dof: usize,
    /// First free (pole) frequencies, rad/s, undamped.
    pub frequencies: Vec<f64>,
    /// Relative errors against exact, (method − exact)/exact; missing where the model has
    /// fewer modes.
    pub frequency_errors: Vec<Option<f64>>,
    pub zeros: Vec<f64>,
    pub zero_errors: Vec<Option<f64>>,
    /// First two non-minimum-phase tip-position zeros σ (the zeros are ±σ, undamped),
    /// 1/s; empty when the model has no tip-position output.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tip_zeros: Vec<f64>,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tip_zero_errors: Vec<Option<f64>>,
    /// Derivation + analysis, seconds.
    pub seconds: f64,
    /// The undamped linear model analysed, kept for the plots (not in the JSON).
    #[serde(skip)]
    pub linear: NumericModel,
}

#[derive(Clone, Debug, Serialize)]
pub struct Comparison {
    pub model: String,
    pub exact_frequencies: Vec<f64>,
    pub exact_zeros: Vec<f64>,
    /// Exact first two tip-position zeros σ (±σ), when computable and asked for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub exact_tip_zeros: Vec<f64>,
    pub rows: Vec<Row>,
    /// What was left out (methods not available for this model) and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// The methods and orders `compare` runs.
pub fn schedule() -> Vec<(&'static str, Discretization)> {
    let lumped = |n| Discretization::Lumped {
        joints: n,
        layout: Layout::Midpoints,
        positions: Vec::new(),
        stiffness: StiffnessRule::Seed,
        rotary_inertia: false,
    };
    let mut v: Vec<(&str, Discretization)> = (1..=6).map(|n| ("lumped", lumped(n))).collect();
    v.extend([1, 2, 3, 4, 6, 8].map(|n| ("modes", Discretization::Modes(n))));
    v.extend([3, 4, 5, 6, 8, 10].map(|d| ("ritz", Discretization::RitzDegree(d))));
    v.extend([1, 2, 4, 8, 16].map(|n| ("elements", Discretization::Elements(n))));
    v
}

/// Undamped copy: the exact solution has no damping, so neither do the compared models.
fn undamped(nm: &NumericModel) -> NumericModel {
    let n = nm.m.nrows();
    NumericModel {
        d: DMatrix::zeros(n, n),
        ..nm.clone()
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b) / b
}

fn colocated_output(model: &Model) -> Option<usize> {
    model
        .outputs
        .iter()
        .position(|o| matches!(o.signal, Signal::ActuatorAngle(_)) && !o.rate)
}

/// Run the whole comparison. Methods that cannot handle the model are reported in `notes`.
pub fn compare(model: &Model) -> Result<Comparison, Failure> {
    let beam = exact_beam(model)?.beam;
    let num = |e: flexdyn_runtime::exact::ExactError| Failure::Numeric(e.to_string());
    let exact_frequencies = beam.pole_frequencies(COMPARED).map_err(num)?;
    let exact_zeros = beam.colocated_zero_frequencies(COMPARED).map_err(num)?;
    let Some(col) = colocated_output(model) else {
        return Err(Failure::Numeric(
            "compare needs the rotor angle (ACTUATOR.angle) among the outputs for the colocated zeros"
                .into(),
        ));
    };
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    let tip = tip_output(model);
    let exact_tip_zeros = match tip {
        None => Vec::new(),
        Some(_) => beam.tip_zeros(TIP_COMPARED).unwrap_or_else(|e| {
            notes.push(format!("exact tip zeros: {e}"));
            Vec::new()
        }),
    };
    for (family, method) in schedule() {
        let m = model.clone().with_method(&method);
        let start = Instant::now();
        let nm = match linear_model(&m) {
            Ok(nm) => undamped(&nm),
            Err(Failure::Model(d)) => {
                let why = d.0.first().map_or_else(String::new, |d| d.message.clone());
                if !notes.iter().any(|n: &String| n.starts_with(family)) {
                    notes.push(format!("{family}: {why}"));
                }
                continue;
            }
            Err(e) => return Err(e),
        };
        let (report, _) = analyze(&m.name, &method.label(), &nm)?;
        let seconds = start.elapsed().as_secs_f64();
        let frequencies: Vec<f64> = report
            .undamped_frequencies
            .iter()
            .copied()
            .filter(|w| *w > 0.0)
            .take(COMPARED)
            .collect();
        let t = report
            .transfer
            .iter()
            .find(|t| t.output == model.outputs[col].name)
            .ok_or_else(|| Failure::Numeric("no colocated transfer".into()))?;
        let mut zeros: Vec<f64> = t
            .zeros
            .iter()
            .filter(|z| z[1] > 0.0)
            .map(|z| z[1])
            .collect();
        zeros.sort_by(f64::total_cmp);
        zeros.truncate(COMPARED);
        let errs = |got: &[f64], exact: &[f64]| -> Vec<Option<f64>> {
            exact
                .iter()
                .enumerate()
                .map(|(i, e)| got.get(i).map(|g| rel(*g, *e)))
                .collect()
        };
        for w in frequencies.iter().chain(&zeros) {
            if !w.is_finite() {
                return Err(Failure::Numeric(format!(
                    "{}: a non-finite frequency came out of the analysis",
                    method.label()
                )));
            }
        }
        let tip_zeros: Vec<f64> = tip
            .and_then(|o| {
                report
                    .transfer
                    .iter()
                    .find(|t| t.output == model.outputs[o].name)
            })
            .map(|t| first_right_half_plane_real(&t.zeros))
            .unwrap_or_default();
        let tip_zero_errors = if exact_tip_zeros.is_empty() {
            Vec::new()
        } else {
            errs(&tip_zeros, &exact_tip_zeros)
        };
        rows.push(Row {
            tip_zeros,
            tip_zero_errors,
            method: method.label(),
            family: family.to_string(),
            dof: nm.coords.len(),
            frequency_errors: errs(&frequencies, &exact_frequencies),
            zero_errors: errs(&zeros, &exact_zeros),
            frequencies,
            zeros,
            seconds,
            linear: nm,
        });
    }
    Ok(Comparison {
        model: model.name.clone(),
        exact_frequencies,
        exact_zeros,
        exact_tip_zeros,
        rows,
        notes,
    })
}

/// How many tip-position zeros are compared: the first non-minimum-phase pair and the next.
pub const TIP_COMPARED: usize = 2;

fn tip_output(model: &Model) -> Option<usize> {
    model
        .outputs
        .iter()
        .position(|o| matches!(o.signal, Signal::TipPosition(_)) && !o.rate)
}

/// The first `TIP_COMPARED` real zeros σ > 0 (undamped, the tip zeros are ±σ pairs).
fn first_right_half_plane_real(zeros: &[[f64; 2]]) -> Vec<f64> {
    let mut v: Vec<f64> = zeros
        .iter()
        .filter(|z| z[1] == 0.0 && z[0] > 0.0)
        .map(|z| z[0])
        .collect();
    v.sort_by(f64::total_cmp);
    v.truncate(TIP_COMPARED);
    v
}

fn pct(e: &Option<f64>) -> String {
    match e {
        None => format!("{:>9}", "—"),
        Some(e) if e.abs() < 1e-12 => format!("{:>9}", "<1e-12"),
        Some(e) => format!("{e:>+9.1e}"),
    }
}

/// What the numbers say, in words (the seed's conclusions, checked).
fn findings(c: &Comparison) -> Vec<String> {
    let mut out = Vec::new();
    let good = |r: &Row, k: usize| {
        r.frequency_errors
            .get(k)
            .copied()
            .flatten()
            .is_some_and(|e| e.abs() < 0.05)
    };
    let lumped: Vec<&Row> = c.rows.iter().filter(|r| r.family == "lumped").collect();
    if let Some(most) = lumped.last() {
        let needs: Vec<String> = (0..COMPARED)
            .map(|k| match lumped.iter().find(|r| good(r, k)) {
                Some(r) => format!("mode {} from {} joint(s)", k + 1, r.dof - 1),
                None => format!("mode {} not by {} joints", k + 1, most.dof - 1),
            })
            .collect();
        out.push(format!(
            "lumped (the seed: N+1 joints for N good modes): within 5% of exact, {}",
            needs.join(", ")
        ));
    }
    let exact_modes = c
        .rows
        .iter()
        .filter(|r| r.family == "modes")
        .all(|r| r.frequency_errors.iter().flatten().all(|e| e.abs() < 1e-9));
    if c.rows.iter().any(|r| r.family == "modes") && exact_modes {
        out.push("assumed modes: every frequency it has equals the exact one (to 1e-9)".into());
    }
    for fam in ["ritz", "elements"] {
        let rs: Vec<&Row> = c.rows.iter().filter(|r| r.family == fam).collect();
        if rs.is_empty() {
            continue;
        }
        let above = rs
            .iter()
            .all(|r| r.frequency_errors.iter().flatten().all(|e| *e >= -1e-9));
        let last = rs[rs.len() - 1];
        let worst = last
            .frequency_errors
            .iter()
            .flatten()
            .fold(0.0f64, |a, e| a.max(e.abs()));
        out.push(format!(
            "{fam}: {} the exact frequencies, converging to {:.2e} relative at {} ({} dof)",
            if above {
                "never below"
            } else {
                "NOT always above"
            },
            worst,
            last.method,
            last.dof
        ));
    }
    out
}

pub fn text(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {}: every method against the exact solution (undamped)",
        c.model
    );
    let f: Vec<String> = c
        .exact_frequencies
        .iter()
        .map(|w| format!("{w:.6}"))
        .collect();
    let z: Vec<String> = c.exact_zeros.iter().map(|w| format!("{w:.6}")).collect();
    let _ = writeln!(s, "exact free frequencies (rad/s): {}", f.join(", "));
    let _ = writeln!(s, "exact colocated zeros  (rad/s): {}", z.join(", "));
    let tips = c.rows.iter().any(|r| !r.tip_zeros.is_empty());
    if !c.exact_tip_zeros.is_empty() {
        let t: Vec<String> = c
            .exact_tip_zeros
            .iter()
            .map(|w| format!("±{w:.6}"))
            .collect();
        let _ = writeln!(s, "exact tip zeros        (1/s):   {}", t.join(", "));
    }
    let _ = writeln!(
        s,
        "\n{:<12} {:>4}  {:>9} {:>9} {:>9}   {:>9} {:>9} {:>9}  {:>9}",
        "method", "dof", "ω1", "ω2", "ω3", "z1", "z2", "z3", "time"
    );
    for r in &c.rows {
        let fe: Vec<String> = r.frequency_errors.iter().map(pct).collect();
        let ze: Vec<String> = r.zero_errors.iter().map(pct).collect();
        let _ = writeln!(
            s,
            "{:<12} {:>4}  {}   {}  {:>7.2}ms",
            r.method,
            r.dof,
            fe.join(" "),
            ze.join(" "),
            r.seconds * 1e3
        );
    }
    if tips {
        // Tip zeros in their own table: the first non-minimum-phase pair ±σ1 and the next.
        let exact = !c.exact_tip_zeros.is_empty();
        let _ = writeln!(
            s,
            "\ntip-position zeros ±σ (1/s){}\n{:<12} {:>12} {:>12}",
            if exact {
                ", relative error against exact"
            } else {
                ""
            },
            "method",
            "σ1",
            "σ2"
        );
        for r in &c.rows {
            let cells: Vec<String> = (0..TIP_COMPARED)
                .map(|k| match (r.tip_zeros.get(k), r.tip_zero_errors.get(k)) {
                    (Some(_), Some(e)) if exact => format!("{:>12}", pct(e)),
                    (Some(v), _) => format!("{v:>12.4}"),
                    (None, _) => format!("{:>12}", "—"),
                })
                .collect();
            let _ = writeln!(s, "{:<12} {}", r.method, cells.join(" "));
        }
    }
    let _ = writeln!(
        s,
        "\n(relative errors (method − exact)/exact; — where the model has fewer modes)"
    );
    for n in &c.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(s);
    for f in findings(c) {
        let _ = writeln!(s, "- {f}");
    }
    // The seed's own chapter V figures, as it prints them, beside ours.
    let seed = SEED_CHAPTER_V;
    let errs: Vec<String> = seed
        .iter()
        .zip(&c.exact_frequencies)
        .map(|(w, e)| format!("{:+.1}%", 100.0 * rel(*w, *e)))
        .collect();
    let _ = writeln!(
        s,
        "- the seed's chapter V (one quintic element, as printed: {} rad/s) errs by {}: its \
         coordinate q2 carries both the rigid rotation and the shape, so the rotation is counted \
         twice; the ritz rows above are the correct Rayleigh–Ritz model",
        seed.map(|w| format!("{w}")).join(", "),
        errs.join(", ")
    );
    s
}

/// Convergence plot (error of ω1 against degrees of freedom, log–log, one line per method)
/// and colocated Bode overlays of each method's highest order on the exact curve.
pub fn plots(dir: &Path, model: &Model, c: &Comparison) -> Result<Vec<PathBuf>, Failure> {
    let mut written = Vec::new();
    let mut series = Vec::new();
    for fam in ["lumped", "modes", "ritz", "elements"] {
        for k in 0..COMPARED {
            let pts: Vec<(f64, f64)> = c
                .rows
                .iter()
                .filter(|r| r.family == fam)
                .filter_map(|r| {
                    let e = r.frequency_errors.get(k).copied().flatten()?;
                    (e.abs() > 0.0).then_some((r.dof as f64, e.abs()))
                })
                .collect();
            if pts.len() > 1 {
                series.push((format!("{fam} ω{}", k + 1), pts));
            }
        }
    }
    // The seed's chapter V figures (one quintic element: 4 dof), labelled as the seed's.
    series.push((
        "seed ch. V as printed (rotation counted twice)".to_string(),
        SEED_CHAPTER_V
            .iter()
            .zip(&c.exact_frequencies)
            .map(|(w, e)| (4.0, rel(*w, *e).abs()))
            .collect(),
    ));
    let svg = crate::plot::convergence_svg(
        &format!(
            "{}: relative frequency error against degrees of freedom",
            c.model
        ),
        &series,
    )
    .map_err(Failure::Numeric)?;
    written.push(write_file(dir, "convergence.svg", &svg)?);

    // Bode overlays, colocated: exact from the closed form, each family's last order.
    let beam = exact_beam(model)?;
    let Some(col) = colocated_output(model) else {
        return Ok(written);
    };
    let marks: Vec<[f64; 2]> = c
        .exact_frequencies
        .iter()
        .chain(&c.exact_zeros)
        .map(|w| [0.0, *w])
        .collect();
    let omega: Vec<f64> = grid(&marks, 800)
        .into_iter()
        .filter(|w| c.exact_frequencies.iter().all(|p| (p - w).abs() > 1e-9 * w))
        .collect();
    let signal = model.outputs[col].signal.clone();
    let exact: Vec<C64> = omega
        .iter()
        .map(|w| exact_response(&beam, &signal, *w))
        .collect::<Result<_, _>>()?;
    // One overlay per family with every order (the seed's figures 3.14–3.33, 4.2–4.3,
    // 5.6–5.8), and one with each family's highest order.
    let mut best = vec![("exact".to_string(), exact.clone())];
    for fam in ["lumped", "modes", "ritz", "elements"] {
        let mut curves = vec![("exact".to_string(), exact.clone())];
        for r in c.rows.iter().filter(|r| r.family == fam) {
            // The model compare() already derived and analysed: not derived again here.
            let nm = r.linear.clone();
            let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)?;
            // At a model's own undamped resonance the response is infinite: leave the point out.
            let g: Vec<C64> = omega
                .iter()
                .map(|w| {
                    flexdyn_runtime::linear::frequency_response(&sys, 0, col, *w)
                        .unwrap_or(C64::new(f64::NAN, f64::NAN))
                })
                .collect();
            curves.push((r.method.clone(), g));
        }
        if curves.len() == 1 {
            continue;
        }
        if let Some(last) = curves.last() {
            best.push(last.clone());
        }
        let svg = crate::plot::overlay_svg(
            &format!(
                "{}: colocated Bode, {fam} against the exact solution",
                c.model
            ),
            &omega,
            &curves,
        )
        .map_err(Failure::Numeric)?;
        written.push(write_file(dir, &format!("bode_overlay_{fam}.svg"), &svg)?);
    }
    let svg = crate::plot::overlay_svg(
        &format!(
            "{}: colocated Bode, each method's highest order against the exact solution",
            c.model
        ),
        &omega,
        &best,
    )
    .map_err(Failure::Numeric)?;
    written.push(write_file(dir, "bode_overlay_colocated.svg", &svg)?);
    Ok(written)
}
