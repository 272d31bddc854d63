# Outputs into blocks that failed their own checks, and one that reads an input's name.
model m
link blade { length = 1 [kg]; mass = 1 [kg]; EI = 1 [N*m^2]; discretize = lumped(joints = 0) }
actuator motor { inertia = 1 [kg] }
chain = ground, motor, blade
input u = motor.torque
output a = blade.tip.angle
output b = motor.speed.rate
output c = u.angle
output d = blade.joint(3).deflection
