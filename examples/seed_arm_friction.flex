# The seed's chapter VI, section 6.3: the arm of seed_arm.flex with the joints' damping
# fixed at its nominal value (0.005 × 2.56 N·m·s/rad), so that sweeping the rotor's viscous
# friction `cr` changes only the actuator (in seed_arm.flex the joint damping follows cr):
#   flexdyn sweep examples/seed_arm_friction.flex --param cr --from 1x --to 1e3x --log
model seed_arm_friction
param l   = 1.61 [m]
param e   = 0.005 [m]
param h   = 0.1 [m]
param rho = 2700 [kg/m^3]
param EI  = 77 [N*m^2]
param Ir  = 0.37568 [kg*m^2]
param mc  = 6.1 [kg]
param cr  = 2.56 [N*m*s/rad]

link blade {
    length = l
    mass = rho * h * e * l
    EI = EI
    discretize = lumped(joints = 3)
    joint_damping = 0.0128 [N*m*s/rad]   # 0.005·c_r at the nominal c_r, held fixed
}
actuator motor { inertia = Ir; viscous = cr }
payload load { mass = mc }
chain = ground, motor, blade, load

input  torque = motor.torque
output rotor  = motor.angle
output load_angle = blade.tip.slope
