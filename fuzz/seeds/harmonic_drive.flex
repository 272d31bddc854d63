# The seed's chapter VI: the flexible arm driven through a harmonic drive (gear n = 80)
# with internal elasticity Ke and dry friction on the rotor. Motor-side values from
# shared/spec/reference-values.md; n = 80 makes n²·Ir = 0.37568 kg·m² and n²·cr = 2.56,
# the nominal values of chapters II–V.
model harmonic_drive
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [N*m^2]
param mc  = 6.1 [kg]
param n   = 80                      # reduction ratio (the seed does not print it)
param Ir  = 5.87e-5 [kg*m^2]        # rotor, motor side
param cr  = 0.0004 [N*m*s/rad]      # viscous friction, motor side
param as  = 0.056 [N*m]             # dry friction level, motor side
param Ke  = 3400 [N*m/rad]          # reducer elasticity, output side

link blade {
    length = l
    mass = rho * h * e * l
    EI = EI
    discretize = lumped(joints = 3)
    joint_damping = 0.005 * n^2 * cr
}
actuator motor {
    inertia = Ir
    viscous = cr
    coulomb = as
    gear = n
    stiffness = Ke
}
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque                # Tm, at the motor
output rotor  = motor.angle                 # θr/n
output Ts     = motor.output_torque         # reducer torque, seed eq. 6.5
output tip    = blade.tip.position

# 20 N·m at the output side for 0.05 s, then −20 N·m for 0.05 s: Tm = ±20/n at the motor.
experiment pulses {
    duration = 2 [s]
    sample = 0.0005 [s]
    torque = if t < 0.05 then 20 [N*m] / n else if t < 0.1 then -20 [N*m] / n else 0
}
