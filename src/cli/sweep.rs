//! Rendering stage for `flexdyn sweep`: the text summary, the JSON, and the SVG root loci
//! (branches in the complex plane with zoomed panels per mode) and mode curves.

use flexdyn::Error as Failure;
use flexdyn::runtime::linear::C64;
use flexdyn::sweep::{Branch, Sweep};
use plotters::prelude::*;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::output::write_file;
use super::summary::fmt_num;

fn pair(c: &C64) -> [f64; 2] {
    [c.re, c.im]
}

fn branch_json(b: &Branch) -> Vec<Option<[f64; 2]>> {
    b.iter().map(|z| z.as_ref().map(pair)).collect()
}

#[derive(Serialize)]
struct ModeJson {
    branches: [usize; 2],
    frequency: Vec<Option<f64>>,
    damping_ratio: Vec<Option<f64>>,
}

#[derive(Serialize)]
struct PairJson {
    input: String,
    output: String,
    nominal: Vec<[f64; 2]>,
    zeros: Vec<Vec<[f64; 2]>>,
    branches: Vec<Vec<Option<[f64; 2]>>>,
}

#[derive(Serialize)]
struct SweepJson<'a> {
    model: &'a str,
    method: &'a str,
    param: &'a str,
    unit: &'a str,
    nominal: f64,
    values: &'a [f64],
    poles: Vec<Vec<[f64; 2]>>,
    nominal_poles: Vec<[f64; 2]>,
    branches: Vec<Vec<Option<[f64; 2]>>>,
    modes: Vec<ModeJson>,
    zeros: Vec<PairJson>,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    skipped: &'a [flexdyn::sweep::Skipped],
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    notes: &'a [String],
}

/// `sweep --json`: `param`, `values`, `poles` per value (the stable part of the schema), plus
/// the tracked branches (`null` where a branch has no point), the modes and every pair's zeros.
pub fn json(s: &Sweep) -> Result<String, Failure> {
    let j = SweepJson {
        model: &s.model,
        method: &s.method,
        param: &s.param,
        unit: &s.unit,
        nominal: s.nominal,
        values: &s.values,
        poles: s
            .poles
            .iter()
            .map(|p| p.iter().map(pair).collect())
            .collect(),
        nominal_poles: s.nominal_poles.iter().map(pair).collect(),
        branches: s.branches.iter().map(branch_json).collect(),
        modes: s
            .modes
            .iter()
            .map(|m| ModeJson {
                branches: m.branches,
                frequency: m.frequency.clone(),
                damping_ratio: m.damping_ratio.clone(),
            })
            .collect(),
        zeros: s
            .pairs
            .iter()
            .map(|p| PairJson {
                input: p.input.clone(),
                output: p.output.clone(),
                nominal: p.nominal.iter().map(pair).collect(),
                zeros: p
                    .zeros
                    .iter()
                    .map(|z| z.iter().map(pair).collect())
                    .collect(),
                branches: p.branches.iter().map(branch_json).collect(),
            })
            .collect(),
        skipped: &s.skipped,
        notes: &s.notes,
    };
    serde_json::to_string(&j)
        .map(|t| t + "\n")
        .map_err(|e| Failure::Numeric(e.to_string()))
}

fn unit(s: &Sweep) -> String {
    if s.unit.is_empty() {
        String::new()
    } else {
        format!(" [{}]", s.unit)
    }
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "–".into(), fmt_num)
}

fn z(c: Option<C64>) -> String {
    match c {
        None => "–".into(),
        Some(c) if c.im == 0.0 => fmt_num(c.re),
        Some(c) => format!(
            "{} {} {}i",
            fmt_num(c.re),
            if c.im < 0.0 { "-" } else { "+" },
            fmt_num(c.im.abs())
        ),
    }
}

/// The summary: each mode's frequency and damping ratio at the first, nominal-nearest and
/// last values, and each pair's zero branches from the first value to the last.
pub fn text(s: &Sweep) -> String {
    let mut o = String::new();
    let u = unit(s);
    let (first, last) = (0, s.values.len() - 1);
    let _ = writeln!(
        o,
        "model {} — method {}: {} values of {} from {} to {}{u} (nominal {})",
        s.model,
        s.method,
        s.values.len(),
        s.param,
        fmt_num(s.values[first]),
        fmt_num(s.values[last]),
        fmt_num(s.nominal)
    );
    let _ = writeln!(
        o,
        "\nmodes (natural frequency rad/s, damping ratio), {} = {} → {}",
        s.param,
        fmt_num(s.values[first]),
        fmt_num(s.values[last])
    );
    for (k, m) in s.modes.iter().enumerate() {
        let _ = writeln!(
            o,
            "  mode {}: ω {} → {}, ζ {} → {}",
            k + 1,
            opt(m.frequency[first]),
            opt(m.frequency[last]),
            opt(m.damping_ratio[first]),
            opt(m.damping_ratio[last])
        );
    }
    let paired: Vec<usize> = s.modes.iter().flat_map(|m| m.branches).collect();
    for (i, b) in s.branches.iter().enumerate() {
        if !paired.contains(&i) {
            let _ = writeln!(o, "  real pole: {} → {}", z(b[first]), z(b[last]));
        }
    }
    for p in &s.pairs {
        let _ = writeln!(o, "\n{} → {}: zeros, first → last value", p.input, p.output);
        for b in &p.branches {
            if b[first].is_some_and(|c| c.im < 0.0) {
                continue;
            }
            let _ = writeln!(o, "  {} → {}", z(b[first]), z(b[last]));
        }
    }
    for k in &s.skipped {
        let _ = writeln!(
            o,
            "\nskipped {} = {}: {}",
            s.param,
            fmt_num(k.value),
            k.reason
        );
    }
    for n in &s.notes {
        let _ = writeln!(o, "\nnote: {n}");
    }
    o
}

const COLORS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;
type Res = Result<(), Box<dyn std::error::Error>>;

/// A window around points, padded, never of zero size.
fn window(pts: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64, f64, f64)> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in pts.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        return None;
    }
    let span = (x1 - x0)
        .max(y1 - y0)
        .max(1e-9 * x0.abs().max(y0.abs()).max(1.0));
    let pad = 0.08 * span;
    let (px, py) = (
        (x1 - x0).max(0.1 * span) / 2.0 + pad,
        (y1 - y0).max(0.1 * span) / 2.0 + pad,
    );
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    Some((cx - px, cx + px, cy - py, cy + py))
}

/// One panel of the complex plane: pole branches (with an arrow head in the direction of
/// increase), zero branches thin, nominal poles × and nominal zeros ○.
#[allow(clippy::too_many_arguments)]
fn locus_panel(
    area: &Area,
    caption: &str,
    s: &Sweep,
    zero_branches: &[Branch],
    zeros: &[C64],
    win: (f64, f64, f64, f64),
    legend: bool,
) -> Res {
    let (x0, x1, y0, y1) = win;
    let inside = |c: &C64| c.re >= x0 && c.re <= x1 && c.im >= y0 && c.im <= y1;
    let mut ch = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 15))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    ch.configure_mesh()
        .x_desc("Re λ (rad/s)")
        .y_desc("Im λ (rad/s)")
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&|v| fmt_num(*v))
        .y_label_formatter(&|v| fmt_num(*v))
        .draw()?;
    let (w, h) = ch.plotting_area().dim_in_pixel();
    let (sx, sy) = (w as f64 / (x1 - x0), h as f64 / (y1 - y0));
    for b in zero_branches {
        let pts: Vec<(f64, f64)> = b
            .iter()
            .flatten()
            .filter(|c| inside(c))
            .map(|c| (c.re, c.im))
            .collect();
        ch.draw_series(LineSeries::new(
            pts,
            RGBColor(150, 150, 150).stroke_width(1),
        ))?;
    }
    for (i, b) in s.branches.iter().enumerate() {
        let c = COLORS[i % COLORS.len()];
        let pts: Vec<(f64, f64)> = b.iter().flatten().map(|c| (c.re, c.im)).collect();
        let seg: Vec<(f64, f64)> = pts
            .iter()
            .copied()
            .filter(|(x, y)| *x >= x0 && *x <= x1 && *y >= y0 && *y <= y1)
            .collect();
        ch.draw_series(LineSeries::new(seg.clone(), c.stroke_width(2)))?;
        // Direction in which the parameter increases: an arrow head half way along the
        // visible part (by length on the page).
        if seg.len() >= 3 {
            let px =
                |i: usize, j: usize| ((seg[j].0 - seg[i].0) * sx).hypot((seg[j].1 - seg[i].1) * sy);
            let total: f64 = (1..seg.len()).map(|i| px(i - 1, i)).sum();
            let mut run = 0.0;
            let mut m = 1;
            while m + 1 < seg.len() - 1 && run + px(m - 1, m) < total / 2.0 {
                run += px(m - 1, m);
                m += 1;
            }
            let increasing = s.values[s.values.len() - 1] >= s.values[0];
            let (a, b2) = if increasing {
                (seg[m - 1], seg[m + 1])
            } else {
                (seg[m + 1], seg[m - 1])
            };
            let (dx, dy) = ((b2.0 - a.0) * sx, (b2.1 - a.1) * sy);
            let l = dx.hypot(dy);
            if l > 1e-9 {
                let (ux, uy) = (dx / l, dy / l);
                let tip = seg[m];
                let head = |ang: f64| {
                    let (c0, s0) = (ang.cos(), ang.sin());
                    let (rx, ry) = (-(ux * c0 - uy * s0) * 9.0, -(ux * s0 + uy * c0) * 9.0);
                    (tip.0 + rx / sx, tip.1 + ry / sy)
                };
                ch.draw_series(std::iter::once(Polygon::new(
                    vec![tip, head(0.45), head(-0.45)],
                    c.filled(),
                )))?;
            }
        }
    }
    let np: Vec<(f64, f64)> = s
        .nominal_poles
        .iter()
        .filter(|c| inside(c))
        .map(|c| (c.re, c.im))
        .collect();
    let series = ch.draw_series(np.iter().map(|p| Cross::new(*p, 6, BLACK.stroke_width(2))))?;
    if legend {
        series
            .label(format!(
                "poles at {} = {} (nominal)",
                s.param,
                fmt_num(s.nominal)
            ))
            .legend(|(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2)));
    }
    let nz: Vec<(f64, f64)> = zeros
        .iter()
        .filter(|c| inside(c))
        .map(|c| (c.re, c.im))
        .collect();
    let series = ch.draw_series(nz.iter().map(|p| Circle::new(*p, 6, BLACK.stroke_width(2))))?;
    if legend {
        series
            .label("zeros (nominal)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2)));
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
    }
    Ok(())
}

/// The root locus of one pair: the whole plane, then one zoomed panel per mode around the
/// band its upper pole branch sweeps (and the pair's zeros in that band).
fn locus_svg(s: &Sweep, pair: usize) -> Result<String, String> {
    let p = &s.pairs[pair];
    let mut svg = String::new();
    let panels: Vec<(String, (f64, f64, f64, f64))> = s
        .modes
        .iter()
        .enumerate()
        .filter_map(|(k, m)| {
            let up = &s.branches[m.branches[0]];
            let lo = up
                .iter()
                .flatten()
                .map(|c| c.norm())
                .fold(f64::INFINITY, f64::min);
            let hi = up.iter().flatten().map(|c| c.norm()).fold(0.0f64, f64::max);
            let zs = p
                .nominal
                .iter()
                .filter(|z| z.im >= 0.0 && z.norm() >= 0.7 * lo && z.norm() <= 1.3 * hi)
                .map(|c| (c.re, c.im));
            let pts = up
                .iter()
                .flatten()
                .filter(|c| c.im >= 0.0)
                .map(|c| (c.re, c.im));
            window(pts.chain(zs)).map(|w| (format!("mode {}", k + 1), w))
        })
        .collect();
    let cols = 2usize;
    let rows = panels.len().div_ceil(cols);
    let height = 560 + 380 * rows as u32;
    {
        let root = SVGBackend::with_string(&mut svg, (1000, height)).into_drawing_area();
        let draw = || -> Res {
            root.fill(&WHITE)?;
            let root = root.titled(
                &format!(
                    "{}: root locus, {} from {} to {}{} ({} → {} zeros grey)",
                    s.model,
                    s.param,
                    fmt_num(s.values[0]),
                    fmt_num(s.values[s.values.len() - 1]),
                    unit(s),
                    p.input,
                    p.output
                ),
                ("sans-serif", 18),
            )?;
            let (top, bottom) = root.split_vertically(530);
            let all = s
                .branches
                .iter()
                .flatten()
                .flatten()
                .chain(&p.nominal)
                .map(|c| (c.re, c.im));
            let win = window(all).unwrap_or((-1.0, 1.0, -1.0, 1.0));
            locus_panel(&top, "whole plane", s, &p.branches, &p.nominal, win, true)?;
            if rows > 0 {
                let cells = bottom.split_evenly((rows, cols));
                for ((name, w), cell) in panels.iter().zip(cells.iter()) {
                    locus_panel(
                        cell,
                        &format!("{name} (zoom)"),
                        s,
                        &p.branches,
                        &p.nominal,
                        *w,
                        false,
                    )?;
                }
            }
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Each mode's natural frequency and damping ratio against the parameter.
fn modes_svg(s: &Sweep, log: bool) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 800)).into_drawing_area();
        let draw = || -> Res {
            root.fill(&WHITE)?;
            let root = root.titled(
                &format!("{}: modes against {}", s.model, s.param),
                ("sans-serif", 18),
            )?;
            let (up, down) = root.split_vertically(380);
            let (v0, v1) = (
                s.values[0].min(s.values[s.values.len() - 1]),
                s.values[0].max(s.values[s.values.len() - 1]),
            );
            let xd = format!("{}{}", s.param, unit(s));
            let fs: Vec<f64> = s
                .modes
                .iter()
                .flat_map(|m| m.frequency.iter().flatten().copied())
                .filter(|w| *w > 0.0)
                .collect();
            let (f0, f1) = fs
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(a, b), w| (a.min(*w), b.max(*w)));
            let (f0, f1) = if f0.is_finite() {
                (f0 / 1.5, f1 * 1.5)
            } else {
                (0.1, 10.0)
            };
            let zs: Vec<f64> = s
                .modes
                .iter()
                .flat_map(|m| m.damping_ratio.iter().flatten().copied())
                .collect();
            let (z0, z1) = zs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), z| {
                    (a.min(*z), b.max(*z))
                });
            let (z0, z1) = if z0.is_finite() && z1 > z0 {
                (z0.min(0.0), z1 * 1.1)
            } else {
                (0.0, 1.0)
            };
            macro_rules! panel {
                ($area:expr, $xs:expr, $ys:expr, $yd:expr, $get:expr) => {{
                    let mut ch = ChartBuilder::on($area)
                        .margin(10)
                        .x_label_area_size(35)
                        .y_label_area_size(65)
                        .build_cartesian_2d($xs, $ys)?;
                    ch.configure_mesh()
                        .x_desc(xd.as_str())
                        .y_desc($yd)
                        .x_label_formatter(&|v| fmt_num(*v))
                        .y_label_formatter(&|v| fmt_num(*v))
                        .draw()?;
                    for (k, m) in s.modes.iter().enumerate() {
                        let c = COLORS[k % COLORS.len()];
                        let pts: Vec<(f64, f64)> = s
                            .values
                            .iter()
                            .zip($get(m))
                            .filter_map(|(v, y): (&f64, Option<f64>)| y.map(|y| (*v, y)))
                            .filter(|(_, y)| y.is_finite())
                            .collect();
                        ch.draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                            .label(format!("mode {}", k + 1))
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c));
                    }
                    ch.configure_series_labels()
                        .background_style(WHITE.mix(0.85))
                        .border_style(BLACK)
                        .draw()?;
                }};
            }
            let fget = |m: &flexdyn::sweep::ModeTrack| m.frequency.clone();
            let zget = |m: &flexdyn::sweep::ModeTrack| m.damping_ratio.clone();
            if log && v0 > 0.0 {
                panel!(
                    &up,
                    (v0..v1).log_scale(),
                    (f0..f1).log_scale(),
                    "natural frequency (rad/s)",
                    fget
                );
                panel!(&down, (v0..v1).log_scale(), z0..z1, "damping ratio", zget);
            } else {
                panel!(
                    &up,
                    v0..v1,
                    (f0..f1).log_scale(),
                    "natural frequency (rad/s)",
                    fget
                );
                panel!(&down, v0..v1, z0..z1, "damping ratio", zget);
            }
            root.present()?;
            Ok(())
        };
        draw().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Every figure, rendered before any is written (a failure writes nothing): one root locus
/// per input/output pair and the mode curves. Returns the files written.
pub fn plots(dir: &Path, s: &Sweep, log: bool) -> Result<Vec<PathBuf>, Failure> {
    let mut files = Vec::new();
    for (k, p) in s.pairs.iter().enumerate() {
        let svg = locus_svg(s, k).map_err(Failure::Numeric)?;
        files.push((
            format!("root_locus_{}_{}_{}.svg", s.param, p.input, p.output),
            svg,
        ));
    }
    files.push((
        format!("modes_{}.svg", s.param),
        modes_svg(s, log).map_err(Failure::Numeric)?,
    ));
    files
        .iter()
        .map(|(name, svg)| write_file(dir, name, svg))
        .collect()
}

/// A progress bar over the values on stderr, only when stderr is a terminal.
pub fn progress_bar(points: usize) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let bar = indicatif::ProgressBar::new(points as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("sweeping {bar:40} {pos}/{len} ({elapsed})")
    {
        bar.set_style(style);
    }
    Some(bar)
}

/// `flexdyn sweep`: parse the range, sweep, render.
pub fn command(model: &flexdyn::Model, a: &Args) -> Result<(), Failure> {
    use flexdyn::sweep::{self, Bound, Spec};
    let model = match a.method.as_deref() {
        None => model.clone(),
        Some(m) => {
            let m: flexdyn::Method = m.parse()?;
            if m.is_exact() {
                return Err(Failure::Usage(
                    "--method exact: the sweep needs a matrix model (lumped, modes, ritz, elements)"
                        .into(),
                ));
            }
            let applied = m.apply(model)?;
            for n in &applied.notes {
                super::output::note(n);
            }
            applied.model
        }
    };
    let spec = Spec {
        param: a.param.clone(),
        from: Bound::parse(&a.from, "--from", &model, &a.param)?,
        to: Bound::parse(&a.to, "--to", &model, &a.param)?,
        points: a.points.unwrap_or(sweep::DEFAULT_POINTS),
        log: a.log,
        skip_invalid: a.skip_invalid,
    };
    let bar = if spec.points >= 200 {
        progress_bar(spec.points)
    } else {
        None
    };
    let s = sweep::sweep(&model, &spec, &|k| {
        if let Some(b) = &bar {
            b.set_position(k as u64);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let s = s?;
    for k in &s.skipped {
        super::output::note(&format!(
            "skipped {} = {}: {}",
            s.param,
            fmt_num(k.value),
            k.reason
        ));
    }
    // Everything is rendered before anything is written.
    let out = if a.json { json(&s)? } else { text(&s) };
    if let Some(dir) = &a.plot {
        for p in plots(dir, &s, a.log)? {
            super::output::note(&format!("wrote {}", p.display()));
        }
    }
    super::output::stdout(&out)
}

/// The arguments of `flexdyn sweep`.
#[derive(Debug)]
pub struct Args {
    pub param: String,
    pub from: String,
    pub to: String,
    pub points: Option<usize>,
    pub log: bool,
    pub method: Option<String>,
    pub json: bool,
    pub plot: Option<PathBuf>,
    pub skip_invalid: bool,
}
