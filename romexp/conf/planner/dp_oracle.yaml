# The DP ceiling: planner=dp12_twr (see dp12_twr.yaml, dp.yaml) planning in the TRUE wind of the test span, written
# exactly on its own POD modes as planner=oracle does (the estimator's coefficients are ignored).
defaults:
  - dp12_twr
  - _self_

wind: truth
