//! Frequency response of a SISO pair, evaluated from the second-order form.

use std::f64::consts::PI;

use nalgebra::DMatrix;

use super::{C64, LinearError, Result, SecondOrder};

/// `G(iω) = (c_q + iω c_v) x`, where `(−ω² M + iω D + K) x = b` is solved by complex LU
/// with partial pivoting. This equals `C (iωI − A)⁻¹ B` but works on the `n×n`
/// dynamic-stiffness matrix (entries of the physical scale) instead of the stiff `2n×2n`
/// state matrix, and never forms `M⁻¹`. A pole on the imaginary axis at `ω` (e.g. `ω = 0`
/// with a rigid-body mode) is [`LinearError::SingularFrequency`].
pub fn frequency_response(
    sys: &SecondOrder,
    input: usize,
    output: usize,
    omega: f64,
) -> Result<C64> {
    if !omega.is_finite() {
        return Err(LinearError::NonFinite {
            name: "omega",
            row: 0,
            col: 0,
        });
    }
    let b = sys.input_column(input)?;
    let (cq, cv) = sys.output_rows(output)?;
    let n = sys.dof();
    let (m, d, k) = (sys.m(), sys.d(), sys.k());
    let p = DMatrix::<C64>::from_fn(n, n, |i, j| {
        C64::new(k[(i, j)] - omega * omega * m[(i, j)], omega * d[(i, j)])
    });
    let rhs = b.map(|x| C64::new(x, 0.0));
    let x = crate::linalg::lu("dynamic stiffness K − ω²M + iωD", p)
        .and_then(|lu| lu.solve_vector(&rhs))
        .map_err(|_| LinearError::SingularFrequency { omega })?;
    let g = (0..n).fold(C64::new(0.0, 0.0), |acc, i| {
        acc + C64::new(cq[i], omega * cv[i]) * x[i]
    });
    if !(g.re.is_finite() && g.im.is_finite()) {
        return Err(LinearError::SingularFrequency { omega });
    }
    Ok(g)
}

/// Frequency response on a grid, with magnitude and unwrapped phase.
#[derive(Debug, Clone, PartialEq)]
pub struct Bode {
    /// Frequencies (rad/s), log-spaced.
    pub omega: Vec<f64>,
    /// `G(iω)`.
    pub response: Vec<C64>,
    /// `|G(iω)|`.
    pub magnitude: Vec<f64>,
    /// `arg G(iω)` in radians, unwrapped: consecutive differences lie in `(−π, π]`; the first
    /// value is the principal argument.
    pub phase: Vec<f64>,
}

impl Bode {
    /// `20 log10 |G|`.
    pub fn magnitude_db(&self) -> Vec<f64> {
        self.magnitude.iter().map(|m| 20.0 * m.log10()).collect()
    }
    /// Unwrapped phase in degrees.
    pub fn phase_deg(&self) -> Vec<f64> {
        self.phase.iter().map(|p| p.to_degrees()).collect()
    }
}

/// Bode data on `points` log-spaced frequencies `ω_k = ω_min (ω_max/ω_min)^{k/(points−1)}`.
pub fn bode(
    sys: &SecondOrder,
    input: usize,
    output: usize,
    omega_min: f64,
    omega_max: f64,
    points: usize,
) -> Result<Bode> {
    if !(omega_min > 0.0 && omega_min.is_finite() && omega_max.is_finite()) {
        return Err(LinearError::InvalidGrid {
            reason: "frequencies must be finite and positive",
        });
    }
    if omega_max <= omega_min || points < 2 {
        return Err(LinearError::InvalidGrid {
            reason: "need omega_max > omega_min and at least 2 points",
        });
    }
    let ratio = (omega_max / omega_min).ln();
    let omega: Vec<f64> = (0..points)
        .map(|k| omega_min * (ratio * k as f64 / (points - 1) as f64).exp())
        .collect();
    let response = omega
        .iter()
        .map(|&w| frequency_response(sys, input, output, w))
        .collect::<Result<Vec<_>>>()?;
    let magnitude = response.iter().map(|g| g.norm()).collect();
    let phase = unwrap_phase(&response);
    Ok(Bode {
        omega,
        response,
        magnitude,
        phase,
    })
}

/// Unwraps `arg g_k`: `φ_k = φ_{k−1} + wrap(arg g_k − arg g_{k−1})`, `wrap` into `(−π, π]`.
pub(crate) fn unwrap_phase(g: &[C64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(g.len());
    let mut prev_arg = 0.0;
    for (k, z) in g.iter().enumerate() {
        let a = z.arg();
        if k == 0 {
            out.push(a);
        } else {
            let mut delta = a - prev_arg;
            while delta > PI {
                delta -= 2.0 * PI;
            }
            while delta <= -PI {
                delta += 2.0 * PI;
            }
            let last = out[k - 1];
            out.push(last + delta);
        }
        prev_arg = a;
    }
    out
}
