# @package _global_
# The Bittle's CPG gait played on the board as a skill, chosen to hold across the servo's plausible slew: the cell
# of `python -m sweep robot=bittle robot.delivery=skill grid=bittle seeds=1 robot.motor.max_speed_rad_s=<s>` at
# 250 and 857 deg/s (4.363, 14.96 rad/s) that was up and feasible at both, then the four best of those rerun with
# 3 seeds at 250, 350, 500 and 857 deg/s; rule: up and feasible on every seed at every slew, the best worst-case
# speed (1.51 BL/s at 250 deg/s, 1.59-1.65 above; docs/results/bittle.md, "Servo slew and the torque-speed line").
# Check it at each slew:
#   python -m sweep experiment=bittle_skill grid=none seeds=3 '+grid.axes.robot.motor.max_speed_rad_s=[4.363,6.109,8.73,14.96]'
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
  omega_swing: 4.5
mapping:
  hip_range: 0.3
  knee_range: 0.45
