# Forward dynamic programming over the reachable states (romexp.planners.dp_forward): paths integrated
# exactly from the current state with one command per stage, merged per cell (least cost-to-come kept),
# so no value function is interpolated (planner=dp's backward sweep smears V over ~100 km at 10-min steps).
# A global search over the layers with the scenario's actuator; J of the returned path is exact.
_target_: romexp.planners.dp_forward.ForwardDPPlanner
horizon_h: 12.0
cost: quadratic        # quadratic: the SQP's normalised cost | twr: time outside radius_km (exact indicator)
w_p: 1.0               # quadratic: weight of the mean squared distance / L^2
w_u: 0.05              # effort (u / u_max)^2, horizon average
w_terminal: 2.0        # end point (quadratic: its squared distance; twr: being outside at the end)
length_scale_km: 100.0 # L
w_shape: 0.1           # twr: + w_shape (d - R)_+ / L, ranks paths that stay outside
stage_min: 60.0        # a command is held this long (whole sampling steps)
cell_km: 10.0          # merge cell, horizontally
cell_alt_m: null       # merge cell, vertically (null: half the least altitude gap a stage opens between commands)
n_alt: 25              # the wind's node levels over the band
n_levels: 5            # fractions of the actuator's limits per stage (odd: down .. stay .. up); discrete: its 3
refine: 1              # the wind's horizontal nodes: the basis grid, each cell split into refine
max_states: 50000      # cap on the states kept after each merge (least cost-to-come first)
spline_degree: 3       # the wind interpolant evaluated at the nodes
wind: forecast         # forecast | truth (planner=dp_forward_oracle, the ceiling)
