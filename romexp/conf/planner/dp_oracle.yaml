# The DP ceiling: planner=dp (see dp.yaml) planning in the TRUE wind of the test span, written
# exactly on its own POD modes as planner=oracle does (the estimator's coefficients are ignored).
defaults:
  - dp
  - _self_

wind: truth
