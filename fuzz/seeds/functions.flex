model fn
param k = sqrt(abs(-4)) * exp(log(2)) + sinh(0) + cosh(0) - tanh(0) + sign(-3)^2
param z = min(1, max(2, 3)) / (1 + cos(pi) + 1) + tan(0.1) + sin(1)
link b { length = k [m]; mass = z [kg]; EI = k * z [N*m^2] }
actuator a { inertia = 1 [kg*m^2]; viscous = 1 [N*m*s/rad] }
chain = ground, a, b
input u = a.torque
output y = a.angle
experiment e { duration = 1 [s]; sample = 0.1 [s]; u = if t >= 0.5 or t == 0 then 1 else if t != 0.2 then 0 else -1 }
