# SQP of the paper's MPC problem (eq. MPCopt), condensed onto the N inputs, warm start +
# multistart, dense QPs by a structure-exploiting interior-point solver.
# Cost (normalised): J = (1/N) sum_i [w_p ||x_h,i - x_ref||^2 / L^2 + w_u (u_i/u_max)^2]
#                        + w_terminal ||x_h,N - x_ref||^2 / L^2,   L = length_scale_km.
# horizon_h = 6: the paper's table shows 6 h as good as 12 h in final distance (13.5 vs 13.4 km)
# at about a third of the run time; 3 h and shorter are clearly myopic. N = horizon_h / dt.
# Solver settings measured on the default scenario (benchmarks/bench.py --study, 5 seeds):
# against a reference solving every plan to convergence from 9 starts, J_cl / J_ref = 1.018
# at 6 h in 1.2 s per 24-h loop and 1.013 at 12 h in 2.6 s (the former exact-Hessian,
# qpOASES, 3-profile, converged-warm-plan settings: 1.028 and 2.9 s at 6 h), TWR50 0.861.
_target_: romexp.planners.sqp.SQPPlanner
horizon_h: 6.0
w_p: 1.0
w_u: 0.05            # full climb rate over the whole horizon ~ being 22 km off target on average
w_terminal: 2.0      # end point counts twice the horizon average
n_starts: 3          # cold altitude profiles besides the warm start: hold, climb, descend
n_levels: 5          # + level starts: full rate to the altitude k/6 of the band (k = 1..5), then hold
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
length_scale_km: 100.0
spline_degree: 3     # the wind interpolant (B-spline degree per axis)
cost: quadratic      # quadratic: the paper's (above) | twr: the time outside radius_km, smoothed (smooth_km)
smooth_km: 10.0      # twr: width s of sigma((d - R) / s)
w_shape: 0.1         # twr: + w_shape (d - R)_+ / L (smoothed), ranks paths that stay outside
initial: null        # a start planner solved from at every multistart, e.g. planner/sqp_dp.yaml's DP
