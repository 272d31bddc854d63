model r
link b { length = 1 [m]; mass = 1 [kg]; EI = 1 [N*m^2] }
actuator a { inertia = 1 [kg*m^2]; viscous = 0.1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output y = a.angle
