use std::collections::HashSet;

use proptest::prelude::*;

use super::*;

fn p(i: u32) -> Expr {
    Expr::param(i)
}
fn q(i: u32) -> Expr {
    Expr::coord(i)
}
fn qd(i: u32) -> Expr {
    Expr::rate(i)
}
fn n(k: i64) -> Expr {
    Expr::integer(k)
}
fn frac(a: i64, b: i64) -> Expr {
    Expr::rational(a, b)
}

/// l, m, mc as p0, p1, p2; coordinates and rates numbered from 1 as in the
/// usual textbook notation.
fn mech_names(v: Var) -> String {
    match v {
        Var::Param(0) => "l".into(),
        Var::Param(1) => "m".into(),
        Var::Param(2) => "mc".into(),
        Var::Param(i) => format!("a{i}"),
        Var::Coord(i) => format!("q{}", i + 1),
        Var::Rate(i) => format!("qd{}", i + 1),
        Var::Time => "t".into(),
    }
}

fn show(e: &Expr) -> String {
    e.display(&mech_names).to_string()
}

// ------------------------------------------------------------- identities

#[test]
fn polynomial_identity_reduces() {
    let x = p(0);
    let e = (&x + n(1)).powi(2) - x.powi(2) - n(2) * &x;
    assert_eq!(e, n(1));
    assert_eq!(e.as_rational(), Some(&Rational::ONE));
    let (a, b) = (p(0), p(1));
    let lhs = (&a + &b) * (&a - &b);
    assert_eq!(lhs, a.powi(2) - b.powi(2));
    assert_eq!((&a + &b).powi(3) - (&a + &b) * (&a + &b) * (&a + &b), n(0));
    assert!(((&a + &b).powi(3) - (&a + &b) * (&a + &b) * (&a + &b)).is_zero());
}

#[test]
fn like_terms_and_powers_collect() {
    let (x, y) = (p(0), p(1));
    assert_eq!(&x * &x, x.powi(2));
    assert_eq!(&x / &x, n(1));
    assert_eq!(&x * &y / &x, y);
    assert_eq!(x.powi(3) / x.powi(5), x.powi(-2));
    assert_eq!(&x + &x + &x, n(3) * &x);
    assert_eq!(frac(1, 2) * &x + frac(1, 3) * &x, frac(5, 6) * &x);
    let s = &x + n(1);
    assert_eq!(&s / &s, n(1));
    assert_eq!((n(2) * &x + n(2)) / &s, n(2));
    assert_eq!(x.sqrt() * x.sqrt(), x);
    assert_eq!(n(2) * n(3) + n(1), n(7));
    assert_eq!(-(-&x), x);
}

#[test]
fn numeric_powers_fold() {
    assert_eq!(frac(9, 4).sqrt(), frac(3, 2));
    assert_eq!(n(8).pow(&frac(2, 3)), n(4));
    assert_eq!(n(2).sqrt() * n(2).sqrt(), n(2));
    assert_eq!(n(8).sqrt(), n(2) * n(2).sqrt());
    assert_eq!(n(2).powi(-1).sqrt(), n(2).sqrt() / n(2));
    assert_eq!(n(2).pow(&frac(3, 2)), n(2) * n(2).sqrt());
    assert_eq!(
        n(2).powi(70).as_rational().map(|r| r.numer()),
        Some(num_bigint::BigInt::from(1u128 << 70))
    );
    assert!(n(2).sqrt().as_rational().is_none());
    assert!((n(-4).sqrt().eval(&Env::default())).is_nan());
}

#[test]
fn function_sign_normalisation_and_folding() {
    let u = q(0) - q(1);
    assert_eq!((-&u).cos(), u.cos());
    assert_eq!((-&u).sin(), -u.sin());
    assert_eq!((q(1) - q(0)).cos(), (q(0) - q(1)).cos());
    assert_eq!(show(&(q(1) - q(0)).cos()), "cos(q1 - q2)");
    assert_eq!((n(-3) * p(0)).tanh(), -(n(3) * p(0)).tanh());
    assert_eq!((-p(0)).cosh(), p(0).cosh());
    assert_eq!((-p(0)).abs(), p(0).abs());
    assert_eq!((n(-3) * p(0)).abs(), n(3) * p(0).abs());
    assert_eq!((n(-3) * p(0)).sign(), -p(0).sign());
    assert_eq!(n(-5).sign(), n(-1));
    assert_eq!(n(0).sin(), n(0));
    assert_eq!(n(0).cos(), n(1));
    assert_eq!(n(0).exp(), n(1));
    assert_eq!(n(1).log(), n(0));
    assert_eq!(p(0).exp().log(), p(0));
    assert_eq!(frac(-7, 2).abs(), frac(7, 2));
    // The argument is canonical too.
    assert_eq!(
        ((q(0) + n(1)).powi(2) - q(0).powi(2)).sin(),
        (n(2) * q(0) + n(1)).sin()
    );
}

#[test]
fn pythagorean_identity_in_sums() {
    let (a, m, b) = (p(3), p(1), p(4));
    let u = q(0) - q(1);
    let e = &a * &m * u.sin().powi(2) + &a * &m * u.cos().powi(2) + &b;
    assert_eq!(e, &a * &m + &b);

    // Partly matching coefficients: the common part collapses, the rest stays.
    let x = q(0);
    let e = n(3) * x.sin().powi(2) + n(2) * x.cos().powi(2);
    assert_eq!(e, n(2) + x.sin().powi(2));
    let e = n(2) * x.sin().powi(2) + n(5) * x.cos().powi(2) + n(1);
    assert_eq!(e, n(3) + n(3) * x.cos().powi(2));

    // Kinetic energy of a point on a rotating rod: v^2 = l^2 qd^2.
    let (l, w) = (p(0), qd(0));
    let vx = -(&l * x.sin() * &w);
    let vy = &l * x.cos() * &w;
    assert_eq!(vx.powi(2) + vy.powi(2), l.powi(2) * w.powi(2));

    // Higher powers: sin^4 + sin^2 cos^2 = sin^2.
    let e = x.sin().powi(4) + x.sin().powi(2) * x.cos().powi(2);
    assert_eq!(e, x.sin().powi(2));

    // Nothing to do with opposite signs or different arguments.
    let e = x.sin().powi(2) - x.cos().powi(2);
    assert_eq!(e.free_vars().len(), 1);
    assert!(matches!(e.view(), View::Sum { terms, .. } if terms.len() == 2));
    let e = x.sin().powi(2) + q(1).cos().powi(2);
    assert!(matches!(e.view(), View::Sum { terms, .. } if terms.len() == 2));
}

#[test]
fn angle_addition_in_sums() {
    let (a, b) = (q(0), q(1));
    let e = a.cos() * b.cos() + a.sin() * b.sin();
    assert_eq!(e, (&a - &b).cos());
    assert_eq!(a.cos() * b.cos() - a.sin() * b.sin(), (&a + &b).cos());
    assert_eq!(a.sin() * b.cos() + a.cos() * b.sin(), (&a + &b).sin());
    assert_eq!(a.sin() * b.cos() - a.cos() * b.sin(), (&a - &b).sin());
    assert_eq!(a.cos() * b.sin() - a.sin() * b.cos(), (&b - &a).sin());
    // Partial: the common part combines, the rest stays.
    let e = n(3) * a.cos() * b.cos() + a.sin() * b.sin();
    assert_eq!(e, (&a - &b).cos() + n(2) * a.cos() * b.cos());
    // With other factors and a third angle left alone.
    let (l, c) = (p(0), q(2));
    let e = &l * a.cos() * b.cos() * c.sin() + &l * a.sin() * b.sin() * c.sin();
    assert_eq!(e, &l * (&a - &b).cos() * c.sin());
}

/// The mass matrix of a two-link chain from Cartesian velocities: the
/// identities bring it to the textbook form.
#[test]
fn kinetic_energy_of_double_pendulum() {
    let (l1, l2, m1, m2) = (p(0), p(1), p(2), p(3));
    let (x1, y1) = (&l1 * q(0).sin(), -(&l1 * q(0).cos()));
    let (x2, y2) = (&x1 + &l2 * q(1).sin(), &y1 - &l2 * q(1).cos());
    let dt = |e: &Expr| (0..2).map(|k| e.diff(Var::Coord(k)) * qd(k)).sum::<Expr>();
    let t = frac(1, 2) * &m1 * (dt(&x1).powi(2) + dt(&y1).powi(2))
        + frac(1, 2) * &m2 * (dt(&x2).powi(2) + dt(&y2).powi(2));
    let mass = |i: u32, j: u32| t.diff(Var::Rate(i)).diff(Var::Rate(j));
    assert_eq!(mass(0, 0), l1.powi(2) * (&m1 + &m2));
    assert_eq!(mass(1, 1), l2.powi(2) * &m2);
    assert_eq!(mass(0, 1), &l1 * &l2 * &m2 * (q(0) - q(1)).cos());
    assert_eq!(mass(1, 0), mass(0, 1));
    let names = |v: Var| match v {
        Var::Param(0) => "l1".to_string(),
        Var::Param(1) => "l2".to_string(),
        Var::Param(2) => "m1".to_string(),
        Var::Param(3) => "m2".to_string(),
        other => mech_names(other),
    };
    assert_eq!(
        mass(0, 1).display(&names).to_string(),
        "l1*l2*m2*cos(q1 - q2)"
    );
    assert_eq!(mass(0, 0).display(&names).to_string(), "l1^2*m1 + l1^2*m2");
}

#[test]
fn division_by_sums_is_kept_as_a_factor() {
    let (x, y) = (p(0), p(1));
    let e = &x / (&y + n(1));
    match e.view() {
        View::Product { coeff, factors } => {
            assert!(coeff.is_one());
            assert_eq!(factors.len(), 2);
        }
        other => panic!("expected a product, got {other:?}"),
    }
    // Content and sign of the denominator are normalised.
    assert_eq!(n(1) / (n(-2) * &y - n(2)), frac(-1, 2) / (&y + n(1)));
    // Division by a zero constant does not panic; it evaluates to infinity.
    let inf = n(1) / n(0);
    assert!(inf.eval(&Env::default()).is_infinite());
}

#[test]
fn equal_expressions_hash_equal() {
    let u = q(0) - q(1);
    let e1 = p(0).powi(2) * p(1) * u.cos() / n(4);
    let e2 = u.cos() * frac(1, 4) * p(1) * p(0) * p(0);
    assert_eq!(e1, e2);
    let set: HashSet<Expr> = [e1.clone(), e2.clone(), e1.clone() + n(0)]
        .into_iter()
        .collect();
    assert_eq!(set.len(), 1);
    assert_eq!(e1.cmp(&e2), std::cmp::Ordering::Equal);
    assert_ne!(e1, e1.clone() + n(1));
}

#[test]
fn exact_decimal_literals() {
    assert_eq!(Expr::decimal("1.61"), Ok(frac(161, 100)));
    assert_eq!(Expr::decimal("7.36e10"), Ok(n(73_600_000_000)));
    assert_eq!(Expr::decimal(".5"), Ok(frac(1, 2)));
    assert_eq!(Expr::decimal("-0.125"), Ok(frac(-1, 8)));
    assert_eq!(Expr::decimal("2.5E-1"), Ok(frac(1, 4)));
    // 0.1 + 0.2 is exactly 0.3 here, unlike in floating point.
    let s = Expr::decimal("0.1").expect("literal") + Expr::decimal("0.2").expect("literal");
    assert_eq!(Ok(s), Expr::decimal("0.3"));
    assert!(Expr::decimal("1.2.3").is_err());
    assert!(Expr::decimal("abc").is_err());
    assert!(Expr::decimal("").is_err());
}

// ---------------------------------------------------------------- display

#[test]
fn display_is_canonical_and_readable() {
    let (l, m, mc) = (p(0), p(1), p(2));
    let e = l.powi(2) * &mc + l.powi(2) * &m / n(4);
    assert_eq!(show(&e), "1/4*l^2*m + l^2*mc");
    let e2 = frac(1, 4) * &m * &l * &l + &mc * l.powi(2);
    assert_eq!(show(&e2), show(&e));

    let d = (q(0) - q(1)).cos().diff(Var::Coord(0));
    assert_eq!(show(&d), "-sin(q1 - q2)");
    assert_eq!(show(&(p(3) / (n(4) * p(4)))), "a3/(4*a4)");
    assert_eq!(show(&p(3).sqrt()), "sqrt(a3)");
    assert_eq!(show(&(n(1) / p(3).sqrt())), "1/sqrt(a3)");
    assert_eq!(show(&(p(3) + n(1)).powi(2)), "2*a3 + a3^2 + 1");
    assert_eq!(show(&(n(2) / (p(3) + n(1)))), "2/(a3 + 1)");
    assert_eq!(show(&(p(3) - n(1))), "a3 - 1");
    assert_eq!(show(&(-p(3) * p(4))), "-a3*a4");
    assert_eq!(show(&p(3).pow(&(p(4) + n(1)))), "a3^(a4 + 1)");
    assert_eq!(show(&p(3).pow(&frac(1, 3))), "a3^(1/3)");
    assert_eq!(show(&(Expr::pi() * qd(0).powi(2) / n(3))), "1/3*pi*qd1^2");
    assert_eq!(show(&frac(-3, 2)), "-3/2");
    assert_eq!(format!("{}", q(0) * Expr::time()), "q0*t");
}

/// The printed form of many differently built but equal expressions is the
/// same string.
#[test]
fn display_is_stable_under_construction_order() {
    let parts = [
        p(0),
        q(0).cos(),
        frac(3, 7),
        qd(1).powi(2),
        (q(0) - q(2)).sin(),
    ];
    let forward: Expr =
        parts.iter().cloned().product::<Expr>() + parts.iter().cloned().sum::<Expr>();
    let backward: Expr =
        parts.iter().rev().cloned().sum::<Expr>() + parts.iter().rev().cloned().product::<Expr>();
    assert_eq!(forward, backward);
    assert_eq!(show(&forward), show(&backward));
    assert_eq!(show(&forward), forward.display(&mech_names).to_string());
}

// ------------------------------------------------------------------- diff

#[test]
fn derivatives_match_hand_results() {
    let (x, y) = (q(0), q(1));
    assert_eq!((&x - &y).cos().diff(Var::Coord(0)), -(&x - &y).sin());
    assert_eq!((&x - &y).cos().diff(Var::Coord(1)), (&x - &y).sin());
    assert_eq!(x.powi(3).diff(Var::Coord(0)), n(3) * x.powi(2));
    assert_eq!(
        x.powi(2).sin().diff(Var::Coord(0)),
        n(2) * &x * x.powi(2).cos()
    );
    assert_eq!(x.log().diff(Var::Coord(0)), x.powi(-1));
    assert_eq!(x.sqrt().diff(Var::Coord(0)), frac(1, 2) / x.sqrt());
    assert_eq!((&x * &y).diff(Var::Coord(0)), y);
    assert_eq!(x.tan().diff(Var::Coord(0)), x.cos().powi(-2));
    assert_eq!(x.abs().diff(Var::Coord(0)), x.sign());
    assert_eq!(x.exp().diff(Var::Coord(0)), x.exp());
    assert_eq!(
        (n(1) / (&x + n(1))).diff(Var::Coord(0)),
        -(&x + n(1)).powi(-2)
    );
    // d/dx x^y = y x^(y-1) (through the general rule).
    let e = x.pow(&p(0));
    assert_eq!(e.diff(Var::Coord(0)), &p(0) * x.pow(&p(0)) / &x);
    assert_eq!(e.diff(Var::Param(0)), x.pow(&p(0)) * x.log());
    // Rates and coordinates are independent; time is explicit only.
    assert!((qd(0) * x.sin()).diff(Var::Rate(1)).is_zero());
    assert!((qd(0) * x.sin()).diff(Var::Time).is_zero());
    assert_eq!((Expr::time() * &x).diff(Var::Time), x);
}

#[test]
fn substitution() {
    let (x, y) = (q(0), q(1));
    let e = (&x - &y).cos() * p(0) + qd(0).powi(2) * &x;
    assert_eq!(e.subs(Var::Coord(0), &y), p(0) + qd(0).powi(2) * &y);
    let rest = e.subs_all(&|v| matches!(v, Var::Coord(_) | Var::Rate(_)).then(Expr::zero));
    assert_eq!(rest, p(0));
    assert!(!rest.depends_on(Var::Coord(0)));
    assert_eq!(e.subs(Var::Param(7), &n(3)), e);
    // Substituting a sum re-expands.
    let f = x.powi(2);
    assert_eq!(
        f.subs(Var::Coord(0), &(&y + n(1))),
        y.powi(2) + n(2) * &y + n(1)
    );
}

#[test]
fn variable_queries_and_view() {
    let e = (q(0) - q(1)).cos() * p(0) + qd(3) * Expr::time() + Expr::pi();
    let vars: Vec<Var> = e.free_vars().into_iter().collect();
    assert_eq!(
        vars,
        vec![
            Var::Param(0),
            Var::Coord(0),
            Var::Coord(1),
            Var::Rate(3),
            Var::Time
        ]
    );
    assert!(e.depends_on(Var::Coord(1)));
    assert!(!e.depends_on(Var::Coord(2)));
    // Coord(14) shares a mask bit with Coord(0); the exact answer is still no.
    assert!(!e.depends_on(Var::Coord(14)));
    assert_eq!(n(3).as_rational(), Some(&Rational::integer(3)));
    assert!(p(0).as_rational().is_none());
    assert!(matches!(e.view(), View::Sum { .. }));
    assert!(matches!(p(0).view(), View::Atom(Atom::Var(Var::Param(0)))));
}

// -------------------------------------------------------------- random trees

/// Construction trees evaluated directly in floating point: an oracle that
/// does not share any code with the canonicaliser.
#[derive(Debug, Clone)]
enum Tree {
    Var(Var),
    Num(i64, i64),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    /// a / (2 + b^2): never singular.
    Div(Box<Tree>, Box<Tree>),
    Powi(Box<Tree>, i64),
    Neg(Box<Tree>),
    Sin(Box<Tree>),
    Cos(Box<Tree>),
    Tanh(Box<Tree>),
    /// exp(sin a): bounded.
    ExpSin(Box<Tree>),
    /// log(1 + a^2)
    Log1p2(Box<Tree>),
    /// sqrt(1 + a^2)
    Hypot1(Box<Tree>),
    Abs(Box<Tree>),
    Sign(Box<Tree>),
}

const VARS: [Var; 5] = [
    Var::Param(0),
    Var::Coord(0),
    Var::Coord(1),
    Var::Rate(0),
    Var::Time,
];

fn leaf() -> impl Strategy<Value = Tree> {
    prop_oneof![
        3 => (0..VARS.len()).prop_map(|i| Tree::Var(VARS[i])),
        1 => (-4i64..5, 1i64..4).prop_map(|(a, b)| Tree::Num(a, b)),
    ]
}

fn tree(smooth: bool, trig: bool, div: bool) -> impl Strategy<Value = Tree> {
    tree_with(smooth, trig, div, true)
}

/// `tree`, optionally without `Hypot1` (√(1 + x²): a power of a sum).
fn tree_with(smooth: bool, trig: bool, div: bool, radicals: bool) -> impl Strategy<Value = Tree> {
    leaf().prop_recursive(4, 24, 2, move |inner| {
        let b = |f: fn(Box<Tree>, Box<Tree>) -> Tree| {
            (inner.clone(), inner.clone()).prop_map(move |(x, y)| f(Box::new(x), Box::new(y)))
        };
        let u = |f: fn(Box<Tree>) -> Tree| inner.clone().prop_map(move |x| f(Box::new(x)));
        let mut options: Vec<(u32, BoxedStrategy<Tree>)> = vec![
            (3, b(Tree::Add).boxed()),
            (2, b(Tree::Sub).boxed()),
            (3, b(Tree::Mul).boxed()),
            (
                1,
                (inner.clone(), 0i64..4)
                    .prop_map(|(x, k)| Tree::Powi(Box::new(x), k))
                    .boxed(),
            ),
            (1, u(Tree::Neg).boxed()),
            (1, u(Tree::Tanh).boxed()),
            (1, u(Tree::ExpSin).boxed()),
            (1, u(Tree::Log1p2).boxed()),
        ];
        if radicals {
            options.push((1, u(Tree::Hypot1).boxed()));
        }
        if div {
            options.push((1, b(Tree::Div).boxed()));
        }
        if trig {
            options.push((2, u(Tree::Sin).boxed()));
            options.push((2, u(Tree::Cos).boxed()));
        }
        if !smooth {
            options.push((1, u(Tree::Abs).boxed()));
            options.push((1, u(Tree::Sign).boxed()));
        }
        proptest::strategy::Union::new_weighted(options)
    })
}

impl Tree {
    fn expr(&self) -> Expr {
        match self {
            Tree::Var(v) => Expr::var(*v),
            Tree::Num(a, b) => frac(*a, *b),
            Tree::Add(a, b) => a.expr() + b.expr(),
            Tree::Sub(a, b) => a.expr() - b.expr(),
            Tree::Mul(a, b) => a.expr() * b.expr(),
            Tree::Div(a, b) => a.expr() / (n(2) + b.expr().powi(2)),
            Tree::Powi(a, k) => a.expr().powi(*k),
            Tree::Neg(a) => -a.expr(),
            Tree::Sin(a) => a.expr().sin(),
            Tree::Cos(a) => a.expr().cos(),
            Tree::Tanh(a) => a.expr().tanh(),
            Tree::ExpSin(a) => a.expr().sin().exp(),
            Tree::Log1p2(a) => (n(1) + a.expr().powi(2)).log(),
            Tree::Hypot1(a) => (n(1) + a.expr().powi(2)).sqrt(),
            Tree::Abs(a) => a.expr().abs(),
            Tree::Sign(a) => a.expr().sign(),
        }
    }

    /// Direct value and a bound on the magnitudes met on the way (used to
    /// scale tolerances: expansion may cancel large terms).
    fn eval(&self, x: &dyn Fn(Var) -> f64) -> (f64, f64) {
        let un = |a: &Tree, f: fn(f64) -> f64| {
            let (v, m) = a.eval(x);
            let r = f(v);
            (r, r.abs() + 3.0 * m)
        };
        match self {
            Tree::Var(v) => (x(*v), x(*v).abs()),
            Tree::Num(a, b) => (*a as f64 / *b as f64, (*a as f64 / *b as f64).abs()),
            Tree::Add(a, b) | Tree::Sub(a, b) => {
                let ((va, ma), (vb, mb)) = (a.eval(x), b.eval(x));
                let v = if matches!(self, Tree::Add(..)) {
                    va + vb
                } else {
                    va - vb
                };
                (v, ma + mb)
            }
            Tree::Mul(a, b) => {
                let ((va, ma), (vb, mb)) = (a.eval(x), b.eval(x));
                (va * vb, ma * mb)
            }
            Tree::Div(a, b) => {
                let ((va, ma), (vb, mb)) = (a.eval(x), b.eval(x));
                (va / (2.0 + vb * vb), ma * (1.0 + mb * mb))
            }
            Tree::Powi(a, k) => {
                let (v, m) = a.eval(x);
                (v.powi(*k as i32), m.powi(*k as i32))
            }
            Tree::Neg(a) => {
                let (v, m) = a.eval(x);
                (-v, m)
            }
            Tree::Sin(a) => un(a, f64::sin),
            Tree::Cos(a) => un(a, f64::cos),
            Tree::Tanh(a) => un(a, f64::tanh),
            Tree::ExpSin(a) => un(a, |v| v.sin().exp()),
            Tree::Log1p2(a) => {
                let (v, m) = a.eval(x);
                ((1.0 + v * v).ln(), (1.0 + v * v).ln() + 3.0 * (1.0 + m * m))
            }
            Tree::Hypot1(a) => {
                let (v, m) = a.eval(x);
                (
                    (1.0 + v * v).sqrt(),
                    (1.0 + v * v).sqrt() + 3.0 * (1.0 + m * m),
                )
            }
            Tree::Abs(a) => un(a, f64::abs),
            Tree::Sign(a) => un(a, |v| Func::Sign.apply_f64(v)),
        }
    }
}

fn point() -> impl Strategy<Value = [f64; 5]> {
    proptest::array::uniform5(-1.3f64..1.3)
}

fn lookup(pt: &[f64; 5]) -> impl Fn(Var) -> f64 + '_ {
    move |v| match VARS.iter().position(|w| *w == v) {
        Some(i) => pt[i],
        None => panic!("unexpected variable {v:?}"),
    }
}

fn env_of(pt: &[f64; 5]) -> ([f64; 1], [f64; 2], [f64; 1], f64) {
    ([pt[0]], [pt[1], pt[2]], [pt[3]], pt[4])
}

/// Magnitude bound of a canonical expression, walked through `view()`.
fn magnitude(e: &Expr, env: &Env<'_>) -> f64 {
    match e.view() {
        View::Const(r) => r.to_f64().abs(),
        View::Atom(_) => e.eval(env).abs(),
        View::Sum { constant, terms } => {
            terms.iter().map(|t| magnitude(t, env)).sum::<f64>() + constant.to_f64().abs()
        }
        View::Product { coeff, factors } => {
            factors.iter().map(|f| magnitude(f, env)).product::<f64>() * coeff.to_f64().abs()
        }
        View::Pow { base, exp } => {
            let m = magnitude(base, env);
            let x = exp.eval(env);
            if x < 0.0 {
                // Denominators here are bounded away from zero.
                e.eval(env).abs() * (1.0 + m)
            } else {
                m.max(1.0).powf(x)
            }
        }
        View::Func(_, a) => e.eval(env).abs() + 3.0 * magnitude(a, env),
    }
}

fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + scale)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    /// The canonical form evaluates to the same number as the construction.
    #[test]
    fn canonical_form_preserves_value(t in tree(false, true, true), pt in point()) {
        let (direct, mag) = t.eval(&lookup(&pt));
        prop_assume!(direct.is_finite() && mag < 1e8);
        let e = t.expr();
        let (params, qs, qds, time) = env_of(&pt);
        let env = Env { params: &params, q: &qs, qd: &qds, t: time };
        let v = e.eval(&env);
        // sign() can flip when cancellation moves its argument across zero.
        let has_sign = format!("{t:?}").contains("Sign");
        prop_assert!(has_sign || close(v, direct, mag, 1e-9), "{} = {v} vs {direct}", e);
    }

    /// Tape and tree evaluation agree on arbitrary canonical expressions.
    #[test]
    fn tape_matches_eval(ts in proptest::collection::vec(tree(false, true, true), 1..5), pt in point()) {
        let exprs: Vec<Expr> = ts.iter().map(Tree::expr).collect();
        let tape = compile(&exprs);
        let (params, qs, qds, time) = env_of(&pt);
        let env = Env { params: &params, q: &qs, qd: &qds, t: time };
        let mut out = vec![0.0; exprs.len()];
        tape.eval(&env, &mut out);
        for (e, o) in exprs.iter().zip(&out) {
            let v = e.eval(&env);
            let mag = magnitude(e, &env);
            prop_assume!(v.is_finite() && mag < 1e8);
            prop_assert!(close(*o, v, mag, 1e-11), "{} : tape {o} vs eval {v}", e);
        }
        // Every op reads only earlier temporaries (code generators rely on it).
        for (i, op) in tape.ops().iter().enumerate() {
            prop_assert!(op.operands().all(|k| (k as usize) < i));
        }
    }

    /// Derivatives against a fourth-order central difference of the
    /// construction tree.
    #[test]
    fn derivative_matches_finite_difference(t in tree(true, true, true), pt in point(), which in 0..VARS.len()) {
        let v = VARS[which];
        let (direct, mag) = t.eval(&lookup(&pt));
        prop_assume!(direct.is_finite() && mag < 1e6);
        let h = 1e-3;
        let at = |s: f64| {
            let mut shifted = pt;
            shifted[which] += s;
            t.eval(&lookup(&shifted)).0
        };
        let fd = (-at(2.0 * h) + 8.0 * at(h) - 8.0 * at(-h) + at(-2.0 * h)) / (12.0 * h);
        let d = t.expr().diff(v);
        let (params, qs, qds, time) = env_of(&pt);
        let env = Env { params: &params, q: &qs, qd: &qds, t: time };
        let dv = d.eval(&env);
        let scale = magnitude(&d, &env).max(mag);
        prop_assert!(close(dv, fd, scale, 1e-6), "d/d{v:?} {} = {dv}, fd {fd}", t.expr());
    }

    /// Substituting a number agrees with evaluating at that number.
    #[test]
    fn substitution_matches_evaluation(t in tree(true, true, true), pt in point(), which in 0..VARS.len(), k in -3i64..4) {
        let v = VARS[which];
        let mut moved = pt;
        moved[which] = k as f64 / 2.0;
        let (direct, mag) = t.eval(&lookup(&moved));
        prop_assume!(direct.is_finite() && mag < 1e8);
        let s = t.expr().subs(v, &frac(k, 2));
        prop_assert!(!s.depends_on(v));
        let (params, qs, qds, time) = env_of(&pt);
        let env = Env { params: &params, q: &qs, qd: &qds, t: time };
        prop_assert!(close(s.eval(&env), direct, mag, 1e-9));
    }

    /// Sums of products of sines and cosines are where the Pythagorean and
    /// angle-addition rewrites fire; their value must not change. Each term
    /// may get a partner with the first two functions swapped (sin <-> cos),
    /// so that matching pairs are common.
    #[test]
    fn trig_rewrites_preserve_value(
        terms in proptest::collection::vec(
            (
                -3i64..4,
                -3i64..4,
                proptest::collection::vec((any::<bool>(), 0usize..3, 1i64..3), 0..4),
            ),
            1..6,
        ),
        pt in point(),
    ) {
        let args = [q(0), q(1), q(0) - q(1)];
        let (params, qs, qds, time) = env_of(&pt);
        let env = Env { params: &params, q: &qs, qd: &qds, t: time };
        let arg_vals = [pt[1], pt[2], pt[1] - pt[2]];
        let mut e = Expr::zero();
        let mut direct = 0.0;
        let mut add_term = |c: i64, factors: &[(bool, usize, i64)]| {
            let mut t = n(c);
            let mut v = c as f64;
            for &(is_sin, which, k) in factors {
                let f = if is_sin { args[which].sin() } else { args[which].cos() };
                t *= f.powi(k);
                let x = arg_vals[which];
                v *= if is_sin { x.sin() } else { x.cos() }.powi(k as i32);
            }
            e += t;
            direct += v;
        };
        for (c, c2, factors) in &terms {
            add_term(*c, factors);
            if *c2 != 0 {
                let mut swapped = factors.clone();
                for f in swapped.iter_mut().take(2) {
                    f.0 = !f.0;
                }
                add_term(*c2, &swapped);
            }
        }
        prop_assert!(close(e.eval(&env), direct, 10.0, 1e-12), "{} = {} vs {direct}", e, e.eval(&env));
    }

    /// Algebraic laws hold structurally for polynomials in atoms and
    /// function applications. Without sin/cos, because the Pythagorean
    /// rewrite is local, without division, because there is no rational
    /// function normal form (see the module notes), and without radicals of
    /// sums: x·√s·s merges into x·s^(3/2), which the distributed x·√s + x·s₁√s
    /// does not recombine into (no normal form for those either).
    #[test]
    fn ring_laws_hold_exactly(a in tree_with(true, false, false, false), b in tree_with(true, false, false, false), c in tree_with(true, false, false, false)) {
        let (a, b, c) = (a.expr(), b.expr(), c.expr());
        prop_assert_eq!(&a + &b, &b + &a);
        prop_assert_eq!(&a * &b, &b * &a);
        prop_assert_eq!((&a + &b) + &c, &a + (&b + &c));
        prop_assert_eq!((&a * &b) * &c, &a * (&b * &c));
        prop_assert_eq!(&a * (&b + &c), &a * &b + &a * &c);
        prop_assert!((&a - &a).is_zero());
        prop_assert_eq!(show(&(&a + &b)), show(&(&b + &a)));
    }

    /// Commutativity holds even with the trigonometric rewrite.
    #[test]
    fn commutativity_with_trig(a in tree(false, true, true), b in tree(false, true, true)) {
        let (a, b) = (a.expr(), b.expr());
        prop_assert_eq!(&a + &b, &b + &a);
        prop_assert_eq!(&a * &b, &b * &a);
        prop_assert!((&a - &a).is_zero());
    }
}

// ------------------------------------------------------------------- tape

#[test]
fn tape_shares_subexpressions() {
    let (l, m) = (p(0), p(1));
    let c = (q(0) - q(1)).cos();
    let exprs = vec![
        &c * &l * &m,
        n(3) * &c * &l * &m,
        &c * &m + l.powi(8),
        l.powi(4),
    ];
    let tape = compile(&exprs);
    let funcs = tape
        .ops()
        .iter()
        .filter(|o| matches!(o, Op::Func(..)))
        .count();
    assert_eq!(funcs, 1, "cos(q1 - q2) computed once: {:?}", tape.ops());
    let loads = tape
        .ops()
        .iter()
        .filter(|o| matches!(o, Op::Load(_)))
        .count();
    assert_eq!(loads, 4);
    // l^8 by squaring: 3 multiplications, l^4 reuses two of them.
    // Ops: sub, cos, l*m, (l*m)*cos, 3*that, m*cos, l^2, l^4, l^8, add.
    assert_eq!(tape.op_count(), 10, "{:?}", tape.ops());
    let env = Env {
        params: &[1.5, 2.0],
        q: &[0.3, -0.4],
        qd: &[],
        t: 0.0,
    };
    let mut out = [0.0; 4];
    tape.eval(&env, &mut out);
    for (e, o) in exprs.iter().zip(out) {
        assert!((e.eval(&env) - o).abs() < 1e-12);
    }
    // A clone evaluates independently.
    let mut out2 = [0.0; 4];
    tape.clone().eval(&env, &mut out2);
    assert_eq!(out, out2);
}

/// What a code generator does with a tape: one `let` per temporary.
#[test]
fn tape_is_walkable_for_code_generation() {
    let c = (q(0) - q(1)).cos();
    let tape = compile(&[p(0) * &c, n(2) * p(0) * &c]);
    let var = |v: Var| match v {
        Var::Param(i) => format!("p[{i}]"),
        Var::Coord(i) => format!("q[{i}]"),
        Var::Rate(i) => format!("qd[{i}]"),
        Var::Time => "t".to_string(),
    };
    let mut src = String::new();
    for (i, op) in tape.ops().iter().enumerate() {
        let rhs = match *op {
            Op::Const(x) => format!("{x:?}"),
            Op::Load(v) => var(v),
            Op::Add(a, b) => format!("t{a} + t{b}"),
            Op::Sub(a, b) => format!("t{a} - t{b}"),
            Op::Mul(a, b) => format!("t{a} * t{b}"),
            Op::Div(a, b) => format!("t{a} / t{b}"),
            Op::Neg(a) => format!("-t{a}"),
            Op::Powi(a, k) => format!("t{a}.powi({k})"),
            Op::Powf(a, x) => format!("t{a}.powf({x:?})"),
            Op::Pow(a, b) => format!("t{a}.powf(t{b})"),
            Op::Sqrt(a) => format!("t{a}.sqrt()"),
            Op::Func(f, a) => format!("t{a}.{}()", f.name()),
        };
        src.push_str(&format!("let t{i} = {rhs};\n"));
    }
    let outs: Vec<String> = tape.outputs().iter().map(|k| format!("t{k}")).collect();
    src.push_str(&format!("[{}]\n", outs.join(", ")));
    assert_eq!(
        src,
        "let t0 = p[0];\nlet t1 = q[0];\nlet t2 = q[1];\nlet t3 = t1 - t2;\nlet t4 = t3.cos();\n\
         let t5 = t0 * t4;\nlet t6 = 2.0;\nlet t7 = t6 * t5;\n[t5, t7]\n"
    );
}

#[test]
fn tape_handles_constants_and_negative_sums() {
    let exprs = vec![
        n(0),
        frac(-3, 2),
        -p(0) - p(1),
        n(1) / p(0).sqrt(),
        p(0).pow(&p(1)),
        -p(0) + n(2),
    ];
    let tape = compile(&exprs);
    let env = Env {
        params: &[4.0, 0.5],
        q: &[],
        qd: &[],
        t: 0.0,
    };
    let mut out = [0.0; 6];
    tape.eval(&env, &mut out);
    assert_eq!(out, [0.0, -1.5, -4.5, 0.5, 2.0, -2.0]);
}

#[test]
fn expressions_are_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Expr>();
    check::<Tape>();
    let e = p(0) * q(0).cos();
    let handle = std::thread::spawn(move || e.diff(Var::Coord(0)));
    let d = handle.join().expect("thread");
    assert_eq!(d, -(p(0) * q(0).sin()));
}

// ------------------------------------------------------------- workloads

/// Mass matrix of a planar chain of `parts` point masses with absolute
/// angles: M_ij = cos(q_i - q_j) · Σ_k m_k a_ki a_kj.
fn chain_mass_matrix(parts: u32) -> Vec<Expr> {
    let (l, m, mc) = (p(0), p(1), p(2));
    let mut out = Vec::new();
    for i in 0..parts {
        for j in i..parts {
            let mut s = Expr::zero();
            for k in j..parts {
                // Point k sits on link k; links have lengths (k+1)/parts·l and
                // masses (k+2)/(2 parts)·m.
                let a_ki = Rational::new(i64::from(i) + 1, i64::from(parts)).expect("nonzero");
                let a_kj = Rational::new(i64::from(j) + 1, i64::from(parts)).expect("nonzero");
                let m_k = Rational::new(i64::from(k) + 2, 2 * i64::from(parts)).expect("nonzero");
                s += Expr::num(&(&m_k * &a_ki) * &a_kj) * l.powi(2) * &m;
            }
            let a_pi = Rational::new(i64::from(i) + 1, i64::from(parts)).expect("nonzero");
            let a_pj = Rational::new(i64::from(j) + 1, i64::from(parts)).expect("nonzero");
            s += Expr::num(&a_pi * &a_pj) * l.powi(2) * &mc;
            out.push((q(i) - q(j)).cos() * s);
        }
    }
    out
}

/// Uniform chain of point masses `m` at the ends of links of length `l`,
/// absolute angles: `T = 1/2 m Σ_k (ẋ_k² + ẏ_k²)`.
fn chain_kinetic_energy(links: u32) -> Expr {
    let (l, m) = (p(0), p(1));
    let mut vx = Expr::zero();
    let mut vy = Expr::zero();
    let mut squares = Vec::new();
    for k in 0..links {
        vx += &l * q(k).cos() * qd(k);
        vy += &l * q(k).sin() * qd(k);
        squares.push(vx.powi(2));
        squares.push(vy.powi(2));
    }
    frac(1, 2) * &m * Expr::sum(squares)
}

/// Closed form of the mass matrix of [`chain_kinetic_energy`]:
/// `M_ij = (links - max(i, j)) l² m cos(q_i - q_j)`, upper triangle.
fn chain_mass_matrix_plain(links: u32) -> Vec<Expr> {
    let (l, m) = (p(0), p(1));
    let mut out = Vec::new();
    for i in 0..links {
        for j in i..links {
            out.push(n(i64::from(links - j)) * l.powi(2) * &m * (q(i) - q(j)).cos());
        }
    }
    out
}

#[test]
fn kinetic_energy_of_small_chain() {
    let ke = chain_kinetic_energy(3);
    let mut m = Vec::new();
    for i in 0..3 {
        for j in i..3 {
            m.push(ke.diff(Var::Rate(i)).diff(Var::Rate(j)));
        }
    }
    assert_eq!(m, chain_mass_matrix_plain(3));
}

#[test]
fn mass_matrix_small_is_right() {
    let mm = chain_mass_matrix(2);
    assert_eq!(mm.len(), 3);
    // M_00 = (m_0 a_00^2 + m_1 a_10^2) l^2 m + a^2 l^2 mc with a = 1/2,
    // m_0 = 1/2, m_1 = 3/4: (1/8 + 3/16) l^2 m + 1/4 l^2 mc.
    assert_eq!(show(&mm[0]), "5/16*l^2*m + 1/4*l^2*mc");
    assert_eq!(
        show(&mm[1]),
        "3/8*l^2*m*cos(q1 - q2) + 1/2*l^2*mc*cos(q1 - q2)"
    );
    let lin: Vec<Expr> = mm
        .iter()
        .map(|e| e.subs_all(&|v| matches!(v, Var::Coord(_)).then(Expr::zero)))
        .collect();
    assert_eq!(show(&lin[1]), "3/8*l^2*m + 1/2*l^2*mc");
}

/// The correctness checks of `bench_mass_matrix` (ignored: it is a timing), at its sizes, in
/// CI (about 4 s in debug on the 2-core machine): the compiled tape of the 100-part chain's
/// mass matrix equals the expression tree on every entry (the bench samples every 97th),
/// dM/dq vanishes at rest, and the mass matrix as second rate derivatives of the Cartesian
/// kinetic energy equals the one written directly.
#[test]
fn chain_mass_matrix_tape_derivatives_and_lagrangian_agree() {
    let parts = 100;
    let mm = chain_mass_matrix(parts);
    let tape = compile(&mm);
    let qs: Vec<f64> = (0..parts).map(|i| 0.07 * f64::from(i)).collect();
    let env = Env {
        params: &[0.7, 1.3, 0.2],
        q: &qs,
        qd: &[],
        t: 0.0,
    };
    let mut out = vec![0.0; mm.len()];
    tape.eval(&env, &mut out);
    for (k, e) in mm.iter().enumerate() {
        assert!(
            (e.eval(&env) - out[k]).abs() < 1e-12 * (1.0 + out[k].abs()),
            "entry {k}"
        );
    }
    let p10 = 10;
    let mm10 = chain_mass_matrix(p10);
    let rest = |v: Var| matches!(v, Var::Coord(_) | Var::Rate(_)).then(Expr::zero);
    for e in &mm10 {
        for k in 0..p10 {
            let d = e.diff(Var::Coord(k));
            assert!(d.subs_all(&rest).is_zero(), "dM/dq{k} at rest");
        }
    }
    for links in [10u32, 20] {
        let ke = chain_kinetic_energy(links);
        let mut m = Vec::new();
        for i in 0..links {
            let di = ke.diff(Var::Rate(i));
            for j in i..links {
                m.push(di.diff(Var::Rate(j)));
            }
        }
        assert_eq!(m, chain_mass_matrix_plain(links), "{links} links");
    }
}

#[test]
#[ignore = "timing; run with --release -- --ignored --nocapture"]
fn bench_mass_matrix() {
    use std::time::Instant;
    let parts = 100;
    let t0 = Instant::now();
    let mm = chain_mass_matrix(parts);
    let t_build = t0.elapsed();
    let t1 = Instant::now();
    let zero_q = |v: Var| matches!(v, Var::Coord(_)).then(Expr::zero);
    let lin: Vec<Expr> = mm.iter().map(|e| e.subs_all(&zero_q)).collect();
    let t_subs = t1.elapsed();
    let t2 = Instant::now();
    let tape = compile(&mm);
    let t_compile = t2.elapsed();
    let t3 = Instant::now();
    let lin_tape = compile(&lin);
    let t_compile_lin = t3.elapsed();
    let total = t0.elapsed();

    let qs: Vec<f64> = (0..parts).map(|i| 0.01 * f64::from(i)).collect();
    let env = Env {
        params: &[0.7, 1.3, 0.2],
        q: &qs,
        qd: &[],
        t: 0.0,
    };
    let mut out = vec![0.0; mm.len()];
    let t4 = Instant::now();
    let reps = 100;
    for _ in 0..reps {
        tape.eval(&env, &mut out);
    }
    let t_eval = t4.elapsed() / reps;
    for (k, e) in mm.iter().enumerate().step_by(97) {
        assert!((e.eval(&env) - out[k]).abs() < 1e-12 * (1.0 + out[k].abs()));
    }
    println!(
        "P={parts}: {} entries; build {:?}, subs q=0 {:?}, compile {:?} ({} ops), compile linearised {:?} ({} ops); total {:?}; tape eval {:?}",
        mm.len(),
        t_build,
        t_subs,
        t_compile,
        tape.op_count(),
        t_compile_lin,
        lin_tape.op_count(),
        total,
        t_eval
    );

    // Christoffel-symbol workload for P = 10: all dM_ij/dq_k, plus
    // linearisation about rest of every entry.
    let p10 = 10;
    let t5 = Instant::now();
    let mm10 = chain_mass_matrix(p10);
    let mut ders = Vec::new();
    for e in &mm10 {
        for k in 0..p10 {
            ders.push(e.diff(Var::Coord(k)));
        }
    }
    let rest = |v: Var| matches!(v, Var::Coord(_) | Var::Rate(_)).then(Expr::zero);
    let lin10: Vec<Expr> = ders.iter().map(|e| e.subs_all(&rest)).collect();
    let t_diff = t5.elapsed();
    let tape10 = compile(&ders);
    let t_all10 = t5.elapsed();
    assert!(lin10.iter().all(Expr::is_zero), "dM/dq vanishes at rest");
    println!(
        "P={p10}: {} derivatives + linearisation {:?}, with compile {:?} ({} ops)",
        ders.len(),
        t_diff,
        t_all10,
        tape10.op_count()
    );

    // Lagrangian route: kinetic energy from Cartesian velocities, then the
    // mass matrix as second rate derivatives (exercises the trigonometric
    // rewrites on large sums).
    for links in [10u32, 20] {
        let t6 = Instant::now();
        let ke = chain_kinetic_energy(links);
        let t_ke = t6.elapsed();
        let mut m = Vec::new();
        for i in 0..links {
            let di = ke.diff(Var::Rate(i));
            for j in i..links {
                m.push(di.diff(Var::Rate(j)));
            }
        }
        let t_all = t6.elapsed();
        let direct = chain_mass_matrix_plain(links);
        assert_eq!(m, direct);
        println!(
            "Cartesian T for {links} links ({} terms): build {t_ke:?}, with mass matrix {t_all:?}",
            match ke.view() {
                View::Sum { terms, .. } => terms.len(),
                _ => 1,
            }
        );
    }
    if !cfg!(debug_assertions) {
        assert!(total.as_secs_f64() < 0.5, "P=100 pipeline took {total:?}");
    }
}
