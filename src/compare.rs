//! Study stage for `flexdyn compare`: every discretisation at rising orders against the
//! exact solution — errors of the free frequencies and of the colocated zeros, degrees of
//! freedom, time taken — with a convergence plot and Bode overlays.

use crate::analyze::{analyze, grid};
use crate::exact_model::{exact_beam, exact_response};
use crate::pipeline::{Failure, NumericModel, linear_model};
use flexdyn_dsl::model::{Discretization, Layout, Model, Signal, StiffnessRule};
use flexdyn_runtime::exact::C64;
use flexdyn_runtime::linear::SecondOrder;
use nalgebra::DMatrix;
use serde::Serialize;
use std::time::Instant;

/// The seed's chapter V poles for one quintic element (rad/s), as printed — from a wrong
/// formulation (shared/spec/reference-values.md).
pub const SEED_CHAPTER_V: [f64; 3] = [25.18, 67.83, 157.18];

/// How many flexible frequencies and colocated zeros are compared.
pub const COMPARED: usize = 3;

#[derive(Clone, Debug, Serialize)]
/// One method at one order.
pub struct Row {
    /// The method label (`ritz:6`).
    pub method: String,
    /// Its family: `lumped`, `modes`, `ritz` or `elements`.
    pub family: String,
    /// Degrees of freedom.
    pub dof: usize,
    /// First free (pole) frequencies, rad/s, undamped.
    pub frequencies: Vec<f64>,
    /// Relative errors against exact, (method − exact)/exact; missing where the model has
    /// fewer modes.
    pub frequency_errors: Vec<Option<f64>>,
    /// First colocated zeros (natural frequencies), rad/s, undamped.
    pub zeros: Vec<f64>,
    /// Relative errors of the zeros against exact.
    pub zero_errors: Vec<Option<f64>>,
    /// First two non-minimum-phase tip-position zeros σ (the zeros are ±σ, undamped),
    /// 1/s; empty when the model has no tip-position output.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tip_zeros: Vec<f64>,
    /// Relative errors of the tip zeros against exact.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub tip_zero_errors: Vec<Option<f64>>,
    /// The file's outputs this method cannot produce (e.g. a lumped joint's deflection on a
    /// continuous link): left out of this row's model, whose poles and colocated zeros are
    /// still compared.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub unavailable_outputs: Vec<String>,
    /// Derivation + analysis, seconds.
    pub seconds: f64,
    /// The undamped linear model analysed, kept for the plots (not in the JSON).
    #[serde(skip)]
    pub linear: NumericModel,
}

#[derive(Clone, Debug, Serialize)]
/// Every method at rising orders against the exact solution.
pub struct Comparison {
    /// The model's name.
    pub model: String,
    /// Exact free frequencies, rad/s.
    pub exact_frequencies: Vec<f64>,
    /// Exact colocated zeros, rad/s.
    pub exact_zeros: Vec<f64>,
    /// Exact first two tip-position zeros σ (±σ), when computable and asked for.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub exact_tip_zeros: Vec<f64>,
    /// One row per method and order.
    pub rows: Vec<Row>,
    /// What was left out (methods not available for this model) and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

/// The lumped family's rule: the file's layout, stiffness and rotary inertia when its
/// flexible link is lumped (explicit positions cannot be re-counted: midpoints then), else
/// the language's defaults, which are the seed's.
fn lumped_rule(model: &Model) -> (Layout, StiffnessRule, bool) {
    model
        .links
        .iter()
        .find_map(|l| match &l.method {
            Discretization::Lumped {
                layout,
                stiffness,
                rotary_inertia,
                ..
            } => Some((
                if *layout == Layout::Explicit {
                    Layout::Midpoints
                } else {
                    *layout
                },
                *stiffness,
                *rotary_inertia,
            )),
            _ => None,
        })
        .unwrap_or(SEED_RULE)
}

/// The seed's lumped rule: midpoints layout, k = N·EI/l, no rotary inertia of the parts.
const SEED_RULE: (Layout, StiffnessRule, bool) = (Layout::Midpoints, StiffnessRule::Seed, false);

/// Family label of the seed's lumped rule when the file's rule differs.
pub const LUMPED_SEED_FAMILY: &str = "lumped (seed rule)";

/// The methods and orders `compare` runs on `model`: the lumped rows follow the file's
/// layout and stiffness (and, when those differ from the seed's, the seed's rule follows as
/// its own family).
pub fn schedule(model: &Model) -> Vec<(&'static str, Discretization)> {
    let lumped = |n, (layout, stiffness, rotary_inertia): (Layout, StiffnessRule, bool)| {
        Discretization::Lumped {
            joints: n,
            layout,
            positions: Vec::new(),
            stiffness,
            rotary_inertia,
        }
    };
    let rule = lumped_rule(model);
    let mut v: Vec<(&str, Discretization)> = (1..=6).map(|n| ("lumped", lumped(n, rule))).collect();
    if rule != SEED_RULE {
        v.extend((1..=6).map(|n| (LUMPED_SEED_FAMILY, lumped(n, SEED_RULE))));
    }
    v.extend([1, 2, 3, 4, 6, 8].map(|n| ("modes", Discretization::Modes(n))));
    v.extend([3, 4, 5, 6, 8, 10].map(|degree| {
        (
            "ritz",
            Discretization::RitzDegree {
                degree,
                moment_free_tip: false,
            },
        )
    }));
    // The seed's chapter V basis (w''(l) = 0 imposed as well) done right: one row, beside
    // the seed's printed figures for the same quintic.
    v.push((
        "ritz (moment-free tip)",
        Discretization::RitzDegree {
            degree: 5,
            moment_free_tip: true,
        },
    ));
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

/// Relative difference (a − b)/b.
pub fn rel(a: f64, b: f64) -> f64 {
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
    for (family, method) in schedule(model) {
        let mut m = model.clone().with_method(&method);
        let start = Instant::now();
        // Outputs only a lumped link has (its joints' deflections) are left out of the other
        // families' models, and said in their rows, rather than dropping the family.
        let mut unavailable_outputs = Vec::new();
        if !matches!(method, Discretization::Lumped { .. }) {
            m.outputs.retain(|o| {
                let keep = !matches!(o.signal, Signal::JointDeflection(..));
                if !keep {
                    unavailable_outputs.push(o.name.clone());
                }
                keep
            });
        }
        let nm = match linear_model(&m) {
            Ok(nm) => undamped(&nm),
            Err(Failure::Model(d)) => {
                let why = d.0.first().map_or_else(String::new, |d| d.message.clone());
                // One note per method: the moment-free ritz row fails as the ritz family does.
                let method_name = family.split(' ').next().unwrap_or(family);
                if !notes.iter().any(|n: &String| n.starts_with(method_name)) {
                    notes.push(format!("{method_name}: {why}"));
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
            unavailable_outputs,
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

/// A relative error as a signed percentage, `—` where there is none.
pub fn pct(e: &Option<f64>) -> String {
    match e {
        None => format!("{:>9}", "—"),
        Some(e) if e.abs() < 1e-12 => format!("{:>9}", "<1e-12"),
        Some(e) => format!("{e:>+9.1e}"),
    }
}

/// What the numbers say, in words (the seed's conclusions, checked): the claims in numbers, computed from its rows.
pub fn findings(c: &Comparison) -> Vec<String> {
    let mut out = Vec::new();
    let good = |r: &Row, k: usize| {
        r.frequency_errors
            .get(k)
            .copied()
            .flatten()
            .is_some_and(|e| e.abs() < 0.05)
    };
    for fam in ["lumped", LUMPED_SEED_FAMILY] {
        let lumped: Vec<&Row> = c.rows.iter().filter(|r| r.family == fam).collect();
        let Some(most) = lumped.last() else {
            continue;
        };
        let needs: Vec<String> = (0..COMPARED)
            .map(|k| match lumped.iter().find(|r| good(r, k)) {
                Some(r) => format!("mode {} from {} joint(s)", k + 1, r.dof - 1),
                None => format!("mode {} not by {} joints", k + 1, most.dof - 1),
            })
            .collect();
        // Whether the errors shrink as joints are added: with the seed's midpoints layout
        // on a long link they need not.
        let first = |r: &Row| r.frequency_errors.first().copied().flatten().map(f64::abs);
        let trend = match (lumped.first().and_then(|r| first(r)), first(most)) {
            (Some(a), Some(b)) if b > a => format!(
                "; the error of ω1 GROWS with the joints ({:.1}% at 1, {:.1}% at {})",
                100.0 * a,
                100.0 * b,
                most.dof - 1
            ),
            _ => String::new(),
        };
        out.push(format!(
            "{fam} (the seed: N+1 joints for N good modes): within 5% of exact, {}{trend}",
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

/// The seed's exact free frequencies (chapter II, its bisection to eight digits), rad/s.
const SEED_EXACT: [f64; 3] = [17.50942188, 51.67329338, 148.36715];

/// Whether the compared arm is the seed's: its exact pole frequencies within 1e-5 of the
/// seed's undamped ones (the hub's viscous damping moves them by under 2e-6; any other
/// geometry or payload moves ω1 by far more). Only then does the seed's chapter V figure
/// belong beside the rows.
pub fn is_seed_arm(c: &Comparison) -> bool {
    c.exact_frequencies.len() >= SEED_EXACT.len()
        && SEED_EXACT
            .iter()
            .zip(&c.exact_frequencies)
            .all(|(s, w)| rel(*w, *s).abs() < 1e-5)
}

/// One labelled frequency response: the method (or `exact`) and its values.
pub type Curve = (String, Vec<C64>);

/// The colocated frequency responses `compare --plot` overlays: the exact one from the
/// closed form, and every family's orders from the models [`compare`] already derived.
#[derive(Clone, Debug)]
pub struct Overlays {
    /// Frequencies, rad/s (off the exact poles, where the response is infinite).
    pub omega: Vec<f64>,
    /// The exact response at each frequency.
    pub exact: Vec<C64>,
    /// Per family (`lumped`, `modes`, …): the exact curve first, then one curve per order,
    /// labelled with its method.
    pub families: Vec<(String, Vec<Curve>)>,
}

/// The overlays of a comparison; `None` when the model has no colocated output.
pub fn overlays(model: &Model, c: &Comparison) -> Result<Option<Overlays>, Failure> {
    let beam = exact_beam(model)?;
    let Some(col) = colocated_output(model) else {
        return Ok(None);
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
    // 5.6–5.8).
    let mut families = Vec::new();
    for fam in ["lumped", LUMPED_SEED_FAMILY, "modes", "ritz", "elements"] {
        let mut curves = vec![("exact".to_string(), exact.clone())];
        for r in c.rows.iter().filter(|r| r.family == fam) {
            // The model compare() already derived and analysed: not derived again here.
            let nm = r.linear.clone();
            // By name: a row may have left out outputs its method cannot produce.
            let Some(col) = nm
                .outputs
                .iter()
                .position(|o| *o == model.outputs[col].name)
            else {
                continue;
            };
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
        if curves.len() > 1 {
            families.push((fam.to_string(), curves));
        }
    }
    Ok(Some(Overlays {
        omega,
        exact,
        families,
    }))
}
