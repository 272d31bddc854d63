//! Derive stage, continuous links: exact polynomials in ξ = x/l over the rationals — the
//! Ritz basis of `ritz(degree = D)` and the cubic Hermite element of `elements(N)`.
//!
//! Everything here is exact (`BigRational`), so the mass and stiffness integrals that the
//! assembly multiplies by ρ lᵏ, EI/lᵏ, … carry no rounding at all.

use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};

/// A polynomial Σ cₖ ξᵏ with exact rational coefficients, lowest power first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Poly(pub Vec<BigRational>);

fn int(n: i64) -> BigRational {
    BigRational::from_integer(BigInt::from(n))
}

impl Poly {
    /// The zero polynomial (no coefficients).
    pub fn zero() -> Poly {
        Poly(Vec::new())
    }

    /// From integer coefficients, lowest power first.
    pub fn from_ints(c: &[i64]) -> Poly {
        Poly(c.iter().map(|&v| int(v)).collect()).trimmed()
    }

    fn trimmed(mut self) -> Poly {
        while self.0.last().is_some_and(Zero::is_zero) {
            self.0.pop();
        }
        self
    }

    /// The sum `self + o`.
    pub fn add(&self, o: &Poly) -> Poly {
        let n = self.0.len().max(o.0.len());
        let z = BigRational::zero();
        Poly(
            (0..n)
                .map(|k| self.0.get(k).unwrap_or(&z) + o.0.get(k).unwrap_or(&z))
                .collect(),
        )
        .trimmed()
    }

    /// Every coefficient multiplied by `c`.
    pub fn scale(&self, c: &BigRational) -> Poly {
        Poly(self.0.iter().map(|a| a * c).collect()).trimmed()
    }

    /// The product `self · o`.
    pub fn mul(&self, o: &Poly) -> Poly {
        if self.0.is_empty() || o.0.is_empty() {
            return Poly::zero();
        }
        let mut c = vec![BigRational::zero(); self.0.len() + o.0.len() - 1];
        for (i, a) in self.0.iter().enumerate() {
            for (j, b) in o.0.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly(c).trimmed()
    }

    /// d/dξ.
    pub fn derivative(&self) -> Poly {
        Poly(
            self.0
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, a)| a * int(k as i64))
                .collect(),
        )
        .trimmed()
    }

    /// The antiderivative that vanishes at ξ = 0: ∫₀^ξ p.
    pub fn antiderivative(&self) -> Poly {
        let mut c = vec![BigRational::zero()];
        c.extend(
            self.0
                .iter()
                .enumerate()
                .map(|(k, a)| a / int(k as i64 + 1)),
        );
        Poly(c).trimmed()
    }

    /// p(1) = Σ cₖ.
    pub fn at_one(&self) -> BigRational {
        self.0.iter().fold(BigRational::zero(), |s, a| s + a)
    }

    /// p(0).
    pub fn at_zero(&self) -> BigRational {
        self.0.first().cloned().unwrap_or_else(BigRational::zero)
    }

    /// ∫₀¹ p dξ = Σ cₖ/(k+1), exact.
    pub fn integral(&self) -> BigRational {
        self.0
            .iter()
            .enumerate()
            .fold(BigRational::zero(), |s, (k, a)| s + a / int(k as i64 + 1))
    }

    /// Degree (0 for the zero polynomial).
    pub fn degree(&self) -> usize {
        self.0.len().saturating_sub(1)
    }
}

/// Binomial coefficient C(n, k) as an exact integer (0 outside 0 ≤ k ≤ n).
fn binomial(n: usize, k: usize) -> BigInt {
    if k > n {
        return BigInt::zero();
    }
    let k = k.min(n - k);
    let mut b = BigInt::one();
    for i in 0..k {
        b = b * BigInt::from(n - i) / BigInt::from(i + 1);
    }
    b
}

/// The shifted Jacobi polynomial Jₙ^α(ξ) = P_n^{(α,0)}(2ξ − 1), orthogonal on [0, 1] with the
/// weight (1 − ξ)^α (α = 0: the shifted Legendre polynomials).
///
/// Formula: Jₙ^α(ξ) = Σ_{m=0}^{n} (−1)^{n−m} C(n, m) C(n+m+α, m) ξᵐ (the hypergeometric form
/// (−1)ⁿ ₂F₁(−n, n+α+1; 1; ξ) of P_n^{(α,0)}(2ξ − 1)), so Jₙ^α(1) = C(n+α, α) and
/// ∫₀¹ (1 − ξ)^α Jₘ^α Jₙ^α dξ = δₘₙ/(2n + α + 1). Exact (integer coefficients).
pub fn jacobi(alpha: usize, n: usize) -> Poly {
    Poly(
        (0..=n)
            .map(|m| {
                let c = binomial(n, m) * binomial(n + m + alpha, m);
                BigRational::from_integer(if (n - m) % 2 == 1 { -c } else { c })
            })
            .collect(),
    )
    .trimmed()
}

/// A polynomial as integer coefficients over one common denominator, for fast exact
/// integrals of products (integer convolutions, a single fraction at the end).
#[derive(Clone, Debug)]
pub struct Scaled {
    num: Vec<BigInt>,
    den: BigInt,
}

impl Scaled {
    /// The same polynomial over the least common denominator of its coefficients.
    pub fn new(p: &Poly) -> Scaled {
        let den = p.0.iter().fold(BigInt::one(), |d, c| {
            num_integer::Integer::lcm(&d, c.denom())
        });
        let num = p.0.iter().map(|c| c.numer() * (&den / c.denom())).collect();
        Scaled { num, den }
    }

    /// ∫₀¹ ξˢ a(ξ) b(ξ) dξ, exact.
    ///
    /// Formula: with a = A/α, b = B/β (A, B integer), the integral is
    /// Σₜ (A∗B)ₜ/(t+s+1) / (αβ) = Σₜ (A∗B)ₜ·(Λ/(t+s+1)) / (Λαβ), Λ = lcm(1 … T+s+1).
    pub fn inner(&self, o: &Scaled, s: usize) -> BigRational {
        if self.num.is_empty() || o.num.is_empty() {
            return BigRational::zero();
        }
        let mut c = vec![BigInt::zero(); self.num.len() + o.num.len() - 1];
        for (i, a) in self.num.iter().enumerate() {
            if a.is_zero() {
                continue;
            }
            for (j, b) in o.num.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        let top = c.len() + s;
        let lcm = (1..=top).fold(BigInt::one(), |d, k| {
            num_integer::Integer::lcm(&d, &BigInt::from(k))
        });
        let sum = c.iter().enumerate().fold(BigInt::zero(), |acc, (t, v)| {
            acc + v * (&lcm / BigInt::from(t + s + 1))
        });
        BigRational::new(sum, lcm * &self.den * &o.den)
    }
}

/// The `ritz(degree = D)` basis: D − 1 polynomials φₙ(ξ), n = 0 … D−2, spanning exactly the
/// polynomials of degree ≤ D with φ(0) = φ'(0) = 0 — the geometric conditions of a link
/// clamped to the rotor frame, and nothing else (Rayleigh–Ritz leaves the tip's natural
/// conditions to the energy, so the basis converges with or without payload inertia).
/// With `moment_free_tip`, D − 2 polynomials that also satisfy φ''(1) = 0 (the seed's
/// chapter V basis; the natural condition of a tip without rotary inertia).
///
/// Construction: φₙ'' = (1 − ξ)ᵃ Jₙ^{2a}(ξ), φₙ = ∫₀^ξ ∫₀^t φₙ'', with a = 0 (shifted
/// Legendre polynomials) for the free tip and a = 1 (P_n^{(2,0)}) for the moment-free one.
/// Every φ'' of the space is (1 − ξ)ᵃ times a polynomial of degree ≤ D − 2 − a, so the Jₙ
/// span it; and ∫φₘ''φₙ'' = ∫(1 − ξ)^{2a} Jₘ^{2a} Jₙ^{2a} is the Jacobi orthogonality, so
/// the stiffness Gram matrix is diagonal, diag(1/(2n + 2a + 1)). That keeps the matrices
/// well conditioned up to D = 30, where the monomial basis ξ², ξ³, … would have a
/// Hilbert-like mass matrix (condition ~10⁴⁰).
pub fn ritz_basis(degree: usize, moment_free_tip: bool) -> Vec<Poly> {
    let (factor, weight, count) = if moment_free_tip {
        (Poly::from_ints(&[1, -1]), 2, degree.saturating_sub(2))
    } else {
        (Poly::from_ints(&[1]), 0, degree.saturating_sub(1))
    };
    (0..count)
        .map(|n| {
            factor
                .mul(&jacobi(weight, n))
                .antiderivative()
                .antiderivative()
        })
        .collect()
}

/// Cubic Hermite shape functions on ξ ∈ [0, 1], without the element length: H₁, H₃ multiply
/// the end deflections, h·H₂ and h·H₄ the end slopes (h the element length).
///
/// H₁ = 1 − 3ξ² + 2ξ³, H₂ = ξ − 2ξ² + ξ³, H₃ = 3ξ² − 2ξ³, H₄ = −ξ² + ξ³.
pub fn hermite() -> [Poly; 4] {
    [
        Poly::from_ints(&[1, 0, -3, 2]),
        Poly::from_ints(&[0, 1, -2, 1]),
        Poly::from_ints(&[0, 0, 3, -2]),
        Poly::from_ints(&[0, 0, -1, 1]),
    ]
}

/// The integrals of one Hermite element in ξ, exact; the assembly supplies the powers of h.
#[derive(Clone, Debug)]
pub struct HermiteIntegrals {
    /// ∫₀¹ Hₐ H_b dξ (the mass matrix is ρ h^{1+σₐ+σ_b} times this).
    pub mass: [[BigRational; 4]; 4],
    /// ∫₀¹ Hₐ'' H_b'' dξ (the stiffness is EI h^{σₐ+σ_b−3} times this).
    pub stiffness: [[BigRational; 4]; 4],
    /// ∫₀¹ Hₐ dξ.
    pub area: [BigRational; 4],
    /// ∫₀¹ ξ Hₐ dξ.
    pub first_moment: [BigRational; 4],
}

/// Exact element integrals of the cubic Hermite functions.
pub fn hermite_integrals() -> HermiteIntegrals {
    let h = hermite();
    let d2: Vec<Poly> = h.iter().map(|p| p.derivative().derivative()).collect();
    let xi = Poly::from_ints(&[0, 1]);
    HermiteIntegrals {
        mass: std::array::from_fn(|a| std::array::from_fn(|b| h[a].mul(&h[b]).integral())),
        stiffness: std::array::from_fn(|a| std::array::from_fn(|b| d2[a].mul(&d2[b]).integral())),
        area: std::array::from_fn(|a| h[a].integral()),
        first_moment: std::array::from_fn(|a| xi.mul(&h[a]).integral()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(n: i64, d: i64) -> BigRational {
        BigRational::new(BigInt::from(n), BigInt::from(d))
    }

    #[test]
    fn jacobi_is_orthogonal_with_its_weight() {
        // Weights (1 − ξ)⁰ and (1 − ξ)², the two the Ritz bases use.
        for (alpha, w) in [
            (0, Poly::from_ints(&[1])),
            (2, Poly::from_ints(&[1, -2, 1])),
        ] {
            for m in 0..8 {
                for n in 0..8 {
                    let g = w.mul(&jacobi(alpha, m)).mul(&jacobi(alpha, n)).integral();
                    let want = if m == n {
                        q(1, (2 * n + alpha + 1) as i64)
                    } else {
                        q(0, 1)
                    };
                    assert_eq!(g, want, "alpha={alpha} m={m} n={n}");
                }
                // The standard normalisation P_n^{(α,0)}(1) = C(n+α, α).
                let n = m as i64;
                let want = if alpha == 0 { 1 } else { (n + 2) * (n + 1) / 2 };
                assert_eq!(jacobi(alpha, m).at_one(), q(want, 1));
            }
        }
        // P₁^{(2,0)}(t) = 3 + 2(t − 1), i.e. J₁ = 4ξ − 1 in ξ; the shifted Legendre
        // P̃₂ = 6ξ² − 6ξ + 1 (any table).
        assert_eq!(jacobi(2, 1), Poly::from_ints(&[-1, 4]));
        assert_eq!(jacobi(0, 2), Poly::from_ints(&[1, -6, 6]));
    }

    #[test]
    fn ritz_basis_satisfies_the_boundary_conditions_and_spans_the_space() {
        for d in 2..=12 {
            let b = ritz_basis(d, false);
            assert_eq!(b.len(), d - 1);
            for (n, p) in b.iter().enumerate() {
                assert_eq!(p.degree(), n + 2);
                assert!(p.at_zero().is_zero());
                assert!(p.derivative().at_zero().is_zero());
            }
            // Degrees n + 2 are distinct, so the D − 1 polynomials are independent, and the
            // space {deg ≤ D, φ(0) = φ'(0) = 0} = span{ξ², …, ξᴰ} has dimension D − 1.
        }
        // The free basis does not impose φ''(1) = 0: φ₀ = ξ²/2 has φ''(1) = 1.
        assert_eq!(
            ritz_basis(2, false),
            [Poly(vec![q(0, 1), q(0, 1), q(1, 2)])]
        );
        for d in 3..=12 {
            let b = ritz_basis(d, true);
            assert_eq!(b.len(), d - 2);
            for (n, p) in b.iter().enumerate() {
                assert_eq!(p.degree(), n + 3);
                assert!(p.at_zero().is_zero());
                assert!(p.derivative().at_zero().is_zero());
                assert!(p.derivative().derivative().at_one().is_zero());
            }
            // Degrees n + 3 are distinct, so the D − 2 polynomials are independent, and the
            // space {deg ≤ D, φ(0) = φ'(0) = φ''(1) = 0} has dimension D − 2: they span it.
        }
        // D = 3: the single shape is ξ²/2 − ξ³/6 (φ'' = 1 − ξ).
        assert_eq!(
            ritz_basis(3, true)[0],
            Poly(vec![q(0, 1), q(0, 1), q(1, 2), q(-1, 6)])
        );
        assert!(ritz_basis(2, true).is_empty());
    }

    /// Both bases have a diagonal stiffness Gram matrix, ∫φₘ''φₙ'' = δₘₙ/(2n + 2a + 1).
    #[test]
    fn ritz_stiffness_is_diagonal() {
        for (mft, a) in [(false, 0), (true, 1)] {
            let b = ritz_basis(14, mft);
            let d2: Vec<Poly> = b.iter().map(|p| p.derivative().derivative()).collect();
            for (m, pm) in d2.iter().enumerate() {
                for (n, pn) in d2.iter().enumerate() {
                    let want = if m == n {
                        q(1, (2 * n + 2 * a + 1) as i64)
                    } else {
                        q(0, 1)
                    };
                    assert_eq!(pm.mul(pn).integral(), want, "mft={mft} m={m} n={n}");
                }
            }
        }
    }

    #[test]
    fn scaled_inner_products_are_the_plain_ones() {
        let b = ritz_basis(9, false);
        let xi = Poly::from_ints(&[0, 1]);
        for p in &b {
            for r in &b {
                let plain = p.mul(r).integral();
                assert_eq!(Scaled::new(p).inner(&Scaled::new(r), 0), plain);
                let moment = xi.mul(p).mul(r).integral();
                assert_eq!(Scaled::new(p).inner(&Scaled::new(r), 1), moment);
            }
        }
    }

    #[test]
    fn hermite_functions_interpolate_end_values_and_slopes() {
        let h = hermite();
        let want = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]];
        for (a, p) in h.iter().enumerate() {
            let d = p.derivative();
            let got = [p.at_zero(), d.at_zero(), p.at_one(), d.at_one()];
            for (k, g) in got.iter().enumerate() {
                assert_eq!(*g, q(want[a][k], 1), "H{} condition {k}", a + 1);
            }
        }
    }
}
