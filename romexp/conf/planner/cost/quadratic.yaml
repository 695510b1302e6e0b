# The station-keeping cost (romexp.planners.costs.CostSettings), shared by sqp, rti, dp and dp_forward:
#   quadratic: J = (1/N) sum_i [w_p ||x_h,i - x_ref||^2 / L^2 + w_u (u_i/u_max)^2] + w_terminal ||x_h,N - x_ref||^2 / L^2
#   twr (planner/cost=twr): the time outside radius_km (exact indicator in the DPs, smoothed in the SQP/RTI)
_target_: romexp.planners.costs.CostSettings
kind: quadratic        # quadratic | twr
w_p: 1.0               # quadratic: weight of the mean squared distance / L^2
w_u: 0.05              # effort (u / u_max)^2, horizon average: a full climb rate over the whole horizon ~ 22 km off
w_terminal: 2.0        # end point (quadratic: its squared distance; twr: being outside at the end)
length_scale_km: 100.0 # L
w_shape: 0.1           # twr: + w_shape (d - R)_+ / L, ranks paths that stay outside
smooth_km: 10.0        # twr in the SQP/RTI: width s of sigma((d - R) / s) (the DPs use the exact indicator)
