# A two-link arm in the vertical plane (issue 15): a direct-drive shoulder turns a stiff upper
# arm, lumped; at its tip an elbow motor, through a reducer with gear 60 and an elastic
# output (a harmonic drive), turns a slender forearm by cubic elements, with a gripper load.
# Gravity acts along -y, so a pose is a static equilibrium only where the motors hold it:
# hanging (shoulder at -90 deg) it needs no torque. Angles from +x, joint angles relative to
# the previous link's tip slope (the language's chain conventions).
model two_link_arm
param l1  = 0.7 [m]
param l2  = 0.5 [m]
param rho1 = 1.6 [kg/m]
param rho2 = 1.0 [kg/m]
param EI1 = 600 [N*m^2]
param EI2 = 90 [N*m^2]
param me  = 0.9 [kg]                # elbow motor and reducer housing
param mg  = 0.4 [kg]                # gripper and load
param n   = 60                      # elbow reduction ratio
param g0  = 9.81 [m/s^2]

link upper {
    length = l1
    density = rho1
    EI = EI1
    discretize = lumped(joints = 4, layout = uniform, stiffness = local)
    joint_damping = 0.02 [N*m*s/rad]
}
link fore {
    length = l2
    density = rho2
    EI = EI2
    discretize = elements(6)
    modal_damping = [0.01]
}
actuator shoulder { inertia = 0.3 [kg*m^2]; viscous = 0.5 [N*m*s/rad] }
actuator elbow {
    inertia = 3e-5 [kg*m^2]           # rotor, motor side (n^2 Ir = 0.108 kg m^2)
    viscous = 2e-4 [N*m*s/rad]        # motor side
    gear = n
    stiffness = 1500 [N*m/rad]        # reducer elasticity, output side
    mass = me
}
payload gripper { mass = mg; inertia = 0.002 [kg*m^2] }
chain = ground, shoulder, upper, elbow, fore, gripper
gravity = g0

input  tau1 = shoulder.torque
input  tau2 = elbow.torque              # motor side: n times this reaches the joint
output q1   = shoulder.angle
output q2   = elbow.angle               # rotor angle / n
output w1   = shoulder.angle.rate
output w2   = elbow.angle.rate
output Ts   = elbow.output_torque       # the torque through the elastic reducer
output tip  = fore.tip.position

# The gravity moments of the rigid arm held horizontal (the weights at their centres, the
# upper arm carrying the elbow, the forearm and the gripper), for the controller's feedforward.
param G1 = g0 * (rho1 * l1 * l1 / 2 + (me + rho2 * l2 + mg) * l1)
param G2 = g0 * (rho2 * l2 * l2 / 2 + mg * l2)

# Run from the arm held stretched out horizontally, at its static equilibrium:
#   flexdyn simulate examples/two_link_arm.flex --at "shoulder=0"
# (the holding torques of that pose are added to these inputs; without `--at`, as `report`
# runs it, the arm starts unsupported and drops a little before the PD catches it). It raises
# the shoulder by 70 deg and folds the elbow by -110 deg along a smooth step of 0.5 s, by PD
# control on each joint, feeding forward how far the rigid arm's gravity moments have moved
# from those at the start (the elbow's torque divided by the gear, at the motor). The loops
# (about 12 and 15 rad/s) are far below the first elastic mode (79 rad/s): the reducer torque
# `Ts` carries the dynamic load, the static deflection follows the pose.
param T  = 0.5 [s]
param kp1 = 300 [N*m/rad]
param kd1 = 35 [N*m*s/rad]
param kp2 = 60 [N*m/rad]
param kd2 = 5 [N*m*s/rad]
experiment swing {
    duration = 1.5 [s]
    sample = 0.002 [s]
    tau1 = kp1 * ((if t < T then (t / T)^2 * (3 - 2 * t / T) else 1) * 70 [deg] - q1) - kd1 * w1 + G1 * (cos(q1) - 1) + G2 * (cos(q1 + q2) - 1)
    tau2 = (kp2 * ((if t < T then (t / T)^2 * (3 - 2 * t / T) else 1) * -110 [deg] - q2) - kd2 * w2 + G2 * (cos(q1 + q2) - 1)) / n
}
