# Uniform random points (log-uniform with log: true): the baseline every comparison needs. A point outside
# robot.feasibility is told its penalty (a failure's value worsened by its violation), as search=cmaes.
defaults:
  - none
  - _self_
name: random
