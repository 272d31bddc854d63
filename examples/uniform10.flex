# The seed's arm as a uniform chain of 11 rigid parts joined by 10 fictitious joints
# (k = N·EI/l each): the 11-DOF model the code-generation benchmark evaluates
# (benches/codegen.rs). The blade's mass is a derived parameter, so the generated
# `Params::mb()` follows any change of `l`, `rho`, `h` or `e`.
model uniform10
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param mb  = rho * h * e * l         # blade mass, 2.1735 kg
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]
param mc  = 6.1 [kg]
param cr  = 2.56 [N*m*s/rad]
param c   = 0.005 * cr              # fictitious-joint damping (the seed's "0.005c")

link blade {
    length = l
    mass = mb
    EI = EI
    discretize = lumped(joints = 10, layout = uniform)
    joint_damping = c
}
actuator motor { inertia = Ir; viscous = cr }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output tip    = blade.tip.position
output tip_rate = blade.tip.position.rate
