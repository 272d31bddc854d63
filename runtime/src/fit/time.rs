//! Identification stage, time records: the output error of the model's exact response to the
//! recorded input (module docs of [`super`]).

use nalgebra::{DMatrix, DVector};

use super::{
    Fit, FitError, FitModel, FitOptions, MAX_POINTS, MIN_POINTS_PER_UNKNOWN, Modal, Params,
    Residual, TimeData, bounds, conclude, gauss_newton, setup, uncertainties,
};
use crate::sim::expm::expm;

/// Modal damping ratios of `model` fitted to the time record `data` (module docs of
/// [`super`]). The measured band is taken as [2π/T, π/dt] (one period in the record up to
/// the Nyquist frequency).
pub fn fit_time_record(
    model: &FitModel,
    data: &TimeData,
    opts: &FitOptions,
) -> Result<Fit, FitError> {
    let n = data.y.len();
    if data.u.len() != n {
        return Err(FitError::Dimension(format!(
            "{n} output samples but {} input samples",
            data.u.len()
        )));
    }
    if n > MAX_POINTS {
        return Err(FitError::Dimension(format!(
            "{n} samples; at most {MAX_POINTS} are accepted"
        )));
    }
    if !(data.dt.is_finite() && data.dt > 0.0) {
        return Err(FitError::BadGrid(format!(
            "the sample interval is {}: it must be positive",
            data.dt
        )));
    }
    if data.u.iter().chain(&data.y).any(|x| !x.is_finite()) {
        return Err(FitError::NonFinite("the time record"));
    }
    if n < 2 {
        return Err(FitError::TooFewPoints {
            found: n,
            unknowns: 1,
            needed: 2 * MIN_POINTS_PER_UNKNOWN,
        });
    }
    let modal = Modal::new(model)?;
    let duration = data.dt * (n - 1) as f64;
    let (lo, hi) = (
        2.0 * std::f64::consts::PI / duration,
        std::f64::consts::PI / data.dt,
    );
    let (mut p, mut modes) = setup(&modal, opts, lo, hi)?;
    let unknowns = p.count();
    let needed = 2 * MIN_POINTS_PER_UNKNOWN * unknowns;
    if n < needed {
        return Err(FitError::TooFewPoints {
            found: n,
            unknowns,
            needed,
        });
    }
    let rms = (data.y.iter().map(|y| y * y).sum::<f64>() / n as f64).sqrt();
    if rms == 0.0 {
        return Err(FitError::BadGrid(
            "the recorded output is zero throughout: nothing to fit".into(),
        ));
    }
    let mut res = TimeResidual {
        modal: &modal,
        data,
        scale: 1.0 / (rms * (n as f64).sqrt()),
    };
    // Start: each mode's ratio from a log grid, the others held (one sweep, lowest first).
    let grid: Vec<f64> = (0..15)
        .map(|i| 10f64.powf(-3.5 + 0.25 * i as f64))
        .collect();
    for &k in &p.fitted.clone() {
        let mut best = (f64::INFINITY, p.zeta[k]);
        for &z in &grid {
            let mut q = p.clone();
            q.zeta[k] = z;
            let c = cost(&res.eval(&q, false)?.0);
            if c < best.0 {
                best = (c, z);
            }
        }
        p.zeta[k] = best.1;
    }
    let initial = cost(&res.eval(&p, false)?.0);
    let (lb, ub) = bounds(&modal, &p, opts.frequency_range);
    let (iterations, e, j) = gauss_newton(&mut res, &mut p, &lb, &ub, opts.max_iterations)?;
    let sigma = uncertainties(&e, &j);
    let residual = cost(&e).sqrt();
    conclude(&mut modes, &modal, &p, &sigma, residual);
    let fitted_output = res.simulate(&p, false)?.0;
    Ok(Fit {
        modes,
        residual,
        initial_residual: initial.sqrt(),
        iterations,
        fitted_response: Vec::new(),
        fitted_output,
    })
}

fn cost(e: &[f64]) -> f64 {
    e.iter().map(|x| x * x).sum()
}

struct TimeResidual<'a> {
    modal: &'a Modal,
    data: &'a TimeData,
    /// 1/(RMS(y)·√N): the residual is relative to the recorded output's size.
    scale: f64,
}

impl TimeResidual<'_> {
    /// The output at every sample and, with `jac`, its sensitivities (N × p).
    ///
    /// State z = [η; η̇], z' = A z + B u with A = [[0, I], [−Λ, −(D̃₀ + diag(2ωζ))]],
    /// B = [0; β]; each sensitivity sₖ = ∂z/∂θₖ obeys sₖ' = A sₖ + (∂A/∂θₖ) z. All advance
    /// by X ← E X + G uᵢ with [E G] the top block row of exp([[Â h, B̂ h], [0, 0]]).
    fn simulate(
        &self,
        p: &Params,
        jac: bool,
    ) -> Result<(Vec<f64>, Option<DMatrix<f64>>), FitError> {
        let m = self.modal;
        let n = m.dof();
        let ns = 2 * n;
        let np = if jac { p.count() } else { 0 };
        let nf = p.fitted.len();
        let na = ns * (1 + np);
        let mut a = DMatrix::zeros(ns, ns);
        for k in 0..n {
            a[(k, n + k)] = 1.0;
            a[(n + k, k)] = -p.omega[k] * p.omega[k];
            for j in 0..n {
                a[(n + k, n + j)] = -m.d0m[(k, j)];
            }
            a[(n + k, n + k)] -= 2.0 * p.omega[k] * p.zeta[k];
        }
        let h = self.data.dt;
        let mut w = DMatrix::zeros(na + 1, na + 1);
        for blk in 0..=np {
            let o = blk * ns;
            w.view_mut((o, o), (ns, ns)).copy_from(&(&a * h));
        }
        for (c, &k) in p.fitted.iter().enumerate().filter(|_| jac) {
            // ∂A/∂ζₖ: −2ωₖ at (n+k, n+k); ∂A/∂ωₖ: −2ωₖ at (n+k, k), −2ζₖ at (n+k, n+k).
            let o = (1 + c) * ns;
            w[(o + n + k, n + k)] = -2.0 * p.omega[k] * h;
            if p.refine {
                let o = (1 + nf + c) * ns;
                w[(o + n + k, k)] = -2.0 * p.omega[k] * h;
                w[(o + n + k, n + k)] = -2.0 * p.zeta[k] * h;
            }
        }
        for k in 0..n {
            w[(n + k, na)] = m.beta[k] * h;
        }
        let ew = expm(&w)?;
        let e = ew.view((0, 0), (na, na)).into_owned();
        let g: DVector<f64> = ew.column(na).rows(0, na).into_owned();
        let c: Vec<f64> = m.gq.iter().chain(&m.gv).copied().collect();
        let samples = self.data.y.len();
        let mut x = DVector::zeros(na);
        let mut y = vec![0.0; samples];
        let mut jm = jac.then(|| DMatrix::zeros(samples, np));
        let mut next = DVector::zeros(na);
        for i in 0..samples {
            y[i] = (0..ns).map(|r| c[r] * x[r]).sum();
            if let Some(jm) = jm.as_mut() {
                for col in 0..np {
                    let o = (1 + col) * ns;
                    jm[(i, col)] = (0..ns).map(|r| c[r] * x[o + r]).sum();
                }
            }
            if i + 1 < samples {
                e.mul_to(&x, &mut next);
                next.axpy(self.data.u[i], &g, 1.0);
                std::mem::swap(&mut x, &mut next);
            }
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(FitError::NonFinite("the model's response"));
        }
        Ok((y, jm))
    }
}

impl Residual for TimeResidual<'_> {
    fn eval(
        &mut self,
        p: &Params,
        jac: bool,
    ) -> Result<(Vec<f64>, Option<DMatrix<f64>>), FitError> {
        let (y, j) = self.simulate(p, jac)?;
        let e = y
            .iter()
            .zip(&self.data.y)
            .map(|(a, b)| (a - b) * self.scale)
            .collect();
        Ok((e, j.map(|j| j * self.scale)))
    }
}
