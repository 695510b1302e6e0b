# The same MPC as sqp, planning in the TRUE wind of the test span (ceiling for planning).
# Solver settings as planner/sqp.yaml (see there).
_target_: romexp.planners.oracle.OraclePlanner
horizon_h: 6.0
w_p: 1.0
w_u: 0.05
w_terminal: 2.0
n_starts: 3
n_levels: 5
multistart_every: 6
n_screen: 2
max_iter: 30
warm_max_iter: 4
tol: 1.0e-3
tol_cost: 1.0e-4
hessian: gauss-newton
qp:
  _target_: romexp.planners.qp.ipm.CumsumIPM
  tol: 1.0e-8
  max_iter: 50
length_scale_km: 100.0
spline_degree: 3
cost: quadratic      # quadratic: the paper's (above) | twr: the time outside radius_km, smoothed (smooth_km)
smooth_km: 10.0      # twr: width s of sigma((d - R) / s)
w_shape: 0.1         # twr: + w_shape (d - R)_+ / L (smoothed), ranks paths that stay outside
initial: null        # a start planner solved from at every multistart, e.g. planner/sqp_dp.yaml's DP
