//! `fit` end to end: data made from a model with known damping through another route than
//! the fit's (the pipeline's full second-order response with the modal damping matrix, or
//! `simulate --linear`), the written file read back by `analyze`, and bad data.

// The helpers below are test code: a failed step should stop the test where it happened.
#![allow(clippy::unwrap_used)]

use flexdyn::runtime::linear::{SecondOrder, frequency_response};
use nalgebra::Complex;
use std::path::{Path, PathBuf};
use std::process::Command;

const MODES: &str = include_str!("../examples/seed_modes.flex");
const SEED: &str = include_str!("../examples/seed_arm.flex");

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexdyn"))
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("flexdyn-fit-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(src: &str) -> flexdyn::dsl::Model {
    match flexdyn::dsl::load_str("t.flex", src) {
        Ok(l) => l.model,
        Err(e) => panic!("{}", e.render()),
    }
}

/// Deterministic normal numbers (xorshift64*, Box–Muller).
struct Rng(u64);
impl Rng {
    fn normal(&mut self) -> f64 {
        let mut u = || {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// The response of `src`'s pair (input 0, `output`) on `points` log-spaced frequencies,
/// with relative complex noise, as an omega,re,im file.
fn frf_csv(src: &str, output: usize, lo: f64, hi: f64, points: usize, noise: f64, path: &Path) {
    let m = load(src);
    let nm = flexdyn::pipeline::linear_model(&m).unwrap();
    let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).unwrap();
    let mut rng = Rng(0x5eed);
    let mut s = String::from("omega,re,im\n");
    for i in 0..points {
        let w = lo * (hi / lo).powf(i as f64 / (points - 1) as f64);
        let h = frequency_response(&sys, 0, output, w).unwrap()
            * Complex::new(1.0 + noise * rng.normal(), noise * rng.normal());
        s.push_str(&format!("{w:e},{:e},{:e}\n", h.re, h.im));
    }
    std::fs::write(path, s).unwrap();
}

fn json(out: &std::process::Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn modes_of(file: &Path) -> Vec<(f64, f64)> {
    let a = json(
        &bin()
            .arg("analyze")
            .arg(file)
            .arg("--json")
            .output()
            .unwrap(),
    );
    a["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["frequency"].as_f64().unwrap(),
                m["damping_ratio"].as_f64().unwrap(),
            )
        })
        .collect()
}

const TRUTH: [f64; 3] = [0.02, 0.015, 0.03];

fn truth_modes() -> String {
    MODES.replace(
        "modal_damping = [0.01, 0.01, 0.01]",
        "modal_damping = [0.02, 0.015, 0.03]",
    )
}

/// modes(3) of the seed's arm with ratios [0.02, 0.015, 0.03], torque → tip, 1 % noise:
/// the fit of the file (ratios 0.01) gets each within 2 %; `--write` then `analyze` of the
/// written file reports the fitted model's poles, and those of the true model within 2 %.
#[test]
fn fit_write_analyze_round_trip_on_assumed_modes() {
    let d = dir("modes");
    let (data, out, model) = (d.join("frf.csv"), d.join("out.flex"), d.join("m.flex"));
    std::fs::write(&model, MODES).unwrap();
    frf_csv(&truth_modes(), 1, 8.0, 400.0, 3000, 0.01, &data);
    let r = json(
        &bin()
            .args([
                "fit",
                model.to_str().unwrap(),
                "--data",
                data.to_str().unwrap(),
            ])
            .args([
                "--pair",
                "torque:tip",
                "--json",
                "--write",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
    );
    let z: Vec<f64> = r["damping_ratios"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(z.len(), 3);
    for (a, b) in z.iter().zip(TRUTH) {
        assert!((a - b).abs() < 0.02 * b, "{z:?}");
    }
    assert!(r["residual"].as_f64().unwrap() < 0.03);
    // Only the ratios changed in the written file.
    let written = std::fs::read_to_string(&out).unwrap();
    let strip = |s: &str| {
        s.lines()
            .filter(|l| !l.contains("modal_damping"))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(strip(&written), strip(MODES));
    // analyze of the written file: the fitted model's poles.
    let got = modes_of(&out);
    let fitted: Vec<f64> = r["modes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["pole"]["damping_ratio"].as_f64().unwrap())
        .collect();
    let truth_file = d.join("truth.flex");
    std::fs::write(&truth_file, truth_modes()).unwrap();
    let truth = modes_of(&truth_file);
    for k in 0..3 {
        assert!(
            (got[k].1 - fitted[k]).abs() < 1e-4 * fitted[k],
            "{got:?} vs {fitted:?}"
        );
        assert!(
            (got[k].1 - truth[k].1).abs() < 0.02 * truth[k].1,
            "{got:?} vs {truth:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// The seed's lumped arm with its joint damping 0.005·cr: the equivalent joint damping
/// comes back within 3 %, the written file holds it, and its poles are the data's.
#[test]
fn lumped_fit_writes_an_equivalent_joint_damping() {
    let d = dir("lumped");
    let (data, out, model) = (d.join("frf.csv"), d.join("out.flex"), d.join("m.flex"));
    let plain: String = SEED
        .lines()
        .filter(|l| !l.contains("joint_damping"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_ne!(plain, SEED);
    std::fs::write(&model, &plain).unwrap();
    frf_csv(SEED, 1, 8.0, 500.0, 3000, 0.01, &data);
    let r = json(
        &bin()
            .args([
                "fit",
                model.to_str().unwrap(),
                "--data",
                data.to_str().unwrap(),
            ])
            .args([
                "--pair",
                "torque:load_angle",
                "--json",
                "--write",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap(),
    );
    assert_eq!(r["writes"], "joint_damping");
    let c = r["joint_damping"]["value"].as_f64().unwrap();
    let want = 0.005 * 2.56;
    assert!((c - want).abs() < 0.03 * want, "c = {c}, want {want}");
    let written = std::fs::read_to_string(&out).unwrap();
    assert!(written.contains("    joint_damping = "), "{written}");
    let got = modes_of(&out);
    let seed_file = d.join("seed.flex");
    std::fs::write(&seed_file, SEED).unwrap();
    let truth = modes_of(&seed_file);
    for k in 0..3 {
        assert!(
            (got[k].1 - truth[k].1).abs() < 0.03 * truth[k].1,
            "{got:?} vs {truth:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

/// A bang-bang run of the true model by `simulate --linear`, 1 % noise on the load angle:
/// every ratio within 5 %.
#[test]
fn a_noisy_bang_bang_record_from_simulate() {
    let d = dir("time");
    let (truth, csv, noisy, model) = (
        d.join("truth.flex"),
        d.join("run.csv"),
        d.join("noisy.csv"),
        d.join("m.flex"),
    );
    std::fs::write(&truth, truth_modes()).unwrap();
    std::fs::write(&model, MODES).unwrap();
    let st = bin()
        .args([
            "simulate",
            truth.to_str().unwrap(),
            "--linear",
            "--csv",
            csv.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(st.status.success());
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    let col = header.split(',').position(|c| c == "load_angle").unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let rms = (rows.iter().map(|r| r[col] * r[col]).sum::<f64>() / rows.len() as f64).sqrt();
    let mut rng = Rng(42);
    let mut s = format!("{header}\n");
    for r in &rows {
        let v: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(j, x)| {
                let x = if j == col {
                    x + 0.01 * rms * rng.normal()
                } else {
                    *x
                };
                format!("{x:e}")
            })
            .collect();
        s.push_str(&v.join(","));
        s.push('\n');
    }
    std::fs::write(&noisy, s).unwrap();
    let r = json(
        &bin()
            .args([
                "fit",
                model.to_str().unwrap(),
                "--data",
                noisy.to_str().unwrap(),
            ])
            .args(["--pair", "torque:load_angle", "--json"])
            .output()
            .unwrap(),
    );
    assert_eq!(r["data"], "time record");
    let z = r["damping_ratios"].as_array().unwrap();
    for (a, b) in z.iter().zip(TRUTH) {
        let a = a.as_f64().unwrap_or(f64::NAN);
        assert!((a - b).abs() < 0.05 * b, "{z:?}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

fn fit_stderr(data: &str, tag: &str) -> (i32, String) {
    let d = dir(tag);
    let (f, model) = (d.join("data.csv"), d.join("m.flex"));
    std::fs::write(&f, data).unwrap();
    std::fs::write(&model, MODES).unwrap();
    let out = bin()
        .current_dir(&d)
        .args(["fit", "m.flex", "--data", "data.csv"])
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&d);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn rows(n: usize) -> String {
    (1..=n)
        .map(|i| format!("{},1e-3,-2e-3\n", 10.0 * i as f64))
        .collect()
}

/// Each kind of bad data: a clear error at its line and column, exit 2.
#[test]
fn bad_data_is_located_and_exits_2() {
    let bad = format!("omega,re,im\n{}20.5,abc,1\n30,1,nan\n5,1,1\n", rows(1));
    let (code, err) = fit_stderr(&bad, "bad");
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("data.csv:3:6: `abc` in column `re` is not a number"),
        "{err}"
    );
    assert!(
        err.contains("data.csv:4:6: `nan` in column `im` is not a finite number"),
        "{err}"
    );
    assert!(
        err.contains("data.csv:5:1: `omega` = 5 does not increase"),
        "{err}"
    );

    let (code, err) = fit_stderr("omega,re\n1,2\n", "missing");
    assert_eq!(code, 2);
    assert!(err.contains("data.csv:1:1: missing column `im`"), "{err}");

    let (code, err) = fit_stderr(&format!("omega,re,im\n{}", rows(3)), "few");
    assert_eq!(code, 2);
    assert!(err.contains("3 data rows; at least 8 are needed"), "{err}");

    let (code, err) = fit_stderr("t,torque,rotor\n0,1,0\n0.1,1,0\n0.3,1,0\n", "uneven");
    assert_eq!(code, 2);
    assert!(err.contains("data.csv:4:1: time step"), "{err}");

    let (code, err) = fit_stderr("t,torque\n0,1\n", "pair");
    assert_eq!(code, 2);
    assert!(err.contains("missing column `rotor`"), "{err}");

    let (code, err) = fit_stderr("x,y\n", "header");
    assert_eq!(code, 2);
    assert!(err.contains("neither `omega`"), "{err}");
}

/// Pure noise: a warning naming every mode, no number in `damping_ratios`, nothing written.
#[test]
fn pure_noise_warns_and_writes_nothing() {
    let d = dir("noise");
    let (data, out, model) = (d.join("n.csv"), d.join("out.flex"), d.join("m.flex"));
    std::fs::write(&model, MODES).unwrap();
    let mut rng = Rng(9);
    let mut s = String::from("omega,re,im\n");
    for i in 0..500 {
        let w = 10.0 * 1.01f64.powi(i);
        s.push_str(&format!(
            "{w},{:e},{:e}\n",
            1e-3 * rng.normal(),
            1e-3 * rng.normal()
        ));
    }
    std::fs::write(&data, s).unwrap();
    let o = bin()
        .args([
            "fit",
            model.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    let r = json(&o);
    let err = String::from_utf8_lossy(&o.stderr);
    for k in 1..=3 {
        assert!(err.contains(&format!("warning: mode {k} (")), "{err}");
    }
    assert!(
        r["damping_ratios"]
            .as_array()
            .unwrap()
            .iter()
            .all(|v| v.is_null())
    );
    let o = bin()
        .args([
            "fit",
            model.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ])
        .args(["--write", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// A band that ends below the third mode: it is named in a warning and keeps the file's
/// ratio in the written list; a missing `modal_damping` is added on its own line, with the
/// link's indentation, after any comment of the last field's line.
#[test]
fn out_of_band_mode_and_layout_of_an_added_field() {
    let d = dir("band");
    let (data, out, model) = (d.join("frf.csv"), d.join("out.flex"), d.join("m.flex"));
    let src = MODES
        .replace("    modal_damping = [0.01, 0.01, 0.01]\n", "")
        .replace(
            "discretize = modes(3)",
            "discretize = modes(3)   # three modes",
        );
    std::fs::write(&model, &src).unwrap();
    frf_csv(&truth_modes(), 1, 8.0, 100.0, 2000, 0.01, &data);
    let o = bin()
        .args([
            "fit",
            model.to_str().unwrap(),
            "--data",
            data.to_str().unwrap(),
        ])
        .args(["--pair", "torque:tip", "--write", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("warning: mode 3 (148.") && err.contains("outside the measured band"),
        "{err}"
    );
    let written = std::fs::read_to_string(&out).unwrap();
    let line = written
        .lines()
        .find(|l| l.contains("modal_damping"))
        .unwrap()
        .to_string();
    let prev = written
        .lines()
        .take_while(|l| !l.contains("modal_damping"))
        .last()
        .unwrap();
    assert_eq!(prev, "    discretize = modes(3)   # three modes");
    assert!(line.starts_with("    modal_damping = ["), "{line}");
    // Two fitted ratios, then mode 3's prior (0: the file had none).
    let list: Vec<f64> = line
        .split(['[', ']'])
        .nth(1)
        .unwrap()
        .split(',')
        .map(|x| x.trim().parse().unwrap())
        .collect();
    assert_eq!(list.len(), 3, "{line}");
    assert_eq!(list[2], 0.0);
    for k in 0..2 {
        assert!((list[k] - TRUTH[k]).abs() < 0.02 * TRUTH[k], "{line}");
    }
    assert_eq!(written.replace(&format!("\n{line}"), ""), src);
    let _ = std::fs::remove_dir_all(&d);
}

flexdyn::model!("examples/seed_ritz.flex");

/// The same fit from Rust on the model `flexdyn::model!` generated: `FitModel::from_fixed`
/// of its `linear_model` and `structural_damping_matrix` gives the matrices the file's
/// pipeline gives, and the ratios of ritz(5) data with [0.02, 0.03, 0.015] within 2 %.
#[test]
fn a_generated_model_supplies_the_same_fit() {
    use flexdyn::runtime::fit::{FitModel, FitOptions, FrequencyData, fit_frequency_response};
    let p = seed_ritz::Params::default();
    let lm = seed_ritz::linear_model(&p).unwrap();
    let fm = FitModel::from_fixed(&lm, &seed_ritz::structural_damping_matrix(&p), 0, 1).unwrap();
    let src = include_str!("../examples/seed_ritz.flex");
    let pair = flexdyn::fit::Pair {
        input: 0,
        output: 1,
    };
    let prep = flexdyn::fit::prepare(&load(src), pair).unwrap();
    let close = |a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>| {
        assert!((a - b).amax() <= 1e-9 * b.amax(), "{a} vs {b}");
    };
    close(&fm.M, &prep.fit_model.M);
    close(&fm.K, &prep.fit_model.K);
    close(&fm.D, &prep.fit_model.D);
    assert_eq!(fm.cq, prep.fit_model.cq);
    // Four flexible modes (ritz:5 on the geometric conditions); the last ratio repeats.
    let truth = [0.02, 0.03, 0.015, 0.015];
    let m = load(&src.replace(
        "modal_damping = [0.01]",
        "modal_damping = [0.02, 0.03, 0.015]",
    ));
    let nm = flexdyn::pipeline::linear_model(&m).unwrap();
    let sys = SecondOrder::new(nm.m, nm.d, nm.k, nm.b, nm.cq, nm.cv).unwrap();
    let mut rng = Rng(3);
    let omega: Vec<f64> = (0..2000).map(|i| 8.0 * 1.0025f64.powi(i)).collect();
    let h = omega
        .iter()
        .map(|&w| {
            frequency_response(&sys, 0, 1, w).unwrap()
                * Complex::new(1.0 + 0.01 * rng.normal(), 0.01 * rng.normal())
        })
        .collect();
    let data = FrequencyData { omega, h };
    let fit = fit_frequency_response(&fm, &data, &FitOptions::default()).unwrap();
    for m in fit.modes.iter().filter(|m| m.fitted) {
        let z = truth[m.index - 1];
        assert!(m.identified && (m.ratio - z).abs() < 0.02 * z, "{m:?}");
    }
    assert!(fit.modes.iter().filter(|m| m.identified).count() >= 2);
}
