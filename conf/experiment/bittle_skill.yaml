# @package _global_
# The Bittle's CPG gait played on the board as a skill, chosen to hold across the servo's plausible slew and the
# floor's plausible friction: the four best cells of `python -m sweep robot=bittle robot.delivery=skill grid=bittle
# seeds=1 robot.motor.max_speed_rad_s=<s>` at 250 and 857 deg/s, each rerun at slews 250, 350, 500 and 857 deg/s
# (4.363, 6.109, 8.73, 14.96 rad/s) x friction 0.3, 0.45 and 0.6; rule: up and feasible on every seed at every
# slew and friction, then the best worst-case speed (docs/results/bittle.md, "Servo slew and the torque-speed line").
# Check it at each slew:
#   python -m sweep experiment=bittle_skill grid=none seeds=3 '+grid.axes.robot.motor.max_speed_rad_s=[4.363,6.109,8.73,14.96]'
# and over friction: add '+grid.axes.perturb.ground_friction=[0.3,0.45,0.6]', or sim.ground_friction=0.3 (0.6).
# Replay its best.yaml as a skill:
#   python -m bittle replay <run>/best.yaml --port /dev/ttyUSB0   (a config swept as a skill replays as one)
# A 5 Hz stance clock, at the edge of what the model's servo follows: check it on a robot with a hand near it.
defaults:
  - override /controller: cpg
  - override /gait: trot
  - override /robot: bittle
robot:
  delivery: skill
cpg:
  omega_stance: 5.0
  omega_swing: 6.0
mapping:
  hip_range: 0.3
  knee_range: 0.15
