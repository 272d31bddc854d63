model cl
link b { length = 1 [m]; mass = 1 [kg]; EI = 9 [N*m^2]; discretize = lumped(joints = 1) }
actuator a { inertia = 1 [kg*m^2]; viscous = 0.1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output th = a.angle
output w = a.angle.rate
experiment hold {
    duration = 1 [s]; sample = 0.01 [s]
    u = max(-2 [N*m], min(2 [N*m], 40 [N*m/rad] * (0.1 [rad] - th) - 4 [N*m*s/rad] * w))
}
