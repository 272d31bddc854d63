# The seed's arm (chapters II and III): a flexible aluminium blade on a DC motor,
# with a payload at the tip. Values from shared/spec/reference-values.md.
model seed_uniform40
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
    joint_damping = 0.005 * cr      # the seed prints "c = 0.005c": c = 0.005·c_r
}
actuator motor { inertia = Ir; viscous = cr }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output tip = blade.tip.position
output load_angle = blade.tip.slope

experiment bang_bang {
    duration = 2 [s]
    sample = 0.001 [s]
    torque = if t < 0.2 then 8 else if t < 0.4 then -8 else 0
}
