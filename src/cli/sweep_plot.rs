//! Rendering stage for `flexdyn sweep`: root loci (branches in the complex plane, a zoomed
//! panel per mode) and mode curves against the parameter, drawn with [`super::figure`].

use flexdyn::runtime::linear::C64;
use flexdyn::sweep::{Branch, Sweep};

use super::figure::{Axis, Figure, Marker, PALETTE, Panel, Series};
use super::summary::fmt_num;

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

fn unit(s: &Sweep) -> String {
    if s.unit.is_empty() {
        String::new()
    } else {
        format!(" ({})", s.unit.replace('*', "·"))
    }
}

/// One panel of the complex plane: pole branches with an arrow towards increasing values,
/// zero branches thin grey, nominal poles × and nominal zeros ○ (□ in the right half-plane).
fn locus_panel(
    s: &Sweep,
    zero_branches: &[Branch],
    zeros: &[C64],
    win: (f64, f64, f64, f64),
    legend: bool,
    height: f64,
) -> Panel {
    let (x0, x1, y0, y1) = win;
    let mut p = Panel::new(
        Axis::linear("real part Re λ (1/s)").range(x0, x1),
        Axis::linear("imaginary part Im λ (rad/s)").range(y0, y1),
    )
    .height(height);
    p.vlines.push(0.0);
    let increasing = s.values[s.values.len() - 1] >= s.values[0];
    let name = |n: String| if legend { Some(n) } else { None };
    for (k, b) in zero_branches.iter().enumerate() {
        let pts: Vec<(f64, f64)> = b.iter().flatten().map(|c| (c.re, c.im)).collect();
        let mut z = Series::line("zero branches", "#9a9a9a", pts).width(1.0);
        z.name = name("zero branches".into()).filter(|_| k == 0);
        p = p.with(z);
    }
    for (i, b) in s.branches.iter().enumerate() {
        let mut pts: Vec<(f64, f64)> = b.iter().flatten().map(|c| (c.re, c.im)).collect();
        if !increasing {
            pts.reverse();
        }
        let mut a = Series::arrow("", PALETTE[i % PALETTE.len()], pts);
        a.name = name(format!("pole branch {}", i + 1)).filter(|_| i < 8);
        p = p.with(a);
    }
    let np = s.nominal_poles.iter().map(|c| (c.re, c.im)).collect();
    let mut poles = Series::points("", "#000000", Marker::Cross, np);
    poles.name = name(format!(
        "poles at {} = {} (nominal)",
        s.param,
        fmt_num(s.nominal)
    ));
    p = p.with(poles);
    let (l, r): (Vec<&C64>, Vec<&C64>) = zeros.iter().partition(|z| z.re <= 0.0);
    let mut zl = Series::points(
        "",
        "#000000",
        Marker::Circle,
        l.iter().map(|c| (c.re, c.im)).collect(),
    );
    zl.name = name("zeros (nominal)".into());
    p = p.with(zl);
    if !r.is_empty() {
        let mut zr = Series::points(
            "",
            "#9467bd",
            Marker::Square,
            r.iter().map(|c| (c.re, c.im)).collect(),
        );
        zr.name = name("zeros, right half-plane (nominal)".into());
        p = p.with(zr);
    }
    p
}

/// The root locus of one pair: the whole plane, then one zoomed panel per mode around the
/// band its upper pole branch sweeps (and the pair's zeros in that band).
pub fn locus_svg(s: &Sweep, pair: usize) -> Result<String, String> {
    let p = s.pairs.get(pair).ok_or("no such pair")?;
    let all = s
        .branches
        .iter()
        .flatten()
        .flatten()
        .chain(&p.nominal)
        .map(|c| (c.re, c.im));
    let win = window(all).unwrap_or((-1.0, 1.0, -1.0, 1.0));
    let mut fig = Figure::new(format!(
        "{}: root locus, {} from {} to {}{} ({} → {})",
        s.model,
        s.param,
        fmt_num(s.values[0]),
        fmt_num(s.values[s.values.len() - 1]),
        unit(s),
        p.input,
        p.output
    ))
    .note("arrows point towards increasing values; below, each mode's band zoomed")
    .panel(locus_panel(s, &p.branches, &p.nominal, win, true, 420.0));
    for m in &s.modes {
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
        if let Some(w) = window(pts.chain(zs)) {
            fig = fig.panel(locus_panel(s, &p.branches, &p.nominal, w, false, 260.0));
        }
    }
    Ok(fig.svg())
}

/// Each mode's natural frequency and damping ratio against the parameter.
pub fn modes_svg(s: &Sweep, log: bool) -> Result<String, String> {
    let (v0, v1) = (
        s.values[0].min(s.values[s.values.len() - 1]),
        s.values[0].max(s.values[s.values.len() - 1]),
    );
    let xd = format!("{}{}", s.param, unit(s));
    let x = || {
        if log && v0 > 0.0 {
            Axis::log(xd.clone()).range(v0, v1)
        } else {
            Axis::linear(xd.clone()).range(v0, v1)
        }
    };
    let mut f = Panel::new(x(), Axis::log("natural frequency |λ| (rad/s)")).height(300.0);
    let mut z = Panel::new(x(), Axis::linear("damping ratio ζ (1)")).height(220.0);
    for (k, m) in s.modes.iter().enumerate() {
        let c = PALETTE[k % PALETTE.len()];
        let pts = |v: &[Option<f64>]| -> Vec<(f64, f64)> {
            s.values
                .iter()
                .zip(v)
                .map(|(a, y)| (*a, y.unwrap_or(f64::NAN)))
                .collect()
        };
        f = f.with(Series::line(format!("mode {}", k + 1), c, pts(&m.frequency)).width(2.0));
        z = z.with(Series::line(format!("mode {}", k + 1), c, pts(&m.damping_ratio)).width(2.0));
    }
    Ok(
        Figure::new(format!("{}: modes against {}", s.model, s.param))
            .panel(f)
            .panel(z)
            .svg(),
    )
}
