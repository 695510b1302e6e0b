# planner=dp (see dp.yaml) with the settings validated on the strato training episodes
# (leave-one-episode-out, folds 0, 4, 8; benchmarks/results/strato_48h.md): a 12-h horizon and the
# cost that scores what TWR50 scores (time outside the radius), TWR50 0.80 vs 0.75 for 6 h quadratic.
defaults:
  - dp
  - _self_

horizon_h: 12.0
cost: twr
