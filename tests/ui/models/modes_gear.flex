# Generated-code fixture (tests/codegen.rs): assumed modes with a gear, a payload with
# rotary inertia, a damping ratio that is a parameter, and gravity.
model modes_gear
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
    discretize = modes(4)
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
