model gs
param n = 50
link b { length = 1 [m]; mass = 1 [kg]; EI = 10 [N*m^2]; discretize = lumped(joints = 1) }
actuator a { inertia = 1e-4 [kg*m^2]; viscous = 1e-3 [N*m*s/rad]; gear = n; stiffness = 2000 [N*m/rad] }
chain = ground, a, b
input u = a.torque
output ts = a.output_torque
output y = a.angle
