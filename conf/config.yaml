# romexp default experiment: built-in Navier–Stokes wind, POD-Galerkin ROM, EKF, CasADi SQP MPC.
defaults:
  - data: navier_stokes
  - flow_model: pod_galerkin
  - estimator: ekf
  - planner: sqp
  - scenario: station_keeping
  - tracking: mlflow
  - _self_

seed: 0          # sensor noise (and nothing else): same config + seed -> same numbers
progress: false  # tqdm bar over the closed loop

hydra:
  run:
    dir: outputs/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: outputs/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: ","
