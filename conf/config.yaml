# The experiment: one gait on one robot, swept over a grid. Every key is typed by sweep/config/schema.py;
# an unknown key, a wrong type or an out-of-range value stops the run before the first trial.
defaults:
  - base_config
  - controller: cpg
  - gait: trot
  - grid: omega
  - search: none       # search=tpe|cmaes|random: an Optuna study over search.space instead of the grid
  - cpg: table1
  - mapping: table1
  - sim: laikago
  - robot: laikago      # after cpg, mapping, sim: a robot file may pick its own (robot/bittle.yaml does)
  - trial: default
  - perturb: none
  - randomize: none    # domain randomisation: randomize=<preset> fills perturb.randomize (conf/randomize/)
  - _self_
  - experiment: null   # experiment=<name>: a result shipped as a file (conf/experiment/), after _self_ so it wins
  - override hydra/job_logging: stdout   # log to the terminal only: no empty <app>.log in every run

seeds: 3          # trials per grid cell, each with its own seed (seeds=1: the paper's single run per cell)
seed_offset: 0    # index of each cell's first seed: seed_offset=100 runs seeds 100.. (a result checked on seeds it
                  # was not chosen on); 0 = the seeds every run used before this key existed
n_jobs: -1        # worker processes; -1 = all cores
backend: loky     # loky (local processes) | dask (an existing cluster at dask.address)
trial_timeout_s: 600   # s; a trial not back after this long becomes an error row (loky and dask)
retry_errors: false    # a resume reruns rows of lost workers and timeouts; true: every error row, raised ones too
wait_for_workers: false  # dask: with no worker left, end after trial_timeout_s; true: wait, saying so every 5 s
dask:
  address: null   # e.g. tcp://127.0.0.1:8786
resume: null      # a run directory to complete (trials already in it are skipped)
progress: true

# Limits a cell must keep (means over seeds) to count as stable for `make best`. Drift is relative to the
# distance walked, so the same limits suit a 25 kg Laikago walking 15 m and a Bittle walking 2 m.
stability:
  lateral_max_frac: 0.5    # mean |lateral_m| / mean distance_m
  yaw_max_rad: 1.0         # mean |yaw_rad| at the end
  roll_rms_max_rad: 0.15
  pitch_rms_max_rad: 0.15
  # Rows with servo limits (the Bittle): the busiest servo's share of time at its speed or torque limit.
  # bittlejuice: gaits slew-saturated more than ~15 % of the time did not transfer to the real Bittle.
  saturation_max: 0.15

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S.%f}
  job:
    chdir: false
  output_subdir: .hydra
