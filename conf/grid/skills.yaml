# Petoi's gaits on the Bittle model (issue 12; docs/results/bittle.md): with controller=skill, each skill at the default
# frame rate (conf/controller/skill.yaml: 20 Hz) and at -30 % and +30 % of it. 9 cells.
name: skills
axes:
  controller:
    skill: [wkF, trF, crF]
    frame_rate_hz: [14.0, 20.0, 26.0]
