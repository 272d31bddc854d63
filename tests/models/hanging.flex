# A pendulum under gravity for the code-generation tests: one link of two rigid parts
# (lumped, 1 joint) on a motor. Rest (q = 0, horizontal) is not an equilibrium; hanging
# straight down (q = -pi/2) is. Also exercises what generated parameters must handle:
# Rust keywords and words that cannot be raw identifiers as names, derived parameters
# with conditionals, units and functions.
model hanging
param l     = 50 [cm]
param type  = 0.8 [kg]              # a keyword: `r#type`
param self  = 9.81 [m/s^2]          # cannot be raw: `self_`
param gen   = 2                     # reserved in edition 2024: `r#gen`
param m     = if type > 1 [kg] then type else gen * type
param k     = max(40, 2 * m * self * l / 1 [N*m]) [N*m/rad]
param damping = sqrt(k * 1 [kg*m^2]) / 100 [rad]   # a trait method's name

link arm {
    length = l
    mass = m
    EI = k * l
    discretize = lumped(joints = 1)
    joint_damping = damping
}
actuator motor { inertia = 0.01 [kg*m^2]; viscous = 0.1 [N*m*s/rad] }
payload bob { mass = 0.2 [kg]; inertia = 1e-4 [kg*m^2] }
chain = ground, motor, arm, bob
gravity = self

input  torque = motor.torque
output angle  = motor.angle
output tip    = arm.tip.position
output bend   = arm.joint(1).deflection.rate
