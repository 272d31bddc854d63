//! Simulation stage, small dense factorizations for the nonlinear integrator's hot loops: an
//! LU with partial pivoting and a Cholesky factorization on contiguous column-major storage.
//!
//! Why not nalgebra's `LU` and `Cholesky`: at the sizes of these models (10–60 coordinates)
//! and the rates they are used at (the iteration matrix solved ~11 times a step, the reduced
//! mass factored at every event check of a stuck friction element), their generic code —
//! a matrix view and an axpy per column — cost more than the arithmetic: nalgebra's
//! `LU::solve_mut` was a sixth of a 22-coordinate run, its Cholesky a tenth of a stick-slip
//! run. These are the textbook algorithms on slices; they are checked against residuals here
//! and, through the integrator, by every simulation test.

use nalgebra::DMatrix;

/// The iteration matrix G's LU factors with partial pivoting (LAPACK's getrf convention: L
/// unit lower and U in one column-major array, row interchanges in order). Why not
/// nalgebra's `LU`: G is solved about 11 times a step, and its generic `solve_mut` (a view
/// and an axpy per column) was a sixth of a 22-coordinate run; these loops run on
/// contiguous slices. Backward stable as any partial-pivoting LU: growth-factor times ε.
#[derive(Clone, Debug)]
pub(crate) struct DenseLu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl DenseLu {
    /// The factors of `g`; `None` if a pivot is zero or not finite (G singular).
    pub(crate) fn new(g: &DMatrix<f64>) -> Option<DenseLu> {
        let n = g.nrows();
        let mut a = g.as_slice().to_vec();
        let mut piv = vec![0; n];
        for k in 0..n {
            let col = k * n;
            let (mut p, mut best) = (k, a[col + k].abs());
            for i in k + 1..n {
                if a[col + i].abs() > best {
                    (p, best) = (i, a[col + i].abs());
                }
            }
            if !(best > 0.0 && best.is_finite()) {
                return None;
            }
            piv[k] = p;
            if p != k {
                for j in 0..n {
                    a.swap(j * n + k, j * n + p);
                }
            }
            let d = 1.0 / a[col + k];
            for x in &mut a[col + k + 1..col + n] {
                *x *= d;
            }
            for j in k + 1..n {
                let akj = a[j * n + k];
                if akj != 0.0 {
                    let (left, right) = a.split_at_mut(j * n);
                    for (x, l) in right[k + 1..n].iter_mut().zip(&left[col + k + 1..col + n]) {
                        *x -= akj * l;
                    }
                }
            }
        }
        Some(DenseLu { n, a, piv })
    }

    /// b ← G⁻¹ b.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        for (k, &p) in self.piv.iter().enumerate() {
            b.swap(k, p);
        }
        for k in 0..n {
            let bk = b[k];
            if bk != 0.0 {
                for (x, l) in b[k + 1..]
                    .iter_mut()
                    .zip(&self.a[k * n + k + 1..(k + 1) * n])
                {
                    *x -= bk * l;
                }
            }
        }
        for k in (0..n).rev() {
            b[k] /= self.a[k * n + k];
            let bk = b[k];
            if bk != 0.0 {
                for (x, u) in b[..k].iter_mut().zip(&self.a[k * n..k * n + k]) {
                    *x -= bk * u;
                }
            }
        }
    }
}

/// The Cholesky factor L (M = LLᵀ) of a symmetric positive definite matrix, column-major in
/// one array (lower triangle). Backward stable without pivoting for SPD matrices.
#[derive(Clone, Debug)]
pub(crate) struct DenseCholesky {
    n: usize,
    l: Vec<f64>,
}

impl DenseCholesky {
    /// The factor of `m` (its lower triangle is read); `None` if a pivot is not positive
    /// and finite (m not positive definite).
    pub(crate) fn new(m: &DMatrix<f64>) -> Option<DenseCholesky> {
        let n = m.nrows();
        let mut l = m.as_slice().to_vec();
        for j in 0..n {
            // Left-looking: column j minus Σ_k<j L[j,k] L[j.., k].
            for k in 0..j {
                let ljk = l[k * n + j];
                if ljk != 0.0 {
                    let (left, right) = l.split_at_mut(j * n);
                    for (x, y) in right[j..n].iter_mut().zip(&left[k * n + j..(k + 1) * n]) {
                        *x -= ljk * y;
                    }
                }
            }
            let d = l[j * n + j];
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let d = d.sqrt();
            l[j * n + j] = d;
            let inv = 1.0 / d;
            for x in &mut l[j * n + j + 1..(j + 1) * n] {
                *x *= inv;
            }
        }
        Some(DenseCholesky { n, l })
    }

    /// b ← M⁻¹ b.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            b[k] /= self.l[k * n + k];
            let bk = b[k];
            if bk != 0.0 {
                for (x, l) in b[k + 1..]
                    .iter_mut()
                    .zip(&self.l[k * n + k + 1..(k + 1) * n])
                {
                    *x -= bk * l;
                }
            }
        }
        for k in (0..n).rev() {
            let col = &self.l[k * n + k + 1..(k + 1) * n];
            let s: f64 = col.iter().zip(&b[k + 1..]).map(|(l, x)| l * x).sum();
            b[k] = (b[k] - s) / self.l[k * n + k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The dense LU against a residual check on random and badly scaled matrices, and a
    /// permutation that needs every interchange: ‖G x − b‖ ≤ 1e-12 ‖G‖ ‖x‖; singular G is
    /// refused.
    #[test]
    fn dense_lu_solves_to_a_backward_stable_residual() {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        for n in [1, 2, 7, 22, 43] {
            for scaled in [false, true] {
                let g = DMatrix::from_fn(n, n, |i, j| {
                    let x = unit();
                    if scaled {
                        x * 10f64.powi((i as i32 - j as i32) * 2)
                    } else {
                        x
                    }
                });
                let b: Vec<f64> = (0..n).map(|_| unit()).collect();
                let lu = DenseLu::new(&g).expect("regular");
                let mut x = b.clone();
                lu.solve(&mut x);
                let xv = DVector::from_column_slice(&x);
                let r = &g * &xv - DVector::from_column_slice(&b);
                let bound = 1e-12 * g.norm() * xv.norm().max(1.0);
                assert!(r.norm() <= bound, "n {n}: residual {} > {bound}", r.norm());
            }
        }
        // Anti-diagonal: every step swaps.
        let n = 6;
        let g = DMatrix::from_fn(
            n,
            n,
            |i, j| if i + j == n - 1 { (i + 1) as f64 } else { 0.0 },
        );
        let lu = DenseLu::new(&g).expect("regular");
        let mut x = vec![1.0; n];
        lu.solve(&mut x);
        for (i, xi) in x.iter().enumerate() {
            assert!((xi - 1.0 / (n - i) as f64).abs() < 1e-15, "{x:?}");
        }
        assert!(DenseLu::new(&DMatrix::zeros(3, 3)).is_none());
    }

    /// The Cholesky solve on random SPD matrices (AᵀA + n I, and a graded one): residual
    /// ‖M x − b‖ ≤ 1e-12 ‖M‖ ‖x‖; an indefinite matrix is refused.
    #[test]
    fn dense_cholesky_solves_spd_systems() {
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut unit = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        for n in [1, 3, 10, 26, 43] {
            let a = DMatrix::from_fn(n, n, |_, _| unit());
            let graded =
                DMatrix::from_diagonal(&DVector::from_fn(n, |i, _| 10f64.powi(i as i32 % 7)));
            for m in [
                a.transpose() * &a + DMatrix::identity(n, n) * n as f64,
                &graded * (a.transpose() * &a + DMatrix::identity(n, n)) * &graded,
            ] {
                let b: Vec<f64> = (0..n).map(|_| unit()).collect();
                let ch = DenseCholesky::new(&m).expect("positive definite");
                let mut x = b.clone();
                ch.solve(&mut x);
                let xv = DVector::from_column_slice(&x);
                let r = &m * &xv - DVector::from_column_slice(&b);
                let bound = 1e-12 * m.norm() * xv.norm().max(1.0);
                assert!(r.norm() <= bound, "n {n}: residual {} > {bound}", r.norm());
            }
        }
        let indefinite = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(DenseCholesky::new(&indefinite).is_none());
    }
}
