//! Check stage, units: the unit table, SI factors and physical dimensions.

use std::fmt;

/// Exponents of mass, length and time. Angles (rad) are dimensionless.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub struct Dim {
    /// Exponent of mass (kg).
    pub mass: i32,
    /// Exponent of length (m).
    pub length: i32,
    /// Exponent of time (s).
    pub time: i32,
}

impl Dim {
    /// Dimensionless (plain numbers and angles in rad).
    pub const NONE: Dim = Dim::new(0, 0, 0);
    /// kg
    pub const MASS: Dim = Dim::new(1, 0, 0);
    /// m
    pub const LENGTH: Dim = Dim::new(0, 1, 0);
    /// s
    pub const TIME: Dim = Dim::new(0, 0, 1);
    /// N = kg·m/s²
    pub const FORCE: Dim = Dim::new(1, 1, -2);
    /// N·m = kg·m²/s² (also energy, J).
    pub const TORQUE: Dim = Dim::new(1, 2, -2);
    /// kg·m²
    pub const INERTIA: Dim = Dim::new(1, 2, 0);
    /// EI, N·m².
    pub const BENDING_STIFFNESS: Dim = Dim::new(1, 3, -2);
    /// N·m·s/rad
    pub const ROTARY_DAMPING: Dim = Dim::new(1, 2, -1);
    /// N·m/rad
    pub const ROTARY_STIFFNESS: Dim = Dim::new(1, 2, -2);
    /// kg/m
    pub const LINEAR_DENSITY: Dim = Dim::new(1, -1, 0);
    /// m/s²
    pub const ACCELERATION: Dim = Dim::new(0, 1, -2);

    /// The dimension kg^mass · m^length · s^time.
    pub const fn new(mass: i32, length: i32, time: i32) -> Self {
        Dim { mass, length, time }
    }
    /// The dimension of a product.
    pub fn times(self, o: Dim) -> Dim {
        Dim::new(
            self.mass + o.mass,
            self.length + o.length,
            self.time + o.time,
        )
    }
    /// The dimension of a quotient `self / o`.
    pub fn per(self, o: Dim) -> Dim {
        Dim::new(
            self.mass - o.mass,
            self.length - o.length,
            self.time - o.time,
        )
    }
    /// The dimension raised to the integer power `n`; `None` when an exponent overflows.
    pub fn pow(self, n: i32) -> Option<Dim> {
        Some(Dim::new(
            self.mass.checked_mul(n)?,
            self.length.checked_mul(n)?,
            self.time.checked_mul(n)?,
        ))
    }
    /// Square root, when every exponent is even.
    pub fn sqrt(self) -> Option<Dim> {
        let even = |e: i32| e % 2 == 0;
        (even(self.mass) && even(self.length) && even(self.time))
            .then(|| Dim::new(self.mass / 2, self.length / 2, self.time / 2))
    }
    /// Whether it is dimensionless.
    pub fn is_none(self) -> bool {
        self == Dim::NONE
    }
}

/// Names an engineer recognises, tried before the base-unit form.
const NAMED: &[(Dim, &str)] = &[
    (Dim::NONE, "dimensionless"),
    (Dim::MASS, "kg"),
    (Dim::LENGTH, "m"),
    (Dim::TIME, "s"),
    (Dim::LINEAR_DENSITY, "kg/m"),
    (Dim::new(1, -3, 0), "kg/m^3"),
    (Dim::INERTIA, "kg*m^2"),
    (Dim::FORCE, "N"),
    (Dim::TORQUE, "N*m"),
    (Dim::BENDING_STIFFNESS, "N*m^2"),
    (Dim::ROTARY_DAMPING, "N*m*s/rad"),
    (Dim::ACCELERATION, "m/s^2"),
    (Dim::new(0, 1, -1), "m/s"),
    (Dim::new(0, 0, -1), "1/s"),
    (Dim::new(1, -1, -2), "Pa"),
    (Dim::new(1, 0, -2), "N/m"),
    (Dim::new(1, 2, -3), "W"),
    (Dim::new(0, 4, 0), "m^4"),
];

impl fmt::Display for Dim {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some((_, n)) = NAMED.iter().find(|(d, _)| d == self) {
            return f.write_str(n);
        }
        let mut num = Vec::new();
        let mut den = Vec::new();
        for (e, n) in [(self.mass, "kg"), (self.length, "m"), (self.time, "s")] {
            let part = |e: i32| {
                if e == 1 {
                    n.to_string()
                } else {
                    format!("{n}^{e}")
                }
            };
            match e.cmp(&0) {
                std::cmp::Ordering::Greater => num.push(part(e)),
                std::cmp::Ordering::Less => den.push(part(-e)),
                std::cmp::Ordering::Equal => {}
            }
        }
        let num = if num.is_empty() {
            "1".to_string()
        } else {
            num.join("*")
        };
        if den.is_empty() {
            f.write_str(&num)
        } else {
            write!(f, "{num}/{}", den.join("/"))
        }
    }
}

/// An exact SI factor `num/den · π^pi`, so that the symbolic stage can keep units exact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Factor {
    /// Numerator of the rational part.
    pub num: i64,
    /// Denominator of the rational part, positive.
    pub den: i64,
    /// Power of π (1 for `deg`: π/180).
    pub pi: i32,
}

impl Factor {
    /// The factor of an SI unit, exactly 1.
    pub const ONE: Factor = Factor {
        num: 1,
        den: 1,
        pi: 0,
    };
    /// The factor as a floating-point number.
    pub fn value(self) -> f64 {
        self.num as f64 / self.den as f64 * std::f64::consts::PI.powi(self.pi)
    }
}

/// One entry of the unit table.
#[derive(Clone, Copy, Debug)]
pub struct UnitDef {
    /// The unit's spelling in `[...]`, `kg`, `mm`, `deg`.
    pub name: &'static str,
    /// Its value in SI units: `mm` is 1/1000.
    pub factor: Factor,
    /// Its physical dimension.
    pub dim: Dim,
}

const fn u(name: &'static str, num: i64, den: i64, pi: i32, dim: Dim) -> UnitDef {
    UnitDef {
        name,
        factor: Factor { num, den, pi },
        dim,
    }
}

/// The units of the language (shared/spec/flex-language.md, "Lexical").
pub const UNITS: &[UnitDef] = &[
    u("kg", 1, 1, 0, Dim::MASS),
    u("g", 1, 1000, 0, Dim::MASS),
    u("m", 1, 1, 0, Dim::LENGTH),
    u("cm", 1, 100, 0, Dim::LENGTH),
    u("mm", 1, 1000, 0, Dim::LENGTH),
    u("s", 1, 1, 0, Dim::TIME),
    u("ms", 1, 1000, 0, Dim::TIME),
    u("rad", 1, 1, 0, Dim::NONE),
    u("deg", 1, 180, 1, Dim::NONE),
    u("N", 1, 1, 0, Dim::FORCE),
    u("Pa", 1, 1, 0, Dim::new(1, -1, -2)),
    u("kPa", 1_000, 1, 0, Dim::new(1, -1, -2)),
    u("MPa", 1_000_000, 1, 0, Dim::new(1, -1, -2)),
    u("GPa", 1_000_000_000, 1, 0, Dim::new(1, -1, -2)),
    u("J", 1, 1, 0, Dim::TORQUE),
    u("W", 1, 1, 0, Dim::new(1, 2, -3)),
    u("Hz", 1, 1, 0, Dim::new(0, 0, -1)),
];

/// The unit with this spelling, if the language has it.
pub fn lookup(name: &str) -> Option<&'static UnitDef> {
    UNITS.iter().find(|u| u.name == name)
}

/// Units people write that the language does not have, each with what it is and how to
/// write it with the language's units (`X` stands for the number).
const NOT_UNITS: &[(&str, &str, &str)] = &[
    (
        "rpm",
        "revolutions per minute",
        "write the speed in rad/s: `X [rpm]` is `(X * 2*pi/60) [rad/s]`",
    ),
    (
        "rev",
        "a revolution",
        "write the angle in rad: `X [rev]` is `(X * 2*pi) [rad]`",
    ),
    (
        "min",
        "a minute",
        "write the time in s: `X [min]` is `(X * 60) [s]`",
    ),
    (
        "h",
        "an hour",
        "write the time in s: `X [h]` is `(X * 3600) [s]`",
    ),
    (
        "kN",
        "a kilonewton",
        "write the force in N: `X [kN]` is `(X * 1000) [N]`",
    ),
    (
        "km",
        "a kilometre",
        "write the length in m: `X [km]` is `(X * 1000) [m]`",
    ),
    (
        "um",
        "a micrometre",
        "write the length in mm: `X [um]` is `(X / 1000) [mm]`",
    ),
    (
        "Nm",
        "a newton-metre",
        "write the product with `*`: `[N*m]`",
    ),
    ("degree", "a degree", "write `[deg]`"),
    ("degrees", "a degree", "write `[deg]`"),
    ("radian", "a radian", "write `[rad]`"),
    ("radians", "a radian", "write `[rad]`"),
    ("sec", "a second", "write `[s]`"),
    ("meter", "a metre", "write `[m]`"),
    ("metre", "a metre", "write `[m]`"),
];

/// For a unit the language does not have but people write (`rpm`, `min`, `kN`): what it
/// is, and how to write the value with the language's units.
pub fn not_a_unit(name: &str) -> Option<(&'static str, &'static str)> {
    NOT_UNITS
        .iter()
        .find(|(n, _, _)| *n == name)
        .map(|&(_, what, instead)| (what, instead))
}

/// All unit spellings, space-separated, for error messages.
pub fn unit_names() -> String {
    UNITS.iter().map(|u| u.name).collect::<Vec<_>>().join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_prefers_named_dimensions() {
        assert_eq!(Dim::TORQUE.to_string(), "N*m");
        assert_eq!(Dim::new(2, 1, 0).to_string(), "kg^2*m");
        assert_eq!(Dim::new(0, -2, 1).to_string(), "s/m^2");
    }

    #[test]
    fn factors_are_si() {
        assert_eq!(lookup("GPa").map(|u| u.factor.value()), Some(1e9));
        let deg = lookup("deg").map(|u| u.factor.value()).unwrap_or(0.0);
        assert!((deg - std::f64::consts::PI / 180.0).abs() < 1e-18);
        // The spec's list (flex-language.md, "Lexical") and nothing else.
        assert_eq!(
            unit_names(),
            "kg g m cm mm s ms rad deg N Pa kPa MPa GPa J W Hz"
        );
        // What the language lacks is never also a unit of it.
        assert!(NOT_UNITS.iter().all(|(n, _, _)| lookup(n).is_none()));
        assert_eq!(Dim::BENDING_STIFFNESS.sqrt(), None);
        assert_eq!(Dim::new(0, 2, -4).sqrt(), Some(Dim::new(0, 1, -2)));
    }
}
