# Two inputs whose laws read each other: an algebraic loop (no dynamics in between).
model two_motors
link upper { length = 0.8 [m]; density = 1.35 [kg/m]; EI = 120 [N*m^2]; discretize = lumped(joints = 2) }
link fore  { length = 0.6 [m]; density = 1.35 [kg/m]; EI = 60 [N*m^2]; discretize = lumped(joints = 2) }
actuator shoulder { inertia = 0.2 [kg*m^2] }
actuator elbow    { inertia = 0.02 [kg*m^2] }
chain = ground, shoulder, upper, elbow, fore

input  tau1 = shoulder.torque
input  tau2 = elbow.torque
output q1   = shoulder.angle
output rate = shoulder.angle.rate

experiment hold {
    duration = 1 [s]
    sample = 0.01 [s]
    tau1 = 20 * (0.3 - q1) - 2 * rate - 0.5 * tau2
    tau2 = -0.2 * tau1
}
