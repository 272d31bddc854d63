# Issue 17's two-link arm: lumped links (uniform layout, local stiffness), a 1.2 s
# bang-bang swing in which the elbow turns more than 2 rad. `joints = 4` is replaced by the
# benchmark (4, 10, 20 joints per link).
model two_link_swing
param l1  = 0.8 [m]
param l2  = 0.6 [m]
param rho = 1.35 [kg/m]
param EI1 = 120 [N*m^2]
param EI2 = 60 [N*m^2]

link upper {
    length = l1
    density = rho
    EI = EI1
    discretize = lumped(joints = 4, layout = uniform, stiffness = local)
    joint_damping = 0.01 [N*m*s/rad]
}
link fore {
    length = l2
    density = rho
    EI = EI2
    discretize = lumped(joints = 4, layout = uniform, stiffness = local)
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
    duration = 1.2 [s]
    sample = 0.001 [s]
    tau1 = if t < 0.6 [s] then 4 else -4
    tau2 = if t < 0.6 [s] then 4 else -4
}
