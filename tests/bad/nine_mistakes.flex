# Nine independent mistakes across every kind of block; `check` reports all nine at once.
model nine
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [kg]                   # 1: a mass where a bending stiffness is meant
param Ir  = 0.37568 [kg*m^2]
param cr  = 2.56 [N*m*s/rad]
param a   = b + 1                     # 2: a cycle, a → b → a
param b   = 2 * a

link blade {
    length = l
    mass = rho * h * e * lenght       # 3: a misspelt name
    EI = EI
    discretize = lumped(joints = 0)   # 4: no joints
}
actuator motor { inertia = Ir; viscous = -cr }   # 5: negative damping
payload load { mass = 6.1 [kg]; colour = 3 }     # 6: a field payloads do not have
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output tip    = blade.tip.angle       # 7: no such signal

experiment step {
    duration = 2 [s]
    sample = 0.001 [m]                # 8: a length where a time is meant
    torque = 1 [N*m]
    q = 3                             # 9: not an experiment field
}
