# @package _global_
# The paper's Table I: the MPC planner at horizons of 1.5, 3, 6 and 12 h, 24 h of station keeping
# sampled every 10 min, each horizon with three sensor-noise seeds (mean +- std in the report).
# A sweep preset: run it with -m (a multirun), the grid comes from hydra.sweeper.params.
#   romexp -m experiment=paper_table                                   # default data, one job at a time
#   romexp -m experiment=paper_table hydra/launcher=joblib hydra.launcher.n_jobs=4   # 4 in parallel
#   romexp -m experiment=paper_table data=era5 data.paths='data/era5/*.nc'           # on ERA5 files
#   romexp -m 'experiment=[paper_era5,paper_table]' data.paths='data/era5/*.nc'      # + the paper's ERA5 box
#   romexp-report --by planner.horizon_h                                # the table, from MLflow
# Any key can still be overridden or swept on the command line (it wins over the grid below),
# e.g. seed=0 for a single seed, or planner=sqp,rti to add a planner axis.
scenario:
  duration_h: 24.0
  dt_min: 10.0

hydra:
  sweeper:
    params:
      planner.horizon_h: 1.5,3,6,12
      seed: 0,1,2
