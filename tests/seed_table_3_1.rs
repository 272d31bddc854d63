//! The seed's Table 3.1 and §3.3–3.5 (shared/spec/reference-values.md), end to end from
//! examples/seed_arm.flex: A, B, poles, colocated and non-colocated zeros, χ and γ, each to
//! the digits printed.

use flexdyn::analyze::{Report, analyze};
use flexdyn::pipeline::linear_model;

fn report(method: &str) -> Report {
    let src = include_str!("../examples/seed_arm.flex");
    let file = flexdyn::load_str("seed_arm.flex", src).expect("seed arm");
    let m = method
        .parse::<flexdyn::Method>()
        .and_then(|me| me.apply(&file))
        .expect("method")
        .model;
    let nm = linear_model(&m).expect("linear model");
    analyze(&m.name, method, &nm).expect("analysis").0
}

/// What is left of a value the seed prints as a whole number `0` (the rigid pole, γ₀, the
/// imaginary part of a real root): zero in exact arithmetic, rounding here. Absolute, and
/// used only for those.
const PRINTED_ZERO: f64 = 1e-9;

/// The tolerance of a printed value. With decimals: one unit in the last printed digit (the
/// seed truncates as often as it rounds), and at least 1e-9 relative (it prints some values
/// to 15 digits, past what its own arithmetic held: its χ₁ for 3 joints, 909508.21508, is
/// 909508.2157107 exactly — off by 7e-10 relative). Whole numbers are exact by construction:
/// `1` is γ's monic leading coefficient (1e-12 relative), `0` see [`PRINTED_ZERO`].
fn tolerance(printed: &str) -> f64 {
    let v: f64 = printed.parse().expect("number");
    match printed.split_once('.') {
        Some((_, d)) => (10f64.powi(-(d.len() as i32))).max(1e-9 * v.abs()),
        None if v == 0.0 => PRINTED_ZERO,
        None => 1e-12 * v.abs(),
    }
}

fn close(what: &str, got: f64, printed: &str) {
    let want: f64 = printed.parse().expect("number");
    assert!(
        (got - want).abs() <= tolerance(printed),
        "{what}: computed {got}, the seed prints {printed}"
    );
}

fn close_all(what: &str, got: &[f64], printed: &[&str]) {
    assert_eq!(got.len(), printed.len(), "{what}: {got:?}");
    for (i, (g, p)) in got.iter().zip(printed).enumerate() {
        close(&format!("{what}[{i}]"), *g, p);
    }
}

/// Complex values printed as "re ± im": matched one to one (each computed root matches
/// exactly one printed root or conjugate, and each printed one is used once), in any order.
fn close_complex(what: &str, got: &[[f64; 2]], printed: &[(&str, &str)]) {
    let mut want: Vec<(f64, f64, &str, &str)> = Vec::new();
    for (re, im) in printed {
        let (r, i): (f64, f64) = (re.parse().expect("re"), im.parse().expect("im"));
        want.push((r, i, re, im));
        if i != 0.0 {
            want.push((r, -i, re, im));
        }
    }
    assert_eq!(got.len(), want.len(), "{what}: {got:?}");
    let mut used = vec![false; want.len()];
    for [re, im] in got {
        let hits: Vec<usize> = want
            .iter()
            .enumerate()
            .filter(|(_, (r, i, pr, pi))| {
                (re - r).abs() <= tolerance(pr) && (im - i).abs() <= tolerance(pi)
            })
            .map(|(k, _)| k)
            .collect();
        assert!(
            hits.len() == 1,
            "{what}: {re} {im:+}i matches {} of the seed's {printed:?}",
            hits.len()
        );
        assert!(
            !used[hits[0]],
            "{what}: two computed roots match the seed's {:?}",
            want[hits[0]]
        );
        used[hits[0]] = true;
    }
}

fn lower_a(r: &Report) -> Vec<Vec<f64>> {
    let ss = r.state_space.as_ref().expect("state space");
    ss.A[r.dof..].to_vec()
}

fn lower_b(r: &Report) -> Vec<f64> {
    let ss = r.state_space.as_ref().expect("state space");
    ss.B[r.dof..].iter().map(|row| row[0]).collect()
}

#[test]
fn one_joint() {
    let r = report("lumped:1");
    let a = lower_a(&r);
    close_all(
        "A row 3",
        &a[0],
        &["-135.627326", "135.627326", "-3.590406", "0.036299"],
    );
    // The seed truncates -0.0409466 to -0.040946: one unit of its last digit.
    close_all(
        "A row 4",
        &a[1],
        &["152.993383", "-152.993383", "3.7466002", "-0.040946"],
    );
    close_all("B", &lower_b(&r), &["1.388323", "-1.447521"]);
    let t = &r.transfer[0];
    close_all(
        "χ",
        t.numerator.as_deref().expect("χ"),
        &["16.080857", "0.004304", "1.388323"],
    );
    let g = t.denominator.as_deref().expect("γ");
    close_all("γ", g, &["0", "41.166993", "288.631727", "3.631353", "1"]);
    close_complex(
        "poles",
        &r.poles,
        &[("-1.744239", "16.88464"), ("-0.142875", "0"), ("0", "0")],
    );
    close_complex("colocated zeros", &t.zeros, &[("-0.00155", "3.40337")]);
    close_complex(
        "non-colocated zeros",
        &r.transfer[1].zeros,
        &[("3.33454", "0"), ("-3.33157", "0")],
    );
}

#[test]
fn two_joints() {
    let r = report("lumped:2");
    // The seed truncates -2.0278599636 to -2.027859.
    close_all("B", &lower_b(&r), &["2.426333", "-2.027859", "1.664882"]);
    let t = &r.transfer[0];
    close_all(
        "χ",
        t.numerator.as_deref().expect("χ"),
        &[
            "83815.728294",
            "22.432137",
            "9315.154384",
            "1.246537",
            "2.426333",
        ],
    );
    let g = t.denominator.as_deref().expect("γ");
    assert!(g[0].abs() < 1e-6, "γ0 = {}", g[0]);
    close_all(
        "γ",
        &g[1..],
        &[
            "214568.264433",
            "1508079.061412",
            "24250.39665",
            "5162.123564",
            "6.901768",
            "1",
        ],
    );
    close_complex(
        "poles",
        &r.poles,
        &[
            ("-1.01601", "69.56776"),
            ("-2.36358", "17.47175"),
            ("-0.142596", "0"),
            ("0", "0"),
        ],
    );
    close_complex(
        "colocated zeros",
        &t.zeros,
        &[("-0.2563", "61.8878"), ("-0.000603", "3.00316")],
    );
    close_complex(
        "non-colocated zeros",
        &r.transfer[1].zeros,
        &[
            ("58.397899", "0"),
            ("-57.94508", "0"),
            ("-3.856133", "0"),
            ("3.858124", "0"),
        ],
    );
}

#[test]
fn three_joints() {
    let r = report("lumped:3");
    close_all(
        "B",
        &lower_b(&r),
        &["2.6311", "-1.5798", "1.2313", "-1.6031"],
    );
    let t = &r.transfer[0];
    close_all(
        "χ",
        t.numerator.as_deref().expect("χ"),
        &[
            "3398298360.34231",
            "909508.21508",
            "419828485.36846",
            "74907.56738",
            "168676.44462",
            "15.04769",
            "2.63109",
        ],
    );
    let g = t.denominator.as_deref().expect("γ");
    assert!(g[0].abs() < 1e-3, "γ0 = {}", g[0]);
    close_all(
        "γ",
        &g[1..],
        &[
            "8699643802.4497",
            "61219667614.3794",
            "1091144908.6187",
            "214999745.722",
            "470138.4324",
            "65983.9093",
            "12.6186",
            "1",
        ],
    );
    close_complex(
        "poles",
        &r.poles,
        &[
            ("-2.84403", "250.02982"),
            ("-0.74609", "55.64809"),
            ("-2.64794", "17.55971"),
            ("-0.142457", "0"),
            ("0", "0"),
        ],
    );
    close_complex(
        "colocated zeros",
        &t.zeros,
        &[
            ("-2.7439", "248.0051"),
            ("-0.11533", "50.84756"),
            ("-0.000362", "2.84973"),
        ],
    );
    close_complex(
        "non-colocated zeros",
        &r.transfer[1].zeros,
        &[
            ("149.905183", "0"),
            ("-147.926903", "0"),
            ("-72.946103", "0"),
            ("73.423922", "0"),
            ("4.225524", "0"),
            ("-4.2239314", "0"),
        ],
    );
}
