# The real Laikago's motors: an explicit PD torque every physics step (the engine's motors off), clipped to
# robot.envelope's torque-speed line (Unitree's const.xacro). Gains: Google's motion_imitation drives its PyBullet
# Laikago with kp 220 on every joint, kd 2 on hip and knee and 0.3 on abduction, at a 1 ms step (one reference,
# not a rule; sweep them as robot.motor.pd.kp.hip etc.). The PD needs a finer step than the paper's 1/240 s: the
# step is checked against the gains and the joints' inertia before the first trial (sweep/trial/motor.py).
defaults:
  - urdf                     # latency and resolution as the paper's; force_nm, time_constant_s, velocity_gain
                             # and max_speed_rad_s are the engine servo's and not read by the pd law
  - override /sim@_global_.sim: laikago_pd

name: unitree
law: pd
envelope_clip: true
pd:
  kp: {abduction: 220.0, hip: 220.0, knee: 220.0}   # N*m/rad (motion_imitation laikago.py)
  kd: {abduction: 0.3, hip: 2.0, knee: 2.0}         # N*m*s/rad
  torque_lag_s: 0.0          # s, first-order lag of the applied torque; 0 = none
