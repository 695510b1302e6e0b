# @package _global_
# planner=dp (the backward DP, planner/dp.yaml) with the settings validated on the strato training
# episodes (leave-one-episode-out, folds 0, 4, 8; benchmarks/results/strato_48h.md): a 12-h horizon
# and the cost that scores what TWR50 scores (time outside the radius).
#   romexp 'experiment=[strato_48h,dp12_twr]'
#   romexp 'experiment=[strato_48h,dp12_twr]' planner.wind=truth      # the DP ceiling
defaults:
  - override /planner: dp
  - override /planner/cost: twr

planner:
  horizon_h: 12.0
