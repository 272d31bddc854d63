//! Rendering stage for `flexdyn compare`: the comparison as a table, its findings, and the
//! convergence and Bode-overlay plots.

use flexdyn::Error as Failure;
use flexdyn::compare::{
    COMPARED, Comparison, LUMPED_SEED_FAMILY, SEED_CHAPTER_V, TIP_COMPARED, findings, is_seed_arm,
    overlays, pct, rel,
};
use flexdyn_dsl::model::Model;
use std::fmt::Write as _;
use std::path::Path;

use super::output::Outputs;

pub fn text(c: &Comparison) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "model {}: every method against the exact solution (undamped)",
        c.model
    );
    let f: Vec<String> = c
        .exact_frequencies
        .iter()
        .map(|w| format!("{w:.6}"))
        .collect();
    let z: Vec<String> = c.exact_zeros.iter().map(|w| format!("{w:.6}")).collect();
    let _ = writeln!(s, "exact free frequencies (rad/s): {}", f.join(", "));
    let _ = writeln!(s, "exact colocated zeros  (rad/s): {}", z.join(", "));
    let tips = c.rows.iter().any(|r| !r.tip_zeros.is_empty());
    if !c.exact_tip_zeros.is_empty() {
        let t: Vec<String> = c
            .exact_tip_zeros
            .iter()
            .map(|w| format!("±{w:.6}"))
            .collect();
        let _ = writeln!(s, "exact tip zeros        (1/s):   {}", t.join(", "));
    }
    let width = c
        .rows
        .iter()
        .map(|r| r.method.chars().count())
        .fold(12, usize::max);
    let _ = writeln!(
        s,
        "\n{:<width$} {:>4}  {:>9} {:>9} {:>9}   {:>9} {:>9} {:>9}  {:>9}",
        "method", "dof", "ω1", "ω2", "ω3", "z1", "z2", "z3", "time"
    );
    let mut family = "";
    for r in &c.rows {
        if r.family != family && r.family == LUMPED_SEED_FAMILY {
            let _ = writeln!(s, "{LUMPED_SEED_FAMILY}:");
        }
        family = &r.family;
        let fe: Vec<String> = r.frequency_errors.iter().map(pct).collect();
        let ze: Vec<String> = r.zero_errors.iter().map(pct).collect();
        let missing = if r.unavailable_outputs.is_empty() {
            String::new()
        } else {
            format!("  (no {})", r.unavailable_outputs.join(", "))
        };
        let _ = writeln!(
            s,
            "{:<width$} {:>4}  {}   {}  {:>7.2}ms{missing}",
            r.method,
            r.dof,
            fe.join(" "),
            ze.join(" "),
            r.seconds * 1e3
        );
    }
    if tips {
        // Tip zeros in their own table: the first non-minimum-phase pair ±σ1 and the next.
        let exact = !c.exact_tip_zeros.is_empty();
        let _ = writeln!(
            s,
            "\ntip-position zeros ±σ (1/s){}\n{:<width$} {:>12} {:>12}",
            if exact {
                ", relative error against exact"
            } else {
                ""
            },
            "method",
            "σ1",
            "σ2"
        );
        for r in &c.rows {
            let cells: Vec<String> = (0..TIP_COMPARED)
                .map(|k| match (r.tip_zeros.get(k), r.tip_zero_errors.get(k)) {
                    (Some(_), Some(e)) if exact => format!("{:>12}", pct(e)),
                    (Some(v), _) => format!("{v:>12.4}"),
                    (None, _) => format!("{:>12}", "—"),
                })
                .collect();
            let _ = writeln!(s, "{:<width$} {}", r.method, cells.join(" "));
        }
    }
    let _ = writeln!(
        s,
        "\n(relative errors (method − exact)/exact; — where the model has fewer modes)"
    );
    for n in &c.notes {
        let _ = writeln!(s, "note: {n}");
    }
    let _ = writeln!(s);
    for f in findings(c) {
        let _ = writeln!(s, "- {f}");
    }
    // The seed's own chapter V figures, as it prints them, beside ours: for its arm only.
    if !is_seed_arm(c) {
        return s;
    }
    let seed = SEED_CHAPTER_V;
    let errs: Vec<String> = seed
        .iter()
        .zip(&c.exact_frequencies)
        .map(|(w, e)| format!("{:+.1}%", 100.0 * rel(*w, *e)))
        .collect();
    let _ = writeln!(
        s,
        "- the seed's chapter V (one quintic element, as printed: {} rad/s) errs by {}: its \
         coordinate q2 carries both the rigid rotation and the shape, so the rotation is counted \
         twice; the ritz rows above are the correct Rayleigh–Ritz model",
        seed.map(|w| format!("{w}")).join(", "),
        errs.join(", ")
    );
    s
}

/// Convergence plot (error of ω1 against degrees of freedom, log–log, one line per method)
/// and colocated Bode overlays of each method's highest order on the exact curve.
pub fn plots(out: &mut Outputs, dir: &Path, model: &Model, c: &Comparison) -> Result<(), Failure> {
    for (name, svg) in figures(model, c)? {
        out.stage_in(dir, &name, svg);
    }
    Ok(())
}

/// The figures of [`plots`] as (file name, SVG).
pub fn figures(model: &Model, c: &Comparison) -> Result<Vec<(String, String)>, Failure> {
    let mut written = Vec::new();
    // The colocated output is the hub's angle, the input its torque.
    let unit = format!(
        "{}/({})",
        super::units::of_dim(flexdyn_dsl::units::Dim::NONE),
        super::units::of_dim(flexdyn_dsl::units::Dim::TORQUE)
    );
    let mut series = Vec::new();
    for fam in ["lumped", LUMPED_SEED_FAMILY, "modes", "ritz", "elements"] {
        for k in 0..COMPARED {
            let pts: Vec<(f64, f64)> = c
                .rows
                .iter()
                .filter(|r| r.family == fam)
                .filter_map(|r| {
                    let e = r.frequency_errors.get(k).copied().flatten()?;
                    (e.abs() > 0.0).then_some((r.dof as f64, e.abs()))
                })
                .collect();
            if pts.len() > 1 {
                series.push((format!("{fam} ω{}", k + 1), pts));
            }
        }
    }
    // The seed's chapter V figures (one quintic element: 4 dof), labelled as the seed's.
    if is_seed_arm(c) {
        series.push((
            "seed ch. V as printed (rotation counted twice)".to_string(),
            SEED_CHAPTER_V
                .iter()
                .zip(&c.exact_frequencies)
                .map(|(w, e)| (4.0, rel(*w, *e).abs()))
                .collect(),
        ));
    }
    let svg = super::plot::convergence_svg(
        &format!(
            "{}: relative frequency error against degrees of freedom",
            c.model
        ),
        &series,
    )
    .map_err(Failure::Numeric)?;
    written.push(("convergence.svg".to_string(), svg));

    let Some(ov) = overlays(model, c)? else {
        return Ok(written);
    };
    let mut best = vec![("exact".to_string(), ov.exact.clone())];
    for (fam, curves) in &ov.families {
        if let Some(last) = curves.last() {
            best.push(last.clone());
        }
        let svg = super::plot::overlay_svg(
            &format!(
                "{}: colocated Bode, {fam} against the exact solution",
                c.model
            ),
            &unit,
            &ov.omega,
            curves,
        )
        .map_err(Failure::Numeric)?;
        // `lumped (seed rule)` → `lumped_seed_rule`: a plain file name.
        let slug: String = fam
            .split(|c: char| !c.is_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect::<Vec<_>>()
            .join("_");
        written.push((format!("bode_overlay_{slug}.svg"), svg));
    }
    let svg = super::plot::overlay_svg(
        &format!(
            "{}: colocated Bode, each method's highest order against the exact solution",
            c.model
        ),
        &unit,
        &ov.omega,
        &best,
    )
    .map_err(Failure::Numeric)?;
    written.push(("bode_overlay_colocated.svg".to_string(), svg));
    Ok(written)
}
