//! Simulation stage, input poles: before a run, every open-loop input is scanned over the
//! run for values that are not finite and for poles, located the way switch times are
//! (scan, then bisection down to adjacent floats), so that a law such as 1/(t − 1),
//! log(t) or tan(2πt) fails with the time of its singularity instead of writing ∞ or being
//! integrated straight through it.
//!
//! **What is found.** (1) A NaN or ±∞ at a sample time or a scan point. (2) A sign change
//! between scan points that bisection narrows to two adjacent floats and around which |u|
//! falls by more than [`POLE_FACTOR`] on both sides within [`PROBE`] ulps: at an odd pole
//! |u| ~ 1/|t − c| falls by ~1e9 there, while the two sides of a jump (a switch) keep their
//! size and a zero crossing of a continuous law grows away from the pair. (A local test: a
//! threshold against the law's typical size fails for a bang-bang law that is 0 most of
//! the time, a threshold against the scan values around the sign change fails for a pole
//! at a scan point, where tan(π/2) = 1.6e16 is finite.)
//! Not found: an even pole (1/(t − c)²) that lies strictly between scan points and the
//! samples — its values stay finite and of one sign there.

use super::{Inputs, SimError};

/// Scan steps over a run (the same density as the switch scan of generated code).
pub const SCAN: usize = 1 << 14;

/// Factor by which |u| must fall on both sides of a narrowed sign change, over [`PROBE`]
/// widths of it, for the sign change to be a pole.
pub const POLE_FACTOR: f64 = 1e3;

/// Distance, in widths of the narrowed pair (adjacent floats), at which `is_pole` probes
/// the input on each side: 2³⁰ ≈ 1e9 ulps, 6e-8 s at t = 0.25 s, far inside the scan step.
pub const PROBE: f64 = (1u64 << 30) as f64;

/// The first input that is not finite, or has a pole, on `[t0, t1]`, looking at the scan
/// points and at `samples` (the run's sample times): `Err(SimError::InputPole)` with that
/// input's index and the time. Feedback laws (which read the outputs) are not scanned.
pub fn check_inputs(
    inputs: &dyn Inputs,
    t0: f64,
    t1: f64,
    samples: &[f64],
) -> Result<(), SimError> {
    let m = inputs.count();
    if m == 0
        || inputs.reads_outputs()
        || inputs.pole_free()
        || t1.is_nan()
        || t0.is_nan()
        || t1 < t0
    {
        return Ok(());
    }
    let mut times: Vec<f64> = (0..=SCAN)
        .map(|i| t0 + (t1 - t0) * (i as f64 / SCAN as f64))
        .chain(samples.iter().copied().filter(|t| *t >= t0 && *t <= t1))
        .collect();
    times.sort_by(f64::total_cmp);
    times.dedup();
    let mut values = vec![Vec::with_capacity(times.len()); m];
    let mut u = vec![0.0; m];
    for &t in &times {
        inputs.eval(t, &mut u);
        for j in 0..m {
            if !u[j].is_finite() {
                return Err(SimError::InputPole { input: j, time: t });
            }
            values[j].push(u[j]);
        }
    }
    for (j, v) in values.iter().enumerate() {
        for i in 1..times.len() {
            let (a, b) = (v[i - 1], v[i]);
            if (a > 0.0 && b < 0.0) || (a < 0.0 && b > 0.0) {
                let (ta, tb) = bisect(inputs, j, times[i - 1], times[i], &mut u);
                inputs.eval(ta, &mut u);
                let ua = u[j];
                inputs.eval(tb, &mut u);
                let ub = u[j];
                if !(ua.is_finite() && ub.is_finite())
                    || is_pole(inputs, j, (ta, ua), (tb, ub), (t0, t1), &mut u)
                {
                    return Err(SimError::InputPole { input: j, time: tb });
                }
            }
        }
    }
    Ok(())
}

/// Whether the sign change narrowed to `(ta, tb)` is a pole: |u| falls by more than
/// [`POLE_FACTOR`] on both sides over [`PROBE`] times the pair's width (a simple pole's
/// 1/(t − c) falls by ~1e9 there, even 1/√|t − c| by 3e4; the two sides of a jump stay the
/// size they are, a zero crossing grows away from the pair).
fn is_pole(
    inputs: &dyn Inputs,
    j: usize,
    (ta, ua): (f64, f64),
    (tb, ub): (f64, f64),
    (t0, t1): (f64, f64),
    u: &mut [f64],
) -> bool {
    let d = PROBE
        * (tb - ta)
            .max(f64::EPSILON * ta.abs().max(tb.abs()))
            .max(f64::MIN_POSITIVE);
    let mut falls = |t: f64, value: f64| {
        let t = t.clamp(t0, t1);
        inputs.eval(t, u);
        u[j].is_finite() && value.abs() > POLE_FACTOR * u[j].abs()
    };
    falls(ta - d, ua) && falls(tb + d, ub)
}

/// Narrow a sign change of input `j` on (a, b) to two adjacent floats (or a non-finite
/// value, which ends the search at its time).
fn bisect(inputs: &dyn Inputs, j: usize, mut a: f64, mut b: f64, u: &mut [f64]) -> (f64, f64) {
    inputs.eval(a, u);
    let positive = u[j] > 0.0;
    loop {
        let mid = 0.5 * (a + b);
        if mid <= a || mid >= b {
            return (a, b);
        }
        inputs.eval(mid, u);
        if !u[j].is_finite() {
            return (mid, mid);
        }
        if (u[j] > 0.0) == positive && u[j] != 0.0 {
            a = mid;
        } else {
            b = mid;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::sim::tests::Law;

    fn pole_time(f: fn(f64) -> f64) -> Option<f64> {
        match check_inputs(&Law(f), 0.0, 2.0, &[0.0, 1.0, 2.0]) {
            Ok(()) => None,
            Err(SimError::InputPole { time, .. }) => Some(time),
            Err(e) => panic!("{e}"),
        }
    }

    #[test]
    fn poles_are_located() {
        // 1/(t − 1): ∞ at the sample t = 1.
        assert_eq!(pole_time(|t| 1.0 / (t - 1.0)), Some(1.0));
        // log t and t⁻²: −∞ and ∞ at t = 0.
        assert_eq!(pole_time(f64::ln), Some(0.0));
        assert_eq!(pole_time(|t| t.powi(-2)), Some(0.0));
        // tan(2πt): finite everywhere in floating point, odd poles at 0.25, 0.75, … .
        let t = pole_time(|t| (std::f64::consts::PI * t / 0.5).tan()).expect("pole of tan");
        assert!((t - 0.25).abs() < 1e-12, "{t}");
        // 1/(t − 1/3): between scan points, found by bisection.
        let t = pole_time(|t| 1.0 / (t - 1.0 / 3.0)).expect("pole");
        assert!((t - 1.0 / 3.0).abs() < 1e-15, "{t}");
    }

    #[test]
    fn zero_crossings_and_jumps_are_not_poles() {
        assert_eq!(
            pole_time(|t| (2.0 * std::f64::consts::PI * 500.0 * t).sin()),
            None
        );
        assert_eq!(pole_time(|t| if t < 0.3 { 8.0 } else { -8.0 }), None);
        // The seed's bang-bang: 0 over most of the run (median 0), two sign changes.
        let bang = |t: f64| {
            if t < 0.2 {
                8.0
            } else if t < 0.4 {
                -8.0
            } else {
                0.0
            }
        };
        assert_eq!(pole_time(bang), None);
        assert_eq!(pole_time(|t| t - 1.0 / 3.0), None);
        assert_eq!(pole_time(|t| 1e-300 * (t - 0.7)), None);
    }
}
