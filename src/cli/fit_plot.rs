//! Rendering stage, identification: measured against fitted response (SVG, plotters).

use nalgebra::Complex;
use plotters::prelude::*;

type C64 = Complex<f64>;

fn range(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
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

/// Unwrapped phase in degrees.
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

/// Magnitude (dB) and phase (degrees) against log frequency: measured points (grey) and
/// the fitted model (blue).
pub fn response_svg(
    title: &str,
    omega: &[f64],
    measured: &[C64],
    fitted: &[C64],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 700)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let root = root.titled(title, ("sans-serif", 20))?;
            let (upper, lower) = root.split_vertically(380);
            let (w0, w1) = (omega[0], omega[omega.len() - 1]);
            let db = |h: &[C64]| {
                h.iter()
                    .map(|z| 20.0 * z.norm().log10())
                    .collect::<Vec<_>>()
            };
            let (md, fd) = (db(measured), db(fitted));
            let (lo, hi) = range(md.iter().chain(&fd).copied());
            let mut mag = ChartBuilder::on(&upper)
                .margin(10)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d((w0..w1).log_scale(), lo..hi)?;
            mag.configure_mesh()
                .y_desc("magnitude (dB)")
                .x_desc("ω (rad/s)")
                .draw()?;
            let grey = RGBColor(150, 150, 150);
            mag.draw_series(LineSeries::new(
                omega.iter().zip(&md).map(|(w, m)| (*w, *m)),
                grey,
            ))?
            .label("measured")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
            mag.draw_series(LineSeries::new(
                omega.iter().zip(&fd).map(|(w, m)| (*w, *m)),
                BLUE.stroke_width(2),
            ))?
            .label("fitted")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
            mag.configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .draw()?;
            let (mp, fp) = (phase(measured), phase(fitted));
            let (lo, hi) = range(mp.iter().chain(&fp).copied());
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
                omega.iter().zip(&mp).map(|(w, p)| (*w, *p)),
                grey,
            ))?;
            ph.draw_series(LineSeries::new(
                omega.iter().zip(&fp).map(|(w, p)| (*w, *p)),
                BLUE.stroke_width(2),
            ))?;
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The recorded output (grey) and the fitted model's response to the recorded input (blue)
/// against time.
pub fn time_svg(
    title: &str,
    t: &[f64],
    measured: &[f64],
    fitted: &[f64],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 500)).into_drawing_area();
        let draw = || -> Result<(), Box<dyn std::error::Error>> {
            root.fill(&WHITE)?;
            let (lo, hi) = range(measured.iter().chain(fitted).copied());
            let (t0, t1) = (t[0], t[t.len() - 1]);
            let mut chart = ChartBuilder::on(&root)
                .caption(title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(t0..t1, lo..hi)?;
            chart
                .configure_mesh()
                .x_desc("t (s)")
                .y_desc("output")
                .draw()?;
            let grey = RGBColor(150, 150, 150);
            chart
                .draw_series(LineSeries::new(
                    t.iter().zip(measured).map(|(a, b)| (*a, *b)),
                    grey,
                ))?
                .label("measured")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], grey));
            chart
                .draw_series(LineSeries::new(
                    t.iter().zip(fitted).map(|(a, b)| (*a, *b)),
                    BLUE.stroke_width(2),
                ))?
                .label("fitted")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE));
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
