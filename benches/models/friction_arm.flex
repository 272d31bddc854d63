# Issue 17's single-link dry-friction run: the seed's blade on a motor with Coulomb
# friction, 25 joints (uniform layout), 3 s: a bang-bang pulse, then the rotor sticks while
# the blade rings down through stick-slip.
model friction_arm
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
    discretize = lumped(joints = 25, layout = uniform)
    joint_damping = 0.005 * cr
}
actuator motor { inertia = Ir; viscous = cr; coulomb = 1.5 [N*m] }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output rate   = motor.angle.rate
output load_angle = blade.tip.slope

experiment pulse {
    duration = 3 [s]
    sample = 0.001 [s]
    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0
}
