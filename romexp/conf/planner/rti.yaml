# Real-time iteration (Diehl et al. 2005): one Gauss-Newton QP per sampling instant around the
# shifted previous solution; a converged multistart SQP at the first call. Same problem,
# weights and scaling as planner/sqp.yaml (horizon 6 h, see there).
defaults:
  - cost: quadratic
  - _self_

_target_: romexp.planners.rti.RTIPlanner
horizon_h: 6.0
wind: forecast       # forecast | truth (the true wind of the test span)
rti_iter: 1          # Gauss-Newton QP steps per call
n_starts: 3          # profiles whose rollout cost is compared each call (and the first call's multistart)
max_iter: 30         # iterations of the converged solve at the first call (and after a failure)
tol: 1.0e-3
tol_cost: 1.0e-4
hessian: gauss-newton
qp:                  # the structure-exploiting IPM (the same QP solutions as qpOASES)
  _target_: romexp.planners.qp.ipm.CumsumIPM
  tol: 1.0e-8
  max_iter: 50
spline_degree: 3
n_level_starts: 0    # extra level profiles compared each call (and cold starts of the first call)
first_hessian: exact # Hessian of the converged first call
initial: null        # a start planner (as planner/sqp.yaml's)
