# The same MPC as sqp, planning in the TRUE wind of the test span (ceiling for planning).
_target_: romexp.planners.oracle.OraclePlanner
horizon_h: 6.0
w_p: 1.0
w_u: 0.05
w_terminal: 2.0
n_starts: 3
multistart_every: 6
max_iter: 30
tol: 1.0e-3
tol_cost: 1.0e-4
hessian: exact
qpsol: qpoases
length_scale_km: 100.0
spline_degree: 3
n_levels: 0
n_screen: 0
warm_max_iter: null
