//! Transfer-function polynomials built from poles and zeros. The coefficients are for
//! reporting only: they are never rooted (rooting a high-degree polynomial is
//! catastrophically ill-conditioned — that is why the zeros are computed structurally).

use super::{C64, LinearError, Result, SisoZeros};

/// Real polynomial, coefficients in ascending powers of `s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// The zero polynomial (`[0]`).
    pub fn zero() -> Self {
        Self { coeffs: vec![0.0] }
    }

    /// `leading · Π (s − r_i)`, multiplying real linear factors `(s − r)` and, for each
    /// conjugate pair, the real quadratic `s² − 2 Re r · s + |r|²`, so all arithmetic is
    /// real. The roots must be closed under *exact* conjugation (as the pole and zero
    /// routines of this module deliver them), else [`LinearError::NotConjugateClosed`];
    /// overflow is [`LinearError::NonFiniteResult`].
    pub fn from_roots(roots: &[C64], leading: f64) -> Result<Self> {
        let mut used = vec![false; roots.len()];
        let mut coeffs = vec![leading];
        for i in 0..roots.len() {
            if used[i] {
                continue;
            }
            let r = roots[i];
            used[i] = true;
            if r.im == 0.0 {
                // (s − r): new_k = old_{k−1} − r·old_k
                coeffs.push(0.0);
                for k in (0..coeffs.len()).rev() {
                    let prev = if k > 0 { coeffs[k - 1] } else { 0.0 };
                    coeffs[k] = prev - r.re * coeffs[k];
                }
                continue;
            }
            let partner = (0..roots.len())
                .find(|&j| !used[j] && roots[j].re == r.re && roots[j].im == -r.im)
                .ok_or(LinearError::NotConjugateClosed {
                    index: i,
                    re: r.re,
                    im: r.im,
                })?;
            used[partner] = true;
            let p1 = -2.0 * r.re;
            let p0 = r.re * r.re + r.im * r.im;
            // (s² + p1 s + p0): new_k = old_{k−2} + p1·old_{k−1} + p0·old_k
            coeffs.push(0.0);
            coeffs.push(0.0);
            for k in (0..coeffs.len()).rev() {
                let o2 = if k >= 2 { coeffs[k - 2] } else { 0.0 };
                let o1 = if k >= 1 { coeffs[k - 1] } else { 0.0 };
                coeffs[k] = o2 + p1 * o1 + p0 * coeffs[k];
            }
        }
        if let Some(k) = coeffs.iter().position(|c| !c.is_finite()) {
            return Err(LinearError::NonFiniteResult {
                what: "a polynomial coefficient",
                detail: format!(
                    "coefficient of s^{k} of a degree-{} polynomial",
                    roots.len()
                ),
            });
        }
        Ok(Self { coeffs })
    }

    /// Coefficients, ascending powers of `s`.
    pub fn coefficients(&self) -> &[f64] {
        &self.coeffs
    }

    /// Degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.coeffs.len().saturating_sub(1)
    }

    /// Horner evaluation `Σ a_k s^k` (for checks; not used to find roots).
    pub fn eval(&self, s: C64) -> C64 {
        self.coeffs
            .iter()
            .rev()
            .fold(C64::new(0.0, 0.0), |acc, &a| acc * s + a)
    }
}

/// `G(s) = numerator(s) / denominator(s)`, denominator monic `Π(s − p_i)`, numerator
/// `gain · Π(s − z_i)` (the zero polynomial when there is no transfer).
#[derive(Debug, Clone, PartialEq)]
pub struct TransferFunction {
    /// χ(s), ascending powers.
    pub numerator: Polynomial,
    /// γ(s), monic, ascending powers.
    pub denominator: Polynomial,
}

impl TransferFunction {
    /// Builds both polynomials from poles and zeros.
    pub fn from_poles_zeros(poles: &[C64], zeros: &SisoZeros) -> Result<Self> {
        let denominator = Polynomial::from_roots(poles, 1.0)?;
        let numerator = match zeros {
            SisoZeros::NoTransfer => Polynomial::zero(),
            SisoZeros::Zeros(z) => Polynomial::from_roots(&z.zeros, z.gain)?,
        };
        Ok(Self {
            numerator,
            denominator,
        })
    }
}
