# Real-time iteration (Diehl et al. 2005): one Gauss-Newton QP per sampling instant around the
# shifted previous solution; a converged multistart SQP at the first call. Same problem,
# weights and scaling as planner/sqp.yaml (horizon 6 h, see there).
_target_: romexp.planners.rti.RTIPlanner
horizon_h: 6.0
w_p: 1.0
w_u: 0.05
w_terminal: 2.0
rti_iter: 1          # Gauss-Newton QP steps per call
n_starts: 3          # profiles whose rollout cost is compared each call (and the first call's multistart)
max_iter: 30         # iterations of the converged solve at the first call (and after a failure)
tol: 1.0e-3
tol_cost: 1.0e-4
hessian: gauss-newton
qp:                  # structure-exploiting IPM (12 h loop: 0.67 s, qpOASES 1.1 s; same QP solutions)
  _target_: romexp.planners.qp.ipm.CumsumIPM
  tol: 1.0e-8
  max_iter: 50
length_scale_km: 100.0
spline_degree: 3
n_levels: 0          # extra level profiles compared each call (and cold starts of the first call)
first_hessian: exact # Hessian of the converged first call
cost: quadratic      # quadratic: the paper's (above) | twr: the time outside radius_km, smoothed (smooth_km)
smooth_km: 10.0      # twr: width s of sigma((d - R) / s)
w_shape: 0.1         # twr: + w_shape (d - R)_+ / L (smoothed), ranks paths that stay outside
initial: null        # a start planner solved from at every multistart, e.g. planner/sqp_dp.yaml's DP
