# One-step greedy (Balloon Learning Environment StationSeeker idea): go to the altitude,
# among n_candidates reachable within one step, whose forecast wind has the largest velocity made
# good toward the target (speed x cosine); inside the station radius prefer the calmest one.
_target_: romexp.planners.baselines.GreedyPlanner
horizon_h: 6.0       # length of the predicted (greedy) path; the decision itself is one-step
n_candidates: 11     # altitudes sampled in the searched band
search: step         # step: reachable within one step (z +- u_max dt) | column: the whole band
calm_inside: true
tie_mps: 1.0e-3
spline_degree: 3
wind: forecast       # forecast | truth (the greedy rule on the true wind of the test span)
