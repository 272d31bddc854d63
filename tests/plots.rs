//! Every plot kind the command writes, read back as SVG text: each axis label carries a
//! unit, tick labels never read `-0`, text uses the system-safe font stack, curves keep
//! sub-pixel coordinates, legends sit outside the plotting area, every input has its own
//! axis, and the Bode plot marks non-minimum-phase zeros apart.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_flexdyn");

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexdyn_plots_{name}_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch");
    d
}

fn run(args: &[&str]) {
    let out = Command::new(BIN).args(args).output().expect("run flexdyn");
    assert!(
        out.status.success(),
        "flexdyn {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The text of every `<text class="CLASS" …>` element, and of every text inside a
/// `<g class="CLASS">` group.
fn texts(svg: &str, class: &str) -> Vec<String> {
    let mut out = Vec::new();
    let key = format!("class=\"{class}\"");
    for (i, _) in svg.match_indices(&key) {
        let before = &svg[..i];
        let tag = &before[before.rfind('<').expect("tag")..];
        let rest = &svg[i..];
        if tag.starts_with("<text") {
            let s = &rest[rest.find('>').expect(">") + 1..];
            out.push(s[..s.find("</text>").expect("end")].to_string());
        } else {
            let group = &rest[..rest.find("</g>").expect("group end")];
            for t in group.split("<text").skip(1) {
                let s = &t[t.find('>').expect(">") + 1..];
                out.push(s[..s.find("</text>").expect("end")].to_string());
            }
        }
    }
    out
}

const UNITS: &[&str] = &[
    "(s)",
    "(rad)",
    "(rad/s)",
    "(m)",
    "(m/s)",
    "(N·m)",
    "(deg)",
    "(1/s)",
    "(count)",
    "(1)",
    "(kg·m^2)",
    "(dB re 1 rad/(N·m))",
    "(dB re 1 m/(N·m))",
];

/// The checks every figure passes; returns its y-axis labels.
fn check(svg: &str, what: &str) -> Vec<String> {
    check_kind(svg, what, true)
}

/// [`check`], for a figure of curves (`curves`: its paths are checked for sub-pixel
/// coordinates) or of markers only (a pole–zero map: a handful of symbols).
fn check_kind(svg: &str, what: &str, curves: bool) -> Vec<String> {
    assert!(svg.starts_with("<svg"), "{what}");
    assert!(
        svg.contains("font-family=\"DejaVu Sans, Arial, Helvetica, sans-serif\""),
        "{what}: font"
    );
    let (x, y) = (texts(svg, "xlabel"), texts(svg, "ylabel"));
    assert!(!x.is_empty() && x.len() == y.len(), "{what}: {x:?} {y:?}");
    for l in x.iter().chain(&y) {
        assert!(
            UNITS.iter().any(|u| l.ends_with(u)),
            "{what}: axis label without a unit: {l:?}"
        );
    }
    for t in texts(svg, "xticks").iter().chain(&texts(svg, "yticks")) {
        let v: f64 = t.parse().unwrap_or_else(|_| panic!("{what}: tick {t:?}"));
        assert!(!(v == 0.0 && t.starts_with('-')), "{what}: tick {t}");
    }
    // Curves at sub-pixel precision: coordinates with two decimals, not all whole.
    let frac = svg
        .split(['M', 'L', ','])
        .filter_map(|n| n.split(|c: char| !(c.is_ascii_digit() || c == '.')).next())
        .filter(|n| n.contains('.') && !n.ends_with(".00"))
        .count();
    assert!(
        !curves || frac > 20,
        "{what}: {frac} fractional coordinates"
    );
    // The legend begins right of every plotting area's frame.
    let frame_right = svg
        .match_indices("fill=\"none\" stroke=\"#333333\"")
        .map(|(i, _)| {
            let tag = &svg[svg[..i].rfind("<rect").expect("rect")..i];
            let num = |k: &str| -> f64 {
                let s = &tag[tag.find(k).expect(k) + k.len()..];
                s[..s.find('"').expect("q")].parse().expect("num")
            };
            num("x=\"") + num("width=\"")
        })
        .fold(0.0f64, f64::max);
    for g in svg.split("<g class=\"legend\">").skip(1) {
        let g = &g[..g.find("</g>").expect("legend end")];
        for t in g.split("<text x=\"").skip(1) {
            let x: f64 = t[..t.find('"').expect("x")].parse().expect("x");
            assert!(
                x > frame_right,
                "{what}: legend text at x {x} inside {frame_right}"
            );
        }
    }
    y
}

#[test]
fn analyze_bode_and_pole_zero_maps() {
    let d = scratch("analyze");
    run(&[
        "analyze",
        "examples/seed_arm.flex",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    for pair in ["torque_rotor", "torque_load_angle"] {
        let y = check(&read(&d, &format!("bode_{pair}.svg")), pair);
        assert_eq!(y[1], "phase ∠G (deg)");
        check_kind(&read(&d, &format!("pz_{pair}.svg")), pair, false);
    }
    // torque → load_angle has three right-half-plane zeros (the seed's non-minimum-phase
    // tip): marked with their own symbol and legend entry; torque → rotor has none.
    // (The legend wraps the label after "half-plane".)
    let nmp = "(non-minimum phase)";
    assert!(read(&d, "bode_torque_load_angle.svg").contains(nmp));
    assert!(read(&d, "pz_torque_load_angle.svg").contains(nmp));
    assert!(!read(&d, "bode_torque_rotor.svg").contains(nmp));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn simulate_gives_each_input_its_own_axis() {
    let d = scratch("simulate");
    run(&[
        "simulate",
        "examples/two_link.flex",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    let svg = read(&d, "two_link_swing_tip.svg");
    let y = check(&svg, "two_link tip");
    assert_eq!(y, ["tip (m)", "input tau1 (N·m)", "input tau2 (N·m)"]);
    let y = check(&read(&d, "two_link_swing_bend.svg"), "two_link bend");
    assert_eq!(y[0], "bend (rad)");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn compare_convergence_and_overlays() {
    let d = scratch("compare");
    run(&[
        "compare",
        "examples/seed_arm.flex",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    let svg = read(&d, "convergence.svg");
    check(&svg, "convergence");
    // The dof axis is labelled where the data are (2 to 40 dof: 2, 5, 10, 20).
    let ticks = texts(&svg, "xticks");
    for t in ["2", "5", "10", "20"] {
        assert!(ticks.iter().any(|x| x == t), "{ticks:?}");
    }
    check(&read(&d, "bode_overlay_colocated.svg"), "overlay");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sweep_root_locus_and_modes() {
    let d = scratch("sweep");
    run(&[
        "sweep",
        "examples/seed_arm.flex",
        "--param",
        "Ir",
        "--from",
        "1x",
        "--to",
        "100x",
        "--points",
        "30",
        "--log",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    check(&read(&d, "root_locus_Ir_torque_rotor.svg"), "locus");
    let y = check(&read(&d, "modes_Ir.svg"), "modes");
    assert_eq!(y, ["natural frequency |λ| (rad/s)", "damping ratio ζ (1)"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn fit_time_record() {
    let d = scratch("fit");
    let csv = d.join("record.csv");
    run(&[
        "simulate",
        "examples/seed_arm.flex",
        "--csv",
        csv.to_str().expect("utf-8"),
    ]);
    run(&[
        "fit",
        "examples/seed_arm.flex",
        "--data",
        csv.to_str().expect("utf-8"),
        "--pair",
        "torque:load_angle",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    let y = check(&read(&d, "fit_torque_load_angle.svg"), "fit");
    assert_eq!(y, ["load_angle (rad)"]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn fit_frequency_response() {
    let d = scratch("fitf");
    // The model's own response on 200 frequencies, computed through the library.
    let model = flexdyn::load(Path::new("examples/seed_modes.flex"))
        .expect("model")
        .model;
    let nm = flexdyn::pipeline::linear_model(&model).expect("linear");
    let sys = flexdyn::runtime::linear::SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv)
        .expect("system");
    let mut s = String::from("omega,re,im\n");
    for k in 0..200 {
        let w = 2.0 * 300f64.powf(k as f64 / 199.0);
        let h = flexdyn::runtime::linear::frequency_response(&sys, 0, 1, w).expect("response");
        s.push_str(&format!("{w:e},{:e},{:e}\n", h.re, h.im));
    }
    let csv = d.join("frf.csv");
    std::fs::write(&csv, s).expect("write");
    run(&[
        "fit",
        "examples/seed_modes.flex",
        "--data",
        csv.to_str().expect("utf-8"),
        "--pair",
        "torque:tip",
        "--plot",
        d.to_str().expect("utf-8"),
    ]);
    let y = check(&read(&d, "fit_torque_tip.svg"), "fit frf");
    assert_eq!(y, ["|G| (dB re 1 m/(N·m))", "phase ∠G (deg)"]);
    let _ = std::fs::remove_dir_all(&d);
}
