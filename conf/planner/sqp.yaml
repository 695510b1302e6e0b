# SQP of the paper's MPC problem (eq. MPCopt) solved to convergence, condensed onto the N
# inputs, exact Hessian (eigenvalue-clipped), dense QPs by qpOASES, warm start + multistart.
# Cost (normalised): J = (1/N) sum_i [w_p ||x_h,i - x_ref||^2 / L^2 + w_u (u_i/u_max)^2]
#                        + w_terminal ||x_h,N - x_ref||^2 / L^2,   L = length_scale_km.
# horizon_h = 6: the paper's table shows 6 h as good as 12 h in final distance (13.5 vs 13.4 km)
# at about a third of the run time; 3 h and shorter are clearly myopic. N = horizon_h / dt.
_target_: romexp.planners.mpc.SQPPlanner
horizon_h: 6.0
w_p: 1.0
w_u: 0.05            # full climb rate over the whole horizon ~ being 22 km off target on average
w_terminal: 2.0      # end point counts twice the horizon average
n_starts: 3          # cold altitude profiles besides the warm start: hold, climb, descend
multistart_every: 6  # cold starts at the first plan and every 6th (hourly at 10 min); 1 = every plan
max_iter: 30         # SQP iterations per start
tol: 1.0e-3          # converged when the QP step < tol (in u / u_max) ...
tol_cost: 1.0e-4     # ... or the relative cost decrease < tol_cost
hessian: exact       # exact | vertical (only d2v/dz2 curvature) | gauss-newton
qpsol: qpoases       # CasADi conic plugin for the dense QPs (daqp is the automatic fallback)
length_scale_km: 100.0
spline_degree: 3
n_levels: 0          # extra cold starts: full rate to the altitude k/(n_levels+1) of the band, then hold
n_screen: 0          # >0: of the cold starts only the n_screen of lowest rollout cost are solved
warm_max_iter: null  # SQP iterations of the warm-only plans between multistarts (null = max_iter)     # the wind interpolant (B-spline degree per axis)
