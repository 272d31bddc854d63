//! Rendering stage, identification: measured against fitted response (SVG, drawn with
//! [`super::figure`]).

use nalgebra::Complex;

use super::figure::{Axis, Figure, Marker, PALETTE, Panel, Series};

type C64 = Complex<f64>;

/// Phase in degrees, the first value in (−180°, 180°], then continuous.
fn phase(h: &[C64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(h.len());
    for (i, z) in h.iter().enumerate() {
        let a = z.arg().to_degrees();
        if i == 0 {
            out.push(a);
        } else {
            let prev = out[i - 1];
            let d = (a - prev).rem_euclid(360.0);
            out.push(prev + if d > 180.0 { d - 360.0 } else { d });
        }
    }
    out
}

const GREY: &str = "#8a8a8a";

/// Magnitude (dB) and phase (degrees) against log frequency: measured points (grey) and
/// the fitted model (blue). `unit` is the pair's transfer unit (`rad/(N·m)`).
pub fn response_svg(
    title: &str,
    unit: &str,
    omega: &[f64],
    measured: &[C64],
    fitted: &[C64],
) -> Result<String, String> {
    let db = |h: &[C64]| -> Vec<(f64, f64)> {
        omega
            .iter()
            .zip(h)
            .map(|(w, z)| (*w, 20.0 * z.norm().log10()))
            .collect()
    };
    let ph = |h: &[C64]| -> Vec<(f64, f64)> { omega.iter().copied().zip(phase(h)).collect() };
    let x = || Axis::log("frequency ω (rad/s)");
    let mag = Panel::new(x(), Axis::linear(format!("|G| (dB re 1 {unit})")))
        .with(Series::points("measured", GREY, Marker::Dot, db(measured)))
        .with(Series::line("fitted", PALETTE[0], db(fitted)).width(2.0));
    let phase = Panel::new(x(), Axis::linear("phase ∠G (deg)"))
        .height(200.0)
        .with(Series::points("measured", GREY, Marker::Dot, ph(measured)))
        .with(Series::line("fitted", PALETTE[0], ph(fitted)).width(2.0));
    Ok(Figure::new(title).panel(mag).panel(phase).svg())
}

/// The recorded output (grey) and the fitted model's response to the recorded input (blue)
/// against time; `label` names the output with its unit.
pub fn time_svg(
    title: &str,
    label: &str,
    t: &[f64],
    measured: &[f64],
    fitted: &[f64],
) -> Result<String, String> {
    let pts = |y: &[f64]| -> Vec<(f64, f64)> { t.iter().copied().zip(y.iter().copied()).collect() };
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    let p = Panel::new(
        Axis::linear("time t (s)").range(t0, t1),
        Axis::linear(label),
    )
    .height(320.0)
    .with(Series::line("measured", GREY, pts(measured)).width(1.2))
    .with(Series::line("fitted", PALETTE[0], pts(fitted)).width(2.0));
    Ok(Figure::new(title).panel(p).svg())
}
