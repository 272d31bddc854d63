//! Identification stage, frequency responses: the relative, log-weighted output error and
//! its equation-error start (module docs of [`super`]).

use nalgebra::{Complex, DMatrix};

use super::{
    Fit, FitError, FitModel, FitOptions, FrequencyData, MAX_POINTS, MIN_POINTS_PER_UNKNOWN, Modal,
    Params, Residual, bounds, conclude, gauss_newton, qp, setup, uncertainties,
};

type C64 = Complex<f64>;

/// Modal damping ratios of `model` fitted to the frequency response `data` (module docs of
/// [`super`] for the formulation, the weights, the uncertainties and the verdicts).
pub fn fit_frequency_response(
    model: &FitModel,
    data: &FrequencyData,
    opts: &FitOptions,
) -> Result<Fit, FitError> {
    check_data(data)?;
    let modal = Modal::new(model)?;
    let (lo, hi) = (data.omega[0], data.omega[data.omega.len() - 1]);
    let (mut p, mut modes) = setup(&modal, opts, lo, hi)?;
    let unknowns = p.count();
    let needed = MIN_POINTS_PER_UNKNOWN * unknowns;
    if data.omega.len() < needed {
        return Err(FitError::TooFewPoints {
            found: data.omega.len(),
            unknowns,
            needed,
        });
    }
    let mut res = FreqResidual::new(&modal, data);
    let start = res.eval(&p, false)?.0;
    for _ in 0..3 {
        equation_error_pass(&mut res, &mut p)?;
    }
    let after_start = res.eval(&p, false)?.0;
    // The equation-error estimate is only a start; should it be worse than the prior, the
    // prior is the better start.
    if cost(&after_start) > cost(&start) || !cost(&after_start).is_finite() {
        let (q, _) = setup(&modal, opts, lo, hi)?;
        p = q;
    }
    let initial = cost(&res.eval(&p, false)?.0);
    let (lb, ub) = bounds(&modal, &p, opts.frequency_range);
    let (iterations, e, j) = gauss_newton(&mut res, &mut p, &lb, &ub, opts.max_iterations)?;
    let sigma = uncertainties(&e, &j);
    let total = data.omega.len() as f64;
    let residual = (cost(&e) / total).sqrt();
    conclude(&mut modes, &modal, &p, &sigma, residual);
    let fitted_response = res.responses(&p)?;
    Ok(Fit {
        modes,
        residual,
        initial_residual: (initial / total).sqrt(),
        iterations,
        fitted_response,
        fitted_output: Vec::new(),
    })
}

fn cost(e: &[f64]) -> f64 {
    e.iter().map(|x| x * x).sum()
}

fn check_data(data: &FrequencyData) -> Result<(), FitError> {
    let n = data.omega.len();
    if data.h.len() != n {
        return Err(FitError::Dimension(format!(
            "{n} frequencies but {} response values",
            data.h.len()
        )));
    }
    if n > MAX_POINTS {
        return Err(FitError::Dimension(format!(
            "{n} frequency points; at most {MAX_POINTS} are accepted"
        )));
    }
    if n < 2 {
        return Err(FitError::TooFewPoints {
            found: n,
            unknowns: 1,
            needed: MIN_POINTS_PER_UNKNOWN,
        });
    }
    for (i, (&w, h)) in data.omega.iter().zip(&data.h).enumerate() {
        if !w.is_finite() {
            return Err(FitError::NonFinite("the frequencies"));
        }
        if !(h.re.is_finite() && h.im.is_finite()) {
            return Err(FitError::NonFinite("the response"));
        }
        if w <= 0.0 {
            return Err(FitError::BadGrid(format!(
                "frequency {} is {w}: frequencies must be positive",
                i + 1
            )));
        }
        if i > 0 && w <= data.omega[i - 1] {
            return Err(FitError::BadGrid(format!(
                "frequency {} ({w}) does not increase",
                i + 1
            )));
        }
        if h.norm() == 0.0 {
            return Err(FitError::BadGrid(format!(
                "the response at ω = {w} is exactly 0 and cannot be weighted relatively"
            )));
        }
    }
    Ok(())
}

/// The relative, log-weighted output error of a frequency response.
struct FreqResidual<'a> {
    modal: &'a Modal,
    omega: &'a [f64],
    h: &'a [C64],
    /// wᵢ² = ℓᵢ / |Hᵢ|² and √ℓᵢ/|Hᵢ|, with ℓ of mean 1.
    w2: Vec<f64>,
    w: Vec<f64>,
}

/// Per-frequency solution of Z x = β and Z y = g (module docs of [`super`]).
struct Point {
    h: C64,
    g: Vec<C64>,
    x: Vec<C64>,
    y: Vec<C64>,
}

impl<'a> FreqResidual<'a> {
    fn new(modal: &'a Modal, data: &'a FrequencyData) -> Self {
        let n = data.omega.len();
        let ln: Vec<f64> = data.omega.iter().map(|w| w.ln()).collect();
        let mut l: Vec<f64> = (0..n)
            .map(|i| {
                let a = if i > 0 { ln[i - 1] } else { ln[i] };
                let b = if i + 1 < n { ln[i + 1] } else { ln[i] };
                0.5 * (b - a)
            })
            .collect();
        let mean = l.iter().sum::<f64>() / n as f64;
        for x in &mut l {
            *x /= mean;
        }
        let w2: Vec<f64> = l
            .iter()
            .zip(&data.h)
            .map(|(l, h)| l / h.norm_sqr())
            .collect();
        let w = w2.iter().map(|x| x.sqrt()).collect();
        FreqResidual {
            modal,
            omega: &data.omega,
            h: &data.h,
            w2,
            w,
        }
    }

    /// Z(ω) x = β, Z(ω) y = g by Woodbury over D̃₀ = U diag(σ) Uᵀ; `None` when singular.
    fn point(&self, p: &Params, w: f64, need_xy: bool) -> Option<Point> {
        let m = self.modal;
        let n = m.dof();
        let iw = C64::new(0.0, w);
        let mut inv = Vec::with_capacity(n);
        let mut g = Vec::with_capacity(n);
        for k in 0..n {
            let wk = p.omega[k];
            let zd = C64::new(wk * wk - w * w, 2.0 * w * wk * p.zeta[k]);
            if zd.norm_sqr() == 0.0 {
                return None;
            }
            inv.push(zd.inv());
            g.push(C64::new(m.gq[k], w * m.gv[k]));
        }
        let a: Vec<C64> = (0..n).map(|k| inv[k] * m.beta[k]).collect();
        let pv: Vec<C64> = (0..n).map(|k| inv[k] * g[k]).collect();
        let mut h: C64 = (0..n).map(|k| g[k] * a[k]).sum();
        let r = m.sigma.len();
        let (mut x, mut y) = (a.clone(), pv.clone());
        if r > 0 {
            // C = diag(1/(iωσ)) + Uᵀ diag(1/Zd) U.
            let mut c = vec![C64::new(0.0, 0.0); r * r];
            for i in 0..r {
                for j in 0..=i {
                    let s: C64 = (0..n).map(|k| inv[k] * (m.u[(k, i)] * m.u[(k, j)])).sum();
                    c[i * r + j] = s;
                    c[j * r + i] = s;
                }
                c[i * r + i] += (iw * m.sigma[i]).inv();
            }
            let ua: Vec<C64> = (0..r)
                .map(|j| (0..n).map(|k| a[k] * m.u[(k, j)]).sum())
                .collect();
            let up: Vec<C64> = (0..r)
                .map(|j| (0..n).map(|k| pv[k] * m.u[(k, j)]).sum())
                .collect();
            let (s, t) = solve2(&mut c, r, ua, up.clone())?;
            h -= (0..r).map(|j| up[j] * s[j]).sum::<C64>();
            if need_xy {
                for k in 0..n {
                    let us: C64 = (0..r).map(|j| s[j] * m.u[(k, j)]).sum();
                    let ut: C64 = (0..r).map(|j| t[j] * m.u[(k, j)]).sum();
                    x[k] -= inv[k] * us;
                    y[k] -= inv[k] * ut;
                }
            }
        }
        Some(Point { h, g, x, y })
    }

    fn responses(&self, p: &Params) -> Result<Vec<C64>, FitError> {
        self.omega
            .iter()
            .map(|&w| {
                self.point(p, w, false)
                    .map(|pt| pt.h)
                    .ok_or(FitError::Singular { omega: w })
            })
            .collect()
    }
}

/// Solves C s = a, C t = b in place (Gaussian elimination with partial pivoting; r is the
/// rank of the physical damping, 1 for a rotor's friction).
fn solve2(
    c: &mut [C64],
    r: usize,
    mut a: Vec<C64>,
    mut b: Vec<C64>,
) -> Option<(Vec<C64>, Vec<C64>)> {
    for col in 0..r {
        let piv =
            (col..r).max_by(|&i, &j| c[i * r + col].norm().total_cmp(&c[j * r + col].norm()))?;
        if c[piv * r + col].norm() == 0.0 {
            return None;
        }
        if piv != col {
            for j in 0..r {
                c.swap(piv * r + j, col * r + j);
            }
            a.swap(piv, col);
            b.swap(piv, col);
        }
        let d = c[col * r + col];
        for i in col + 1..r {
            let f = c[i * r + col] / d;
            for j in col..r {
                let v = c[col * r + j];
                c[i * r + j] -= f * v;
            }
            let (va, vb) = (a[col], b[col]);
            a[i] -= f * va;
            b[i] -= f * vb;
        }
    }
    for col in (0..r).rev() {
        let d = c[col * r + col];
        for j in col + 1..r {
            let v = c[col * r + j];
            let (sa, sb) = (a[j], b[j]);
            a[col] -= v * sa;
            b[col] -= v * sb;
        }
        a[col] /= d;
        b[col] /= d;
    }
    Some((a, b))
}

impl Residual for FreqResidual<'_> {
    /// eᵢ = wᵢ (H(iωᵢ; θ) − Hᵢ) as (Re, Im) rows; ∂H/∂ζₖ = −yₖ (2iωωₖ) xₖ and
    /// ∂H/∂ωₖ = −yₖ (2ωₖ + 2iωζₖ) xₖ (Z is complex symmetric, so gᵀZ⁻¹ = yᵀ).
    fn eval(
        &mut self,
        p: &Params,
        jac: bool,
    ) -> Result<(Vec<f64>, Option<DMatrix<f64>>), FitError> {
        let n = self.omega.len();
        let np = p.count();
        let nf = p.fitted.len();
        let mut e = vec![0.0; 2 * n];
        let mut j = jac.then(|| DMatrix::zeros(2 * n, np));
        for (i, &w) in self.omega.iter().enumerate() {
            let Some(pt) = self.point(p, w, jac) else {
                // A trial on an undamped pole: rejected by its cost.
                e[2 * i] = f64::NAN;
                continue;
            };
            let d = (pt.h - self.h[i]) * self.w[i];
            e[2 * i] = d.re;
            e[2 * i + 1] = d.im;
            if let Some(j) = j.as_mut() {
                for (c, &k) in p.fitted.iter().enumerate() {
                    let xy = pt.x[k] * pt.y[k] * self.w[i];
                    let wk = p.omega[k];
                    let dz = -xy * C64::new(0.0, 2.0 * w * wk);
                    j[(2 * i, c)] = dz.re;
                    j[(2 * i + 1, c)] = dz.im;
                    if p.refine {
                        let dw = -xy * C64::new(2.0 * wk, 2.0 * w * p.zeta[k]);
                        j[(2 * i, nf + c)] = dw.re;
                        j[(2 * i + 1, nf + c)] = dw.im;
                    }
                }
            }
        }
        Ok((e, j))
    }
}

/// One Sanathanan–Koerner pass of the equation error (module docs of [`super`]): for each
/// fitted mode k, (Hᵢ − B_k)(ωₖ² − ωᵢ² + iωᵢd̃ₖₖ + 2iωᵢωₖζₖ) = gₖβₖ with the background B_k
/// and the weight 1/|Zₖₖ| from the current estimate: linear in ζ, bounds 0 ≤ ζ ≤ 1, one
/// convex QP (diagonal, as the modes decouple once their backgrounds are fixed).
fn equation_error_pass(res: &mut FreqResidual, p: &mut Params) -> Result<(), FitError> {
    let m = res.modal;
    let nf = p.fitted.len();
    let mut P = DMatrix::zeros(nf, nf);
    let mut q = vec![0.0; nf];
    for (i, &w) in res.omega.iter().enumerate() {
        let Some(pt) = res.point(p, w, false) else {
            continue;
        };
        for (c, &k) in p.fitted.iter().enumerate() {
            let wk = p.omega[k];
            let own = C64::new(wk * wk - w * w, w * m.d0[k]);
            let zk = own + C64::new(0.0, 2.0 * w * wk * p.zeta[k]);
            let r = pt.g[k] * m.beta[k];
            let term = r / zk;
            let hk = res.h[i] - (pt.h - term);
            let a = hk * C64::new(0.0, 2.0 * w * wk);
            let b = r - hk * own;
            let wt = res.w2[i] / zk.norm_sqr();
            P[(c, c)] += a.norm_sqr() * wt;
            q[c] -= (a.conj() * b).re * wt;
        }
    }
    let lo = vec![0.0; nf];
    let hi = vec![1.0; nf];
    let z = qp::bounded_quadratic(&P, &q, &lo, &hi, "the equation-error start")?;
    for (c, &k) in p.fitted.iter().enumerate() {
        p.zeta[k] = z[c];
    }
    Ok(())
}
