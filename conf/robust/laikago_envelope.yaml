# The Laikago's foot friction as a range (python -m analysis.robust <run> --suite conf/robust/laikago_envelope.yaml):
# 0.6-1.0, the floor's coefficient with the toes' 1.0 (PyBullet multiplies them): 1.0 is the paper's floor, 0.6
# the low end of rubber feet on a lab floor (legged_gym randomises 0.5-1.25, conf/robust/laikago.yaml). A shipped
# Laikago gait on Unitree's envelope must hold (up, feasible) across it.
robot: laikago
seeds: 5
conditions:
  nominal: {}
  friction_0.6: {perturb.ground_friction: 0.6}
  friction_0.7: {perturb.ground_friction: 0.7}
  friction_0.8: {perturb.ground_friction: 0.8}
  friction_0.9: {perturb.ground_friction: 0.9}
  friction_1.0: {perturb.ground_friction: 1.0}
