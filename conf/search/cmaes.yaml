# Optuna's CMA-ES sampler (cmaes package): ranges only, at least two keys; one generation per popsize points.
# No constraints in CMA-ES: a point outside robot.feasibility is ranked by its penalty, a failure's value worsened by
# its violation (-1 BL/s less the worst share over its allowance; cot: 100 x (1 + that share)).
defaults:
  - none
  - _self_
name: cmaes
