//! Wiring stage for `--method exact`: a model that is one flexible link pinned to a rotor,
//! with an optional tip payload, as the runtime's exact Euler–Bernoulli solution.

use crate::analyze::{ModeJson, Report, TransferJson};
use crate::pipeline::Failure;
use flexdyn_dsl::Diagnostic;
use flexdyn_dsl::model::{ChainItem, Discretization, Model, Signal};
use flexdyn_runtime::exact::{C64, ExactBeam, TipZeroPair};

/// The exact solution of a model: the beam on its rotor (rotor inertia and friction as seen
/// by the link, n²·Ir) and the gear ratio n, by which a motor torque reaches the link.
#[derive(Clone, Debug)]
pub struct Exact {
    /// The beam on its rotor, as the link sees it.
    pub beam: ExactBeam,
    /// Gear ratio n.
    pub gear: f64,
}

/// The model's single flexible link on its rotor, as the exact solution's parameters; any
/// other shape of model is a located error.
pub fn exact_beam(model: &Model) -> Result<Exact, Failure> {
    let refuse = |why: &str| {
        let span = model.links.first().map_or(Default::default(), |l| l.span);
        Failure::from(
            Diagnostic::error(
                span,
                "exact solution not available for this model",
                why.to_string(),
            )
            .with_help(
                "the exact solution is for one flexible link pinned to a rotor: \
                 `chain = ground, ACTUATOR, LINK[, PAYLOAD]`, no internal elasticity",
            ),
        )
    };
    let (a, l, p) = match model.chain.as_slice() {
        [ChainItem::Actuator(a), ChainItem::Link(l)] => (*a, *l, None),
        [
            ChainItem::Actuator(a),
            ChainItem::Link(l),
            ChainItem::Payload(p),
        ] => (*a, *l, Some(*p)),
        _ => return Err(refuse("the chain is not a single link on a rotor")),
    };
    let act = &model.actuators[a];
    let link = &model.links[l];
    if act.stiffness.is_some() {
        return Err(refuse("the actuator has internal elasticity"));
    }
    if link.method == Discretization::Rigid {
        return Err(refuse("the link is rigid"));
    }
    let Some(ei) = &link.ei else {
        return Err(refuse("the link has no EI"));
    };
    let n = act.gear_ratio();
    let ir = act.inertia.value * n * n;
    let len = link.length.value;
    let rho = link.total_mass() / len;
    let (mc, jc) = p.map_or((0.0, 0.0), |p| {
        let pl = &model.payloads[p];
        (pl.mass.value, pl.inertia.as_ref().map_or(0.0, |q| q.value))
    });
    let beam =
        ExactBeam::new(ir, rho, len, ei.value, mc).map_err(|e| Failure::Numeric(e.to_string()))?;
    let beam = if jc > 0.0 {
        beam.with_payload_inertia(jc)
            .map_err(|e| Failure::Numeric(e.to_string()))?
    } else {
        beam
    };
    Ok(Exact { beam, gear: n })
}

fn num<T>(r: Result<T, flexdyn_runtime::exact::ExactError>) -> Result<T, Failure> {
    r.map_err(|e| Failure::Numeric(e.to_string()))
}

/// Poles and zeros from the transcendental equations: the rigid double pole at 0 and the
/// first `k` flexible pole pairs ±iω; colocated zeros ±iz (rotor angle); the `k` tip-position
/// zero pairs of smallest modulus: real pairs ±σ and, with a payload's rotary inertia, one
/// imaginary pair ±iω; tip-slope zeros ±σ (real pairs). The exact solution is undamped:
/// friction and damping are not in it.
pub fn exact_report(model: &Model, k: usize) -> Result<Report, Failure> {
    let Exact { beam, gear } = exact_beam(model)?;
    let w = num(beam.pole_frequencies(k))?;
    let mut poles = vec![[0.0, 0.0], [0.0, 0.0]];
    for wi in &w {
        poles.push([0.0, *wi]);
        poles.push([0.0, -*wi]);
    }
    let it = num(beam.total_inertia())?;
    let mut transfer = Vec::new();
    let mut notes = Vec::new();
    for input in &model.inputs {
        for o in &model.outputs {
            let (zeros, gain) = match (&o.signal, o.rate) {
                (Signal::ActuatorAngle(_), false) => {
                    let z = num(beam.colocated_zero_frequencies(k))?;
                    (
                        z.iter().flat_map(|z| [[0.0, *z], [0.0, -*z]]).collect(),
                        gear / it,
                    )
                }
                (Signal::TipPosition(_), false) => {
                    // Not certified (the count of the argument principle disagrees): the
                    // rest is still reported, with the reason.
                    let z = match beam.tip_zero_pairs(k) {
                        Ok(z) => z,
                        Err(e) => {
                            notes.push(format!(
                                "{} → {}: tip zeros not computed: {e}",
                                input.name, o.name
                            ));
                            continue;
                        }
                    };
                    let l = model.links[0].length.value;
                    (
                        z.iter()
                            .flat_map(|z| match *z {
                                TipZeroPair::Real(x) => [[-x, 0.0], [x, 0.0]],
                                TipZeroPair::Imaginary(w) => [[0.0, w], [0.0, -w]],
                            })
                            .collect(),
                        gear * l / it,
                    )
                }
                (Signal::TipSlope(_), false) => {
                    let z = match beam.tip_slope_zeros(k) {
                        Ok(z) => z,
                        Err(e) => {
                            notes.push(format!(
                                "{} → {}: tip-slope zeros not computed: {e}",
                                input.name, o.name
                            ));
                            continue;
                        }
                    };
                    // Rigid body: y'(l) = θ.
                    (
                        z.iter().flat_map(|z| [[-*z, 0.0], [*z, 0.0]]).collect(),
                        gear / it,
                    )
                }
                _ => {
                    notes.push(format!(
                        "{} → {}: the exact solution gives zeros for the rotor angle, the tip \
                         position and the tip slope only; this pair is left out",
                        input.name, o.name
                    ));
                    continue;
                }
            };
            transfer.push(TransferJson {
                input: input.name.clone(),
                output: o.name.clone(),
                zeros,
                zero_errors: Vec::new(),
                gain,
                numerator: None,
                denominator: None,
            });
        }
    }
    Ok(Report {
        model: model.name.clone(),
        method: "exact".into(),
        dof: 0,
        coordinates: Vec::new(),
        mass: None,
        stiffness: None,
        damping: None,
        state_space: None,
        poles,
        modes: w
            .iter()
            .map(|f| ModeJson {
                frequency: *f,
                damping_ratio: 0.0,
            })
            .collect(),
        undamped_frequencies: std::iter::once(0.0).chain(w.iter().copied()).collect(),
        transfer,
        notes,
        operating_point: None,
    })
}

/// The exact frequency response of an output at s = iω, from the closed form of the
/// boundary-value problem (no truncation).
pub fn exact_response(exact: &Exact, signal: &Signal, omega: f64) -> Result<C64, Failure> {
    let s = C64::new(0.0, omega);
    let beam = &exact.beam;
    // Per unit motor torque: the link receives n of it.
    let per_link_torque = num(match signal {
        Signal::ActuatorAngle(_) => beam.rotor_angle_response(s),
        Signal::TipPosition(_) => beam.tip_position_response(s),
        Signal::TipSlope(_) => beam.tip_slope_response(s),
        _ => {
            return Err(Failure::Numeric(
                "the exact solution has no response for this output".into(),
            ));
        }
    })?;
    Ok(per_link_torque * exact.gear)
}

/// Bode curves of the exact solution, evaluated from its closed form (no truncation), on
/// 601 points spanning a decade beyond the report's poles and zeros.
pub fn exact_bode_curves(model: &Model, r: &Report) -> Result<Vec<crate::analyze::Bode>, Failure> {
    let beam = exact_beam(model)?;
    let mut out = Vec::new();
    for t in &r.transfer {
        let Some(o) = model.outputs.iter().find(|o| o.name == t.output) else {
            continue;
        };
        let marks: Vec<[f64; 2]> = r.poles.iter().chain(&t.zeros).copied().collect();
        // Stay off the poles themselves, where the response is infinite.
        let omega: Vec<f64> = crate::analyze::grid(&marks, 601)
            .into_iter()
            .filter(|w| r.poles.iter().all(|p| (p[1].abs() - w).abs() > 1e-9 * w))
            .collect();
        let g: Vec<C64> = omega
            .iter()
            .map(|w| exact_response(&beam, &o.signal, *w))
            .collect::<Result<_, _>>()?;
        let (magnitude_db, phase_deg) = crate::analyze::magnitude_phase(&g);
        out.push(crate::analyze::Bode {
            input: t.input.clone(),
            output: t.output.clone(),
            omega,
            magnitude_db,
            phase_deg,
        });
    }
    Ok(out)
}
