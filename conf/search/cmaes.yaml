# Optuna's CMA-ES sampler (cmaes package): ranges only, at least two keys; one generation per popsize points.
defaults:
  - none
  - _self_
name: cmaes
