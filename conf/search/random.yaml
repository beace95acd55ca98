# Uniform random points (log-uniform with log: true): the baseline every comparison needs.
defaults:
  - none
  - _self_
name: random
