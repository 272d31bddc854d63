# A two-link flexible robot in the horizontal plane: a shoulder motor drives a flexible
# upper arm, an elbow motor (carried at the upper arm's tip) drives a flexible forearm
# with a gripper load. Angles are absolute in the plane; each actuator angle is relative
# to the tip slope of the body before it.
model two_link
param l1  = 0.8 [m]
param l2  = 0.6 [m]
param rho = 1.35 [kg/m]
param EI1 = 120 [N*m^2]
param EI2 = 60 [N*m^2]

link upper {
    length = l1
    density = rho
    EI = EI1
    discretize = lumped(joints = 2, layout = uniform)
    joint_damping = 0.01 [N*m*s/rad]
}
link fore {
    length = l2
    density = rho
    EI = EI2
    discretize = lumped(joints = 2, layout = uniform)
    joint_damping = 0.01 [N*m*s/rad]
}
actuator shoulder { inertia = 0.2 [kg*m^2]; viscous = 1.0 [N*m*s/rad] }
actuator elbow    { inertia = 0.02 [kg*m^2]; viscous = 0.2 [N*m*s/rad]; mass = 1.2 [kg] }
payload gripper   { mass = 0.5 [kg]; inertia = 0.001 [kg*m^2] }
chain = ground, shoulder, upper, elbow, fore, gripper

input  tau1 = shoulder.torque
input  tau2 = elbow.torque
output q1   = shoulder.angle
output q2   = elbow.angle
output tip  = fore.tip.position
output bend = upper.joint(1).deflection

experiment swing {
    duration = 1.5 [s]
    sample = 0.001 [s]
    tau1 = if t < 0.1 then 4 else if t < 0.2 then -4 else 0
    tau2 = if t < 0.3 [s] then 0.5 * sin(2 * pi * t / 0.3 [s]) else 0
}
