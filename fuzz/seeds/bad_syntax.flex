model s
param = 3
param q 4
link { }
experiment e { t = 1; initial = }
