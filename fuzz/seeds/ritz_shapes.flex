model rs
link b { length = 1 [m]; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = ritz(shapes = [x^2, x^3, x^2 * x^2]) }
actuator a { inertia = 1 [kg*m^2]; viscous = 1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output y = a.angle
