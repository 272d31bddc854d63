# The seed's arm as a uniform chain of 41 rigid parts joined by 40 fictitious joints
# (41 degrees of freedom): the large model of the sweep benchmark (README, "Parameter studies"); in tests/models so that the
# code-generation comparison of every example (tests/codegen.rs) does not compile it.
model chain40
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]
param mc  = 6.1 [kg]
param cr  = 2.56 [N*m*s/rad]

link blade {
    length = l
    mass = rho * h * e * l
    EI = EI
    discretize = lumped(joints = 40, layout = uniform)
    joint_damping = 0.005 * cr
}
actuator motor { inertia = Ir; viscous = cr }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output tip    = blade.tip.position
