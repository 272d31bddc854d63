# Two mistakes: the compile errors must name both, each with file:line:col.
model arm
param l   = 1.61 [m]
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]

link blade {
    length = l
    mass = rhoo * l
    EI = EI
    discretize = lumped(joints = 2)
}
actuator motor { inertia = Ir; viscous = cr }
chain = ground, motor, blade

input  torque = motor.torque
output rotor  = motor.angle
