//! Analysis stage of the library: a numeric linear model's poles, modes, zeros and
//! transfer-function polynomials as the report behind `flexdyn analyze` (its stable JSON
//! schema), and the frequency responses its Bode plots draw.

use crate::pipeline::{Failure, NumericModel};
use flexdyn_runtime::linear::{Analysis, C64, SecondOrder, SisoZeros};
use nalgebra::DMatrix;
use serde::Serialize;

/// `analyze --json`, the stable schema of shared/spec/flex-language.md (plus
/// `undamped_frequencies`, the natural frequencies of (K, M)).
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// The model's name in its file.
    pub model: String,
    /// The method label (`lumped:3`, `elements:8`, `exact`).
    pub method: String,
    /// Degrees of freedom n.
    pub dof: usize,
    /// Names of the n coordinates, in the order of q.
    pub coordinates: Vec<String>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// M of the linearisation about rest, row by row (absent for `exact`).
    pub mass: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// K, row by row.
    pub stiffness: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// D, row by row.
    pub damping: Option<Vec<Vec<f64>>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// A, B, C, D of x = [q, q̇].
    pub state_space: Option<StateSpaceJson>,
    /// Poles `[re, im]`, canonical order.
    pub poles: Vec<[f64; 2]>,
    /// Oscillatory modes: natural frequency and damping ratio of each pole pair.
    pub modes: Vec<ModeJson>,
    /// Natural frequencies of (K, M), rad/s.
    pub undamped_frequencies: Vec<f64>,
    /// One entry per input/output pair.
    pub transfer: Vec<TransferJson>,
    /// What was left out and why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
    /// The static equilibrium the model was linearised about (`--at`; absent at rest).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub operating_point: Option<crate::pose::OperatingPoint>,
}

#[derive(Clone, Debug, Serialize)]
#[allow(non_snake_case)]
/// The state space of the report.
pub struct StateSpaceJson {
    /// State matrix (2n × 2n).
    pub A: Vec<Vec<f64>>,
    /// Input matrix (2n × inputs).
    pub B: Vec<Vec<f64>>,
    /// Output matrix (outputs × 2n).
    pub C: Vec<Vec<f64>>,
    /// Feedthrough (zero for mechanical outputs).
    pub D: Vec<Vec<f64>>,
    /// Input names, in the order of B's columns.
    pub inputs: Vec<String>,
    /// Output names, in the order of C's rows.
    pub outputs: Vec<String>,
}

#[derive(Clone, Copy, Debug, Serialize)]
/// One flexible mode: an oscillatory pole pair, or (ζ > 1) an overdamped pair of real poles.
pub struct ModeJson {
    /// Natural frequency |λ| of a complex pair, √(λ₁λ₂) of an overdamped real pair, rad/s.
    pub frequency: f64,
    /// Damping ratio −Re λ / |λ|; for an overdamped pair −(λ₁ + λ₂)/(2√(λ₁λ₂)) > 1.
    pub damping_ratio: f64,
}

#[derive(Clone, Debug, Serialize)]
/// One input/output pair's transfer function.
pub struct TransferJson {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Transmission zeros `[re, im]`.
    pub zeros: Vec<[f64; 2]>,
    /// Estimated relative error of each zero (same order as `zeros`; 0 for a structural
    /// zero). Empty for the exact solution, whose zeros are certified roots.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub zero_errors: Vec<f64>,
    /// Leading numerator coefficient.
    pub gain: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Numerator coefficients, ascending powers of s.
    pub numerator: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none")]
    /// Denominator coefficients, ascending, monic.
    pub denominator: Option<Vec<f64>>,
}

/// A matrix as a list of rows (the JSON layout).
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

fn pair(c: &C64) -> [f64; 2] {
    [c.re, c.im]
}

/// Derive, linearise and analyse a model at its file's parameter values: the report of
/// `flexdyn analyze` (its method label is that of the model's first flexible link).
pub fn analyze_model(model: &flexdyn_dsl::Model) -> Result<Report, Failure> {
    // Under gravity a lumped or rigid chain is analysed held at its rest pose.
    let (nm, op) = crate::pose::linear_model_posed(model, None)?;
    let mut r = analyze(&model.name, &crate::pipeline::method_label(model), &nm)?.0;
    r.operating_point = op;
    Ok(r)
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
                            "{input} → {output}: zero {:.7} {:+.7}i is uncertain (estimated \
                             relative error {e:.1e})",
                            zero.re, zero.im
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
    let modes = flexible_modes(&an);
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
        operating_point: None,
    };
    Ok((report, an))
}

/// The flexible modes: every oscillatory pole pair, and for each flexible mode of (K, M) that
/// has none (damped beyond critical) the pair of real poles it became. Which modes those are
/// follows from the diagonal of ΦᵀDΦ (the largest modal damping estimates 2ζω); each takes
/// the two remaining real poles whose product is nearest ω² (for a mode decoupled by its
/// damping λ₁λ₂ = ω² exactly). Rigid-body poles are not modes.
fn flexible_modes(an: &Analysis) -> Vec<ModeJson> {
    let mut modes: Vec<ModeJson> = an
        .modes()
        .iter()
        .filter(|m| m.oscillatory)
        .map(|m| ModeJson {
            frequency: m.natural_frequency,
            damping_ratio: m.damping_ratio.unwrap_or(0.0),
        })
        .collect();
    let modal = an.modal();
    let flexible: Vec<usize> = (0..modal.frequencies.len())
        .filter(|&k| modal.frequencies[k] > 0.0)
        .collect();
    let overdamped = flexible.len().saturating_sub(modes.len());
    if overdamped > 0 {
        let dm = an.damping_in_modes();
        let mut by_damping = flexible.clone();
        by_damping.sort_by(|&a, &b| {
            let z = |k: usize| dm[(k, k)] / (2.0 * modal.frequencies[k]);
            z(b).total_cmp(&z(a))
        });
        let mut real: Vec<f64> = an
            .poles()
            .iter()
            .filter(|p| p.im == 0.0 && p.re < 0.0)
            .map(|p| p.re)
            .collect();
        for &k in by_damping.iter().take(overdamped) {
            // In logarithms and square roots: the product of two real poles of a heavily
            // damped model (1e296 · 1e300) overflows where its root does not.
            let ln_w2 = 2.0 * modal.frequencies[k].ln();
            let mut best: Option<(usize, usize, f64)> = None;
            for i in 0..real.len() {
                for j in i + 1..real.len() {
                    let d = ((-real[i]).ln() + (-real[j]).ln() - ln_w2).abs();
                    if best.is_none_or(|b| d < b.2) {
                        best = Some((i, j, d));
                    }
                }
            }
            let Some((i, j, _)) = best else { break };
            let (a, b) = (-real[i], -real[j]);
            let w = a.sqrt() * b.sqrt();
            modes.push(ModeJson {
                frequency: w,
                damping_ratio: 0.5 * (a / w + b / w),
            });
            real.remove(j);
            real.remove(i);
        }
        modes.sort_by(|a, b| a.frequency.total_cmp(&b.frequency));
    }
    modes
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

/// One input/output pair's frequency response, for a Bode plot.
#[derive(Clone, Debug)]
pub struct Bode {
    /// Input name.
    pub input: String,
    /// Output name.
    pub output: String,
    /// Log-spaced frequencies, rad/s.
    pub omega: Vec<f64>,
    /// Magnitude, dB.
    pub magnitude_db: Vec<f64>,
    /// Unwrapped phase, degrees.
    pub phase_deg: Vec<f64>,
}

/// The frequency response of every pair of the report, on 600 points spanning a decade
/// beyond its poles and zeros.
pub fn bode_curves(r: &Report, an: &Analysis) -> Result<Vec<Bode>, Failure> {
    let mut out = Vec::new();
    let Some(ss) = &r.state_space else {
        return Ok(out);
    };
    for t in &r.transfer {
        let (Some(j), Some(i)) = (
            ss.inputs.iter().position(|n| *n == t.input),
            ss.outputs.iter().position(|n| *n == t.output),
        ) else {
            continue;
        };
        let marks: Vec<[f64; 2]> = r.poles.iter().chain(&t.zeros).copied().collect();
        let (lo, hi) = span(&marks);
        let bode = flexdyn_runtime::linear::bode(an.system(), j, i, lo, hi, 600)?;
        out.push(Bode {
            input: t.input.clone(),
            output: t.output.clone(),
            magnitude_db: bode.magnitude_db(),
            phase_deg: bode.phase_deg(),
            omega: bode.omega,
        });
    }
    Ok(out)
}

/// Magnitude (dB) and unwrapped phase (degrees) of a response sampled on a grid.
pub fn magnitude_phase(g: &[C64]) -> (Vec<f64>, Vec<f64>) {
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
