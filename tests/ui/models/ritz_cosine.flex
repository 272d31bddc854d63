# Generated-code fixture (tests/codegen.rs): Rayleigh–Ritz with a shape that is not a
# polynomial, so its integrals are quadrature sums at the file's value of `l` (frozen in the
# generated code); a gear, a payload with rotary inertia, and gravity.
model ritz_cosine
param l    = 1.2 [m]
param rho  = 1.35 [kg/m]
param EI   = 60 [N*m^2]
param Ir   = 0.01 [kg*m^2]
param cr   = 0.05 [N*m*s/rad]
param n    = 3
param zeta = 0.02

link arm {
    length = l
    density = rho
    EI = EI
    discretize = ritz(shapes = [1 - cos(pi*x/(2*l)), x^2/l^2, x^3/l^3])
    modal_damping = [zeta, 0.03]
}
actuator motor { inertia = Ir; viscous = cr; gear = n }
payload tool { mass = 0.4 [kg]; inertia = 0.002 [kg*m^2] }
chain = ground, motor, arm, tool
gravity = 9.81 [m/s^2]

input  torque = motor.torque
output angle  = motor.angle
output tip    = arm.tip.position
output slope_rate = arm.tip.slope.rate
