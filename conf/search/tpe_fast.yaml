# The "going further" study of issue 23: TPE over nine keys of the open-loop CPG and its mapping, on the
# Laikago, for the fastest stable trot (search.objective=speed: a point where a seed fell, or whose means break
# the stability limits of make best, is told as -1 BL/s). Run it with seeds=3 and a budget of at most 300 points:
#   python -m sweep search=tpe_fast seeds=3
# The point it found is shipped as conf/experiment/laikago_fast.yaml.
defaults:
  - tpe
  - _self_
budget: 300
batch: 2          # fixed, so the study proposes the same points on any machine
space:
  cpg:
    omega_stance: {low: 2.0, high: 7.0, log: false}
    omega_swing: {low: 2.0, high: 7.0, log: false}
    omega_scale: {low: 4.0, high: 9.0, log: false}
    gamma: {low: 1.0, high: 40.0, log: true}
    ramp_s: {low: 0.0, high: 2.0, log: false}
  mapping:
    hip_base: {low: 0.0, high: 0.6, log: false}
    hip_range: {low: 0.1, high: 0.5, log: false}
    knee_base: {low: -1.5, high: -0.4, log: false}
    knee_range: {low: 0.3, high: 1.8, log: false}
