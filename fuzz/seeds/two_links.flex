model tl
link p { length = 0.5 [m]; density = 1 [kg/m]; EI = 50 [N*m^2]; discretize = lumped(joints = 1) }
link q { length = 0.4 [m]; density = 1 [kg/m]; EI = 40 [N*m^2] }
actuator s { inertia = 0.1 [kg*m^2]; viscous = 0.5 [N*m*s/rad] }
actuator e { inertia = 0.01 [kg*m^2]; viscous = 0.1 [N*m*s/rad]; mass = 0.5 [kg] }
payload g { mass = 0.1 [kg] }
chain = ground, s, p, e, q, g
input u1 = s.torque
input u2 = e.torque
output y1 = s.angle
output y2 = q.tip.position
