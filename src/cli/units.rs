//! Rendering stage, units: the unit a figure's axis shows for each output, input and
//! transfer function, from the dimensions the dsl gives every signal.

use flexdyn_dsl::Model;
use flexdyn_dsl::units::Dim;

/// The unit of a value of dimension `dim`, written as an engineer reads it. Every
/// dimensionless signal of a model is an angle (rotor, slope, joint deflection), so `rad`.
pub fn of_dim(dim: Dim) -> String {
    let named = [
        (Dim::NONE, "rad"),
        (Dim::new(0, 0, -1), "rad/s"),
        (Dim::new(0, 0, -2), "rad/s²"),
        (Dim::LENGTH, "m"),
        (Dim::new(0, 1, -1), "m/s"),
        (Dim::ACCELERATION, "m/s²"),
        (Dim::TORQUE, "N·m"),
        (Dim::new(1, 2, -3), "N·m/s"),
        (Dim::FORCE, "N"),
    ];
    named
        .iter()
        .find(|(d, _)| *d == dim)
        .map_or_else(|| dim.to_string().replace('*', "·"), |(_, n)| n.to_string())
}

/// The unit of the output named `name` (empty when the model has no such output).
pub fn output(model: &Model, name: &str) -> String {
    model
        .outputs
        .iter()
        .find(|o| o.name == name)
        .map_or_else(String::new, |o| of_dim(o.dim()))
}

/// Every input is an actuator's motor torque.
pub fn input(_model: &Model, _name: &str) -> String {
    of_dim(Dim::TORQUE)
}

/// The unit of an output per input, `rad/(N·m)`.
pub fn transfer(model: &Model, input: &str, output: &str) -> String {
    let (o, i) = (self::output(model, output), self::input(model, input));
    let o = if o.contains('/') { format!("({o})") } else { o };
    format!("{o}/({i})")
}

/// `name (unit)`, or the name alone without a unit.
pub fn label(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} ({unit})")
    }
}
