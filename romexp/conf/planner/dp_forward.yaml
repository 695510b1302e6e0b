# Forward dynamic programming over the reachable states (romexp.planners.dp_forward): paths integrated
# exactly from the current state with one command per stage, merged per cell (least cost-to-come kept),
# so no value function is interpolated (planner=dp's backward sweep smears V over ~100 km at 10-min steps).
# A global search over the layers with the scenario's actuator; J of the returned path is exact.
defaults:
  - cost: quadratic    # planner/cost=twr: the time outside radius_km (exact indicator)
  - _self_

_target_: romexp.planners.dp_forward.ForwardDPPlanner
horizon_h: 12.0
stage_min: 60.0        # a command is held this long (whole sampling steps)
cell_km: 10.0          # merge cell, horizontally
cell_alt_m: null       # merge cell, vertically (null: half the least altitude gap a stage opens between commands)
n_alt: 25              # the wind's node levels over the band
n_commands: 5          # fractions of the actuator's limits per stage (odd: down .. stay .. up); discrete: its 3
refine: 1              # the wind's horizontal nodes: the basis grid, each cell split into refine
max_states: 50000      # cap on the states kept after each merge (least cost-to-come first)
spline_degree: 3       # the wind interpolant evaluated at the nodes
wind: forecast         # forecast | truth (the true wind of the test span: the ceiling)
