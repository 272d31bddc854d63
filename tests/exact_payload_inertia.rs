//! The exact solution with a payload's rotary inertia (issue 10): its tip-position zeros
//! (real pairs ±σ and the imaginary pair ±iω the rotary inertia brings), tip-slope zeros
//! (real pairs, independent of the rotary inertia) and colocated zeros
//! against the roots of the 4×4 boundary determinant in 40-digit arithmetic
//! (tests/reference/hub_beam_tip_zeros.py → .csv, dimensional, classical basis), its poles
//! against tests/reference/hub_beam_tip_inertia.csv; and poles, colocated zeros and tip zeros
//! against cubic elements with Richardson extrapolation (and ritz for the tip zeros).
//! Three arms: the seed's with J_c = 0.05 kg·m², a second one, and the seed's with
//! J_c = 2 kg·m², where the imaginary pair is the lowest tip zero.

use flexdyn::dsl::model::{Discretization, Model};
use flexdyn::pipeline::linear_model;
use flexdyn::runtime::exact::{ExactBeam, TipZeroPair};
use flexdyn::runtime::linear::{Analysis, C64, SecondOrder};
use flexdyn::runtime::modal::natural_frequencies;

/// (set, (Ir, ρ, l, EI, mc, Jc)): the seed's arm with a payload inertia, another arm, and the
/// seed's arm with a heavy one.
const ARMS: [(&str, [f64; 6]); 3] = [
    ("seed_jc", [0.37568, 1.35, 1.61, 77.0, 6.1, 0.05]),
    ("second", [0.05, 3.0, 1.2, 250.0, 2.0, 0.02]),
    ("heavy_jc", [0.37568, 1.35, 1.61, 77.0, 6.1, 2.0]),
];

/// The model file of an arm of `ARMS` (its method is replaced by each test).
fn arm_source(name: &str, p: &[f64; 6]) -> String {
    let [ir, rho, l, ei, mc, jc] = *p;
    format!(
        "model {name}\n\
         link blade {{ length = {l} [m]; mass = {} [kg]; EI = {ei} [N*m^2]; discretize = elements(40) }}\n\
         actuator motor {{ inertia = {ir} [kg*m^2] }}\n\
         payload load {{ mass = {mc} [kg]; inertia = {jc} [kg*m^2] }}\n\
         chain = ground, motor, blade, load\ninput torque = motor.torque\n\
         output rotor = motor.angle\noutput tip = blade.tip.position\noutput slope = blade.tip.slope\n",
        rho * l
    )
}

fn model(src: &str) -> Model {
    flexdyn::dsl::load_str("t.flex", src)
        .unwrap_or_else(|e| panic!("{}", e.render()))
        .model
}

fn beam(p: [f64; 6]) -> ExactBeam {
    ExactBeam::new(p[0], p[1], p[2], p[3], p[4])
        .and_then(|b| b.with_payload_inertia(p[5]))
        .expect("exact beam")
}

fn rel(a: f64, b: f64) -> f64 {
    ((a - b) / b).abs()
}

/// The reference values of one set and kind, index 1 first.
fn reference(file: &str, set: &str, kind: Option<&str>) -> Vec<f64> {
    file.lines()
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let hit = f[0] == set && kind.is_none_or(|k| f[1] == k);
            hit.then(|| f[f.len() - 1].parse().expect("number"))
        })
        .collect()
}

const ZEROS: &str = include_str!("reference/hub_beam_tip_zeros.csv");
const POLES: &str = include_str!("reference/hub_beam_tip_inertia.csv");

fn split(pairs: &[TipZeroPair]) -> (Vec<f64>, Vec<f64>) {
    let mut real = Vec::new();
    let mut imaginary = Vec::new();
    for p in pairs {
        match *p {
            TipZeroPair::Real(x) => real.push(x),
            TipZeroPair::Imaginary(w) => imaginary.push(w),
        }
    }
    (real, imaginary)
}

/// Exact zeros against the 40-digit determinant roots to 1e-12 relative: the six lowest
/// real tip pairs, the one imaginary pair (the script scans the whole axis range and finds
/// exactly one, as the proof in runtime::exact says), seven colocated zeros; poles where the
/// reference has them.
#[test]
fn exact_zeros_are_the_roots_of_the_boundary_determinant() {
    for (set, p) in ARMS {
        let b = beam(p);
        let want_real = reference(ZEROS, set, Some("tip_real"));
        let want_imag = reference(ZEROS, set, Some("tip_imaginary"));
        let want_col = reference(ZEROS, set, Some("colocated"));
        assert_eq!((want_real.len(), want_imag.len()), (6, 1), "{set}");
        // Every pair up to the sixth real one: the imaginary one is among them.
        let (real, imag) = split(&b.tip_zero_pairs(7).expect("tip zeros"));
        assert_eq!(imag.len(), 1, "{set}");
        for (g, w) in real
            .iter()
            .zip(&want_real)
            .chain(imag.iter().zip(&want_imag))
        {
            assert!(rel(*g, *w) < 1e-12, "{set} tip: {g} vs {w}");
        }
        let col = b
            .colocated_zero_frequencies(want_col.len())
            .expect("colocated");
        for (g, w) in col.iter().zip(&want_col) {
            assert!(rel(*g, *w) < 1e-12, "{set} colocated: {g} vs {w}");
        }
        // Tip slope: real pairs only (the script finds no imaginary one), J_c plays no part.
        let want_slope = reference(ZEROS, set, Some("slope_real"));
        assert_eq!(want_slope.len(), 7, "{set}");
        assert!(reference(ZEROS, set, Some("slope_imaginary")).is_empty());
        let slope = b.tip_slope_zeros(7).expect("tip-slope zeros");
        for (g, w) in slope.iter().zip(&want_slope) {
            assert!(rel(*g, *w) < 1e-12, "{set} slope: {g} vs {w}");
        }
        let poles = reference(POLES, set, None);
        if !poles.is_empty() {
            let got = b.pole_frequencies(poles.len()).expect("poles");
            for (g, w) in got.iter().zip(&poles) {
                assert!(rel(*g, *w) < 1e-11, "{set} pole: {g} vs {w}");
            }
        }
    }
}

/// Undamped model of an arm by a method: flexible frequencies, and the zeros of the rotor and
/// tip outputs.
struct Elements {
    frequencies: Vec<f64>,
    rotor: Vec<C64>,
    tip: Vec<C64>,
    slope: Vec<C64>,
}

fn elements(src: &str, n: usize) -> Elements {
    analysed(src, Discretization::Elements(n))
}

fn analysed(src: &str, method: Discretization) -> Elements {
    let m = model(src).with_method(&method);
    let nm = linear_model(&m).expect("linear model");
    let w = natural_frequencies(&nm.m, &nm.k).expect("frequencies");
    let dof = nm.m.nrows();
    let sys = SecondOrder::new(
        nm.m,
        nalgebra::DMatrix::zeros(dof, dof),
        nm.k,
        nm.b,
        nm.cq,
        nm.cv,
    )
    .expect("model");
    let an = Analysis::new(sys).expect("analysis");
    let zeros = |name: &str| {
        let oi = nm.outputs.iter().position(|o| o == name).expect("output");
        an.zeros(0, oi)
            .unwrap_or_else(|e| panic!("{} {}: {name}: {e}", m.name, method.label()))
            .zero_set()
            .expect("transfer")
            .zeros
            .clone()
    };
    Elements {
        frequencies: w[1..].to_vec(),
        rotor: zeros("rotor"),
        tip: zeros("tip"),
        slope: zeros("slope"),
    }
}

fn nearest(zs: &[C64], want: C64) -> C64 {
    *zs.iter()
        .min_by(|a, b| (**a - want).norm().total_cmp(&(**b - want).norm()))
        .expect("a zero")
}

/// Relative errors of z(N2) and of the h⁴ Richardson extrapolation
/// z(N2) + (z(N2) − z(N1))/((N2/N1)⁴ − 1) against exact.
fn richardson(got: [f64; 2], n: [f64; 2], exact: f64) -> (f64, f64) {
    let r4 = (n[1] / n[0]).powi(4);
    (
        rel(got[1], exact),
        rel(got[1] + (got[1] - got[0]) / (r4 - 1.0), exact),
    )
}

/// The tip zeros of a model nearest to those of the exact solution, each checked to lie
/// on the exact zero's axis (real pairs real, the imaginary pair imaginary).
fn tip_nearest(set: &str, tip: &[C64], pairs: &[TipZeroPair]) -> Vec<f64> {
    let mut out = Vec::new();
    for p in pairs {
        let dir = match p {
            TipZeroPair::Real(_) => C64::new(1.0, 0.0),
            TipZeroPair::Imaginary(_) => C64::new(0.0, 1.0),
        };
        for sign in [1.0, -1.0] {
            let z = nearest(tip, dir * (sign * p.modulus()));
            // On the axis to rounding (the runtime returns e.g. 1e-12 + 67.29i).
            assert!(
                (z / dir).im.abs() <= 1e-9 * z.norm(),
                "{set}: {p:?}: {z} off its axis"
            );
            out.push((z / dir).re * sign);
        }
    }
    out
}

/// Cubic elements against exact, poles and colocated zeros: the three lowest of each from
/// elements(16) and elements(32), undamped. elements(32) is within 1e-6 relative (measured
/// 4e-11 to 4e-7: cubic elements converge as h⁴) and the Richardson extrapolation within
/// 1e-8 (measured ≤ 1e-9).
#[test]
fn converged_elements_poles_and_colocated_zeros_agree_with_exact() {
    for (set, p) in ARMS {
        let src = &arm_source(set, &p);
        let b = beam(p);
        let poles = b.pole_frequencies(3).expect("poles");
        let col = b.colocated_zero_frequencies(3).expect("colocated");
        let (e16, e32) = (elements(src, 16), elements(src, 32));
        let check = |what: &str, got: [f64; 2], exact: f64| {
            let (e, r) = richardson(got, [16.0, 32.0], exact);
            eprintln!("{set} {what} {exact:.6}: elements(32) {e:.1e}, Richardson {r:.1e}");
            assert!(e < 1e-6 && r < 1e-8, "{set} {what}: {got:?} vs {exact}");
        };
        for k in 0..3 {
            check("pole", [e16.frequencies[k], e32.frequencies[k]], poles[k]);
        }
        for w in &col {
            let at = |e: &Elements| {
                let z = nearest(&e.rotor, C64::new(0.0, *w));
                assert!(z.re == 0.0, "{set}: colocated {z}");
                z.im
            };
            check("colocated", [at(&e16), at(&e32)], *w);
        }
    }
}

/// Cubic elements against exact, tip zeros: the two lowest real pairs and the imaginary
/// pair (all ± zeros, each on its axis) from elements(8) and elements(12), undamped, where
/// the runtime's zeros of the elements' tip are right (tests/zeros_reference.rs,
/// other_elements12): elements(12) within 5e-4 relative and the h⁴ Richardson extrapolation
/// within 1e-5 (measured on the seed's arm: 8e-6 and 7e-8 at ±39.12, 7e-6 and 2e-7 at
/// ±67.29i, 2e-4 and 5e-6 at ±222.3); and ritz(degree = 14) (exponential convergence)
/// within 1e-7 of exact on the same zeros. Tip slope likewise, its three lowest real pairs,
/// from elements(6) and elements(10) (12 and 20 in the converged test below): within
/// 1e-3 and 5e-5 (measured 1e-8…7e-4 and 7e-11…2.5e-5), ritz(14) within 1e-7.
#[test]
fn elements_and_ritz_tip_zeros_agree_with_exact() {
    for (set, p) in ARMS {
        let src = &arm_source(set, &p);
        let b = beam(p);
        let pairs = b.tip_zero_pairs(3).expect("tip zeros");
        let exact: Vec<f64> = pairs
            .iter()
            .flat_map(|p| [p.modulus(), p.modulus()])
            .collect();
        let e8 = tip_nearest(set, &elements(src, 8).tip, &pairs);
        let e12 = tip_nearest(set, &elements(src, 12).tip, &pairs);
        for k in 0..exact.len() {
            let (e, r) = richardson([e8[k], e12[k]], [8.0, 12.0], exact[k]);
            eprintln!(
                "{set} tip {:.6}: elements(12) {e:.1e}, Richardson {r:.1e}",
                exact[k]
            );
            assert!(e < 5e-4 && r < 1e-5, "{set} tip {}: {e:e} {r:e}", exact[k]);
        }
        let ritz = Discretization::RitzDegree {
            degree: 14,
            moment_free_tip: false,
        };
        let rz = tip_nearest(set, &analysed(src, ritz.clone()).tip, &pairs);
        for (g, w) in rz.iter().zip(&exact) {
            assert!(rel(*g, *w) < 1e-7, "{set} ritz(14) tip {g} vs {w}");
        }
        // Tip slope: the three lowest real pairs.
        let slope: Vec<TipZeroPair> = b
            .tip_slope_zeros(3)
            .expect("tip-slope zeros")
            .into_iter()
            .map(TipZeroPair::Real)
            .collect();
        let e6 = tip_nearest(set, &elements(src, 6).slope, &slope);
        let e10 = tip_nearest(set, &elements(src, 10).slope, &slope);
        for (k, p) in slope.iter().flat_map(|p| [p, p]).enumerate() {
            let (e, r) = richardson([e6[k], e10[k]], [6.0, 10.0], p.modulus());
            eprintln!(
                "{set} slope {:.6}: elements(10) {e:.1e}, Richardson {r:.1e}",
                p.modulus()
            );
            assert!(e < 1e-3 && r < 5e-5, "{set} slope {p:?}: {e:e} {r:e}");
        }
        let rz = tip_nearest(set, &analysed(src, ritz).slope, &slope);
        for (g, p) in rz.iter().zip(slope.iter().flat_map(|p| [p, p])) {
            assert!(
                rel(*g, p.modulus()) < 1e-7,
                "{set} ritz(14) slope {g} vs {p:?}"
            );
        }
    }
}

/// The same with converged elements: tip zeros from elements(32) and (48), tip-slope zeros
/// from elements(12) and (20), each zero found on its exact axis, the finer within 1e-6
/// (tip) and 1e-4 (slope) of exact and the Richardson extrapolation within 1e-8 and 1e-5.
/// The meshes are the coarsest where the third pair's discretisation error meets these
/// (cubic elements converge as h⁴, the extrapolation gains three digits): at elements(40)
/// the third tip pair is 1.7e-6 off (seed_jc ±222.32, second ±465.84, heavy_jc ±229.84;
/// extrapolated from 32 and 40 to 2.2e-9), at elements(16) the third slope pair 1.07e-4
/// (±293.17, ±653.53; extrapolated 1.1e-6). elements(32) and (12) are kept for what they
/// used to get wrong (issue 10): a spurious quartet ±53.31 ± 21.25i in place of ±39.12 on
/// the seed's arm with J_c = 0.05, the lowest slope pair ±17.3667 of the second arm missing;
/// and elements(40) the error "gain -inf" (tip c M⁻¹ b at rounding level).
#[test]
fn converged_elements_tip_zeros_agree_with_exact() {
    for (set, p) in ARMS {
        let src = &arm_source(set, &p);
        let b = beam(p);
        let pairs = b.tip_zero_pairs(3).expect("tip zeros");
        let e32 = tip_nearest(set, &elements(src, 32).tip, &pairs);
        let e48 = tip_nearest(set, &elements(src, 48).tip, &pairs);
        for (k, p) in pairs.iter().flat_map(|p| [p, p]).enumerate() {
            let (e, r) = richardson([e32[k], e48[k]], [32.0, 48.0], p.modulus());
            assert!(e < 1e-6 && r < 1e-8, "{set} tip {p:?}: {e:e} {r:e}");
        }
        let slope: Vec<TipZeroPair> = b
            .tip_slope_zeros(3)
            .expect("tip-slope zeros")
            .into_iter()
            .map(TipZeroPair::Real)
            .collect();
        let e12 = tip_nearest(set, &elements(src, 12).slope, &slope);
        let e20 = tip_nearest(set, &elements(src, 20).slope, &slope);
        for (k, p) in slope.iter().flat_map(|p| [p, p]).enumerate() {
            let (e, r) = richardson([e12[k], e20[k]], [12.0, 20.0], p.modulus());
            assert!(e < 1e-4 && r < 1e-5, "{set} slope {p:?}: {e:e} {r:e}");
        }
    }
}

/// `analyze --method exact` on an arm with payload rotary inertia gives the tip zeros (real
/// and imaginary pairs) beside the poles and colocated zeros, with no note.
#[test]
fn exact_report_has_tip_zeros_with_payload_inertia() {
    let m = model(&arm_source(ARMS[0].0, &ARMS[0].1));
    let r = flexdyn::exact_model::exact_report(&m, 4).expect("report");
    assert!(r.notes.is_empty(), "{:?}", r.notes);
    let tip = r
        .transfer
        .iter()
        .find(|t| t.output == "tip")
        .expect("tip transfer");
    assert_eq!(tip.zeros.len(), 8);
    let imaginary = tip.zeros.iter().filter(|z| z[0] == 0.0).count();
    assert_eq!(imaginary, 2, "{:?}", tip.zeros);
    let want = reference(ZEROS, "seed_jc", Some("tip_imaginary"))[0];
    assert!(tip.zeros.iter().any(|z| rel(z[1], want) < 1e-12));
}
