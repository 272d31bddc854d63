# Issue 15's comparison against an independent flexible-multibody simulation: the arm of
# benches/models/two_link_swing.flex with both links by cubic Hermite elements (8 each) and no
# structural damping (Exudyn's ANCF cable model, tests/reference/two_link_swing_exudyn.py, has
# none). The reference run: tests/reference/two_link_swing_exudyn.csv.
model two_link_swing_elements
param l1  = 0.8 [m]
param l2  = 0.6 [m]
param rho = 1.35 [kg/m]
param EI1 = 120 [N*m^2]
param EI2 = 60 [N*m^2]

link upper {
    length = l1
    density = rho
    EI = EI1
    discretize = elements(8)
}
link fore {
    length = l2
    density = rho
    EI = EI2
    discretize = elements(8)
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

experiment swing {
    duration = 1.2 [s]
    sample = 0.01 [s]
    tau1 = if t < 0.6 [s] then 4 else -4
    tau2 = if t < 0.6 [s] then 4 else -4
}
