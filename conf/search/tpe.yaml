# Optuna's TPE sampler (multivariate, constant liar for points in flight): 10 random points, then a model.
# Feasibility by Optuna's constraints (Trial.set_constraint, Optuna 5's form of constraints_func): a point with a
# seed outside robot.feasibility is infeasible, ranked by how far outside (sweep/run/search/objective.py).
defaults:
  - none
  - _self_
name: tpe
