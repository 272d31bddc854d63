//! Hand-assembled test models: rotor + blade cut into rigid parts by fictitious joints
//! (small-angle kinetic energy, absolute part angles as coordinates), tip payload.

use nalgebra::{DMatrix, DVector};

use crate::linear::SecondOrder;

/// Physical data of the dissertation's beam.
pub const IR: f64 = 0.37568;
pub const L: f64 = 1.61;
pub const MB: f64 = 2700.0 * 0.1 * 0.005 * 1.61;
pub const MC: f64 = 6.1;
pub const EI: f64 = 77.0;
pub const CR: f64 = 2.56;
pub const C: f64 = 0.005 * CR;

/// `M`, `D`, `K` of a chain of parts with lengths `lengths` (part `k` of mass
/// `MB·L_k/L` at its centre) and springs `springs[i]` on `q_{i+1} − q_i`:
/// `T = ½ Ir q̇₁² + ½ Σ_k m_k (Σ_{j<k} L_j q̇_j + L_k/2 q̇_k)² + ½ mc (Σ_j L_j q̇_j)²`.
pub fn chain_matrices(
    lengths: &[f64],
    springs: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = lengths.len();
    assert_eq!(springs.len(), n - 1);
    let mut m = DMatrix::zeros(n, n);
    m[(0, 0)] += IR;
    for k in 0..n {
        let mk = MB * lengths[k] / L;
        let mut a = DVector::zeros(n);
        for j in 0..k {
            a[j] = lengths[j];
        }
        a[k] = 0.5 * lengths[k];
        m += mk * &a * a.transpose();
    }
    let t = DVector::from_column_slice(lengths);
    m += MC * &t * t.transpose();
    let mut k = DMatrix::zeros(n, n);
    let mut d = DMatrix::zeros(n, n);
    d[(0, 0)] += CR;
    for (i, &ki) in springs.iter().enumerate() {
        for (r, s, sign) in [
            (i, i, 1.0),
            (i + 1, i + 1, 1.0),
            (i, i + 1, -1.0),
            (i + 1, i, -1.0),
        ] {
            k[(r, s)] += sign * ki;
            d[(r, s)] += sign * C;
        }
    }
    (m, d, k)
}

/// Outputs: 0 = rotor angle `q₁` (colocated), 1 = last-part angle (non-colocated),
/// 2 = tip position `Σ L_j q_j`, 3 = rotor rate `q̇₁`, 4 = mixed `q_last + 0.01 q̇_last`.
pub fn chain(lengths: &[f64], springs: &[f64], damped: bool) -> SecondOrder {
    let n = lengths.len();
    let (m, mut d, k) = chain_matrices(lengths, springs);
    if !damped {
        d.fill(0.0);
    }
    let mut b = DMatrix::zeros(n, 1);
    b[(0, 0)] = 1.0;
    let mut cq = DMatrix::zeros(5, n);
    let mut cv = DMatrix::zeros(5, n);
    cq[(0, 0)] = 1.0;
    cq[(1, n - 1)] = 1.0;
    for j in 0..n {
        cq[(2, j)] = lengths[j];
    }
    cv[(3, 0)] = 1.0;
    cq[(4, n - 1)] = 1.0;
    cv[(4, n - 1)] = 0.01;
    SecondOrder::new(m, d, k, b, cq, cv).expect("valid chain model")
}

/// The dissertation's lumped beam with `nj` fictitious joints at [`joint_positions`] and
/// springs `N·EI/l`.
pub fn beam(nj: usize, damped: bool) -> SecondOrder {
    let pos = joint_positions(nj);
    let mut lengths = Vec::new();
    let mut last = 0.0;
    for &p in pos.iter().chain(std::iter::once(&L)) {
        lengths.push(p - last);
        last = p;
    }
    let springs = vec![nj as f64 * EI / L; nj];
    chain(&lengths, &springs, damped)
}

/// Joint positions as printed: N = 1: l/2; N = 2: l/4, 3l/4; N = 3: l/8, l/2, 7l/8.
/// Other N (only used for timing): `(2i+1)l/(2N)`, the rule that gives N = 1, 2.
pub fn joint_positions(nj: usize) -> Vec<f64> {
    match nj {
        1 => vec![L / 2.0],
        3 => vec![L / 8.0, L / 2.0, 7.0 * L / 8.0],
        _ => (0..nj)
            .map(|i| L * (2 * i + 1) as f64 / (2 * nj) as f64)
            .collect(),
    }
}

/// Uniform chain of `parts` equal parts, joints at the part boundaries,
/// `k_i = EI / (distance between neighbouring centres) = EI·parts/L`.
pub fn uniform_chain(parts: usize, damped: bool) -> SecondOrder {
    let lp = L / parts as f64;
    chain(&vec![lp; parts], &vec![EI / lp; parts - 1], damped)
}

/// `sys` with one position output `cq` (a 1 × n row) in place of its outputs.
pub fn with_position_output(sys: &SecondOrder, cq: DMatrix<f64>) -> SecondOrder {
    let n = sys.dof();
    SecondOrder::new(
        sys.m().clone(),
        sys.d().clone(),
        sys.k().clone(),
        sys.b().clone(),
        cq,
        DMatrix::zeros(1, n),
    )
    .unwrap()
}
