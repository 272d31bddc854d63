model seed_arm
param l = 1.61 [m]
param ÿþ = 2
