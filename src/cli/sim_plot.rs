//! Rendering stage for time runs: SVG figures of outputs and inputs against time, and the
//! terminal progress bar.

use plotters::prelude::*;

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn range(series: &[&[f64]], extra: &[f64]) -> (f64, f64) {
    let (lo, hi) = series
        .iter()
        .flat_map(|s| s.iter())
        .chain(extra)
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if lo.is_finite() && hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else if lo.is_finite() {
        (lo - 1.0, lo + 1.0)
    } else {
        (-1.0, 1.0)
    }
}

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

const COLORS: [RGBColor; 4] = [BLUE, RED, GREEN, MAGENTA];

/// The output against time (upper panel, with ±level dashed when given: the dry-friction
/// level n·a_s at the output side) and every input beneath.
pub fn time_svg(
    title: &str,
    t: &[f64],
    name: &str,
    y: &[f64],
    level: Option<f64>,
    input_names: &[String],
    inputs: &[Vec<f64>],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 650)).into_drawing_area();
        draw(&root, title, t, name, y, level, input_names, inputs).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

#[allow(clippy::too_many_arguments)]
fn draw(
    root: &Area,
    title: &str,
    t: &[f64],
    name: &str,
    y: &[f64],
    level: Option<f64>,
    input_names: &[String],
    inputs: &[Vec<f64>],
) -> Result<(), Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let (upper, lower) = root.split_vertically(400);
    let (t0, t1) = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0).max(1e-300),
    );
    let levels: Vec<f64> = level.map(|l| vec![l, -l]).unwrap_or_default();
    let (lo, hi) = range(&[y], &levels);
    let mut chart = ChartBuilder::on(&upper)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    chart.configure_mesh().y_desc(name).x_desc("t (s)").draw()?;
    chart
        .draw_series(LineSeries::new(thin(t, y), &BLUE))?
        .label(name)
        .legend(|(x, yy)| PathElement::new(vec![(x, yy), (x + 20, yy)], BLUE));
    if let Some(l) = level {
        for (k, v) in [l, -l].into_iter().enumerate() {
            let dashes: Vec<(f64, f64)> = (0..80)
                .filter(|i| i % 2 == 0)
                .flat_map(|i| {
                    let a = t0 + (t1 - t0) * i as f64 / 80.0;
                    let b = t0 + (t1 - t0) * (i + 1) as f64 / 80.0;
                    [(a, v), (b, v)]
                })
                .collect();
            let series = chart.draw_series(
                dashes
                    .chunks(2)
                    .map(|c| PathElement::new(c.to_vec(), RED.stroke_width(1))),
            )?;
            if k == 0 {
                series
                    .label(format!("dry-friction level ±n·a_s = ±{l:.4}"))
                    .legend(|(x, yy)| PathElement::new(vec![(x, yy), (x + 20, yy)], RED));
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    let refs: Vec<&[f64]> = inputs.iter().map(Vec::as_slice).collect();
    let (lo, hi) = range(&refs, &[]);
    let mut ch = ChartBuilder::on(&lower)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(70)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    ch.configure_mesh().y_desc("input").x_desc("t (s)").draw()?;
    for (j, (n, u)) in input_names.iter().zip(inputs).enumerate() {
        let c = COLORS[j % COLORS.len()];
        ch.draw_series(LineSeries::new(thin(t, u), c))?
            .label(n.as_str())
            .legend(move |(x, yy)| PathElement::new(vec![(x, yy), (x + 20, yy)], c));
    }
    ch.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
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
