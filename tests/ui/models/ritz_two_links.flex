# A Rayleigh–Ritz link in a two-link chain: the continuous derivation (and so code
# generation) handles a single link on a rotor only.
model two_ritz
param l1  = 0.8 [m]
param l2  = 0.6 [m]
param rho = 1.35 [kg/m]

link upper {
    length = l1
    density = rho
    EI = 120 [N*m^2]
    discretize = ritz(degree = 4)
}
link fore { length = l2; density = rho; discretize = rigid }
actuator shoulder { inertia = 0.2 [kg*m^2]; viscous = 1.0 [N*m*s/rad] }
actuator elbow    { inertia = 0.02 [kg*m^2]; viscous = 0.2 [N*m*s/rad] }
chain = ground, shoulder, upper, elbow, fore

input  tau1 = shoulder.torque
output q1   = shoulder.angle
