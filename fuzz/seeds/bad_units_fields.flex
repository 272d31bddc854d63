model u
param p = 1 [furlong]
link b { length = p; mass = 1 [kg/m]; EI = 1; colour = 2 }
chain = b, ground
output y = b.joint(0).deflection
