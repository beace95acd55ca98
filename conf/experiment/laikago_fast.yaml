# @package _global_
# The fastest stable Laikago trot the harness found (issue 23): point #230 of the TPE study
# `python -m sweep search=tpe_fast seeds=3 n_jobs=2` (conf/search/tpe_fast.yaml, 300 points x 3 seeds), its values
# as the study sampled them. Checked on seeds it was not chosen on:
#   python -m sweep experiment=laikago_fast grid=none seeds=5 seed_offset=100
# Measured results and what limits the gait: docs/results/laikago-fast.md.
# The paper's motor model's record, NOT a gait the real Laikago can make: on that check every seed is infeasible
# on Unitree's envelope (18.9 % of joint samples outside it, every joint at the URDF's 100 N*m, joint speed to
# 18 rad/s against 12.8); on Unitree's motors (robot/motor=unitree sim=laikago_pd) it falls within 0.14 s. The
# fastest gait feasible on the real motors: conf/experiment/laikago_real.yaml (docs/results/laikago-motors.md).
defaults:
  - override /controller: cpg
  - override /gait: trot
  - override /cpg: table1
  - override /mapping: table1
  - override /sim: laikago
  - override /robot: laikago
  - override /perturb: none
cpg:
  omega_stance: 5.908893477273846
  omega_swing: 6.7748956214281675
  omega_scale: 8.871865885945592
  gamma: 29.5953442780146
  ramp_s: 1.9103997219407274
mapping:
  hip_base: 0.40211988431149537
  hip_range: 0.4989329030884629
  knee_base: -0.7366358147112576
  knee_range: 0.86160072982654
