model x
param a = b
param b = a
link l { length = a [m] ; mass = 1 [kg]
chain = ground, l
