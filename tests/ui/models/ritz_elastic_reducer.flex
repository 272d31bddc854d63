# A Rayleigh–Ritz link driven through an elastic reducer: the single-link continuous
# derivation (and so code generation) has no rotor coordinate for internal elasticity.
model ritz_reducer
param l1  = 0.8 [m]
param rho = 1.35 [kg/m]

link upper {
    length = l1
    density = rho
    EI = 120 [N*m^2]
    discretize = ritz(degree = 4)
}
actuator shoulder {
    inertia = 2e-4 [kg*m^2]
    gear = 30
    stiffness = 800 [N*m/rad]
}
chain = ground, shoulder, upper

input  tau1 = shoulder.torque
output q1   = shoulder.angle
