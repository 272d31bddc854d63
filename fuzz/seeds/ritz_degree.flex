model rd
link b { length = 1 [m]; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = ritz(degree = 4, moment_free_tip = true) }
actuator a { inertia = 1 [kg*m^2]; viscous = 1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output y = b.tip.slope
