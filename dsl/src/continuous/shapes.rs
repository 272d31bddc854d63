//! Derive stage, continuous links: user shape functions of `x` (`ritz(shapes = [...])`) —
//! integrated exactly when they are polynomials in x, by Gauss–Legendre quadrature otherwise.
//!
//! # What is guaranteed
//! * Polynomial shapes (any expression that is a polynomial in x, with coefficients that
//!   are expressions of the parameters, e.g. `x^2/l^2 - x^3/(3*l^3)`): every integral is
//!   exact and symbolic, ∫₀ˡ xᵐ dx = lᵐ⁺¹/(m+1).
//! * Other shapes (`1 - cos(pi*x/(2*l))`): composite Gauss–Legendre with [`POINTS`] points per
//!   panel, the panel count doubled until the a-posteriori estimate |I(2P) − I(P)| is at most
//!   [`TARGET`] of each integral's Cauchy–Schwarz scale; the finer result is kept. For shapes
//!   analytic on [0, l] the rule converges geometrically, so the kept result is far more
//!   accurate than the estimate, which is what [`super::Quadrature::error_estimate`]
//!   reports. Shapes with kinks (`abs`, `sign`) converge only algebraically: accepted with
//!   their estimate up to [`ACCEPT`], refused beyond. No rigorous bound is claimed for
//!   arbitrary integrands. The resulting entries are numbers (ρ, EI, mc, Jc still symbolic).
//! * Linear dependence: for polynomial shapes whose coefficients are rational at the file's
//!   values, the rank is decided exactly; otherwise a shape whose normalised Gram pivot
//!   (1 − R² of it on the previous shapes) is below [`DEPENDENT`] is refused.

use super::{Elastic, Quadrature, Sym};
use crate::ast;
use crate::diag::Diagnostic;
use crate::lower::{Bindings, lower};
use crate::model::{Link, Model};
use crate::sym::{Env, Expr, Rational, Var, View, compile};
use num_bigint::BigInt;
use num_rational::BigRational;
use num_traits::{One, Zero};

/// `x` is carried as the time variable while the shapes are integrated: a shape function
/// cannot mention time (the check stage refuses `t` there), so the variable is free.
const X: Var = Var::Time;
/// Above this degree a polynomial is integrated by quadrature (its exact coefficients would
/// only come from a typo such as `x^1000`).
const MAX_POLY_DEGREE: usize = 64;
/// Gauss–Legendre points per panel.
pub const POINTS: usize = 20;
/// Refinement stops when the estimate reaches this.
pub const TARGET: f64 = 1e-13;
/// Largest estimate accepted when the panel budget runs out.
pub const ACCEPT: f64 = 1e-8;
/// Panel budget.
const MAX_PANELS: usize = 1 << 14;
/// Normalised Gram pivot below which a shape counts as dependent on the previous ones.
pub const DEPENDENT: f64 = 1e-10;

/// Degree in X of a polynomial expression, `None` if it is not one.
fn poly_degree(e: &Expr) -> Option<usize> {
    if !e.depends_on(X) {
        return Some(0);
    }
    match e.view() {
        View::Const(_) => Some(0),
        View::Atom(_) => Some(1),
        View::Sum { terms, .. } => terms
            .iter()
            .try_fold(0, |m, t| Some(m.max(poly_degree(t)?))),
        View::Product { factors, .. } => {
            factors.iter().try_fold(0, |s, f| Some(s + poly_degree(f)?))
        }
        View::Pow { base, exp } => {
            let n = exp.as_rational()?.to_i64()?;
            let n = usize::try_from(n).ok()?;
            poly_degree(base)?.checked_mul(n)
        }
        View::Func(..) => None,
    }
}

/// Coefficients c₀ … c_d (expressions of the parameters) with e = Σ cₖ xᵏ, or `None`.
///
/// Formula: cₖ = e⁽ᵏ⁾(0)/k!, then Σ cₖ xᵏ − e is checked to be identically 0 (canonical
/// forms are expanded, so a polynomial reduces to 0 exactly).
fn poly_coeffs(e: &Expr) -> Option<Vec<Expr>> {
    let d = poly_degree(e)?;
    if d > MAX_POLY_DEGREE {
        return None;
    }
    let mut out = Vec::with_capacity(d + 1);
    let mut der = e.clone();
    let mut fact = BigInt::one();
    for k in 0..=d {
        if k > 0 {
            fact *= BigInt::from(k);
        }
        let c =
            der.subs(X, &Expr::zero()) * Expr::from(BigRational::new(BigInt::one(), fact.clone()));
        out.push(c);
        der = der.diff(X);
    }
    let back: Expr = out
        .iter()
        .enumerate()
        .map(|(k, c)| c * Expr::var(X).powi(k as i64))
        .sum();
    (back - e).is_zero().then_some(out)
}

fn conv(a: &[Expr], b: &[Expr]) -> Vec<Expr> {
    if a.is_empty() || b.is_empty() {
        return Vec::new();
    }
    let mut c = vec![Expr::zero(); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        if x.is_zero() {
            continue;
        }
        for (j, y) in b.iter().enumerate() {
            if !y.is_zero() {
                c[i + j] = &c[i + j] + x * y;
            }
        }
    }
    c
}

fn deriv(a: &[Expr]) -> Vec<Expr> {
    a.iter()
        .enumerate()
        .skip(1)
        .map(|(k, c)| c * Expr::integer(k as i64))
        .collect()
}

/// ∫₀ˡ Σ pₘ xᵐ dx = Σ pₘ lᵐ⁺¹/(m+1), exact.
fn integral(p: &[Expr], l: &Expr) -> Expr {
    p.iter()
        .enumerate()
        .filter(|(_, c)| !c.is_zero())
        .map(|(m, c)| c * l.powi(m as i64 + 1) * Expr::rational(1, m as i64 + 1))
        .sum()
}

/// Σ pₘ lᵐ.
fn at(p: &[Expr], l: &Expr) -> Expr {
    p.iter()
        .enumerate()
        .map(|(m, c)| c * l.powi(m as i64))
        .sum()
}

/// A number as an expression: the shortest decimal that reads back as the same f64.
/// Callers pass finite values only (quadrature sums of finite samples, checked tip values,
/// parameter values).
fn number(v: f64) -> Expr {
    Expr::decimal(&format!("{v:e}")).unwrap_or_default()
}

/// Gauss–Legendre nodes and weights on [−1, 1].
///
/// Formula: nodes are the roots of Pₙ by Newton from cos(π(i + ¾)/(n + ½)), Pₙ by the
/// recurrence kPₖ = (2k−1)xPₖ₋₁ − (k−1)Pₖ₋₂, weights 2/((1 − x²)Pₙ'(x)²). Tolerance: Newton
/// to |Δx| ≤ 1e-15 (quadratic convergence from that guess), so the rule integrates
/// polynomials of degree ≤ 2n − 1 to rounding.
fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let legendre = |x: f64| {
        let (mut p0, mut p1) = (1.0, x);
        for k in 2..=n {
            let k = k as f64;
            let p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
            p0 = p1;
            p1 = p2;
        }
        (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
    };
    let mut nodes = vec![0.0; n];
    let mut weights = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, d) = legendre(x);
            let dx = p / d;
            x -= dx;
            if dx.abs() <= 1e-15 {
                break;
            }
        }
        let (_, d) = legendre(x);
        let w = 2.0 / ((1.0 - x * x) * d * d);
        nodes[i] = -x;
        nodes[n - 1 - i] = x;
        weights[i] = w;
        weights[n - 1 - i] = w;
    }
    (nodes, weights)
}

/// ∫x φₖ, ∫φₖ, ∫φⱼφₖ, ∫φⱼ''φₖ'' over [0, l] (no physical factors).
#[derive(Clone, Debug)]
struct Numeric {
    x_phi: Vec<f64>,
    phi: Vec<f64>,
    gram: Vec<Vec<f64>>,
    stiff: Vec<Vec<f64>>,
}

/// Composite rule with `panels` equal panels; `f` gives [φ₀…, φ₀''…] at x, or `None` if a
/// value is not finite there.
fn composite(
    f: &mut dyn FnMut(f64, &mut [f64]) -> bool,
    n: usize,
    l: f64,
    panels: usize,
    rule: &(Vec<f64>, Vec<f64>),
) -> Result<Numeric, f64> {
    let mut r = Numeric {
        x_phi: vec![0.0; n],
        phi: vec![0.0; n],
        gram: vec![vec![0.0; n]; n],
        stiff: vec![vec![0.0; n]; n],
    };
    let h = l / panels as f64;
    let mut v = vec![0.0; 2 * n];
    for p in 0..panels {
        let mid = (p as f64 + 0.5) * h;
        for (t, w) in rule.0.iter().zip(&rule.1) {
            let x = mid + 0.5 * h * t;
            if !f(x, &mut v) {
                return Err(x);
            }
            let w = 0.5 * h * w;
            for j in 0..n {
                r.x_phi[j] += w * x * v[j];
                r.phi[j] += w * v[j];
                for k in j..n {
                    r.gram[j][k] += w * v[j] * v[k];
                    r.stiff[j][k] += w * v[n + j] * v[n + k];
                }
            }
        }
    }
    for j in 0..n {
        for k in 0..j {
            r.gram[j][k] = r.gram[k][j];
            r.stiff[j][k] = r.stiff[k][j];
        }
    }
    Ok(r)
}

/// max relative change between two rules, each entry against its Cauchy–Schwarz scale.
fn change(a: &Numeric, b: &Numeric, l: f64) -> f64 {
    let n = a.phi.len();
    let tiny = f64::MIN_POSITIVE;
    let mut e: f64 = 0.0;
    for j in 0..n {
        let gj = b.gram[j][j].max(tiny);
        e = e.max((a.x_phi[j] - b.x_phi[j]).abs() / (l.powi(3) / 3.0 * gj).sqrt());
        e = e.max((a.phi[j] - b.phi[j]).abs() / (l * gj).sqrt());
        for k in 0..n {
            let g = (gj * b.gram[k][k].max(tiny)).sqrt();
            let s = (b.stiff[j][j].max(tiny) * b.stiff[k][k].max(tiny)).sqrt();
            e = e.max((a.gram[j][k] - b.gram[j][k]).abs() / g);
            e = e.max((a.stiff[j][k] - b.stiff[j][k]).abs() / s);
        }
    }
    e
}

/// Exact rational value of a coefficient at the file's parameter values, if it has one.
fn rational_at(c: &Expr, values: &[f64]) -> Option<Rational> {
    let v = c.subs_all(&|var| match var {
        Var::Param(i) => values.get(i as usize).map(|&x| number(x)),
        _ => None,
    });
    v.as_rational().cloned()
}

/// Index of the first row that is a combination of the rows before it (exact elimination).
fn first_dependent_exact(rows: &[Vec<BigRational>]) -> Option<usize> {
    // Echelon basis: (pivot column, row normalised to 1 there).
    let mut basis: Vec<(usize, Vec<BigRational>)> = Vec::new();
    for (i, r) in rows.iter().enumerate() {
        let mut r = r.clone();
        for (p, b) in &basis {
            if !r[*p].is_zero() {
                let f = r[*p].clone();
                for (x, y) in r.iter_mut().zip(b) {
                    *x -= &f * y;
                }
            }
        }
        match r.iter().position(|x| !x.is_zero()) {
            None => return Some(i),
            Some(p) => {
                let inv = BigRational::one() / &r[p];
                let r = r.iter().map(|x| x * &inv).collect();
                basis.push((p, r));
            }
        }
    }
    None
}

/// Index of the first shape whose normalised Gram pivot is below [`DEPENDENT`].
///
/// Formula: Cholesky of C = D^{-1/2} G D^{-1/2} (D = diag G); the k-th squared pivot is
/// 1 − R² of shape k regressed on the shapes before it. Tolerance: pivots are accurate to
/// ~1e-16·cond, far below the threshold for sets that pass.
fn first_dependent_numeric(g: &[Vec<f64>]) -> Option<usize> {
    let n = g.len();
    let mut c: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            (0..n)
                .map(|j| g[i][j] / (g[i][i] * g[j][j]).sqrt())
                .collect()
        })
        .collect();
    for k in 0..n {
        let d = c[k][k];
        if d.is_nan() || d <= DEPENDENT {
            return Some(k);
        }
        let s = d.sqrt();
        for row in c.iter_mut().skip(k) {
            row[k] /= s;
        }
        // Only the lower triangle is read and updated.
        let col: Vec<f64> = c.iter().map(|row| row[k]).collect();
        for (i, row) in c.iter_mut().enumerate().skip(k + 1) {
            for (j, v) in row.iter_mut().enumerate().take(i + 1).skip(k + 1) {
                *v -= col[i] * col[j];
            }
        }
    }
    None
}

/// The elastic part of `ritz(shapes = [...])`.
pub(super) fn shapes(
    model: &Model,
    link: &Link,
    exprs: &[ast::Expr],
    s: &Sym,
) -> Result<(Elastic, Option<Quadrature>), Diagnostic> {
    let values = model.param_values();
    let env = |x: f64| Env {
        params: &values,
        q: &[],
        qd: &[],
        t: x,
    };
    let bind = Bindings {
        time: false,
        x: Some(Expr::var(X)),
    };
    let lowered: Vec<Expr> = exprs
        .iter()
        .map(|e| lower(model, e, &bind))
        .collect::<Result<_, _>>()?;
    let polys: Vec<Option<Vec<Expr>>> = lowered.iter().map(poly_coeffs).collect();
    let n = lowered.len();
    let l = link.length.value;
    let d1: Vec<Expr> = lowered.iter().map(|e| e.diff(X)).collect();
    let d2: Vec<Expr> = d1.iter().map(|e| e.diff(X)).collect();

    // Clamped to the rotor frame (the check stage tests this too; repeated here because the
    // energy expressions below assume it).
    for (k, e) in lowered.iter().enumerate() {
        let (w0, s0, wl) = (e.eval(&env(0.0)), d1[k].eval(&env(0.0)), e.eval(&env(l)));
        let scale = wl.abs().max(f64::MIN_POSITIVE);
        if !(w0.abs() <= 1e-12 * scale && (s0 * l).abs() <= 1e-12 * scale) {
            return Err(Diagnostic::error(
                exprs[k].span,
                format!(
                    "shape function {} must satisfy w(0) = w'(0) = 0 (found w(0) = {w0:.4e}, \
                     w'(0) = {s0:.4e})",
                    k + 1
                ),
                "not clamped to the rotor frame",
            ));
        }
    }

    let all_poly = polys.iter().all(Option::is_some);
    let quad = if all_poly {
        None
    } else {
        Some(quadrature(&lowered, &d2, l, &values, exprs)?)
    };

    // Linear dependence: exactly when possible.
    let exact_rows: Option<Vec<Vec<BigRational>>> = all_poly
        .then(|| {
            let deg = polys.iter().flatten().map(Vec::len).max().unwrap_or(0);
            polys
                .iter()
                .flatten()
                .map(|p| {
                    (0..deg)
                        .map(|m| match p.get(m) {
                            Some(c) => rational_at(c, &values).map(|r| r.to_big()),
                            None => Some(BigRational::zero()),
                        })
                        .collect::<Option<Vec<_>>>()
                })
                .collect::<Option<Vec<_>>>()
        })
        .flatten();
    let dependent = match &exact_rows {
        Some(rows) => first_dependent_exact(rows),
        None => {
            let gram: Vec<Vec<f64>> = match &quad {
                Some((num, _)) => num.gram.clone(),
                None => {
                    let ps: Vec<&Vec<Expr>> = polys.iter().flatten().collect();
                    let lv = number(l);
                    (0..n)
                        .map(|j| {
                            (0..n)
                                .map(|k| integral(&conv(ps[j], ps[k]), &lv).eval(&env(0.0)))
                                .collect()
                        })
                        .collect()
                }
            };
            first_dependent_numeric(&gram)
        }
    };
    if let Some(k) = dependent {
        return Err(Diagnostic::error(
            exprs[k].span,
            format!(
                "shape function {} is a linear combination of the ones before it{}: the mass \
                 matrix would be singular",
                k + 1,
                if exact_rows.is_some() {
                    ""
                } else {
                    " (to within rounding)"
                }
            ),
            "linearly dependent shape",
        )
        .with_help("remove it, or replace it by a shape outside the span of the others"));
    }

    let mut el = Elastic {
        ..Elastic::default()
    };
    let sl = &s.l;
    for j in 0..n {
        match (&polys[j], &quad) {
            (Some(p), _) => {
                let mut xp = vec![Expr::zero()];
                xp.extend(p.iter().cloned());
                el.coupling.push(&s.rho * integral(&xp, sl));
                el.area.push(&s.rho * integral(p, sl));
                el.tip.push(at(p, sl));
                el.tip_slope.push(at(&deriv(p), sl));
            }
            (None, Some((num, _))) => {
                el.coupling.push(&s.rho * number(num.x_phi[j]));
                el.area.push(&s.rho * number(num.phi[j]));
                let (w, dw) = (lowered[j].eval(&env(l)), d1[j].eval(&env(l)));
                if !(w.is_finite() && dw.is_finite()) {
                    return Err(Diagnostic::error(
                        exprs[j].span,
                        format!(
                            "shape function {} or its slope is not finite at the tip",
                            j + 1
                        ),
                        "not defined at x = length",
                    ));
                }
                el.tip.push(number(w));
                el.tip_slope.push(number(dw));
            }
            (None, None) => unreachable!("quadrature runs whenever a shape is not polynomial"),
        }
        let mut mrow = Vec::with_capacity(n);
        let mut krow = Vec::with_capacity(n);
        for k in 0..n {
            match (&polys[j], &polys[k], &quad) {
                (Some(pj), Some(pk), _) => {
                    mrow.push(&s.rho * integral(&conv(pj, pk), sl));
                    krow.push(&s.ei * integral(&conv(&deriv(&deriv(pj)), &deriv(&deriv(pk))), sl));
                }
                (_, _, Some((num, _))) => {
                    mrow.push(&s.rho * number(num.gram[j][k]));
                    krow.push(&s.ei * number(num.stiff[j][k]));
                }
                _ => unreachable!("quadrature runs whenever a shape is not polynomial"),
            }
        }
        el.mass.push(mrow);
        el.stiffness.push(krow);
    }

    let report = quad.map(|(_, mut q)| {
        let mut frozen: Vec<usize> = lowered
            .iter()
            .zip(&polys)
            .filter(|(_, p)| p.is_none())
            .flat_map(|(e, _)| e.free_vars())
            .chain(s.l.free_vars())
            .filter_map(|v| match v {
                Var::Param(i) => Some(i as usize),
                _ => None,
            })
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        // And every parameter those are computed from.
        let mut k = 0;
        while k < frozen.len() {
            for &d in &model.params[frozen[k]].deps {
                if !frozen.contains(&d) {
                    frozen.push(d);
                }
            }
            k += 1;
        }
        frozen.sort_unstable();
        q.frozen = frozen;
        q
    });
    Ok((el, report))
}

/// Adaptive composite Gauss–Legendre over [0, l] for every shape integral.
fn quadrature(
    lowered: &[Expr],
    d2: &[Expr],
    l: f64,
    values: &[f64],
    exprs: &[ast::Expr],
) -> Result<(Numeric, Quadrature), Diagnostic> {
    let n = lowered.len();
    let all: Vec<Expr> = lowered.iter().chain(d2).cloned().collect();
    let tape = compile(&all);
    let mut f = |x: f64, out: &mut [f64]| {
        let env = Env {
            params: values,
            q: &[],
            qd: &[],
            t: x,
        };
        tape.eval(&env, out);
        out.iter().all(|v| v.is_finite())
    };
    let rule = gauss_legendre(POINTS);
    let not_finite = |x: f64| {
        // Name the first shape that is not finite there.
        let env = Env {
            params: values,
            q: &[],
            qd: &[],
            t: x,
        };
        let k = (0..n)
            .find(|&k| !(lowered[k].eval(&env).is_finite() && d2[k].eval(&env).is_finite()))
            .unwrap_or(0);
        Diagnostic::error(
            exprs[k].span,
            format!(
                "shape function {} (or its second derivative) is not finite at x = {x:.6e}",
                k + 1
            ),
            "cannot be integrated",
        )
    };
    let mut panels = 1;
    let mut coarse = composite(&mut f, n, l, panels, &rule).map_err(not_finite)?;
    loop {
        let fine = composite(&mut f, n, l, 2 * panels, &rule).map_err(not_finite)?;
        let est = change(&coarse, &fine, l);
        panels *= 2;
        if est <= TARGET || (panels >= MAX_PANELS && est <= ACCEPT) {
            return Ok((
                fine,
                Quadrature {
                    points: POINTS,
                    panels,
                    error_estimate: est,
                    frozen: Vec::new(),
                },
            ));
        }
        if panels >= MAX_PANELS || !est.is_finite() {
            return Err(Diagnostic::error(
                exprs[0].span.join(exprs[n - 1].span),
                format!(
                    "the shape integrals do not converge: Gauss–Legendre with {panels} panels \
                     still changes them by {est:.1e} (relative)"
                ),
                "shapes not smooth enough for quadrature",
            )
            .with_help("use smooth shapes (polynomials are integrated exactly)"));
        }
        coarse = fine;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polynomial_detection() {
        let x = Expr::var(X);
        let l = Expr::param(0);
        let p = (&x / &l).powi(2) - x.powi(3) * Expr::rational(1, 3) / l.powi(3);
        let c = poly_coeffs(&p).expect("a polynomial");
        assert_eq!(c.len(), 4);
        assert!(c[0].is_zero() && c[1].is_zero());
        assert_eq!(c[2], l.powi(-2));
        assert!(poly_coeffs(&(&x * Expr::pi() / &l).cos()).is_none());
        assert!(poly_coeffs(&x.sqrt()).is_none());
        assert!(poly_coeffs(&(Expr::one() / (&x + Expr::one()))).is_none());
        // (x − l)² expands: degree 2.
        assert_eq!(poly_coeffs(&(&x - &l).powi(2)).map(|c| c.len()), Some(3));
    }

    #[test]
    fn gauss_legendre_integrates_degree_2n_minus_1() {
        let (x, w) = gauss_legendre(POINTS);
        let deg = 2 * POINTS as i32 - 1;
        let got: f64 = x
            .iter()
            .zip(&w)
            .map(|(x, w)| w * (x.powi(deg - 1) + 1.0))
            .sum();
        let want = 2.0 / deg as f64 + 2.0;
        assert!((got - want).abs() < 1e-14, "{got} vs {want}");
    }

    #[test]
    fn exact_dependence() {
        let r = |v: &[i64]| -> Vec<BigRational> {
            v.iter()
                .map(|&a| BigRational::from_integer(a.into()))
                .collect()
        };
        assert_eq!(
            first_dependent_exact(&[r(&[0, 0, 1, 0]), r(&[0, 0, 0, 1])]),
            None
        );
        assert_eq!(
            first_dependent_exact(&[r(&[0, 1, 2]), r(&[0, 0, 1]), r(&[0, 2, 1])]),
            Some(2)
        );
        // Nearly dependent shapes fail the numeric test, independent ones pass.
        let g = [vec![1.0, 0.5], vec![0.5, 1.0]];
        assert_eq!(first_dependent_numeric(&g), None);
        let g = [vec![1.0, 1.0 - 1e-12], vec![1.0 - 1e-12, 1.0]];
        assert_eq!(first_dependent_numeric(&g), Some(1));
    }
}
