# The Laikago on its real motors (issue 30): TPE over thirteen keys, the CPG's rhythm, its mapping and the PD
# gains of robot/motor=unitree, for the fastest trot that stays up, stable and feasible on Unitree's envelope
# (search.objective=speed; a point with a seed outside robot.feasibility is a failure: TPE ranks it by its
# violation through Optuna's constraints_func, and it is told -1 BL/s less its violation, the penalty a CMA-ES
# or random study ranks by). Run at the low end of the foot friction range (Bullet multiplies the foot's
# friction by the ground's 1.0), then check the point found at both ends:
#   python -m sweep robot/motor=unitree robot.foot_friction=0.6 search=tpe_real seeds=2 n_jobs=2
# torque_lag_s stays 0: a lag is the motor's property, not a gain to choose. The point it found is shipped as
# conf/experiment/laikago_real.yaml.
defaults:
  - tpe
  - _self_
budget: 160
batch: 2          # fixed, so the study proposes the same points on any machine
space:
  cpg:
    omega_stance: {low: 1.0, high: 6.0, log: false}
    omega_swing: {low: 1.0, high: 7.0, log: false}
    ramp_s: {low: 0.0, high: 2.0, log: false}
  mapping:
    hip_base: {low: 0.0, high: 0.6, log: false}
    hip_range: {low: 0.1, high: 0.6, log: false}
    knee_base: {low: -1.5, high: -0.4, log: false}
    knee_range: {low: 0.2, high: 1.5, log: false}
  robot:
    motor:
      pd:
        kp: {abduction: {low: 100.0, high: 800.0, log: true}, hip: {low: 60.0, high: 600.0, log: true},
             knee: {low: 60.0, high: 600.0, log: true}}
        kd: {abduction: {low: 0.2, high: 5.0, log: true}, hip: {low: 0.5, high: 8.0, log: true},
             knee: {low: 0.5, high: 8.0, log: true}}
