//! Rendering stage, figures: SVG charts written directly — axes with units, ticks, panels
//! stacked on a shared x axis, legends beside the data — shared by every plot of the command.
//!
//! Written by hand rather than through plotters' SVG backend because that backend rounds
//! every coordinate to a whole pixel (curves become staircases) and cannot place a legend
//! outside the plotting area. Coordinates here carry two decimals; fonts are system-safe.

use std::fmt::Write as _;

/// Font stack of every text element: present on Linux (DejaVu), macOS and Windows, so a
/// figure renders the same in a browser and in a converter.
pub const FONT: &str = "DejaVu Sans, Arial, Helvetica, sans-serif";

/// Qualitative palette (colour-blind friendly first entries).
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
    "#bcbd22", "#7f7f7f",
];

/// How an axis maps values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scale {
    /// Proportional.
    Linear,
    /// Logarithmic (non-positive values are left out).
    Log,
}

/// One axis: its label (with the unit in parentheses), scale and optional fixed range.
#[derive(Clone, Debug)]
pub struct Axis {
    pub label: String,
    pub scale: Scale,
    pub range: Option<(f64, f64)>,
}

impl Axis {
    pub fn linear(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            scale: Scale::Linear,
            range: None,
        }
    }
    pub fn log(label: impl Into<String>) -> Self {
        Axis {
            label: label.into(),
            scale: Scale::Log,
            range: None,
        }
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
}

/// Marker shapes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Marker {
    /// ×, poles.
    Cross,
    /// ○, zeros in the left half-plane.
    Circle,
    /// □, zeros in the right half-plane (non-minimum phase).
    Square,
    /// ●, small filled dot (data points).
    Dot,
}

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Style {
    /// A polyline (broken at non-finite points) of this width; dashed when `dash`.
    Line { width: f64, dash: bool },
    /// Markers at the points.
    Points(Marker),
    /// A polyline with an arrow head at its end (a root-locus branch).
    Arrow { width: f64 },
}

/// A named (or anonymous: no legend entry) set of points.
#[derive(Clone, Debug)]
pub struct Series {
    pub name: Option<String>,
    pub color: String,
    pub style: Style,
    pub points: Vec<(f64, f64)>,
}

impl Series {
    pub fn line(name: impl Into<String>, color: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: Some(name.into()),
            color: color.to_string(),
            style: Style::Line {
                width: 1.6,
                dash: false,
            },
            points,
        }
    }
    pub fn points(
        name: impl Into<String>,
        color: &str,
        marker: Marker,
        points: Vec<(f64, f64)>,
    ) -> Self {
        Series {
            name: Some(name.into()),
            color: color.to_string(),
            style: Style::Points(marker),
            points,
        }
    }
    pub fn arrow(name: impl Into<String>, color: &str, points: Vec<(f64, f64)>) -> Self {
        Series {
            name: Some(name.into()),
            color: color.to_string(),
            style: Style::Arrow { width: 2.0 },
            points,
        }
    }
    pub fn width(mut self, w: f64) -> Self {
        if let Style::Line { width, .. } | Style::Arrow { width } = &mut self.style {
            *width = w;
        }
        self
    }
    pub fn dashed(mut self) -> Self {
        if let Style::Line { dash, .. } = &mut self.style {
            *dash = true;
        }
        self
    }
    pub fn unnamed(mut self) -> Self {
        self.name = None;
        self
    }
}

/// One plotting area with its own axes.
#[derive(Clone, Debug)]
pub struct Panel {
    pub x: Axis,
    pub y: Axis,
    pub series: Vec<Series>,
    /// Height of the plotting area, px.
    pub height: f64,
    /// Thin reference lines x = c (e.g. the imaginary axis of a pole–zero map).
    pub vlines: Vec<f64>,
    /// Thin reference lines y = c.
    pub hlines: Vec<f64>,
}

impl Panel {
    pub fn new(x: Axis, y: Axis) -> Self {
        Panel {
            x,
            y,
            series: Vec::new(),
            height: 260.0,
            vlines: Vec::new(),
            hlines: Vec::new(),
        }
    }
    pub fn with(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }
    pub fn height(mut self, h: f64) -> Self {
        self.height = h;
        self
    }
}

/// A titled stack of panels.
#[derive(Clone, Debug)]
pub struct Figure {
    pub title: String,
    pub panels: Vec<Panel>,
    pub width: f64,
    /// A line of small print under the title (what a range or a convention is).
    pub note: Option<String>,
}

const LEFT: f64 = 84.0;
const LEGEND: f64 = 230.0;
const GAP: f64 = 18.0;
const TITLE: f64 = 34.0;
const BELOW: f64 = 46.0;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A short stable id from the title, so several figures inlined in one page keep distinct
/// clip-path ids.
fn id_of(s: &str) -> String {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in s.bytes() {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x100000001b3);
    }
    format!("f{:08x}", h as u32)
}

/// A tick label without `-0`, with as many decimals as the step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let v = if v.abs() < step.abs() * 1e-9 { 0.0 } else { v };
    let mag = v.abs();
    if v == 0.0 {
        return "0".into();
    }
    if !(1e-4..1e6).contains(&mag) {
        let s = format!("{v:.1e}");
        return s.replace(".0e", "e");
    }
    let decimals = if step > 0.0 {
        (-step.log10().floor()).max(0.0) as usize
    } else {
        0
    };
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        s
    }
}

/// Ticks for a linear range: steps of 1, 2 or 5 times a power of ten, about six of them.
pub fn linear_ticks(lo: f64, hi: f64) -> (Vec<f64>, f64) {
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return (vec![lo], 1.0);
    }
    let raw = span / 6.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    let ticks = (first..=last).map(|k| k as f64 * step).collect();
    (ticks, step)
}

/// Ticks for a log range: decades, or 1-2-5 within a decade or two, so a short range (the
/// degrees of freedom 2–40 of a convergence plot) is labelled where its data are.
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let (a, b) = (lo.log10(), hi.log10());
    let decades = (a.ceil() as i64..=b.floor() as i64).collect::<Vec<_>>();
    if b - a <= 2.5 {
        let mut t = Vec::new();
        for k in (a.floor() as i64)..=(b.ceil() as i64) {
            for m in [1.0, 2.0, 5.0] {
                let v = m * 10f64.powi(k as i32);
                if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                    t.push(v);
                }
            }
        }
        return t;
    }
    let every = (decades.len() / 8 + 1) as i64;
    decades
        .into_iter()
        .filter(|k| k.rem_euclid(every) == 0)
        .map(|k| 10f64.powi(k as i32))
        .collect()
}

fn log_label(v: f64) -> String {
    let k = v.log10().floor();
    if (-4.0..6.0).contains(&k) {
        let decimals = (-k).max(0.0) as usize;
        format!("{v:.decimals$}")
    } else {
        let m = v / 10f64.powf(k);
        if (m - 1.0).abs() < 1e-9 {
            format!("1e{k}")
        } else {
            format!("{m:.0}e{k}")
        }
    }
}

struct Map {
    scale: Scale,
    lo: f64,
    hi: f64,
    a: f64,
    b: f64,
}

impl Map {
    fn t(&self, v: f64) -> f64 {
        match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log => (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln()),
        }
    }
    fn at(&self, v: f64) -> f64 {
        self.a + (self.b - self.a) * self.t(v)
    }
    fn ok(&self, v: f64) -> bool {
        v.is_finite() && (self.scale == Scale::Linear || v > 0.0)
    }
}

/// The data range of one coordinate, padded by 5 % (linear) or a twentieth of the span in
/// log space; a degenerate range is widened.
fn auto_range(vals: impl Iterator<Item = f64>, scale: Scale) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals {
        if v.is_finite() && (scale == Scale::Linear || v > 0.0) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    match scale {
        Scale::Linear => {
            if !lo.is_finite() {
                (-1.0, 1.0)
            } else if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
                let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
                (lo - d, hi + d)
            } else {
                let pad = 0.05 * (hi - lo);
                (lo - pad, hi + pad)
            }
        }
        Scale::Log => {
            if !lo.is_finite() {
                (0.1, 10.0)
            } else if hi / lo < 1.0 + 1e-9 {
                (lo / 2.0, hi * 2.0)
            } else {
                let f = (hi / lo).powf(0.05);
                (lo / f, hi * f)
            }
        }
    }
}

fn wrap(s: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for w in s.split(' ') {
        if !cur.is_empty() && cur.chars().count() + 1 + w.chars().count() > width {
            lines.push(std::mem::take(&mut cur));
        }
        if !cur.is_empty() {
            cur.push(' ');
        }
        cur.push_str(w);
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

fn marker(out: &mut String, m: Marker, x: f64, y: f64, color: &str) {
    let _ = match m {
        Marker::Cross => write!(
            out,
            r#"<path d="M{:.2},{:.2}l8,8m0,-8l-8,8" stroke="{color}" stroke-width="1.8" fill="none"/>"#,
            x - 4.0,
            y - 4.0
        ),
        Marker::Circle => write!(
            out,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="4.2" stroke="{color}" stroke-width="1.6" fill="none"/>"#
        ),
        Marker::Square => write!(
            out,
            r#"<rect x="{:.2}" y="{:.2}" width="8.4" height="8.4" stroke="{color}" stroke-width="1.6" fill="{color}" fill-opacity="0.35"/>"#,
            x - 4.2,
            y - 4.2
        ),
        Marker::Dot => write!(
            out,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="2.6" fill="{color}"/>"#
        ),
    };
}

impl Figure {
    pub fn new(title: impl Into<String>) -> Self {
        Figure {
            title: title.into(),
            panels: Vec::new(),
            width: 960.0,
            note: None,
        }
    }
    pub fn panel(mut self, p: Panel) -> Self {
        self.panels.push(p);
        self
    }
    pub fn note(mut self, n: impl Into<String>) -> Self {
        self.note = Some(n.into());
        self
    }

    /// The figure as a standalone SVG document (also valid inline in HTML).
    pub fn svg(&self) -> String {
        let id = id_of(&self.title);
        let legend = self
            .panels
            .iter()
            .any(|p| p.series.iter().any(|s| s.name.is_some()));
        let right = if legend { LEGEND } else { 24.0 };
        let (x0, x1) = (LEFT, self.width - right);
        let top = TITLE + if self.note.is_some() { 16.0 } else { 0.0 };
        let height = top
            + self
                .panels
                .iter()
                .map(|p| p.height + GAP + BELOW)
                .sum::<f64>();
        let mut o = String::new();
        let _ = write!(
            o,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{height:.0}" viewBox="0 0 {w} {height:.0}" font-family="{FONT}" font-size="12">"#,
            w = self.width
        );
        let _ = write!(
            o,
            r##"<rect width="100%" height="100%" fill="#ffffff"/><text class="title" x="{:.2}" y="22" text-anchor="middle" font-size="16">{}</text>"##,
            self.width / 2.0,
            esc(&self.title)
        );
        if let Some(n) = &self.note {
            let _ = write!(
                o,
                r##"<text class="note" x="{:.2}" y="40" text-anchor="middle" font-size="11" fill="#444444">{}</text>"##,
                self.width / 2.0,
                esc(n)
            );
        }
        let mut y = top + GAP;
        for (k, p) in self.panels.iter().enumerate() {
            self.draw_panel(&mut o, p, &format!("{id}p{k}"), (x0, x1), y, legend);
            y += p.height + GAP + BELOW;
        }
        o.push_str("</svg>\n");
        o
    }

    fn draw_panel(
        &self,
        o: &mut String,
        p: &Panel,
        clip: &str,
        (x0, x1): (f64, f64),
        y0: f64,
        legend: bool,
    ) {
        let y1 = y0 + p.height;
        let pts = || p.series.iter().flat_map(|s| s.points.iter());
        let xr =
            p.x.range
                .unwrap_or_else(|| auto_range(pts().map(|q| q.0), p.x.scale));
        let yr = p.y.range.unwrap_or_else(|| {
            auto_range(
                pts().map(|q| q.1).chain(p.hlines.iter().copied()),
                p.y.scale,
            )
        });
        let mx = Map {
            scale: p.x.scale,
            lo: xr.0,
            hi: xr.1,
            a: x0,
            b: x1,
        };
        let my = Map {
            scale: p.y.scale,
            lo: yr.0,
            hi: yr.1,
            a: y1,
            b: y0,
        };
        let _ = write!(
            o,
            r#"<clipPath id="{clip}"><rect x="{x0:.2}" y="{y0:.2}" width="{:.2}" height="{:.2}"/></clipPath>"#,
            x1 - x0,
            y1 - y0
        );
        // Grid and ticks.
        let xt: Vec<(f64, String)> = match p.x.scale {
            Scale::Linear => {
                let (t, s) = linear_ticks(xr.0, xr.1);
                t.into_iter().map(|v| (v, tick_label(v, s))).collect()
            }
            Scale::Log => log_ticks(xr.0, xr.1)
                .into_iter()
                .map(|v| (v, log_label(v)))
                .collect(),
        };
        let yt: Vec<(f64, String)> = match p.y.scale {
            Scale::Linear => {
                let (t, s) = linear_ticks(yr.0, yr.1);
                t.into_iter().map(|v| (v, tick_label(v, s))).collect()
            }
            Scale::Log => log_ticks(yr.0, yr.1)
                .into_iter()
                .map(|v| (v, log_label(v)))
                .collect(),
        };
        o.push_str(r##"<g stroke="#e3e3e3" stroke-width="1">"##);
        for (v, _) in &xt {
            let x = mx.at(*v);
            let _ = write!(o, r#"<path d="M{x:.2},{y0:.2}V{y1:.2}"/>"#);
        }
        for (v, _) in &yt {
            let y = my.at(*v);
            let _ = write!(o, r#"<path d="M{x0:.2},{y:.2}H{x1:.2}"/>"#);
        }
        o.push_str("</g>");
        o.push_str(r##"<g stroke="#777777" stroke-width="1">"##);
        for v in &p.vlines {
            if mx.ok(*v) && (xr.0..=xr.1).contains(v) {
                let x = mx.at(*v);
                let _ = write!(o, r#"<path d="M{x:.2},{y0:.2}V{y1:.2}"/>"#);
            }
        }
        for v in &p.hlines {
            if my.ok(*v) && (yr.0..=yr.1).contains(v) {
                let y = my.at(*v);
                let _ = write!(o, r#"<path d="M{x0:.2},{y:.2}H{x1:.2}"/>"#);
            }
        }
        o.push_str("</g>");
        o.push_str(r#"<g class="xticks" text-anchor="middle">"#);
        for (v, s) in &xt {
            let _ = write!(
                o,
                r#"<text x="{:.2}" y="{:.2}">{}</text>"#,
                mx.at(*v),
                y1 + 16.0,
                esc(s)
            );
        }
        o.push_str("</g>");
        o.push_str(r#"<g class="yticks" text-anchor="end">"#);
        for (v, s) in &yt {
            let _ = write!(
                o,
                r#"<text x="{:.2}" y="{:.2}">{}</text>"#,
                x0 - 6.0,
                my.at(*v) + 4.0,
                esc(s)
            );
        }
        o.push_str("</g>");
        let _ = write!(
            o,
            r#"<text class="xlabel" x="{:.2}" y="{:.2}" text-anchor="middle" font-size="13">{}</text>"#,
            (x0 + x1) / 2.0,
            y1 + 36.0,
            esc(&p.x.label)
        );
        let (lx, ly) = (18.0, (y0 + y1) / 2.0);
        let _ = write!(
            o,
            r#"<text class="ylabel" x="{lx:.2}" y="{ly:.2}" text-anchor="middle" font-size="13" transform="rotate(-90 {lx:.2} {ly:.2})">{}</text>"#,
            esc(&p.y.label)
        );
        // Data.
        let _ = write!(o, r#"<g clip-path="url(#{clip})">"#);
        for s in &p.series {
            match s.style {
                Style::Line { .. } | Style::Arrow { .. } if !s.points.is_empty() => {
                    let (width, dash) = match s.style {
                        Style::Line { width, dash } => (width, dash),
                        Style::Arrow { width } => (width, false),
                        Style::Points(_) => (1.0, false),
                    };
                    let mut d = String::new();
                    let mut pen = false;
                    let mut last = None;
                    for (a, b) in &s.points {
                        if mx.ok(*a) && my.ok(*b) {
                            let (x, y) = (mx.at(*a), my.at(*b));
                            let _ = write!(d, "{}{x:.2},{y:.2}", if pen { "L" } else { "M" });
                            pen = true;
                            last = Some((x, y));
                        } else {
                            pen = false;
                        }
                    }
                    let dash = if dash {
                        r#" stroke-dasharray="6,4""#
                    } else {
                        ""
                    };
                    let _ = write!(
                        o,
                        r#"<path d="{d}" stroke="{}" stroke-width="{width}" fill="none" stroke-linejoin="round"{dash}/>"#,
                        s.color
                    );
                    if let (Style::Arrow { .. }, Some(_)) = (s.style, last) {
                        // The head sits half way along the visible part (by length on the
                        // page) and points along the series' order.
                        let seg: Vec<(f64, f64)> = s
                            .points
                            .iter()
                            .filter(|(a, b)| mx.ok(*a) && my.ok(*b))
                            .map(|(a, b)| (mx.at(*a), my.at(*b)))
                            .filter(|(x, y)| {
                                (x0 - 1.0..=x1 + 1.0).contains(x)
                                    && (y0 - 1.0..=y1 + 1.0).contains(y)
                            })
                            .collect();
                        let len =
                            |k: usize| (seg[k].0 - seg[k - 1].0).hypot(seg[k].1 - seg[k - 1].1);
                        let total: f64 = (1..seg.len()).map(len).sum();
                        let mut run = 0.0;
                        let mut k = 1;
                        while k < seg.len() && run + len(k) < total / 2.0 {
                            run += len(k);
                            k += 1;
                        }
                        if k < seg.len() && total > 12.0 && len(k) > 0.0 {
                            let (dx, dy) = (seg[k].0 - seg[k - 1].0, seg[k].1 - seg[k - 1].1);
                            let l = dx.hypot(dy);
                            let f = (total / 2.0 - run) / l;
                            let (x, y) = (seg[k - 1].0 + f * dx, seg[k - 1].1 + f * dy);
                            let (ux, uy) = (dx / l, dy / l);
                            let (bx, by) = (x - 10.0 * ux, y - 10.0 * uy);
                            let _ = write!(
                                o,
                                r#"<path d="M{x:.2},{y:.2}L{:.2},{:.2}L{:.2},{:.2}Z" fill="{}"/>"#,
                                bx - 4.5 * uy,
                                by + 4.5 * ux,
                                bx + 4.5 * uy,
                                by - 4.5 * ux,
                                s.color
                            );
                        }
                    }
                }
                Style::Points(m) => {
                    for (a, b) in &s.points {
                        if mx.ok(*a) && my.ok(*b) {
                            marker(o, m, mx.at(*a), my.at(*b), &s.color);
                        }
                    }
                }
                _ => {}
            }
        }
        o.push_str("</g>");
        let _ = write!(
            o,
            r##"<rect x="{x0:.2}" y="{y0:.2}" width="{:.2}" height="{:.2}" fill="none" stroke="#333333"/>"##,
            x1 - x0,
            y1 - y0
        );
        // Legend beside the plotting area, never on the data.
        if legend {
            let lx = x1 + 14.0;
            let mut ly = y0 + 8.0;
            o.push_str(r#"<g class="legend">"#);
            for s in &p.series {
                let Some(name) = &s.name else { continue };
                let cy = ly + 4.0;
                match s.style {
                    Style::Points(m) => marker(o, m, lx + 11.0, cy, &s.color),
                    Style::Line { width, dash } => {
                        let dash = if dash {
                            r#" stroke-dasharray="6,4""#
                        } else {
                            ""
                        };
                        let _ = write!(
                            o,
                            r#"<path d="M{lx:.2},{cy:.2}h22" stroke="{}" stroke-width="{width}"{dash}/>"#,
                            s.color
                        );
                    }
                    Style::Arrow { width } => {
                        let _ = write!(
                            o,
                            r#"<path d="M{lx:.2},{cy:.2}h18" stroke="{c}" stroke-width="{width}"/><path d="M{:.2},{cy:.2}l-7,-4v8Z" fill="{c}"/>"#,
                            lx + 24.0,
                            c = s.color
                        );
                    }
                }
                for line in wrap(name, 29) {
                    let _ = write!(
                        o,
                        r#"<text x="{:.2}" y="{:.2}">{}</text>"#,
                        lx + 30.0,
                        ly + 8.0,
                        esc(&line)
                    );
                    ly += 15.0;
                }
                ly += 4.0;
            }
            o.push_str("</g>");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_negative_zero_tick() {
        let (t, s) = linear_ticks(-0.37, 0.41);
        let labels: Vec<String> = t.iter().map(|v| tick_label(*v, s)).collect();
        assert!(labels.contains(&"0".to_string()), "{labels:?}");
        assert!(
            labels
                .iter()
                .all(|l| l != "-0" && l != "-0.0" && l != "-0.00")
        );
        // A tick computed as −1e−17 (rounding) prints as 0.
        assert_eq!(tick_label(-1e-17, 0.1), "0");
    }

    #[test]
    fn short_log_range_is_labelled_inside() {
        let t = log_ticks(1.6, 50.0);
        assert_eq!(t, vec![2.0, 5.0, 10.0, 20.0, 50.0]);
        let t = log_ticks(0.01, 1e5);
        assert!(t.len() >= 4 && t.iter().all(|v| (0.01..=1e5).contains(v)));
    }

    #[test]
    fn coordinates_are_sub_pixel() {
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|k| (k as f64 * 0.013, (k as f64 * 0.3).sin()))
            .collect();
        let svg = Figure::new("t")
            .panel(
                Panel::new(Axis::linear("t (s)"), Axis::linear("y (m)"))
                    .with(Series::line("y", PALETTE[0], pts)),
            )
            .svg();
        let d = svg.split("d=\"M").nth(4).unwrap_or_default();
        assert!(
            d.split(['L', ',', '"'])
                .take(20)
                .any(|n| n.contains('.') && !n.ends_with(".00")),
            "{d}"
        );
    }
}
