# Dynamic programming over (x, y, altitude) nodes and the horizon's steps on the predicted wind
# (backward value iteration, semi-Lagrangian transport, trilinear values; romexp.planners.dp):
# a global search over the layers, with the scenario's actuator (rate limits, discrete commands).
# The settings validated on the strato training episodes (12 h, cost twr): experiment=dp12_twr.
defaults:
  - cost: quadratic    # planner/cost=twr: the time outside radius_km (exact indicator)
  - _self_

_target_: romexp.planners.dp.DPPlanner
horizon_h: 6.0
n_alt: 25              # vertical levels in [z_min, z_max] (~570 m apart on the built-in 15-28.75 km band)
n_commands: 5          # speeds of a continuous actuator per step (odd: down .. stay .. up); discrete: its 3
refine: 1              # horizontal nodes: the basis grid; k > 1 splits cells near the target into k
refine_radius_km: null # ... within this distance of the target (null = 2 radius_km)
spline_degree: 3       # the wind interpolant (as the other planners)
wind: forecast         # forecast: the predicted wind | truth: the true wind of the test span (the DP ceiling)
