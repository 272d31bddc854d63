//! Exact rational coefficients with a machine-word fast path.

use std::cmp::Ordering;
use std::fmt;
use std::sync::Arc;

use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::{BigRational, Ratio};
use num_traits::{Signed, ToPrimitive};

/// An exact rational number.
///
/// Almost every coefficient met in mechanics fits in a pair of `i64`, so that
/// case is stored inline and computed through `i128`; only results that do
/// not fit are promoted to a shared `BigRational`. The representation is
/// unique (lowest terms, positive denominator, `Big` only when `Small` cannot
/// hold the value), so derived equality and hashing are value equality.
#[derive(Clone, PartialEq, Eq, Hash)]
pub struct Rational(Repr);

#[derive(Clone, PartialEq, Eq, Hash)]
enum Repr {
    Small(i64, i64),
    Big(Arc<BigRational>),
}

/// Why a decimal literal was rejected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ParseDecimalError {
    /// The literal is empty.
    #[error("empty decimal literal")]
    Empty,
    /// A character out of place: not a digit, or a second `.` as in `1.2.3`.
    #[error("invalid character {0:?} in decimal literal")]
    InvalidChar(char),
    /// No digits in the mantissa.
    #[error("decimal literal has no digits")]
    NoDigits,
    /// `e` without an exponent, or one beyond ±100 000.
    #[error("decimal exponent is missing or out of range")]
    BadExponent,
}

/// Exponents beyond this would only come from typos, and would allocate
/// enormous integers.
const MAX_DECIMAL_EXPONENT: i64 = 100_000;

impl Rational {
    /// 0
    pub const ZERO: Rational = Rational(Repr::Small(0, 1));
    /// 1
    pub const ONE: Rational = Rational(Repr::Small(1, 1));
    /// −1
    pub const MINUS_ONE: Rational = Rational(Repr::Small(-1, 1));

    /// `n / d`, or `None` when `d == 0`.
    pub fn new(n: i64, d: i64) -> Option<Rational> {
        if d == 0 {
            return None;
        }
        Some(Self::from_i128(i128::from(n), i128::from(d)))
    }

    /// The integer `n`.
    pub fn integer(n: i64) -> Rational {
        Rational(Repr::Small(n, 1))
    }

    /// Normalises a fraction whose parts are known to be small enough for
    /// `i128`; `d != 0`.
    fn from_i128(mut n: i128, mut d: i128) -> Rational {
        debug_assert!(d != 0);
        if d < 0 {
            n = -n;
            d = -d;
        }
        let g = n.gcd(&d);
        if g > 1 {
            n /= g;
            d /= g;
        }
        match (i64::try_from(n), i64::try_from(d)) {
            (Ok(n), Ok(d)) => Rational(Repr::Small(n, d)),
            _ => Rational(Repr::Big(Arc::new(BigRational::new_raw(
                BigInt::from(n),
                BigInt::from(d),
            )))),
        }
    }

    /// The value of an arbitrary-precision rational, stored small when it fits in `i64`.
    pub fn from_big(r: BigRational) -> Rational {
        match (r.numer().to_i64(), r.denom().to_i64()) {
            (Some(n), Some(d)) => Rational(Repr::Small(n, d)),
            _ => Rational(Repr::Big(Arc::new(r))),
        }
    }

    /// The value as an arbitrary-precision rational.
    pub fn to_big(&self) -> BigRational {
        match &self.0 {
            Repr::Small(n, d) => BigRational::new_raw(BigInt::from(*n), BigInt::from(*d)),
            Repr::Big(b) => (**b).clone(),
        }
    }

    /// Nearest `f64` (correctly rounded).
    pub fn to_f64(&self) -> f64 {
        const EXACT: i64 = 1 << 53;
        match &self.0 {
            Repr::Small(n, d) if n.unsigned_abs() <= EXACT as u64 && *d <= EXACT => {
                *n as f64 / *d as f64
            }
            Repr::Small(n, d) => Ratio::new_raw(*n, *d).to_f64().unwrap_or(f64::NAN),
            Repr::Big(b) => b.to_f64().unwrap_or_else(|| {
                // Only overflow makes to_f64 fail.
                if b.is_negative() {
                    f64::NEG_INFINITY
                } else {
                    f64::INFINITY
                }
            }),
        }
    }

    /// `(numerator, denominator)` when both fit in `i64`.
    pub fn to_i64_pair(&self) -> Option<(i64, i64)> {
        match self.0 {
            Repr::Small(n, d) => Some((n, d)),
            Repr::Big(_) => None,
        }
    }

    /// The value as an `i64` when it is an integer that fits.
    pub fn to_i64(&self) -> Option<i64> {
        match self.0 {
            Repr::Small(n, 1) => Some(n),
            _ => None,
        }
    }

    /// Whether it is 0.
    pub fn is_zero(&self) -> bool {
        matches!(self.0, Repr::Small(0, _))
    }

    /// Whether it is 1.
    pub fn is_one(&self) -> bool {
        matches!(self.0, Repr::Small(1, 1))
    }

    /// Whether the denominator is 1.
    pub fn is_integer(&self) -> bool {
        match &self.0 {
            Repr::Small(_, d) => *d == 1,
            Repr::Big(b) => b.is_integer(),
        }
    }

    /// Whether it is below 0.
    pub fn is_negative(&self) -> bool {
        match &self.0 {
            Repr::Small(n, _) => *n < 0,
            Repr::Big(b) => b.is_negative(),
        }
    }

    /// Whether it is above 0.
    pub fn is_positive(&self) -> bool {
        match &self.0 {
            Repr::Small(n, _) => *n > 0,
            Repr::Big(b) => b.is_positive(),
        }
    }

    /// The numerator in lowest terms, carrying the sign.
    pub fn numer(&self) -> BigInt {
        match &self.0 {
            Repr::Small(n, _) => BigInt::from(*n),
            Repr::Big(b) => b.numer().clone(),
        }
    }

    /// The denominator in lowest terms, always positive.
    pub fn denom(&self) -> BigInt {
        match &self.0 {
            Repr::Small(_, d) => BigInt::from(*d),
            Repr::Big(b) => b.denom().clone(),
        }
    }

    fn add_r(&self, o: &Rational) -> Rational {
        match (&self.0, &o.0) {
            (Repr::Small(a, 1), Repr::Small(c, 1)) => match a.checked_add(*c) {
                Some(s) => Rational(Repr::Small(s, 1)),
                None => Self::from_i128(i128::from(*a) + i128::from(*c), 1),
            },
            (Repr::Small(a, b), Repr::Small(c, d)) => {
                let (a, b, c, d) = (
                    i128::from(*a),
                    i128::from(*b),
                    i128::from(*c),
                    i128::from(*d),
                );
                Self::from_i128(a * d + c * b, b * d)
            }
            _ => Self::from_big(self.to_big() + o.to_big()),
        }
    }

    fn sub_r(&self, o: &Rational) -> Rational {
        self.add_r(&o.neg_r())
    }

    fn mul_r(&self, o: &Rational) -> Rational {
        match (&self.0, &o.0) {
            (Repr::Small(a, 1), Repr::Small(c, 1)) => match a.checked_mul(*c) {
                Some(p) => Rational(Repr::Small(p, 1)),
                None => Self::from_i128(i128::from(*a) * i128::from(*c), 1),
            },
            (Repr::Small(a, b), Repr::Small(c, d)) => Self::from_i128(
                i128::from(*a) * i128::from(*c),
                i128::from(*b) * i128::from(*d),
            ),
            _ => Self::from_big(self.to_big() * o.to_big()),
        }
    }

    /// `1 / self`, or `None` for zero.
    pub fn recip(&self) -> Option<Rational> {
        match &self.0 {
            Repr::Small(0, _) => None,
            Repr::Small(n, d) => Some(Self::from_i128(i128::from(*d), i128::from(*n))),
            Repr::Big(b) => Some(Self::from_big(b.recip())),
        }
    }

    fn neg_r(&self) -> Rational {
        match &self.0 {
            Repr::Small(n, d) => match n.checked_neg() {
                Some(m) => Rational(Repr::Small(m, *d)),
                None => Self::from_i128(-i128::from(*n), i128::from(*d)),
            },
            Repr::Big(b) => Self::from_big(-(**b).clone()),
        }
    }

    /// The absolute value.
    pub fn abs(&self) -> Rational {
        if self.is_negative() {
            self.neg_r()
        } else {
            self.clone()
        }
    }

    /// -1, 0 or 1.
    pub fn signum(&self) -> i64 {
        if self.is_negative() {
            -1
        } else if self.is_zero() {
            0
        } else {
            1
        }
    }

    /// `self^n` for an integer exponent; `None` for `0^negative`.
    pub fn powi(&self, n: i64) -> Option<Rational> {
        if n < 0 {
            return self.recip()?.powi(n.checked_neg()?);
        }
        let mut base = self.clone();
        let mut acc = Rational::ONE;
        let mut e = n as u64;
        while e > 0 {
            if e & 1 == 1 {
                acc = acc.mul_r(&base);
            }
            e >>= 1;
            if e > 0 {
                base = base.mul_r(&base);
            }
        }
        Some(acc)
    }

    /// Exact `q`-th root when numerator and denominator are perfect powers
    /// (`q > 0`; negative values only for odd `q`).
    pub fn exact_root(&self, q: u32) -> Option<Rational> {
        if q == 1 {
            return Some(self.clone());
        }
        if self.is_negative() {
            return if q % 2 == 1 {
                Some(self.neg_r().exact_root(q)?.neg_r())
            } else {
                None
            };
        }
        let n = self.numer();
        let d = self.denom();
        let rn = n.nth_root(q);
        let rd = d.nth_root(q);
        if num_traits::pow(rn.clone(), q as usize) == n
            && num_traits::pow(rd.clone(), q as usize) == d
        {
            Some(Self::from_big(BigRational::new_raw(rn, rd)))
        } else {
            None
        }
    }

    /// Greatest common divisor of two non-negative rationals in the sense
    /// `gcd(a/b, c/d) = gcd(a, c) / lcm(b, d)`; used to extract the content
    /// of a sum.
    pub fn gcd(&self, o: &Rational) -> Rational {
        match (&self.0, &o.0) {
            (Repr::Small(a, b), Repr::Small(c, d)) => {
                let (a, b, c, d) = (
                    i128::from(*a),
                    i128::from(*b),
                    i128::from(*c),
                    i128::from(*d),
                );
                Self::from_i128(a.gcd(&c), b.lcm(&d))
            }
            _ => {
                let (x, y) = (self.to_big(), o.to_big());
                Self::from_big(BigRational::new(
                    x.numer().gcd(y.numer()),
                    x.denom().lcm(y.denom()),
                ))
            }
        }
    }

    /// Parses a decimal literal exactly: `"1.61"` is 161/100, `"7.36e10"`,
    /// `".5"`, `"-2E-3"`.
    pub fn from_decimal(s: &str) -> Result<Rational, ParseDecimalError> {
        let s = s.trim();
        if s.is_empty() {
            return Err(ParseDecimalError::Empty);
        }
        let (negative, rest) = match s.as_bytes()[0] {
            b'-' => (true, &s[1..]),
            b'+' => (false, &s[1..]),
            _ => (false, s),
        };
        let (mantissa, exponent) = match rest.find(['e', 'E']) {
            Some(i) => (&rest[..i], Some(&rest[i + 1..])),
            None => (rest, None),
        };
        let mut digits = String::with_capacity(mantissa.len());
        let mut frac_len: i64 = 0;
        let mut seen_point = false;
        for ch in mantissa.chars() {
            match ch {
                '0'..='9' => {
                    digits.push(ch);
                    if seen_point {
                        frac_len += 1;
                    }
                }
                '.' if !seen_point => seen_point = true,
                _ => return Err(ParseDecimalError::InvalidChar(ch)),
            }
        }
        if digits.is_empty() {
            return Err(ParseDecimalError::NoDigits);
        }
        let exp: i64 = match exponent {
            None => 0,
            Some(e) => e.parse().map_err(|_| ParseDecimalError::BadExponent)?,
        };
        if exp.abs() > MAX_DECIMAL_EXPONENT {
            return Err(ParseDecimalError::BadExponent);
        }
        let shift = exp - frac_len;
        let mut m: BigInt = digits.parse().map_err(|_| ParseDecimalError::NoDigits)?;
        if negative {
            m = -m;
        }
        let ten = BigInt::from(10);
        let scale = num_traits::pow(ten, shift.unsigned_abs() as usize);
        let r = if shift >= 0 {
            BigRational::from_integer(m * scale)
        } else {
            BigRational::new(m, scale)
        };
        Ok(Self::from_big(r))
    }
}

macro_rules! rational_binop {
    ($tr:ident, $m:ident, $f:ident) => {
        impl std::ops::$tr<&Rational> for &Rational {
            type Output = Rational;
            fn $m(self, o: &Rational) -> Rational {
                self.$f(o)
            }
        }
        impl std::ops::$tr<Rational> for Rational {
            type Output = Rational;
            fn $m(self, o: Rational) -> Rational {
                self.$f(&o)
            }
        }
    };
}
rational_binop!(Add, add, add_r);
rational_binop!(Sub, sub, sub_r);
rational_binop!(Mul, mul, mul_r);

impl std::ops::Neg for &Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        self.neg_r()
    }
}

impl std::ops::Neg for Rational {
    type Output = Rational;
    fn neg(self) -> Rational {
        self.neg_r()
    }
}

impl Default for Rational {
    fn default() -> Self {
        Rational::ZERO
    }
}

impl From<i64> for Rational {
    fn from(n: i64) -> Self {
        Rational::integer(n)
    }
}

impl From<i32> for Rational {
    fn from(n: i32) -> Self {
        Rational::integer(i64::from(n))
    }
}

impl From<BigRational> for Rational {
    fn from(r: BigRational) -> Self {
        Rational::from_big(r)
    }
}

impl From<BigInt> for Rational {
    fn from(n: BigInt) -> Self {
        Rational::from_big(BigRational::from_integer(n))
    }
}

impl From<Ratio<i64>> for Rational {
    fn from(r: Ratio<i64>) -> Self {
        // Ratio<i64> is already reduced with a positive denominator.
        Rational(Repr::Small(*r.numer(), *r.denom()))
    }
}

impl Ord for Rational {
    fn cmp(&self, o: &Self) -> Ordering {
        match (&self.0, &o.0) {
            (Repr::Small(a, b), Repr::Small(c, d)) => {
                (i128::from(*a) * i128::from(*d)).cmp(&(i128::from(*c) * i128::from(*b)))
            }
            _ => self.to_big().cmp(&o.to_big()),
        }
    }
}

impl PartialOrd for Rational {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

impl fmt::Display for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.0 {
            Repr::Small(n, 1) => write!(f, "{n}"),
            Repr::Small(n, d) => write!(f, "{n}/{d}"),
            Repr::Big(b) if b.is_integer() => write!(f, "{}", b.numer()),
            Repr::Big(b) => write!(f, "{}/{}", b.numer(), b.denom()),
        }
    }
}

impl fmt::Debug for Rational {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl Rational {
    /// A 64-bit digest that depends only on the value, stable across runs
    /// (expression hashes are built from it).
    pub(crate) fn digest(&self) -> u64 {
        match &self.0 {
            Repr::Small(n, d) => super::expr::mix(*n as u64, *d as u64),
            Repr::Big(b) => {
                let mut h = 0x9e37_79b9_7f4a_7c15;
                for part in [b.numer(), b.denom()] {
                    let (sign, digits) = part.to_u64_digits();
                    h = super::expr::mix(h, sign as u64);
                    for w in digits {
                        h = super::expr::mix(h, w);
                    }
                }
                h
            }
        }
    }

    #[cfg(test)]
    pub(crate) fn is_big(&self) -> bool {
        matches!(self.0, Repr::Big(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn r(n: i64, d: i64) -> Rational {
        Rational::new(n, d).expect("nonzero denominator")
    }

    #[test]
    fn normalises_and_compares() {
        assert_eq!(r(2, 4), r(-1, -2));
        assert_eq!(r(2, 4).to_string(), "1/2");
        assert!(r(1, 3) < r(1, 2));
        assert!(r(-1, 2) < r(-1, 3));
        assert!(Rational::new(1, 0).is_none());
    }

    #[test]
    fn promotes_on_overflow_and_demotes_back() {
        let big = &Rational::integer(i64::MAX) + &Rational::ONE;
        assert!(big.is_big());
        assert_eq!(big.to_string(), "9223372036854775808");
        let back = &big - &Rational::ONE;
        assert!(!back.is_big());
        assert_eq!(back, Rational::integer(i64::MAX));
        let min = Rational::integer(i64::MIN);
        assert_eq!(-(-&min), min);
        assert!((-&min).is_big());
        let p = Rational::integer(3).powi(100).expect("positive exponent");
        assert_eq!(
            p.to_big(),
            BigRational::from_integer(num_traits::pow(BigInt::from(3), 100))
        );
        assert!(p > Rational::integer(i64::MAX));
        assert_eq!(p.digest(), Rational::from_big(p.to_big()).digest());
    }

    #[test]
    fn exact_decimals() {
        assert_eq!(Rational::from_decimal("1.61"), Ok(r(161, 100)));
        assert_eq!(Rational::from_decimal(".5"), Ok(r(1, 2)));
        assert_eq!(Rational::from_decimal("-2E-3"), Ok(r(-1, 500)));
        assert_eq!(
            Rational::from_decimal("7.36e10"),
            Ok(Rational::integer(73_600_000_000))
        );
        assert_eq!(Rational::from_decimal("5."), Ok(r(5, 1)));
        assert_eq!(Rational::from_decimal("0.1").map(|x| x.to_f64()), Ok(0.1));
        let tiny = Rational::from_decimal("1e-30").expect("valid literal");
        assert_eq!(tiny.denom(), num_traits::pow(BigInt::from(10), 30));
        assert_eq!(tiny.to_f64(), 1e-30);
        assert_eq!(Rational::from_decimal(""), Err(ParseDecimalError::Empty));
        assert_eq!(
            Rational::from_decimal("."),
            Err(ParseDecimalError::NoDigits)
        );
        assert_eq!(
            Rational::from_decimal("1.2.3"),
            Err(ParseDecimalError::InvalidChar('.'))
        );
        assert_eq!(
            Rational::from_decimal("1e"),
            Err(ParseDecimalError::BadExponent)
        );
        assert_eq!(
            Rational::from_decimal("1x"),
            Err(ParseDecimalError::InvalidChar('x'))
        );
    }

    #[test]
    fn roots_and_gcd() {
        assert_eq!(r(9, 4).exact_root(2), Some(r(3, 2)));
        assert_eq!(r(2, 1).exact_root(2), None);
        assert_eq!(r(-8, 27).exact_root(3), Some(r(-2, 3)));
        assert_eq!(r(-4, 1).exact_root(2), None);
        assert_eq!(r(2, 3).gcd(&r(4, 9)), r(2, 9));
    }
}
