# SQP of the paper's MPC problem (eq. MPCopt), condensed onto the N inputs, warm start +
# multistart, dense QPs by a structure-exploiting interior-point solver.
# Cost (normalised): J = (1/N) sum_i [w_p ||x_h,i - x_ref||^2 / L^2 + w_u (u_i/u_max)^2]
#                        + w_terminal ||x_h,N - x_ref||^2 / L^2,   L = length_scale_km.
# N = horizon_h / dt; the solver settings were chosen in benchmarks/NOTES.md (benchmarks/bench.py --study).
defaults:
  - cost: quadratic
  - _self_

_target_: romexp.planners.sqp.SQPPlanner
horizon_h: 6.0
wind: forecast       # forecast: the predicted wind | truth: the true wind of the test span (the ceiling)
n_starts: 3          # cold altitude profiles besides the warm start: hold, climb, descend
n_level_starts: 5    # + level starts: full rate to the altitude k/6 of the band (k = 1..5), then hold
multistart_every: 6  # cold starts at the first plan and every 6th (hourly at 10 min); 1 = every plan
n_screen: 2          # hourly re-checks solve only the 2 cold starts of lowest rollout cost (0 = all;
                     # the first plan always solves all 8)
max_iter: 30         # SQP iterations per start
warm_max_iter: 4     # ... and of the warm-only plans in between (null = max_iter): later plans
                     # continue from them, so the iterations are spread over the sampling instants
tol: 1.0e-3          # converged when the QP step < tol (in u / u_max) ...
tol_cost: 1.0e-4     # ... or the relative cost decrease < tol_cost
hessian: gauss-newton  # exact (eigenvalue-clipped) | vertical (only d2v/dz2 curvature) | gauss-newton
qp:                  # the QP solver component (romexp.planners.qp): this structure-exploiting IPM,
  _target_: romexp.planners.qp.ipm.CumsumIPM   # or romexp.planners.qp.conic.ConicQP with plugin: qpoases | daqp | osqp | proxqp
  tol: 1.0e-8
  max_iter: 50
spline_degree: 3     # the wind interpolant (B-spline degree per axis)
initial: null        # a start planner solved from at every multistart: +planner@planner.initial=dp_forward
                     # (or experiment=sqp_dp_forward, which also gives it the SQP's horizon and cost)
