//! Rendering stage for `flexdyn analyze`: the report laid out like the seed's Table 3.1, and
//! Bode plots of the model and of the exact solution.

use flexdyn::Error as Failure;
use flexdyn::analyze::{Bode, Report};
use std::fmt::Write as _;
use std::path::Path;

use super::output::Outputs;
use super::summary::fmt_num;

/// Seven significant digits, as the seed prints its tables.
pub fn g7(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e9).contains(&a) {
        let digits = (7 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.6e}")
    }
}

/// The pose, the holding torques and the static tip displacement of an operating point.
fn operating_point_text(s: &mut String, op: &flexdyn::pose::OperatingPoint) {
    let pose: Vec<String> = op
        .pose
        .iter()
        .map(|(a, v)| format!("{a} = {} rad ({} deg)", g7(*v), g7(v.to_degrees())))
        .collect();
    let _ = writeln!(
        s,
        "\noperating point: {} (static equilibrium: {} Newton steps, relative residual {:.1e})",
        if pose.is_empty() {
            "rest".to_string()
        } else {
            pose.join(", ")
        },
        op.iterations,
        op.residual
    );
    for (name, t) in &op.holding {
        let _ = writeln!(s, "  holding torque {name:<12} {} N·m", g7(*t));
    }
    for (link, dx, dy) in &op.tip_displacement {
        let _ = writeln!(
            s,
            "  static tip displacement of {link}: dx = {} m, dy = {} m",
            g7(*dx),
            g7(*dy)
        );
    }
}

/// Ten significant digits, for polynomial coefficients (the seed prints up to 15).
fn g10(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e12).contains(&a) {
        let digits = (10 - 1 - a.log10().floor() as i32).max(0) as usize;
        format!("{v:.digits$}")
    } else {
        format!("{v:.9e}")
    }
}

fn complex_list(v: &[[f64; 2]]) -> Vec<String> {
    // Pairs are exactly conjugate and adjacent: print each once as a ± b i.
    let mut out = Vec::new();
    let mut i = 0;
    while i < v.len() {
        let [re, im] = v[i];
        // A real part below rounding of the magnitude prints as 0 (the JSON keeps it).
        let re = if re.abs() <= 1e-13 * im.abs() {
            0.0
        } else {
            re
        };
        if im != 0.0 && i + 1 < v.len() && v[i + 1][1] == -im {
            out.push(format!("{} ± {}i", g7(re), g7(im.abs())));
            i += 2;
        } else {
            out.push(
                g7(re)
                    + &if im != 0.0 {
                        format!(" {:+}i", im)
                    } else {
                        String::new()
                    },
            );
            i += 1;
        }
    }
    out
}

fn matrix_text(s: &mut String, name: &str, m: &[Vec<f64>]) {
    let _ = writeln!(s, "  {name}");
    for r in m {
        let cells: Vec<String> = r.iter().map(|x| format!("{:>14}", g7(*x))).collect();
        let _ = writeln!(s, "    {}", cells.join(" "));
    }
}

/// The report laid out like the seed's Table 3.1.
pub fn text(r: &Report) -> String {
    let mut s = String::new();
    if r.state_space.is_none() {
        let _ = writeln!(
            s,
            "model {} — exact solution of the Euler–Bernoulli link (transcendental; undamped: \
             friction and damping are not in it)",
            r.model
        );
    } else {
        let _ = writeln!(
            s,
            "model {} — method {}, {} degrees of freedom",
            r.model, r.method, r.dof
        );
        let _ = writeln!(s, "coordinates: {}", r.coordinates.join(", "));
    }
    if let Some(op) = &r.operating_point {
        operating_point_text(&mut s, op);
    }
    let about = if r.operating_point.is_some() {
        "the operating point: M(q*) q'' + D q' + (K + ∂g/∂q) q = B u"
    } else {
        "rest: M q'' + D q' + K q = B u"
    };
    if r.dof <= 8 && r.state_space.is_some() {
        let _ = writeln!(s, "\nlinearised about {about}");
        for (name, m) in [("M", &r.mass), ("K", &r.stiffness), ("D", &r.damping)] {
            if let Some(m) = m {
                matrix_text(&mut s, name, m);
            }
        }
        if let Some(ss) = &r.state_space {
            let n = r.dof;
            matrix_text(&mut s, "A (lower rows: -M⁻¹K, -M⁻¹D)", &ss.A[n..]);
            let b: Vec<Vec<f64>> = ss.B[n..].to_vec();
            matrix_text(&mut s, "B (lower rows: M⁻¹B)", &b);
        }
    }
    let _ = writeln!(s, "\npoles (shared by every input/output pair)");
    for p in complex_list(&r.poles) {
        let _ = writeln!(s, "  {p}");
    }
    let _ = writeln!(
        s,
        "\nmodes                 frequency (rad/s)   damping ratio"
    );
    for m in &r.modes {
        let _ = writeln!(
            s,
            "                      {:>17}   {:>13}{}",
            g7(m.frequency),
            g7(m.damping_ratio),
            if m.damping_ratio > 1.0 {
                "   (overdamped: two real poles)"
            } else {
                ""
            }
        );
    }
    if r.transfer.is_empty() {
        let _ = writeln!(
            s,
            "(no input/output pair: the model has no `input` or no `output`, so no zeros)"
        );
    }
    let und: Vec<String> = r.undamped_frequencies.iter().map(|w| fmt_num(*w)).collect();
    let _ = writeln!(
        s,
        "undamped natural frequencies (K, M): {} rad/s",
        und.join(", ")
    );
    for n in &r.notes {
        let _ = writeln!(s, "\nnote: {n}");
    }
    for t in &r.transfer {
        let _ = writeln!(s, "\n{} → {}", t.input, t.output);
        let z = complex_list(&t.zeros);
        let _ = writeln!(
            s,
            "  zeros ({}): {}",
            t.zeros.len(),
            if z.is_empty() {
                "none".to_string()
            } else {
                z.join(", ")
            }
        );
        if r.method == "exact" {
            let _ = writeln!(s, "  rigid-body gain (s² G(s) as s → 0): {}", g7(t.gain));
        } else {
            let _ = writeln!(s, "  gain (leading numerator coefficient): {}", g7(t.gain));
        }
        let poly = |c: &Option<Vec<f64>>| {
            c.as_ref().map_or(
                "(overflows f64; see the zeros and poles)".to_string(),
                |c| c.iter().map(|x| g10(*x)).collect::<Vec<_>>().join(", "),
            )
        };
        if r.state_space.is_some() {
            let _ = writeln!(
                s,
                "  numerator χ   (ascending powers of s): [{}]",
                poly(&t.numerator)
            );
            let _ = writeln!(
                s,
                "  denominator γ (ascending, monic):      [{}]",
                poly(&t.denominator)
            );
        }
    }
    s
}

/// Bode plots (magnitude and phase against log frequency) and pole–zero maps, two SVGs per
/// input/output pair named `bode_IN_OUT.svg` and `pz_IN_OUT.svg` (`bode_exact_…`, `pz_exact_…`
/// for the exact solution's), units from the model's signals.
pub fn figures(
    model: &flexdyn::Model,
    r: &Report,
    curves: &[Bode],
    exact: bool,
) -> Result<Vec<(String, String)>, Failure> {
    let (tag, file, pz) = if exact {
        (" (exact)", "bode_exact", "pz_exact")
    } else {
        ("", "bode", "pz")
    };
    let mut out = Vec::new();
    for b in curves {
        let zeros = r
            .transfer
            .iter()
            .find(|t| t.input == b.input && t.output == b.output)
            .map_or(&[][..], |t| &t.zeros[..]);
        let unit = super::units::transfer(model, &b.input, &b.output);
        let svg = super::plot::bode_svg(
            &format!("{}{tag}: {} → {}", r.model, b.input, b.output),
            &unit,
            &b.omega,
            &b.magnitude_db,
            &b.phase_deg,
            &r.poles,
            zeros,
        )
        .map_err(Failure::Numeric)?;
        out.push((format!("{file}_{}_{}.svg", b.input, b.output), svg));
        let svg = super::plot::pole_zero_svg(
            &format!(
                "{}{tag}: poles and zeros of {} → {}",
                r.model, b.input, b.output
            ),
            &r.poles,
            zeros,
        );
        out.push((format!("{pz}_{}_{}.svg", b.input, b.output), svg));
    }
    Ok(out)
}

/// [`figures`] staged into `dir` (written when the run commits).
pub fn bode_plots(
    out: &mut Outputs,
    dir: &Path,
    model: &flexdyn::Model,
    r: &Report,
    curves: &[Bode],
    exact: bool,
) -> Result<(), Failure> {
    for (name, svg) in figures(model, r, curves, exact)? {
        out.stage_in(dir, &name, svg);
    }
    Ok(())
}
