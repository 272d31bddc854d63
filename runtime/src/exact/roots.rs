//! Bracketing root finder for real transcendental functions on `(start, max_x]`.
//!
//! Characteristic equations of beams have infinitely many simple roots whose
//! spacing tends to π, so a fixed-step sign-change scan brackets them all as long
//! as the step is below the spacing. A scan alone cannot *prove* that nothing was
//! missed (two roots inside one step cancel their sign changes), so the
//! recommended entry point, [`first_roots_counted`], takes an exact counting
//! function (for the beam: the Wittrick–Williams eigenvalue count) and subdivides
//! every step until each bracket holds exactly the number of roots the counter
//! says. [`first_roots`] is the uncounted variant; it only has a step-halving
//! consistency check, which is a heuristic.

use thiserror::Error;

/// Failure of the root finder. Every failure is reported; no NaN is returned.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum RootError {
    /// The scan configuration is unusable (non-finite or non-positive step, ...).
    #[error("invalid scan configuration: {0}")]
    InvalidConfig(&'static str),
    /// The function returned NaN or ±∞.
    #[error("function is not finite at x = {x}")]
    NonFinite {
        /// Where the function was evaluated.
        x: f64,
    },
    /// The function is exactly zero on a run of consecutive floats.
    #[error("function vanishes identically near x = {x}")]
    ZeroPlateau {
        /// Where the plateau was met.
        x: f64,
    },
    /// The scan reached `max_x` before `requested` roots were found.
    #[error("only {found} of {requested} roots found in (start, {max_x}]")]
    NotEnoughRoots {
        /// Roots found.
        found: usize,
        /// Roots asked for.
        requested: usize,
        /// End of the scanned range.
        max_x: f64,
    },
    /// `brent` was called on an interval without a sign change.
    #[error("no sign change on [{a}, {b}]")]
    NoSignChange {
        /// Left end.
        a: f64,
        /// Right end.
        b: f64,
    },
    /// The counter says the interval holds roots that could not be isolated
    /// (double root, or the function and the counter disagree).
    #[error("could not isolate {count} root(s) in [{a}, {b}]")]
    Unresolved {
        /// Left end.
        a: f64,
        /// Right end.
        b: f64,
        /// Roots the counter expects in the interval.
        count: usize,
    },
    /// A sign change where the counter says there is no root, or a decreasing count.
    #[error("function and root counter disagree on [{a}, {b}]")]
    Inconsistent {
        /// Left end.
        a: f64,
        /// Right end.
        b: f64,
    },
    /// Brent's iteration did not converge (cannot happen for a continuous function).
    #[error("Brent iteration did not converge on [{a}, {b}]")]
    NoConvergence {
        /// Left end.
        a: f64,
        /// Right end.
        b: f64,
    },
}

/// Scan range and step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScanConfig {
    /// Left end of the scan; roots must be strictly greater than this.
    pub start: f64,
    /// Scan step; must be smaller than the smallest root spacing for the
    /// uncounted scan to be complete (the counted scan subdivides as needed).
    pub step: f64,
    /// Right end of the scan.
    pub max_x: f64,
}

impl Default for ScanConfig {
    /// `start = 1e-2`, `step = π/16`, `max_x = 1e4`: suitable for beam-type
    /// characteristic functions (root spacing → π, a triple root at 0).
    fn default() -> Self {
        Self {
            start: 1e-2,
            step: std::f64::consts::PI / 16.0,
            max_x: 1e4,
        }
    }
}

impl ScanConfig {
    fn check(&self) -> Result<(), RootError> {
        if !(self.start.is_finite() && self.max_x.is_finite() && self.step.is_finite()) {
            return Err(RootError::InvalidConfig(
                "start, step and max_x must be finite",
            ));
        }
        if self.step <= 0.0 {
            return Err(RootError::InvalidConfig("step must be positive"));
        }
        if self.max_x <= self.start {
            return Err(RootError::InvalidConfig("max_x must exceed start"));
        }
        Ok(())
    }
}

/// Maximal bisection depth when isolating roots inside one scan step
/// (2⁻⁶⁰ of a step is below one ulp for any step we use).
const MAX_DEPTH: u32 = 60;
/// Maximal number of Brent iterations (Brent's bound is ~ (log2(width/tol))², far less here).
const MAX_BRENT: usize = 400;

/// Evaluates `f(x)`, nudging `x` up by one ulp at a time (at most 16 times) if the
/// value is exactly zero, so that every scan point has a definite sign.
fn eval_signed<F: Fn(f64) -> f64>(f: &F, x: f64) -> Result<(f64, f64), RootError> {
    let mut xx = x;
    for _ in 0..16 {
        let v = f(xx);
        if !v.is_finite() {
            return Err(RootError::NonFinite { x: xx });
        }
        if v != 0.0 {
            return Ok((xx, v));
        }
        xx = xx.next_up();
    }
    Err(RootError::ZeroPlateau { x })
}

fn sign_change(fa: f64, fb: f64) -> bool {
    (fa < 0.0) != (fb < 0.0)
}

/// Brent's method (zeroin) on a bracket `[a, b]` with `f(a)·f(b) ≤ 0`.
///
/// Computes x* with f(x*) = 0 (sign change of the computed f). Tolerance: stops
/// when the bracket `[b, c]` around the returned `b` satisfies |c − b| ≤ 2·ε·|b|
/// (ε = `f64::EPSILON`), i.e. the returned root is within 4 ulp of the sign change.
pub fn brent<F: Fn(f64) -> f64>(f: F, a: f64, b: f64) -> Result<f64, RootError> {
    let fa = f(a);
    let fb = f(b);
    brent_with_values(&f, a, fa, b, fb)
}

fn brent_with_values<F: Fn(f64) -> f64>(
    f: &F,
    a0: f64,
    fa0: f64,
    b0: f64,
    fb0: f64,
) -> Result<f64, RootError> {
    if !fa0.is_finite() {
        return Err(RootError::NonFinite { x: a0 });
    }
    if !fb0.is_finite() {
        return Err(RootError::NonFinite { x: b0 });
    }
    if fa0 == 0.0 {
        return Ok(a0);
    }
    if fb0 == 0.0 {
        return Ok(b0);
    }
    if !sign_change(fa0, fb0) {
        return Err(RootError::NoSignChange { a: a0, b: b0 });
    }
    let (mut a, mut fa, mut b, mut fb) = (a0, fa0, b0, fb0);
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..MAX_BRENT {
        if !sign_change(fb, fc) {
            // Keep the root bracketed between b and c.
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        // Half-width tolerance ε|b| (plus the smallest normal, for a root at 0):
        // the final bracket is ≤ 2ε|b| ≤ 4 ulp(b) wide.
        let tol1 = f64::EPSILON * b.abs() + f64::MIN_POSITIVE;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // Inverse quadratic (or secant) interpolation.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b);
        if !fb.is_finite() {
            return Err(RootError::NonFinite { x: b });
        }
    }
    Err(RootError::NoConvergence { a: a0, b: b0 })
}

/// First `k` roots of `f` in `(0.01, 1e4]` with the default [`ScanConfig`].
/// See [`first_roots_with`].
pub fn first_roots<F: Fn(f64) -> f64>(f: F, k: usize) -> Result<Vec<f64>, RootError> {
    first_roots_with(f, k, &ScanConfig::default())
}

/// First `k` roots of `f` in `(cfg.start, cfg.max_x]`, without a root counter.
///
/// Each step `[a, b]` is also sampled at its midpoint; where that reveals two
/// sign changes the coarse step missed, the step is subdivided until the halves
/// agree. This catches root pairs closer than the step in most cases, but is a
/// heuristic: use [`first_roots_counted`] when an exact counter exists.
pub fn first_roots_with<F: Fn(f64) -> f64>(
    f: F,
    k: usize,
    cfg: &ScanConfig,
) -> Result<Vec<f64>, RootError> {
    cfg.check()?;
    let mut roots = Vec::with_capacity(k);
    if k == 0 {
        return Ok(roots);
    }
    let (mut a, mut fa) = eval_signed(&f, cfg.start)?;
    while roots.len() < k {
        if a >= cfg.max_x {
            return Err(RootError::NotEnoughRoots {
                found: roots.len(),
                requested: k,
                max_x: cfg.max_x,
            });
        }
        let (b, fb) = eval_signed(&f, (a + cfg.step).min(cfg.max_x))?;
        scan_halving(&f, a, fa, b, fb, 0, &mut roots)?;
        a = b;
        fa = fb;
    }
    roots.truncate(k);
    Ok(roots)
}

fn scan_halving<F: Fn(f64) -> f64>(
    f: &F,
    a: f64,
    fa: f64,
    b: f64,
    fb: f64,
    depth: u32,
    out: &mut Vec<f64>,
) -> Result<(), RootError> {
    let (m, fm) = eval_signed(f, 0.5 * (a + b))?;
    let coarse = usize::from(sign_change(fa, fb));
    let fine = usize::from(sign_change(fa, fm)) + usize::from(sign_change(fm, fb));
    if coarse == fine {
        if coarse == 1 {
            let root = if sign_change(fa, fm) {
                brent_with_values(f, a, fa, m, fm)?
            } else {
                brent_with_values(f, m, fm, b, fb)?
            };
            out.push(root);
        }
        return Ok(());
    }
    if depth >= MAX_DEPTH {
        return Err(RootError::Unresolved { a, b, count: fine });
    }
    scan_halving(f, a, fa, m, fm, depth + 1, out)?;
    scan_halving(f, m, fm, b, fb, depth + 1, out)
}

/// First `k` roots of `f` in `(cfg.start, cfg.max_x]`, verified by an exact
/// counter: `count(x)` must return the number of roots of `f` strictly below
/// `x` (for `x` not a root). Roots below `cfg.start` are skipped.
///
/// Every step `[a, b]` is subdivided until each piece holds `count(b) −
/// count(a) ≤ 1` roots with a matching sign change; each single root is then
/// refined by Brent to 4 ulp. A root that produces no sign change (even
/// multiplicity) or a sign change the counter does not know of is an error, so
/// success proves that no root is missed or duplicated.
pub fn first_roots_counted<F, C>(
    f: F,
    count: C,
    k: usize,
    cfg: &ScanConfig,
) -> Result<Vec<f64>, RootError>
where
    F: Fn(f64) -> f64,
    C: Fn(f64) -> usize,
{
    cfg.check()?;
    let mut roots = Vec::with_capacity(k);
    if k == 0 {
        return Ok(roots);
    }
    let (mut a, mut fa) = eval_signed(&f, cfg.start)?;
    let mut na = count(a);
    while roots.len() < k {
        if a >= cfg.max_x {
            return Err(RootError::NotEnoughRoots {
                found: roots.len(),
                requested: k,
                max_x: cfg.max_x,
            });
        }
        let (b, fb) = eval_signed(&f, (a + cfg.step).min(cfg.max_x))?;
        let nb = count(b);
        isolate(&f, &count, (a, fa, na), (b, fb, nb), 0, &mut roots)?;
        a = b;
        fa = fb;
        na = nb;
    }
    roots.truncate(k);
    Ok(roots)
}

fn isolate<F, C>(
    f: &F,
    count: &C,
    (a, fa, na): (f64, f64, usize),
    (b, fb, nb): (f64, f64, usize),
    depth: u32,
    out: &mut Vec<f64>,
) -> Result<(), RootError>
where
    F: Fn(f64) -> f64,
    C: Fn(f64) -> usize,
{
    if nb < na {
        return Err(RootError::Inconsistent { a, b });
    }
    let expected = nb - na;
    let changes = sign_change(fa, fb);
    match (expected, changes) {
        (0, false) => return Ok(()),
        (0, true) => return Err(RootError::Inconsistent { a, b }),
        (1, true) => {
            out.push(brent_with_values(f, a, fa, b, fb)?);
            return Ok(());
        }
        _ => {}
    }
    if depth >= MAX_DEPTH || b - a <= 4.0 * f64::EPSILON * b.abs() {
        return Err(RootError::Unresolved {
            a,
            b,
            count: expected,
        });
    }
    let (m, fm) = eval_signed(f, 0.5 * (a + b))?;
    let nm = count(m);
    isolate(f, count, (a, fa, na), (m, fm, nm), depth + 1, out)?;
    isolate(f, count, (m, fm, nm), (b, fb, nb), depth + 1, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn ulps_apart(a: f64, b: f64) -> u64 {
        // Both positive here.
        a.to_bits().abs_diff(b.to_bits())
    }

    #[test]
    fn brent_finds_sqrt2_to_4_ulp() {
        let r = brent(|x| x * x - 2.0, 0.0, 2.0).unwrap();
        assert!(ulps_apart(r, std::f64::consts::SQRT_2) <= 4, "{r}");
    }

    #[test]
    fn brent_rejects_no_sign_change() {
        assert!(matches!(
            brent(|x| x * x + 1.0, -1.0, 1.0),
            Err(RootError::NoSignChange { .. })
        ));
    }

    #[test]
    fn brent_reports_nan() {
        assert!(matches!(
            brent(|_| f64::NAN, 0.0, 1.0),
            Err(RootError::NonFinite { .. })
        ));
    }

    #[test]
    fn sine_roots_are_multiples_of_pi() {
        let r = first_roots(f64::sin, 10).unwrap();
        for (k, x) in r.iter().enumerate() {
            let exact = (k as f64 + 1.0) * std::f64::consts::PI;
            assert!(ulps_apart(*x, exact) <= 4, "{x} vs {exact}");
        }
    }

    #[test]
    fn halving_check_recovers_close_pair() {
        // Roots at 1.0 and 1.05, closer than the step 0.2, inside one step.
        let f = |x: f64| (x - 1.0) * (x - 1.05) * (x - 3.0);
        let cfg = ScanConfig {
            start: 0.01,
            step: 0.2,
            max_x: 10.0,
        };
        let r = first_roots_with(f, 3, &cfg).unwrap();
        assert_eq!(r.len(), 3);
        assert!((r[0] - 1.0).abs() < 1e-15 && (r[1] - 1.05).abs() < 1e-15);
    }

    #[test]
    fn counted_scan_isolates_close_pair_the_scan_misses() {
        // Roots 2.0 and 2.0 + 1e-9 give no sign change at step 1; the counter forces
        // subdivision.
        let d = 1e-9;
        let f = move |x: f64| (x - 2.0) * (x - 2.0 - d) * (x - 5.0);
        let count = move |x: f64| [2.0, 2.0 + d, 5.0].iter().filter(|&&r| r < x).count();
        let cfg = ScanConfig {
            start: 0.5,
            step: 1.0,
            max_x: 10.0,
        };
        let r = first_roots_counted(f, count, 3, &cfg).unwrap();
        assert!((r[0] - 2.0).abs() < 1e-15);
        assert!((r[1] - 2.0 - d).abs() < 1e-15);
        assert!((r[2] - 5.0).abs() < 1e-14);
    }

    #[test]
    fn counted_scan_rejects_double_root() {
        let f = |x: f64| (x - 2.0).powi(2) + 0.0 * x;
        let count = |x: f64| if x > 2.0 { 2 } else { 0 };
        let cfg = ScanConfig {
            start: 0.5,
            step: 1.0,
            max_x: 10.0,
        };
        assert!(matches!(
            first_roots_counted(f, count, 1, &cfg),
            Err(RootError::Unresolved { .. })
        ));
    }

    #[test]
    fn counted_scan_rejects_unknown_sign_change() {
        let cfg = ScanConfig {
            start: 0.5,
            step: 1.0,
            max_x: 10.0,
        };
        assert!(matches!(
            first_roots_counted(|x| x - 3.0, |_| 0, 1, &cfg),
            Err(RootError::Inconsistent { .. })
        ));
    }

    #[test]
    fn not_enough_roots_is_an_error() {
        let cfg = ScanConfig {
            start: 0.5,
            step: 1.0,
            max_x: 10.0,
        };
        assert!(matches!(
            first_roots_with(|x| x - 3.0, 2, &cfg),
            Err(RootError::NotEnoughRoots { found: 1, .. })
        ));
    }

    #[test]
    fn bad_config_is_an_error() {
        let cfg = ScanConfig {
            start: 0.5,
            step: -1.0,
            max_x: 10.0,
        };
        assert!(matches!(
            first_roots_with(f64::sin, 1, &cfg),
            Err(RootError::InvalidConfig(_))
        ));
    }

    proptest! {
        #[test]
        fn brent_on_random_cubics(r1 in 0.1f64..10.0, gap in 0.3f64..5.0, c in 0.1f64..3.0) {
            let r2 = r1 + gap;
            let f = move |x: f64| (x - r1) * (x - r2) * (x * x + c);
            let cfg = ScanConfig { start: 0.05, step: 0.1, max_x: 20.0 };
            let r = first_roots_with(f, 2, &cfg).unwrap();
            prop_assert!((r[0] - r1).abs() <= 8.0 * f64::EPSILON * r1);
            prop_assert!((r[1] - r2).abs() <= 8.0 * f64::EPSILON * r2);
        }
    }
}
