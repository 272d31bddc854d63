//! Fits of synthetic data made here by independent formulas: the modal sum
//! H(iω) = Σₖ (cᵀφₖ)(φₖᵀb)/(ωₖ² − ω² + 2iζₖωₖω) (rigid term (cᵀφ₀)(φ₀ᵀb)/(−ω²)) over a
//! chosen mass-normalised Φ, and the closed-form step responses of its modes for a
//! bang-bang input. The code under test sees only M = Φ⁻ᵀΦ⁻¹, K = Φ⁻ᵀΛΦ⁻¹, b, c.

use super::*;
use nalgebra::{Complex, DMatrix, DVector};

type C64 = Complex<f64>;

/// A reproducible normal generator (xorshift64* and Box–Muller), so the noise is fixed by
/// its seed.
struct Rng(u64);

impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((v >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.uniform(), self.uniform());
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// Rigid mode plus three flexible modes at `omega` with ratios `zeta`.
struct Case {
    phi: DMatrix<f64>,
    omega: [f64; 3],
    zeta: [f64; 3],
    b: DVector<f64>,
    c: DVector<f64>,
}

fn case(set: usize) -> Case {
    match set {
        0 => Case {
            phi: DMatrix::from_row_slice(
                4,
                4,
                &[
                    0.5, 0.4, 0.3, 0.2, //
                    0.5, 0.9, -0.4, -0.5, //
                    0.5, 0.2, 0.8, 0.4, //
                    0.5, -0.6, 0.1, 1.0,
                ],
            ),
            omega: [12.0, 47.0, 130.0],
            zeta: [0.012, 0.025, 0.04],
            b: DVector::from_column_slice(&[1.0, 0.0, 0.0, 0.0]),
            c: DVector::from_column_slice(&[0.2, 0.0, 0.3, 1.0]),
        },
        _ => Case {
            phi: DMatrix::from_row_slice(
                4,
                4,
                &[
                    0.3, 0.7, -0.2, 0.1, //
                    0.3, 0.1, 0.6, -0.3, //
                    0.3, -0.5, 0.3, 0.7, //
                    0.3, 0.2, -0.6, 0.4,
                ],
            ),
            omega: [5.0, 9.0, 31.0],
            zeta: [0.05, 0.008, 0.02],
            b: DVector::from_column_slice(&[1.0, 0.5, 0.0, 0.0]),
            c: DVector::from_column_slice(&[0.0, 0.3, 0.2, 1.0]),
        },
    }
}

impl Case {
    fn model(&self) -> FitModel {
        let inv = self.phi.clone().try_inverse().expect("Φ invertible");
        let lam = DMatrix::from_diagonal(&DVector::from_iterator(
            4,
            [0.0].iter().chain(&self.omega).map(|w| w * w),
        ));
        let m = inv.transpose() * &inv;
        let k = inv.transpose() * lam * &inv;
        FitModel {
            M: (&m + m.transpose()) * 0.5,
            D: DMatrix::zeros(4, 4),
            K: (&k + k.transpose()) * 0.5,
            b: self.b.clone(),
            cq: self.c.clone(),
            cv: DVector::zeros(4),
        }
    }
    /// The same with the output a rate: y = cᵀq̇.
    fn rate_model(&self) -> FitModel {
        let mut m = self.model();
        m.cv = std::mem::replace(&mut m.cq, DVector::zeros(4));
        m
    }
    /// Residues (cᵀφₖ)(φₖᵀb), rigid first.
    fn residues(&self) -> Vec<f64> {
        (0..4)
            .map(|k| self.c.dot(&self.phi.column(k)) * self.phi.column(k).dot(&self.b))
            .collect()
    }
    fn h(&self, w: f64, omega: &[f64; 3]) -> C64 {
        let r = self.residues();
        let mut h = C64::new(r[0], 0.0) / C64::new(-w * w, 0.0);
        for k in 0..3 {
            let wk = omega[k];
            h += r[k + 1] / C64::new(wk * wk - w * w, 2.0 * self.zeta[k] * wk * w);
        }
        h
    }
    fn data(&self, points: usize, lo: f64, hi: f64, noise: f64, seed: u64) -> FrequencyData {
        self.data_at(points, lo, hi, noise, seed, &self.omega)
    }
    fn data_at(
        &self,
        points: usize,
        lo: f64,
        hi: f64,
        noise: f64,
        seed: u64,
        omega: &[f64; 3],
    ) -> FrequencyData {
        let w: Vec<f64> = (0..points)
            .map(|i| lo * (hi / lo).powf(i as f64 / (points - 1) as f64))
            .collect();
        self.data_on(w, noise, seed, omega)
    }
    fn data_on(&self, w: Vec<f64>, noise: f64, seed: u64, omega: &[f64; 3]) -> FrequencyData {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x1000_0001));
        let h = w
            .iter()
            .map(|&x| self.h(x, omega) * C64::new(1.0 + noise * rng.normal(), noise * rng.normal()))
            .collect();
        FrequencyData { omega: w, h }
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// 2 % complex noise (each part of the relative error N(0, 0.02²)), 1500 log-spaced points
/// from 0.5 ω₁ to 2 ω₃, ten seeds per set: every ratio within 2 %, and the error within five
/// of its stated standard deviations.
#[test]
fn noisy_modal_sums_give_every_ratio_within_two_percent() {
    for set in 0..2 {
        let cs = case(set);
        let model = cs.model();
        let mut worst: f64 = 0.0;
        for seed in 0..10 {
            let data = cs.data(1500, 0.5 * cs.omega[0], 2.0 * cs.omega[2], 0.02, seed);
            let fit = fit_frequency_response(&model, &data, &FitOptions::default()).unwrap();
            assert_eq!(fit.modes.len(), 3);
            for (m, (&z, &w)) in fit.modes.iter().zip(cs.zeta.iter().zip(&cs.omega)) {
                assert!(m.fitted && m.identified, "set {set} seed {seed}: {m:?}");
                assert!(rel(m.model_frequency, w) < 1e-9, "{m:?}");
                let err = rel(m.ratio, z);
                worst = worst.max(err);
                assert!(
                    err < 0.02,
                    "set {set} seed {seed} mode {}: {} vs {z}",
                    m.index,
                    m.ratio
                );
                assert!(
                    (m.ratio - z).abs() < 5.0 * m.sigma,
                    "set {set} seed {seed}: error {} beyond 5σ = {}",
                    m.ratio - z,
                    5.0 * m.sigma
                );
            }
            assert!(
                fit.residual > 0.01 && fit.residual < 0.05,
                "{}",
                fit.residual
            );
        }
        eprintln!("set {set}: worst relative error of a ratio {worst:.2e}");
    }
}

/// The data of `tests/yardstick/lscf.py` (the sets above, 2 % noise, 20 seeds, 1500 points
/// linearly spaced from 0.5 ω₁ to 2 ω₃, as LSCF needs): flexdyn's worst relative error per
/// set, for the comparison stored in `tests/yardstick/`. Run with `--ignored --nocapture`.
#[test]
#[ignore = "yardstick figures, run by hand"]
fn yardstick_on_the_lscf_grid() {
    for set in 0..2 {
        let cs = case(set);
        let (lo, hi) = (0.5 * cs.omega[0], 2.0 * cs.omega[2]);
        let mut worst: f64 = 0.0;
        for seed in 0..20 {
            let w = (0..1500)
                .map(|i| lo + (hi - lo) * i as f64 / 1499.0)
                .collect();
            let data = cs.data_on(w, 0.02, seed, &cs.omega);
            let fit = fit_frequency_response(&cs.model(), &data, &FitOptions::default()).unwrap();
            for (m, &z) in fit.modes.iter().zip(&cs.zeta) {
                assert!(m.identified);
                worst = worst.max(rel(m.ratio, z));
            }
        }
        println!("set {set}: flexdyn worst relative error over 20 seeds {worst:.4}");
    }
}

/// Without noise the ratios come back to the solver's accuracy.
#[test]
fn exact_modal_sums_give_the_ratios_to_solver_accuracy() {
    for set in 0..2 {
        let cs = case(set);
        let data = cs.data(400, 0.5 * cs.omega[0], 2.0 * cs.omega[2], 0.0, 0);
        let fit = fit_frequency_response(&cs.model(), &data, &FitOptions::default()).unwrap();
        for (m, &z) in fit.modes.iter().zip(&cs.zeta) {
            assert!(rel(m.ratio, z) < 1e-6, "set {set}: {} vs {z}", m.ratio);
        }
        assert!(fit.residual < 1e-6, "{}", fit.residual);
    }
}

/// Data whose resonances sit 3 % off the model's: `refine_frequencies` finds them and the
/// ratios stay within 2 %.
#[test]
fn refined_frequencies_recover_shifted_resonances() {
    let cs = case(0);
    let shifted = [cs.omega[0] * 1.03, cs.omega[1] * 0.97, cs.omega[2] * 1.02];
    let data = cs.data_at(
        1500,
        0.5 * cs.omega[0],
        2.0 * cs.omega[2],
        0.01,
        3,
        &shifted,
    );
    let opts = FitOptions {
        refine_frequencies: true,
        ..FitOptions::default()
    };
    let fit = fit_frequency_response(&cs.model(), &data, &opts).unwrap();
    for (k, m) in fit.modes.iter().enumerate() {
        assert!(rel(m.frequency, shifted[k]) < 1e-3, "{m:?}");
        assert!(rel(m.ratio, cs.zeta[k]) < 0.02, "{m:?}");
        assert!(m.identified, "{m:?}");
    }
}

/// A band that stops below the third mode: it is not fitted and says so; the others are.
#[test]
fn a_mode_outside_the_band_is_named_and_keeps_its_prior() {
    let cs = case(0);
    let data = cs.data(800, 6.0, 80.0, 0.01, 1);
    let opts = FitOptions {
        prior: vec![0.03],
        ..FitOptions::default()
    };
    let fit = fit_frequency_response(&cs.model(), &data, &opts).unwrap();
    assert!(fit.modes[0].identified && fit.modes[1].identified);
    let third = &fit.modes[2];
    assert!(!third.fitted && !third.identified);
    assert_eq!(third.ratio, 0.03);
    let w = third.warning.as_deref().unwrap();
    assert!(
        w.contains("mode 3") && w.contains("outside the measured band"),
        "{w}"
    );
    assert_eq!(fit.ratios(&opts.prior)[2], 0.03);
    for k in 0..2 {
        assert!(rel(fit.modes[k].ratio, cs.zeta[k]) < 0.02);
    }
}

/// Pure noise identifies nothing: every mode is flagged, with a warning naming it.
#[test]
fn pure_noise_gives_warnings_not_numbers() {
    let cs = case(0);
    let mut rng = Rng(77);
    let omega: Vec<f64> = (0..600).map(|i| 6.0 * 1.006f64.powi(i)).collect();
    let scale = cs.h(30.0, &cs.omega).norm();
    let h = omega
        .iter()
        .map(|_| C64::new(rng.normal(), rng.normal()) * scale)
        .collect();
    let data = FrequencyData { omega, h };
    let fit = fit_frequency_response(&cs.model(), &data, &FitOptions::default()).unwrap();
    for m in &fit.modes {
        assert!(!m.identified, "{m:?}");
        let w = m.warning.as_deref().unwrap();
        assert!(w.contains(&format!("mode {}", m.index)), "{w}");
    }
    assert!(fit.ratios(&[]).iter().all(|z| *z == 0.0));
}

#[test]
fn bad_grids_and_too_few_points_are_errors() {
    let cs = case(0);
    let mut data = cs.data(50, 6.0, 300.0, 0.0, 0);
    data.omega[10] = data.omega[9];
    assert!(matches!(
        fit_frequency_response(&cs.model(), &data, &FitOptions::default()),
        Err(FitError::BadGrid(_))
    ));
    let few = cs.data(5, 6.0, 300.0, 0.0, 0);
    assert!(matches!(
        fit_frequency_response(&cs.model(), &few, &FitOptions::default()),
        Err(FitError::TooFewPoints { .. })
    ));
    let mut nan = cs.data(50, 6.0, 300.0, 0.0, 0);
    nan.h[3].re = f64::NAN;
    assert!(matches!(
        fit_frequency_response(&cs.model(), &nan, &FitOptions::default()),
        Err(FitError::NonFinite(_))
    ));
    let band = cs.data(50, 200.0, 300.0, 0.0, 0);
    assert!(matches!(
        fit_frequency_response(&cs.model(), &band, &FitOptions::default()),
        Err(FitError::NoModeInBand { .. })
    ));
}

/// Closed-form rate of the step response of a mode per unit residue, i.e. its impulse
/// response e^{−ζωτ} sin(ω_d τ)/ω_d (rigid: τ).
fn step_rate(w: f64, z: f64, t: f64) -> f64 {
    if t < 0.0 {
        return 0.0;
    }
    if w == 0.0 {
        return t;
    }
    let wd = w * (1.0 - z * z).sqrt();
    (-z * w * t).exp() * (wd * t).sin() / wd
}

/// A bang-bang run (8 N·m for 0.2 s, −8 for 0.2 s, then 0), 3 s at 2 ms, a rate output
/// (a tachometer or gyro: the rigid motion stops at 0.4 s, the vibration stays) by the
/// closed-form modal responses, with noise of 1 % of its RMS: every ratio within 5 %.
/// The input's spectrum 8(1 − e^{−0.2iω})²/(iω) vanishes at multiples of 2π/0.2 = 31.4 rad/s,
/// so the highest mode of each set is moved off them (130 → 80, 31 → 45 rad/s): a mode
/// the input does not excite is not identified (and the fit says so, see the last check).
#[test]
fn a_noisy_bang_bang_record_gives_every_ratio_within_five_percent() {
    for set in 0..3 {
        let mut cs = case(set.min(1));
        match set {
            0 => cs.omega[2] = 80.0,
            1 => cs.omega[2] = 45.0,
            _ => {}
        }
        let r = cs.residues();
        let dt = 0.002;
        let n = 1501;
        let mut rng = Rng(11 + set as u64);
        let u: Vec<f64> = (0..n)
            .map(|i| match i {
                0..100 => 8.0,
                100..200 => -8.0,
                _ => 0.0,
            })
            .collect();
        let clean: Vec<f64> = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                let mut y = 0.0;
                for k in 0..4 {
                    let (w, z) = if k == 0 {
                        (0.0, 0.0)
                    } else {
                        (cs.omega[k - 1], cs.zeta[k - 1])
                    };
                    y += r[k]
                        * 8.0
                        * (step_rate(w, z, t) - 2.0 * step_rate(w, z, t - 0.2)
                            + step_rate(w, z, t - 0.4));
                }
                y
            })
            .collect();
        let rms = (clean.iter().map(|y| y * y).sum::<f64>() / n as f64).sqrt();
        let y = clean
            .iter()
            .map(|y| y + 0.01 * rms * rng.normal())
            .collect();
        let data = TimeData { dt, u, y };
        let fit = fit_time_record(&cs.rate_model(), &data, &FitOptions::default()).unwrap();
        if set == 2 {
            // 31 rad/s against the input's zero at 31.4: flagged, not a number.
            let m = &fit.modes[2];
            assert!(!m.identified, "{m:?}");
            assert!(m.warning.as_deref().unwrap().contains("mode 3"), "{m:?}");
            continue;
        }
        for (m, &z) in fit.modes.iter().zip(&cs.zeta) {
            eprintln!(
                "time set {set} mode {}: error {:.2e}",
                m.index,
                rel(m.ratio, z)
            );
            assert!(m.identified, "set {set}: {m:?}");
            assert!(
                rel(m.ratio, z) < 0.05,
                "set {set} mode {}: {} vs {z}",
                m.index,
                m.ratio
            );
        }
        assert!(fit.residual < 0.02, "{}", fit.residual);
    }
}

#[test]
fn significant_digits() {
    assert_eq!(significant(0.0123456789, 4), "0.01235");
    assert_eq!(significant(2.5, 6), "2.5");
    assert_eq!(significant(1234.5678, 3), "1235");
}
