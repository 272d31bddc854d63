model lj
param l = 2 [m]
link b {
    length = l; density = 0.5 [kg/m]; EI = 30 [N*m^2]
    discretize = lumped(joints = 2, layout = uniform, stiffness = local)
    joint_damping = 0.01 [N*m*s/rad]
}
actuator a { inertia = 0.1 [kg*m^2]; viscous = 0 [N*m*s/rad] }
payload p { mass = 0.2 [kg]; inertia = 0.001 [kg*m^2] }
chain = ground, a, b, p
input u = a.torque
output d = b.joint(2).deflection
output s = b.tip.slope.rate
