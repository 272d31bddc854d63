//! Rendering stage for time runs: SVG figures of outputs and inputs against time, and the
//! terminal progress bar.

use super::figure::{Axis, Figure, PALETTE, Panel, Series};
use super::units;

/// At most this many points per curve (a 10⁷-sample run stays a small file): every k-th
/// sample plus each window's extremes, so peaks survive.
const MAX_POINTS: usize = 4000;

fn thin(t: &[f64], y: &[f64]) -> Vec<(f64, f64)> {
    if t.len() <= MAX_POINTS {
        return t.iter().copied().zip(y.iter().copied()).collect();
    }
    let w = t.len().div_ceil(MAX_POINTS / 2);
    let mut out = Vec::with_capacity(MAX_POINTS + 2);
    for chunk in (0..t.len()).collect::<Vec<_>>().chunks(w) {
        let (mut imin, mut imax) = (chunk[0], chunk[0]);
        for &i in chunk {
            if y[i] < y[imin] {
                imin = i;
            }
            if y[i] > y[imax] {
                imax = i;
            }
        }
        let (a, b) = if imin < imax {
            (imin, imax)
        } else {
            (imax, imin)
        };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    out
}

/// The output against time (upper panel, with ±level dashed when given: the dry-friction
/// level n·a_s at the output side) and one panel per input beneath, each on its own scale
/// (a 0.05 N·m input stays visible beside a 6 N·m one). `inputs` holds each input's name,
/// unit and samples. Units label every axis.
pub fn time_svg(
    title: &str,
    t: &[f64],
    (name, unit): (&str, &str),
    y: &[f64],
    level: Option<f64>,
    inputs: &[(String, String, Vec<f64>)],
) -> Result<String, String> {
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0).max(1e-300),
    );
    let x = || Axis::linear("time t (s)").range(t0, t1);
    let mut top = Panel::new(x(), Axis::linear(units::label(name, unit)))
        .height(280.0)
        .with(Series::line(name, PALETTE[0], thin(t, y)).width(1.6));
    if let Some(l) = level {
        top = top.with(
            Series::line(
                format!("dry-friction level ±n·a_s = ±{l:.4} {unit}"),
                PALETTE[1],
                vec![(t0, l), (t1, l)],
            )
            .dashed()
            .width(1.2),
        );
        top = top.with(
            Series::line("", PALETTE[1], vec![(t0, -l), (t1, -l)])
                .dashed()
                .width(1.2)
                .unnamed(),
        );
    }
    let mut fig = Figure::new(title).panel(top);
    for (j, (n, u, v)) in inputs.iter().enumerate() {
        fig = fig.panel(
            Panel::new(x(), Axis::linear(units::label(&format!("input {n}"), u)))
                .height(130.0)
                .with(
                    Series::line(n.as_str(), PALETTE[(j + 2) % PALETTE.len()], thin(t, v))
                        .width(1.4),
                ),
        );
    }
    Ok(fig.svg())
}

/// A progress bar on stderr, only when stderr is a terminal.
pub fn progress_bar() -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(1000);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("simulating {bar:40} {percent}% ({elapsed})")
    {
        bar.set_style(style);
    }
    Some(bar)
}
