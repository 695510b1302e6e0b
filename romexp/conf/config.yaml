# romexp default experiment: built-in Navier–Stokes wind, POD-Galerkin ROM, EKF, CasADi SQP MPC.
defaults:
  - paths: default   # data, cache and output roots (docs/paths.md)
  - data: navier_stokes
  - flow_model: pod_galerkin
  - estimator: ekf
  - planner: sqp
  - scenario: station_keeping
  - tracking: mlflow
  - _self_
  # a preset of romexp/conf/experiment/ by name, after _self_ so that its values win:
  # romexp experiment=strato_48h (romexp +experiment=... works too)
  - experiment: null

seed: 0          # sensor noise (and nothing else): same config + seed -> same numbers
progress: true   # the closed loop's progress: a bar in a terminal, a line every 30 s in a log (romexp.console)
figures: null    # the paper's per-run figures into <run dir>/figures and MLflow (null: single runs only, not sweeps)
resume: false    # true: a job whose config (hash, tag romexp.config_hash) already FINISHED in the store is not rerun
fit_cache:       # fitted flow models cached by content (training data, flow_model config, romexp code): one fit per sweep
  enabled: true
  dir: ${paths.cache_dir}/fits   # beside the data cache (docs/paths.md); a shared file system on a cluster
data_cache:      # loaded data sets cached by content (the source's files, data config, romexp code): read once per sweep
  enabled: true
  dir: ${paths.cache_dir}/data   # beside fits; the built-in Navier-Stokes source keeps its own cache
skill:           # forecast RMSE vs lead time on the test span, model beside persistence
  enabled: null  # null: single runs only; true/false for every run
  max_lead_h: 12.0
  lead_step_h: 1.0
  n_starts: 8

hydra:
  # Hydra's job logging (console + <run dir>/<job>.log) with one change: the console shows romexp's
  # records and other libraries' only from ERROR (their INFO chatter and warnings stay in the log
  # file; romexp.console.ConsoleFilter)
  job_logging:
    filters:
      console_edge:
        (): romexp.console.ConsoleFilter
    handlers:
      console:
        filters: [console_edge]
  hydra_logging:   # the same for the process that launches a sweep's jobs
    filters:
      console_edge:
        (): romexp.console.ConsoleFilter
    handlers:
      console:
        filters: [console_edge]
  callbacks:
    sweep:
      _target_: romexp.tracking.sweep.SweepCallback
  help:
    app_name: romexp
    header: |
      romexp: flow-aware path planning with POD reduced-order wind models and MPC.
      Usage: romexp [group=option ...] [key=value ...]     (sweeps: romexp -m key=a,b,c)
    footer: |
      == Metrics (metrics.json, the printed table and MLflow; distances horizontal) ==
        d_f_km            distance to the target at the end of the run
        mean_dist_km      mean distance over the states after each step; min_dist_km the closest
        twr50             fraction of those states within scenario.radius_km (50) of the target
        gamma_bar         mean cos(agent velocity, estimated wind at the agent): 1 = rides the wind it predicts
        u_rms_mps         RMS of the applied vertical speed command u_z
        j_cl              closed-loop cost: mean of w_p d^2/L^2 + w_u (u/u_max)^2 (w_p 1, w_u 0.05, L 100 km)
        field_rmse_mps    mean RMS error of the estimated vs the true horizontal wind field
        runtime_s         wall time of the closed loop (data_time_s, fit_time_s: loading, ROM fit)
        solve_p50_ms, solve_p95_ms, solve_max_ms   planner time per step (median, 95th pct, max)
        solver_failures   steps whose plan failed (previous plan shifted, else u = 0)
        out_of_domain_frac  fraction of states outside the data box (wind read at its face)
        rom_blowups       ROM states that left the fitted bound (or went non-finite) and were scaled back
        forecast_rmse_<L>h, persistence_rmse_<L>h   forecast field RMSE L hours ahead (skill.*)
        n_steps, n_modes, horizon_steps   closed-loop steps, POD modes, planner steps
      Examples:
        romexp planner.horizon_h=6 estimator=open_loop seed=3
        romexp -m planner=sqp,rti,greedy,hold seed=0,1,2
        romexp --cfg job          # print the composed config
      Docs: README.md and docs/. Runs are logged to MLflow (make ui).
    template: |
      ${hydra.help.header}
      == Options (choose one per group with group=option) ==
      $APP_CONFIG_GROUPS
      == Default configuration (override any key with key=value) ==
      $CONFIG
      ${hydra.help.footer}
  run:
    dir: ${paths.output_dir}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.output_dir}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  job:
    name: romexp   # the job's log file: <run dir>/romexp.log
    chdir: false
    config:
      override_dirname:
        kv_sep: "="
        item_sep: ","
