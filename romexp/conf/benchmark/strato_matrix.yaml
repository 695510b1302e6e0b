# @package _global_
# The strato navigation matrix (benchmarks/navigation.py's MATRIX) as one resumable Hydra multirun:
#   romexp -m +benchmark=strato_matrix                                       # 22 configurations x 10 test episodes
#   romexp -m +benchmark=strato_matrix strato_config=sqp_ekf,sqp_forecast    # the command line wins over the grid
#   romexp -m +benchmark=strato_matrix hydra/launcher=joblib hydra.launcher.n_jobs=2
#   romexp-report --experiment strato_matrix --by benchmark.config --unit data.test_episode \
#       --paired fdp_ekf,sqp_ekf --paired sqp_ekf,sqp_forecast              # mean ± SEM and paired differences
# Each configuration is an option of the group strato_config (romexp/conf/strato_config/<name>.yaml,
# the overrides of MATRIX; its name is the param benchmark.config). Episode k runs with seed k, the same
# for every configuration (navigation.py's pairing). resume=true: a job whose config already FINISHED in
# the tracking store (tag romexp.config_hash) is not rerun, so the same command continues after an
# interrupt; its run under the new sweep copies the metrics (tag romexp.resumed_from). Runs go to the
# MLflow experiment strato_matrix. The fit cache shares the fit of a flow model and training set
# between the configurations and episodes (fit_cache.*).
defaults:
  - /experiment/strato_48h
  - /strato_config: fdp_ekf   # after the experiment preset, so a configuration's overrides win

seed: ${data.test_episode}
resume: true
tracking:
  experiment: strato_matrix

hydra:
  sweeper:
    params:
      strato_config: hold,greedy,sqp_forecast,sqp_ekf,sqp_gp,sqp_oracle_est,sqp_truth,sqpdpf_ekf,fdp_forecast,fdp_ekf,fdp_gp,fdp_oracle_est,fdp_truth,dp_ekf,dp_truth,sqp_forecast_x3,sqp_ekf_x3,sqp_gp_x3,sqp_truth_x3,fdp_forecast_x3,fdp_ekf_x3,fdp_truth_x3
      data.test_episode: range(10,20)
