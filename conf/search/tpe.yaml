# Optuna's TPE sampler (multivariate, constant liar for points in flight): 10 random points, then a model.
defaults:
  - none
  - _self_
name: tpe
