model ja
param l = 1 [m]
link b { length = l; mass = 1 [kg]; EI = 5 [N*m^2]; discretize = lumped(joints at [l/4, 3*l/4]) }
actuator a { inertia = 1 [kg*m^2]; viscous = 1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output y = b.tip.position
