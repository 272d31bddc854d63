model m
param w = 3000 [rpm]
param f = 2 [kN]
param k = 1 [Nm/rad]
param tm = 1.5 [min]
param q = 3 [kgg*mm^2]
param r = (3000 * 2*pi/60) [rad/s]
