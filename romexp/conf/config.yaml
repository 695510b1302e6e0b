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
figures: null    # the paper's per-run figures into <run dir>/figures and MLflow (null: single runs only, not sweeps)
skill:           # forecast RMSE vs lead time on the test span, model beside persistence
  enabled: null  # null: single runs only; true/false for every run
  max_lead_h: 12.0
  lead_step_h: 1.0
  n_starts: 8

hydra:
  callbacks:
    sweep:
      _target_: romexp.tracking.sweep.SweepCallback
  help:
    app_name: romexp
    header: |
      romexp: flow-aware path planning with POD reduced-order wind models and MPC.
      Usage: romexp [group=option ...] [key=value ...]     (sweeps: romexp -m key=a,b,c)
    footer: |
      Examples:
        romexp planner.horizon_h=6 estimator=open_loop seed=3
        romexp -m planner=sqp,rti,greedy,hold seed=0,1,2
        romexp --cfg job          # print the composed config
      Docs: README.md. Runs are logged to MLflow (make ui).
    template: |
      ${hydra.help.header}
      == Options (choose one per group with group=option) ==
      $APP_CONFIG_GROUPS
      == Default configuration (override any key with key=value) ==
      $CONFIG
      ${hydra.help.footer}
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
