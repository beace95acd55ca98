# The Bittle's servo and floor as ranges (python -m analysis.robust <run> --suite conf/robust/bittle_envelope.yaml):
# the servo's slew over the plausible range of the servo alone, 250-857 deg/s (the stock firmware's measured
# 110-166 deg/s bounds servo + firmware ramp, so the servo alone is faster; the P1S datasheet's no-load
# 0.07 s/60 deg = 857 deg/s is the top: conf/robot/motor/servo.yaml), and the floor's friction 0.3-0.6 (the feet's
# is 1.0: the coefficient itself), each end and the corners. A shipped Bittle gait must hold (up, feasible) on all.
robot: bittle
seeds: 5
conditions:
  nominal: {}
  slew_250: {perturb.max_speed_rad_s: 4.363}
  slew_350: {perturb.max_speed_rad_s: 6.109}
  slew_857: {perturb.max_speed_rad_s: 14.96}
  friction_0.3: {perturb.ground_friction: 0.3}
  friction_0.6: {perturb.ground_friction: 0.6}
  slew_250_friction_0.3: {perturb.max_speed_rad_s: 4.363, perturb.ground_friction: 0.3}
  slew_857_friction_0.3: {perturb.max_speed_rad_s: 14.96, perturb.ground_friction: 0.3}
  slew_250_friction_0.6: {perturb.max_speed_rad_s: 4.363, perturb.ground_friction: 0.6}
  slew_857_friction_0.6: {perturb.max_speed_rad_s: 14.96, perturb.ground_friction: 0.6}
