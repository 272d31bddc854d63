//! The validated second-order model and its first-order (state-space) form.

use nalgebra::{DMatrix, DVector};

use super::{LinearError, Result};

/// Symmetry tolerance for `M`, `D`, `K`: `|a_ij − a_ji| ≤ SYMMETRY_REL_TOL · max_kl |a_kl|`.
/// Entries within it are averaged (`(A + Aᵀ)/2`); beyond it the model is rejected. The
/// value allows for matrices assembled with rounding (≈ a few thousand ulps), not for
/// genuinely non-symmetric data.
pub const SYMMETRY_REL_TOL: f64 = 1e-10;

/// A Cholesky pivot `d_j` of `M` must exceed `MASS_PIVOT_REL_TOL · M_jj`. A smaller pivot
/// means `M` is singular to working precision (a rank-deficient mass matrix yields pivots
/// of order `n·ε·M_jj ≈ 1e-14`), and mass-normalised modes would be meaningless.
pub const MASS_PIVOT_REL_TOL: f64 = 1e-12;

/// Linear second-order model `M q'' + D q' + K q = B u`, `y = Cq q + Cv q'`.
///
/// Invariants (checked by [`SecondOrder::new`]): sizes agree, all entries finite, `M`, `D`,
/// `K` symmetric within [`SYMMETRY_REL_TOL`] (stored exactly symmetrised), `M` positive
/// definite (Cholesky with pivot tolerance [`MASS_PIVOT_REL_TOL`]). `K ⪰ 0` is checked by the
/// modal analysis (it needs the generalised eigenvalues); `D ⪰ 0` is assumed, not checked
/// (an indefinite `D` merely gives unstable poles).
#[derive(Debug, Clone, PartialEq)]
pub struct SecondOrder {
    m: DMatrix<f64>,
    d: DMatrix<f64>,
    k: DMatrix<f64>,
    b: DMatrix<f64>,
    cq: DMatrix<f64>,
    cv: DMatrix<f64>,
    /// Lower Cholesky factor `L` of `M = L Lᵀ`.
    l: DMatrix<f64>,
}

/// First-order model `x' = A x + B u`, `y = C x + D u` with `x = [q; q']`.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// State matrix `[[0, I], [−M⁻¹K, −M⁻¹D]]`.
    pub a: DMatrix<f64>,
    /// Input matrix `[0; M⁻¹B]`.
    pub b: DMatrix<f64>,
    /// Output matrix `[Cq, Cv]`.
    pub c: DMatrix<f64>,
    /// Feedthrough (zero for mechanical outputs).
    pub d: DMatrix<f64>,
}

impl SecondOrder {
    /// Validates and stores the model. `m`, `d`, `k` are `n×n`, `b` is `n×m_in`, `cq` and
    /// `cv` are `p×n`.
    pub fn new(
        m: DMatrix<f64>,
        d: DMatrix<f64>,
        k: DMatrix<f64>,
        b: DMatrix<f64>,
        cq: DMatrix<f64>,
        cv: DMatrix<f64>,
    ) -> Result<Self> {
        let n = m.nrows();
        if n == 0 {
            return Err(LinearError::Empty);
        }
        check_shape("M", &m, n, n)?;
        check_shape("D", &d, n, n)?;
        check_shape("K", &k, n, n)?;
        check_shape("B", &b, n, b.ncols())?;
        check_shape("Cq", &cq, cq.nrows(), n)?;
        check_shape("Cv", &cv, cq.nrows(), n)?;
        for (name, a) in [
            ("M", &m),
            ("D", &d),
            ("K", &k),
            ("B", &b),
            ("Cq", &cq),
            ("Cv", &cv),
        ] {
            check_finite(name, a)?;
        }
        let m = symmetrised("M", m)?;
        let d = symmetrised("D", d)?;
        let k = symmetrised("K", k)?;
        let l = cholesky("mass", &m)?;
        Ok(Self {
            m,
            d,
            k,
            b,
            cq,
            cv,
            l,
        })
    }

    /// Number of degrees of freedom `n`.
    pub fn dof(&self) -> usize {
        self.m.nrows()
    }
    /// Number of inputs (columns of `B`).
    pub fn inputs(&self) -> usize {
        self.b.ncols()
    }
    /// Number of outputs (rows of `Cq`/`Cv`).
    pub fn outputs(&self) -> usize {
        self.cq.nrows()
    }
    /// Mass matrix (symmetrised).
    pub fn m(&self) -> &DMatrix<f64> {
        &self.m
    }
    /// Damping matrix (symmetrised).
    pub fn d(&self) -> &DMatrix<f64> {
        &self.d
    }
    /// Stiffness matrix (symmetrised).
    pub fn k(&self) -> &DMatrix<f64> {
        &self.k
    }
    /// Input matrix.
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// Position output matrix.
    pub fn cq(&self) -> &DMatrix<f64> {
        &self.cq
    }
    /// Rate output matrix.
    pub fn cv(&self) -> &DMatrix<f64> {
        &self.cv
    }
    /// Lower Cholesky factor `L` of `M = L Lᵀ`.
    pub fn mass_cholesky(&self) -> &DMatrix<f64> {
        &self.l
    }

    /// Input column `j` of `B`.
    pub fn input_column(&self, j: usize) -> Result<DVector<f64>> {
        if j >= self.inputs() {
            return Err(LinearError::IndexOutOfRange {
                what: "input",
                index: j,
                len: self.inputs(),
            });
        }
        Ok(self.b.column(j).into_owned())
    }

    /// Output rows `(cq_i, cv_i)` of output `i`, as column vectors.
    pub fn output_rows(&self, i: usize) -> Result<(DVector<f64>, DVector<f64>)> {
        if i >= self.outputs() {
            return Err(LinearError::IndexOutOfRange {
                what: "output",
                index: i,
                len: self.outputs(),
            });
        }
        Ok((self.cq.row(i).transpose(), self.cv.row(i).transpose()))
    }

    /// Solves `M X = R` with the stored Cholesky factor (`X = L⁻ᵀ (L⁻¹ R)`).
    pub fn solve_mass(&self, r: &DMatrix<f64>) -> Result<DMatrix<f64>> {
        let y = self
            .l
            .solve_lower_triangular(r)
            .ok_or(LinearError::Singular {
                what: "mass matrix",
            })?;
        self.l
            .tr_solve_lower_triangular(&y)
            .ok_or(LinearError::Singular {
                what: "mass matrix",
            })
    }

    /// State space with `x = [q; q']`:
    /// `A = [[0, I], [−M⁻¹K, −M⁻¹D]]`, `B = [0; M⁻¹B]`, `C = [Cq, Cv]`, `D = 0`,
    /// where `M⁻¹[K D B]` is one Cholesky solve (no inverse is formed).
    pub fn state_space(&self) -> Result<StateSpace> {
        let n = self.dof();
        let mi = self.inputs();
        let p = self.outputs();
        let mut rhs = DMatrix::zeros(n, 2 * n + mi);
        rhs.view_mut((0, 0), (n, n)).copy_from(&self.k);
        rhs.view_mut((0, n), (n, n)).copy_from(&self.d);
        rhs.view_mut((0, 2 * n), (n, mi)).copy_from(&self.b);
        let x = self.solve_mass(&rhs)?;
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n)).fill_with_identity();
        a.view_mut((n, 0), (n, 2 * n))
            .copy_from(&(-x.view((0, 0), (n, 2 * n))));
        let mut b = DMatrix::zeros(2 * n, mi);
        b.view_mut((n, 0), (n, mi))
            .copy_from(&x.view((0, 2 * n), (n, mi)));
        let mut c = DMatrix::zeros(p, 2 * n);
        c.view_mut((0, 0), (p, n)).copy_from(&self.cq);
        c.view_mut((0, n), (p, n)).copy_from(&self.cv);
        let ss = StateSpace {
            a,
            b,
            c,
            d: DMatrix::zeros(p, mi),
        };
        check_result_finite("state-space matrices", &ss.a)?;
        check_result_finite("state-space matrices", &ss.b)?;
        Ok(ss)
    }
}

fn check_shape(name: &'static str, a: &DMatrix<f64>, rows: usize, cols: usize) -> Result<()> {
    if a.nrows() != rows || a.ncols() != cols {
        return Err(LinearError::Shape {
            name,
            rows: a.nrows(),
            cols: a.ncols(),
            expected_rows: rows,
            expected_cols: cols,
        });
    }
    Ok(())
}

pub(crate) fn check_finite(name: &'static str, a: &DMatrix<f64>) -> Result<()> {
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            if !a[(i, j)].is_finite() {
                return Err(LinearError::NonFinite {
                    name,
                    row: i,
                    col: j,
                });
            }
        }
    }
    Ok(())
}

pub(crate) fn check_result_finite(what: &'static str, a: &DMatrix<f64>) -> Result<()> {
    if a.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(LinearError::NonFiniteResult {
            what,
            detail: format!("{}x{} matrix with non-finite entries", a.nrows(), a.ncols()),
        })
    }
}

/// Checks symmetry within [`SYMMETRY_REL_TOL`] and returns `(A + Aᵀ)/2`.
pub(crate) fn symmetrised(name: &'static str, a: DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let tolerance = SYMMETRY_REL_TOL * a.amax();
    let mut s = a.clone();
    for j in 0..n {
        for i in (j + 1)..n {
            let deviation = (a[(i, j)] - a[(j, i)]).abs();
            if deviation > tolerance {
                return Err(LinearError::NotSymmetric {
                    name,
                    row: i,
                    col: j,
                    deviation,
                    tolerance,
                });
            }
            let avg = 0.5 * (a[(i, j)] + a[(j, i)]);
            s[(i, j)] = avg;
            s[(j, i)] = avg;
        }
    }
    Ok(s)
}

/// Cholesky factor `L` of `A = L Lᵀ` (`l_jj = sqrt(a_jj − Σ_{k<j} l_jk²)`,
/// `l_ij = (a_ij − Σ_{k<j} l_ik l_jk)/l_jj`); a pivot `≤ MASS_PIVOT_REL_TOL · a_jj` is a
/// typed error naming the pivot.
pub(crate) fn cholesky(name: &'static str, a: &DMatrix<f64>) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let mut l = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        let mut dj = a[(j, j)];
        for k in 0..j {
            dj -= l[(j, k)] * l[(j, k)];
        }
        let tolerance = MASS_PIVOT_REL_TOL * a[(j, j)].max(0.0);
        if !(dj > tolerance && dj > 0.0) {
            return Err(LinearError::SingularMass {
                name,
                pivot: j,
                value: dj,
                tolerance,
            });
        }
        let ljj = dj.sqrt();
        l[(j, j)] = ljj;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / ljj;
        }
    }
    Ok(l)
}
