model eg
gravity = 9.81 [m/s^2]
link b { length = 50 [cm]; mass = 300 [g]; EI = 2 [N*m^2]; discretize = elements(2); modal_damping = [0.05] }
actuator a { inertia = 1e-3 [kg*m^2]; viscous = 1e-2 [N*m*s/rad]; coulomb = 0.01 [N*m] }
chain = ground, a, b
input u = a.torque
output y = a.angle
experiment drop { duration = 0.2 [s]; sample = 1 [ms]; u = 0; initial a.angle = 30 [deg] }
