model me
param EI = 7.7e1 [N*m^2]   # comment after a value
link b { length = 1.5 [m]; mass = 2 [kg]; EI = EI; discretize = modes(2); modal_damping = [0.02, 0.01] }
actuator a { inertia = 0.4 [kg*m^2]; viscous = 2 [N*m*s/rad] }
payload p { mass = 1 [kg] }
chain = ground, a, b, p
input u = a.torque
output y = b.tip.position
experiment e {
    duration = 0.5 [s]; sample = 0.01 [s]
    u = if t < 0.1 [s] and not (t > 0.2) then 1 else -1
}
