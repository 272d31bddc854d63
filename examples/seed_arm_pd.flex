# The seed's arm under a PD controller on the hub (a closed-loop experiment): the motor
# torque is a law of the measured rotor angle and rate, evaluated continuously.
model seed_arm_pd
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]
param mc  = 6.1 [kg]
param cr  = 2.56 [N*m*s/rad]
param kp  = 60 [N*m/rad]
param kd  = 6 [N*m*s/rad]

link blade {
    length = l
    mass = rho * h * e * l
    EI = EI
    discretize = lumped(joints = 3)
    joint_damping = 0.005 * cr
}
actuator motor { inertia = Ir; viscous = cr }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output speed  = motor.angle.rate
output tip    = blade.tip.position

# Bring the hub to 0.3 rad and hold it there.
experiment hold {
    duration = 3 [s]
    sample = 0.002 [s]
    torque = kp * (0.3 [rad] - rotor) - kd * speed
}

# The same law through a saturating amplifier (±8 N·m): not affine, integrated to the
# integrator's tolerance.
experiment hold_saturated {
    duration = 3 [s]
    sample = 0.002 [s]
    torque = max(-8 [N*m], min(8 [N*m], kp * (0.3 [rad] - rotor) - kd * speed))
}
