# @package _global_
# The Bittle's fastest stable CPG gait played on the board as a skill (issue 20): the fastest cell of
# `python -m sweep robot=bittle grid=bittle robot.delivery=skill seeds=3` that kept the stability limits on both
# boards (BiBoard 1.87 BL/s, NyBoard 1.51 over 5 seeds; docs/results/bittle.md, "Stream or skill"). Run it, or
# replay its best.yaml as a skill:
#   python -m sweep experiment=bittle_skill grid=none seeds=5 [robot.board.name=nyboard]
#   python -m bittle replay <run>/best.yaml --port /dev/ttyUSB0   (a config swept as a skill replays as one)
# A 5 Hz stride, at the edge of what the model's servo follows: check it on a robot with a hand near it.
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
