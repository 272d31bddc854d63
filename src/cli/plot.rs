//! Rendering stage: SVG figures of the frequency domain — Bode plots, pole–zero maps,
//! convergence and Bode overlays — drawn with [`super::figure`].

use super::figure::{Axis, Figure, Marker, PALETTE, Panel, Series};

const POLE: &str = "#d62728";
const ZERO: &str = "#2ca02c";
const NMP: &str = "#9467bd";

/// `|z|` at or below this fraction of the largest mark counts as at the origin.
const ORIGIN: f64 = 1e-9;

fn wrap180(d: f64) -> f64 {
    let r = d.rem_euclid(360.0);
    if r > 180.0 { r - 360.0 } else { r }
}

/// The phase as a reader expects it: the value at the lowest frequency taken in
/// [−180°, 180°] (−180° rather than +180° when poles at the origin make the response
/// negative real there: a double integrator lags), then continuous. A jump of ±180° between
/// two samples (an undamped pole or zero between them, where the response is real and
/// changes sign) is resolved by what lies between: −180° per pole and per right-half-plane
/// zero, +180° per left-half-plane zero, instead of the arbitrary sign of a plain unwrap.
pub fn unwrap_phase(
    omega: &[f64],
    phase_deg: &[f64],
    poles: &[[f64; 2]],
    zeros: &[[f64; 2]],
) -> Vec<f64> {
    let scale = poles
        .iter()
        .chain(zeros)
        .map(|[a, b]| a.hypot(*b))
        .fold(0.0f64, f64::max)
        .max(1e-300);
    let at_origin = |v: &[[f64; 2]]| {
        v.iter()
            .filter(|[a, b]| a.hypot(*b) <= ORIGIN * scale)
            .count() as i64
    };
    let integrators = at_origin(poles) - at_origin(zeros);
    let mut out: Vec<f64> = Vec::with_capacity(phase_deg.len());
    for (i, p) in phase_deg.iter().enumerate() {
        if i == 0 {
            let mut s = wrap180(*p);
            if integrators > 0 && (s - 180.0).abs() < 1e-6 {
                s = -180.0;
            }
            out.push(s);
            continue;
        }
        let prev = out[i - 1];
        let mut d = wrap180(p - phase_deg[i - 1]);
        if d.abs() > 170.0 {
            let (w0, w1) = (omega[i - 1], omega[i]);
            let between = |z: &&[f64; 2]| {
                let w = z[0].hypot(z[1]);
                w > w0 && w <= w1 && z[1] >= 0.0
            };
            let np = poles.iter().filter(between).count() as i64;
            let nl = zeros.iter().filter(between).filter(|z| z[0] <= 0.0).count() as i64;
            let nr = zeros.iter().filter(between).filter(|z| z[0] > 0.0).count() as i64;
            let net = 180.0 * (nl - np - nr) as f64;
            if net != 0.0 {
                // The representative of d modulo 360 nearest to the expected net jump.
                d += 360.0 * ((net - d) / 360.0).round();
            }
        }
        out.push(prev + d);
    }
    out
}

fn natural(v: &[[f64; 2]], w0: f64, w1: f64) -> Vec<f64> {
    v.iter()
        .map(|[a, b]| a.hypot(*b))
        .filter(|w| *w >= w0 && *w <= w1)
        .collect()
}

/// Magnitude (dB) and phase (degrees) against log frequency, with the natural frequencies of
/// the poles (×), the left-half-plane zeros (○) and the non-minimum-phase zeros (□) marked
/// on the magnitude panel. `unit` is the transfer function's (`rad/(N·m)`).
pub fn bode_svg(
    title: &str,
    unit: &str,
    omega: &[f64],
    mag_db: &[f64],
    phase_deg: &[f64],
    poles: &[[f64; 2]],
    zeros: &[[f64; 2]],
) -> Result<String, String> {
    let (Some(w0), Some(w1)) = (omega.first().copied(), omega.last().copied()) else {
        return Err("no frequencies to plot".into());
    };
    let phase = unwrap_phase(omega, phase_deg, poles, zeros);
    let finite = mag_db.iter().filter(|m| m.is_finite());
    let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
        (a.min(*m), b.max(*m))
    });
    let (lo, hi) = if lo.is_finite() && hi > lo {
        (lo - 0.08 * (hi - lo), hi + 0.05 * (hi - lo))
    } else {
        (-1.0, 1.0)
    };
    let base = lo + 0.035 * (hi - lo);
    let lhp: Vec<[f64; 2]> = zeros.iter().filter(|z| z[0] <= 0.0).copied().collect();
    let rhp: Vec<[f64; 2]> = zeros.iter().filter(|z| z[0] > 0.0).copied().collect();
    let at = |v: Vec<f64>| v.into_iter().map(|w| (w, base)).collect::<Vec<_>>();
    let x = || Axis::log("frequency ω (rad/s)").range(w0, w1);
    let mut mag = Panel::new(
        x(),
        Axis::linear(format!("|G| (dB re 1 {unit})")).range(lo, hi),
    )
    .with(
        Series::line(
            "|G(iω)|",
            PALETTE[0],
            omega.iter().copied().zip(mag_db.iter().copied()).collect(),
        )
        .width(1.8),
    )
    .with(Series::points(
        "poles |λ|",
        POLE,
        Marker::Cross,
        at(natural(poles, w0, w1)),
    ));
    if !lhp.is_empty() {
        mag = mag.with(Series::points(
            "zeros |z|, left half-plane",
            ZERO,
            Marker::Circle,
            at(natural(&lhp, w0, w1)),
        ));
    }
    if !rhp.is_empty() {
        mag = mag.with(Series::points(
            "zeros |z|, right half-plane (non-minimum phase)",
            NMP,
            Marker::Square,
            at(natural(&rhp, w0, w1)),
        ));
    }
    let ph = Panel::new(x(), Axis::linear("phase ∠G (deg)"))
        .with(
            Series::line(
                "∠G(iω)",
                PALETTE[0],
                omega.iter().copied().zip(phase).collect(),
            )
            .width(1.8),
        )
        .height(220.0);
    Ok(Figure::new(title)
        .note(format!(
            "ω from a decade below the lowest to a decade above the highest non-zero pole or zero; phase continuous from its value at ω = {} rad/s taken in [−180°, 180°]",
            super::figure::tick_label(w0, w0 / 100.0)
        ))
        .panel(mag)
        .panel(ph)
        .svg())
}

/// A pole–zero map: poles ×, left-half-plane zeros ○, right-half-plane zeros □.
pub fn pole_zero_svg(title: &str, poles: &[[f64; 2]], zeros: &[[f64; 2]]) -> String {
    let pts = |v: &[[f64; 2]], right: Option<bool>| -> Vec<(f64, f64)> {
        v.iter()
            .filter(|z| right.is_none_or(|r| (z[0] > 0.0) == r))
            .map(|z| (z[0], z[1]))
            .collect()
    };
    // A symmetric real axis around the imaginary axis when every point is near it (lightly
    // damped poles would otherwise fill the width with a few per cent of real part).
    let all: Vec<(f64, f64)> = pts(poles, None)
        .into_iter()
        .chain(pts(zeros, None))
        .collect();
    let re = all
        .iter()
        .map(|p| p.0.abs())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let im = all
        .iter()
        .map(|p| p.1.abs())
        .fold(0.0f64, f64::max)
        .max(1e-12);
    let mut p = Panel::new(
        Axis::linear("real part Re s (1/s)").range(-1.1 * re, 1.1 * re),
        Axis::linear("imaginary part Im s (rad/s)").range(-1.1 * im, 1.1 * im),
    )
    .height(420.0)
    .with(Series::points(
        "poles",
        POLE,
        Marker::Cross,
        pts(poles, None),
    ));
    p.vlines.push(0.0);
    p.hlines.push(0.0);
    let (l, r) = (pts(zeros, Some(false)), pts(zeros, Some(true)));
    p = p.with(Series::points(
        "zeros, left half-plane",
        ZERO,
        Marker::Circle,
        l,
    ));
    if !r.is_empty() {
        p = p.with(Series::points(
            "zeros, right half-plane (non-minimum phase)",
            NMP,
            Marker::Square,
            r,
        ));
    }
    Figure::new(title)
        .note("poles ×, zeros ○, non-minimum-phase zeros □; axes to scale of the largest |Re| and |Im|")
        .panel(p)
        .svg()
}

/// Log–log lines of (degrees of freedom, relative error), one per named series.
pub fn convergence_svg(
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, String> {
    let mut p = Panel::new(
        Axis::log("degrees of freedom (count)"),
        Axis::log("|relative error of ω| (1)"),
    )
    .height(420.0);
    for (i, (name, pts)) in series.iter().enumerate() {
        // The last series (the seed's figures) is drawn black, as points.
        if i + 1 == series.len() {
            p = p.with(Series::points(name, "#000000", Marker::Square, pts.clone()));
        } else {
            let c = PALETTE[i % PALETTE.len()];
            p = p
                .with(Series::line(name, c, pts.clone()))
                .with(Series::points(name, c, Marker::Dot, pts.clone()).unnamed());
        }
    }
    Ok(Figure::new(title).panel(p).svg())
}

/// Magnitude curves of several responses on one log-frequency axis (the first is drawn
/// black and thick: the reference). `unit` is the transfer function's.
pub fn overlay_svg(
    title: &str,
    unit: &str,
    omega: &[f64],
    curves: &[(String, Vec<nalgebra::Complex<f64>>)],
) -> Result<String, String> {
    let mut p = Panel::new(
        Axis::log("frequency ω (rad/s)"),
        Axis::linear(format!("|G| (dB re 1 {unit})")),
    )
    .height(420.0);
    for (i, (name, g)) in curves.iter().enumerate() {
        let pts = omega
            .iter()
            .zip(g)
            .map(|(w, z)| (*w, 20.0 * z.norm().log10()))
            .collect();
        p = p.with(if i == 0 {
            Series::line(name, "#000000", pts).width(3.0)
        } else {
            Series::line(name, PALETTE[(i - 1) % PALETTE.len()], pts).width(1.2)
        });
    }
    Ok(Figure::new(title).panel(p).svg())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An undamped arm, 1/(s²(s²+100)) with a zero pair at ±5i: the response is real, the
    /// phase −180° below 5 rad/s, 0° between 5 and 10, −180° above (the seed's rigid mode,
    /// a zero lifting and a pole dropping the phase) — never climbing by 180° per pole.
    #[test]
    fn undamped_phase_follows_poles_and_zeros() {
        let poles = [[0.0, 0.0], [0.0, 0.0], [0.0, 10.0], [0.0, -10.0]];
        let zeros = [[0.0, 5.0], [0.0, -5.0]];
        let omega: Vec<f64> = (0..200).map(|k| 0.5 * 1.02f64.powi(k)).collect();
        let raw: Vec<f64> = omega
            .iter()
            .map(|w| {
                let g = (25.0 - w * w) / (-w * w * (100.0 - w * w));
                if g >= 0.0 { 0.0 } else { 180.0 }
            })
            .collect();
        let ph = unwrap_phase(&omega, &raw, &poles, &zeros);
        for (w, p) in omega.iter().zip(&ph) {
            let want = if *w < 5.0 || *w > 10.0 { -180.0 } else { 0.0 };
            assert!((p - want).abs() < 1e-9, "ω {w}: {p}");
        }
    }

    #[test]
    fn nmp_zero_is_marked_apart() {
        let omega: Vec<f64> = (0..50).map(|k| 0.1 * 1.2f64.powi(k)).collect();
        let v = vec![0.0; 50];
        let s = bode_svg(
            "t",
            "m/(N·m)",
            &omega,
            &v,
            &v,
            &[[-1.0, 3.0]],
            &[[2.0, 0.0], [-2.0, 0.0]],
        )
        .expect("bode svg");
        // The legend wraps long labels over lines: both halves are there.
        assert!(s.contains("zeros |z|, right half-plane") && s.contains("(non-minimum phase)"));
        assert!(s.contains("<rect x=") && s.contains("fill-opacity"));
    }
}
