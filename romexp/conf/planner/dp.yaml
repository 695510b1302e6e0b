# Dynamic programming over (x, y, altitude) nodes and the horizon's steps on the predicted wind
# (backward value iteration, semi-Lagrangian transport, trilinear values; romexp.planners.dp):
# a global search over the layers, with the scenario's actuator (rate limits, discrete commands).
_target_: romexp.planners.dp.DPPlanner
horizon_h: 6.0
cost: quadratic        # quadratic: the SQP's normalised cost (planner/sqp.yaml) | twr: time outside radius_km
w_p: 1.0               # quadratic: weight of the mean squared distance / L^2
w_u: 0.05              # effort (u / u_max)^2, horizon average (both costs)
w_terminal: 2.0        # end point (quadratic: its squared distance; twr: being outside at the end)
length_scale_km: 100.0 # L
w_shape: 0.1           # twr: + w_shape (d - R)_+ / L, ranks paths that stay outside
n_alt: 25              # vertical levels in [z_min, z_max] (~570 m apart on the built-in 15-28.75 km band)
n_levels: 5            # speeds of a continuous actuator per step (odd: down .. stay .. up); discrete: its 3
refine: 1              # horizontal nodes: the basis grid; k > 1 splits cells near the target into k
refine_radius_km: null # ... within this distance of the target (null = 2 radius_km)
spline_degree: 3       # the wind interpolant (as the other planners)
wind: forecast         # forecast: the predicted wind | truth: the true wind of the test span (planner=dp_oracle)
