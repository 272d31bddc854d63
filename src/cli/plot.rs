//! Rendering stage: SVG figures (Bode plots) drawn with plotters.

use plotters::prelude::*;

/// Magnitude (dB) and phase (degrees) against log frequency, with the natural frequencies of
/// the poles (×) and zeros (○) marked on the magnitude curve's frequency axis.
pub fn bode_svg(
    title: &str,
    omega: &[f64],
    mag_db: &[f64],
    phase_deg: &[f64],
    poles: &[[f64; 2]],
    zeros: &[[f64; 2]],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 700)).into_drawing_area();
        draw(&root, title, omega, mag_db, phase_deg, poles, zeros).map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

fn range(v: &[f64]) -> (f64, f64) {
    let (lo, hi) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(*x), b.max(*x))
        });
    if lo.is_finite() && hi > lo {
        let pad = 0.05 * (hi - lo);
        (lo - pad, hi + pad)
    } else {
        (lo - 1.0, lo + 1.0)
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

fn draw(
    root: &Area,
    title: &str,
    omega: &[f64],
    mag_db: &[f64],
    phase_deg: &[f64],
    poles: &[[f64; 2]],
    zeros: &[[f64; 2]],
) -> Result<(), Box<dyn std::error::Error>> {
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 20))?;
    let (upper, lower) = root.split_vertically(380);
    let (w0, w1) = (omega[0], omega[omega.len() - 1]);
    let marks = |v: &[[f64; 2]]| -> Vec<f64> {
        v.iter()
            .map(|[a, b]| a.hypot(*b))
            .filter(|w| *w >= w0 && *w <= w1)
            .collect()
    };
    let (pm, zm) = (marks(poles), marks(zeros));

    let (lo, hi) = range(mag_db);
    let mut mag = ChartBuilder::on(&upper)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d((w0..w1).log_scale(), lo..hi)?;
    mag.configure_mesh()
        .y_desc("magnitude (dB)")
        .x_desc("ω (rad/s)")
        .draw()?;
    mag.draw_series(LineSeries::new(
        omega.iter().zip(mag_db).map(|(w, m)| (*w, *m)),
        &BLUE,
    ))?
    .label("|G(iω)|")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
    // Poles and zeros at their natural frequencies, on the bottom edge of the panel.
    let base = lo + 0.04 * (hi - lo);
    mag.draw_series(
        pm.iter()
            .map(|w| Cross::new((*w, base), 6, RED.stroke_width(2))),
    )?
    .label("poles |λ|")
    .legend(|(x, y)| Cross::new((x + 10, y), 5, RED.stroke_width(2)));
    mag.draw_series(
        zm.iter()
            .map(|w| Circle::new((*w, base), 5, GREEN.stroke_width(2))),
    )?
    .label("zeros |z|")
    .legend(|(x, y)| Circle::new((x + 10, y), 4, GREEN.stroke_width(2)));
    mag.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;

    let (lo, hi) = range(phase_deg);
    let mut ph = ChartBuilder::on(&lower)
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(60)
        .build_cartesian_2d((w0..w1).log_scale(), lo..hi)?;
    ph.configure_mesh()
        .y_desc("phase (deg)")
        .x_desc("ω (rad/s)")
        .draw()?;
    ph.draw_series(LineSeries::new(
        omega.iter().zip(phase_deg).map(|(w, p)| (*w, *p)),
        &BLUE,
    ))?;
    Ok(())
}

const PALETTE: [RGBColor; 13] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 128),
    RGBColor(128, 0, 0),
    RGBColor(0, 0, 0),
];

/// Log–log lines of (degrees of freedom, relative error), one per named series.
pub fn convergence_svg(
    title: &str,
    series: &[(String, Vec<(f64, f64)>)],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let pts = series.iter().flat_map(|(_, p)| p.iter());
            let (x0, x1, y0, y1) = pts.fold(
                (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64),
                |(a, b, c, d), (x, y)| (a.min(*x), b.max(*x), c.min(*y), d.max(*y)),
            );
            let (x0, x1) = if x0.is_finite() {
                (x0 * 0.8, x1 * 1.25)
            } else {
                (1.0, 10.0)
            };
            let (y0, y1) = if y0.is_finite() {
                (y0 * 0.5, y1 * 2.0)
            } else {
                (1e-6, 1.0)
            };
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
            chart
                .configure_mesh()
                .x_desc("degrees of freedom")
                .y_desc("|relative error|")
                .x_label_formatter(&|v| format!("{v:.0}"))
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .draw()?;
            for (i, (name, p)) in series.iter().enumerate() {
                // The last series (the seed's figures) is drawn black.
                let c = if i + 1 == series.len() {
                    BLACK
                } else {
                    PALETTE[i % (PALETTE.len() - 1)]
                };
                chart
                    .draw_series(LineSeries::new(p.iter().copied(), c.stroke_width(2)))?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                chart.draw_series(p.iter().map(|pt| Circle::new(*pt, 3, c.filled())))?;
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Magnitude curves of several responses on one log-frequency axis (the first is drawn
/// black: the reference).
pub fn overlay_svg(
    title: &str,
    omega: &[f64],
    curves: &[(String, Vec<nalgebra::Complex<f64>>)],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let db: Vec<(String, Vec<f64>)> = curves
                .iter()
                .map(|(n, g)| {
                    (
                        n.clone(),
                        g.iter().map(|z| 20.0 * z.norm().log10()).collect(),
                    )
                })
                .collect();
            let all: Vec<f64> = db.iter().flat_map(|(_, v)| v.iter().copied()).collect();
            let (lo, hi) = range(&all);
            let (w0, w1) = (omega[0], omega[omega.len() - 1]);
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(60)
                .build_cartesian_2d((w0..w1).log_scale(), lo..hi)?;
            chart
                .configure_mesh()
                .x_desc("ω (rad/s)")
                .y_desc("magnitude (dB)")
                .x_label_formatter(&|v| format!("{v}"))
                .draw()?;
            for (i, (name, v)) in db.iter().enumerate() {
                let c = if i == 0 {
                    BLACK
                } else {
                    PALETTE[(i - 1) % PALETTE.len()]
                };
                let width = if i == 0 { 3 } else { 1 };
                chart
                    .draw_series(LineSeries::new(
                        omega
                            .iter()
                            .zip(v)
                            .filter(|(_, m)| m.is_finite())
                            .map(|(w, m)| (*w, *m)),
                        c.stroke_width(width),
                    ))?
                    .label(name)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
