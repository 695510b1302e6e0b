# ROM propagation from the initial estimate, no correction (baseline).
_target_: romexp.estimators.open_loop.OpenLoopEstimator
