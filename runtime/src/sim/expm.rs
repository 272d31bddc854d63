//! Simulation stage, kernel: the matrix exponential by scaling and squaring with diagonal
//! Padé approximants (Higham, SIAM J. Matrix Anal. Appl. 26 (2005) 1179–1193, Alg. 2.3).
//!
//! `e^W ≈ r_m(W/2^s)^(2^s)`, `r_m = q_m(W)⁻¹ p_m(W)` the [m/m] Padé approximant, m ∈ {3, 5, 7,
//! 9, 13} and s ≥ 0 chosen from ‖W‖₁ so that the *backward* error is below the unit roundoff
//! u = 2⁻⁵³: the computed result is e^{W+ΔW} with ‖ΔW‖₁ ≤ u‖W‖₁ (in exact arithmetic; the
//! rounding of the squarings adds about 2^s·u relative to ‖e^W‖). For the dissipative,
//! frequency-scaled matrices of [`super::linear`], ‖e^W‖ ≤ 1 and the forward error per
//! step is ≈ (‖W‖₁ + 2^s)·u.

use nalgebra::DMatrix;

use super::{Result, SimError};

// Higham's θ_m are quoted with all the digits of the paper.
#[allow(clippy::excessive_precision)]
/// θ_m of Higham (2005), Table 2.3: the largest ‖W‖₁ for which [m/m] Padé meets u.
const THETA: [(usize, f64); 5] = [
    (3, 1.495_585_217_958_292e-2),
    (5, 2.539_398_330_063_230e-1),
    (7, 9.504_178_996_162_932e-1),
    (9, 2.097_847_961_257_068),
    (13, 5.371_920_351_148_152),
];

/// Coefficients b_k of p_m(x) = Σ b_k x^k (q_m(x) = p_m(−x)).
fn coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[
            17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0,
        ],
        9 => &[
            17643225600.0,
            8821612800.0,
            2075673600.0,
            302702400.0,
            30270240.0,
            2162160.0,
            110880.0,
            3960.0,
            90.0,
            1.0,
        ],
        _ => &[
            64764752532480000.0,
            32382376266240000.0,
            7771770303897600.0,
            1187353796428800.0,
            129060195264000.0,
            10559470521600.0,
            670442572800.0,
            33522128640.0,
            1323241920.0,
            40840800.0,
            960960.0,
            16380.0,
            182.0,
            1.0,
        ],
    }
}

fn norm1(a: &DMatrix<f64>) -> f64 {
    a.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// `e^W` for a square matrix (see the module docs for the accuracy).
pub fn expm(w: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = w.nrows();
    if w.ncols() != n {
        return Err(SimError::Shape {
            what: "matrix exponential (square matrix)",
            expected: n,
            found: w.ncols(),
        });
    }
    let norm = norm1(w);
    if !norm.is_finite() || w.iter().any(|x| !x.is_finite()) {
        return Err(SimError::NonFiniteState { time: 0.0 });
    }
    let id = DMatrix::<f64>::identity(n, n);
    if norm == 0.0 {
        return Ok(id);
    }
    for &(m, theta) in &THETA[..4] {
        if norm <= theta {
            return pade_low(w, m, &id);
        }
    }
    // Scale so that ‖W/2^s‖₁ ≤ θ₁₃.
    let s = (norm / THETA[4].1).log2().ceil().max(0.0) as i32;
    let ws = w * 0.5f64.powi(s);
    let mut r = pade13(&ws, &id)?;
    for _ in 0..s {
        r = &r * &r;
    }
    Ok(r)
}

/// [m/m] Padé for m ≤ 9: U = W Σ_{k odd} b_k W^{k−1}, V = Σ_{k even} b_k W^k, r = (V−U)⁻¹(V+U).
fn pade_low(w: &DMatrix<f64>, m: usize, id: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let b = coefficients(m);
    let w2 = w * w;
    let mut powers = vec![id.clone(), w2.clone()];
    while powers.len() <= m / 2 {
        let next = &powers[powers.len() - 1] * &w2;
        powers.push(next);
    }
    let mut u = DMatrix::zeros(w.nrows(), w.ncols());
    let mut v = DMatrix::zeros(w.nrows(), w.ncols());
    for (k, p) in powers.iter().enumerate() {
        if 2 * k < m {
            u += p * b[2 * k + 1];
        }
        v += p * b[2 * k];
    }
    let u = w * u;
    solve(&(&v - &u), &(&v + &u))
}

/// [13/13] Padé with Higham's grouping (6 products and one solve).
fn pade13(w: &DMatrix<f64>, id: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let b = coefficients(13);
    let w2 = w * w;
    let w4 = &w2 * &w2;
    let w6 = &w4 * &w2;
    let inner_u = &w6 * b[13] + &w4 * b[11] + &w2 * b[9];
    let u = w * (&w6 * inner_u + &w6 * b[7] + &w4 * b[5] + &w2 * b[3] + id * b[1]);
    let inner_v = &w6 * b[12] + &w4 * b[10] + &w2 * b[8];
    let v = &w6 * inner_v + &w6 * b[6] + &w4 * b[4] + &w2 * b[2] + id * b[0];
    solve(&(&v - &u), &(&v + &u))
}

fn solve(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    Ok(crate::linalg::solve("Padé denominator q(W)", a.clone(), b)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_generator_gives_cos_sin_at_every_scale() {
        for &theta in &[1e-3, 0.2, 0.9, 2.0, 5.0, 30.0, 1400.0] {
            let w = DMatrix::from_row_slice(2, 2, &[0.0, theta, -theta, 0.0]);
            let e = expm(&w).unwrap();
            let (s, c) = theta.sin_cos();
            let err = (e[(0, 0)] - c)
                .abs()
                .max((e[(0, 1)] - s).abs())
                .max((e[(1, 0)] + s).abs())
                .max((e[(1, 1)] - c).abs());
            // Forward error ≈ (θ + 2^s)·u (module docs).
            assert!(
                err < 8.0 * (theta + 1.0) * f64::EPSILON,
                "θ = {theta}: {err:e}"
            );
        }
    }

    #[test]
    fn nilpotent_and_diagonal_cases_are_exact() {
        let w = DMatrix::from_row_slice(3, 3, &[0.0, 2.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        let e = expm(&w).unwrap();
        let want = DMatrix::from_row_slice(3, 3, &[1.0, 2.0, 1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 1.0]);
        assert!((e - want).amax() < 1e-15);
        let d = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![-50.0, 0.5, 3.0]));
        let e = expm(&d).unwrap();
        for (i, x) in [-50.0f64, 0.5, 3.0].iter().enumerate() {
            assert!((e[(i, i)] / x.exp() - 1.0).abs() < 64.0 * f64::EPSILON);
        }
    }

    #[test]
    fn non_finite_is_an_error() {
        let w = DMatrix::from_row_slice(1, 1, &[f64::NAN]);
        assert!(expm(&w).is_err());
    }
}
