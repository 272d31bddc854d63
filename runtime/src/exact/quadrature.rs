//! Gauss–Legendre quadrature, used to normalise low-λ modes (where the
//! closed-form energy identity cancels) and, in the tests, to check
//! orthogonality independently of any closed form.

use super::ExactError;

/// Gauss–Legendre rule on [−1, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct GaussLegendre {
    /// Nodes, ascending.
    pub nodes: Vec<f64>,
    /// Weights (sum 2).
    pub weights: Vec<f64>,
}

impl GaussLegendre {
    /// n-point rule, 1 ≤ n ≤ 200.
    ///
    /// Formula: nodes are the roots of Pₙ (Newton from the Tricomi guess
    /// cos(π(i − ¼)/(n + ½)), three-term recurrence for Pₙ), weights
    /// wᵢ = 2/((1 − xᵢ²) Pₙ'(xᵢ)²). Tolerance: nodes to |Δx| ≤ 1e-15, so the rule
    /// is exact to rounding for polynomials of degree ≤ 2n − 1.
    pub fn new(n: usize) -> Result<Self, ExactError> {
        if n == 0 || n > 200 {
            return Err(ExactError::InvalidParameter {
                name: "quadrature order",
                value: n as f64,
            });
        }
        let nf = n as f64;
        let mut nodes = vec![0.0; n];
        let mut weights = vec![0.0; n];
        for i in 0..n.div_ceil(2) {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre(n, x);
                dp = d;
                let dx = p / d;
                x -= dx;
                if dx.abs() <= 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre(n, x);
            if d.is_finite() {
                dp = d;
            }
            let w = 2.0 / ((1.0 - x * x) * dp * dp);
            nodes[i] = -x;
            nodes[n - 1 - i] = x;
            weights[i] = w;
            weights[n - 1 - i] = w;
        }
        if n % 2 == 1 {
            nodes[n / 2] = 0.0;
        }
        Ok(Self { nodes, weights })
    }

    /// ∫ₐᵇ f dx split into `panels` equal panels, this rule on each.
    pub fn integrate<F: FnMut(f64) -> f64>(&self, mut f: F, a: f64, b: f64, panels: usize) -> f64 {
        let panels = panels.max(1);
        let h = (b - a) / panels as f64;
        let mut sum = 0.0;
        for p in 0..panels {
            let mid = a + (p as f64 + 0.5) * h;
            for (x, w) in self.nodes.iter().zip(&self.weights) {
                sum += w * f(mid + 0.5 * h * x);
            }
        }
        0.5 * h * sum
    }
}

/// (Pₙ(x), Pₙ'(x)) for |x| < 1.
///
/// Formula: kPₖ = (2k − 1)xPₖ₋₁ − (k − 1)Pₖ₋₂, Pₙ' = n(xPₙ − Pₙ₋₁)/(x² − 1).
/// Tolerance: the recurrence is stable on [−1, 1]; ~n ulp.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    if n == 0 {
        return (1.0, 0.0);
    }
    let nf = n as f64;
    (p1, nf * (x * p1 - p0) / (x * x - 1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_degree_2n_minus_1() {
        for n in [1, 2, 5, 12, 40] {
            let gl = GaussLegendre::new(n).unwrap();
            let deg = 2 * n - 1;
            let got = gl.integrate(|x| x.powi(deg as i32) + x.powi(deg as i32 - 1), 0.0, 1.0, 1);
            let exact = 1.0 / (deg as f64 + 1.0) + 1.0 / deg as f64;
            assert!((got - exact).abs() < 1e-14, "n={n}: {got} vs {exact}");
            let wsum: f64 = gl.weights.iter().sum();
            assert!((wsum - 2.0).abs() < 1e-14);
        }
    }

    #[test]
    fn oscillatory_integral() {
        let gl = GaussLegendre::new(24).unwrap();
        let got = gl.integrate(|x| (50.0 * x).sin().powi(2), 0.0, 1.0, 16);
        let exact = 0.5 - (100.0f64).sin() / 200.0;
        assert!((got - exact).abs() < 1e-14);
    }

    #[test]
    fn rejects_bad_order() {
        assert!(GaussLegendre::new(0).is_err());
    }
}
