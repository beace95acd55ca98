# @package _global_
# The fastest Laikago trot the harness found that is feasible on Unitree's motors (issue 30): point #50 of the TPE
# study over the CPG's rhythm, its mapping and the PD gains (conf/search/tpe_real.yaml), run at the low end of
# the foot friction range,
#   python -m sweep robot/motor=unitree robot.foot_friction=0.6 search=tpe_real seeds=2 n_jobs=2
# its values as the study sampled them. Checked on seeds it was not chosen on, at both ends of friction 0.6-1.0:
#   python -m sweep experiment=laikago_real grid=none seeds=5 seed_offset=100
#   python -m sweep experiment=laikago_real grid=none seeds=5 seed_offset=100 robot.foot_friction=0.6
# Measured results, and the paper's grid on both motor models: docs/results/laikago-motors.md.
defaults:
  - override /controller: cpg
  - override /gait: trot
  - override /cpg: table1
  - override /mapping: table1
  - override /robot: laikago
  - override /robot/motor: unitree   # the PD torque on Unitree's torque-speed line, at sim=laikago_pd's 1/960 s
  - override /perturb: none
cpg:
  omega_stance: 5.458090769565471
  omega_swing: 6.353488873967085
  ramp_s: 0.7727690658847538
mapping:
  hip_range: 0.2146007030126
  knee_range: 0.6802968547681056
  hip_base: 0.5580298253779604
  knee_base: -1.1093594256314905
robot:
  motor:
    pd:
      kp:
        abduction: 513.8611201038933
        hip: 175.4970712909626
        knee: 327.0511985179649
      kd:
        abduction: 3.4701843639143104
        hip: 2.2988637633963576
        knee: 1.8695097628171222
