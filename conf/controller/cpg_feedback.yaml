# The paper's CPG closed through the robot's senses (sweep/trial/controllers/feedback_cpg.py; docs/guide/controllers.md):
# foot contacts hold an oscillator at a transition until its event (Righetti & Ijspeert, ICRA 2008), the IMU's
# heading and attitude correct the mapping. Every gain at 0 is the open-loop CPG, bit for bit. The network is the
# `cpg`, `gait` and `mapping` groups, as for controller=cpg. The gains are the robot's own, chosen on it
# (docs/results/closed-loop.md): conf/controller/feedback/<robot>.yaml, picked by the robot group.
defaults:
  - feedback@_here_: ${robot}
  - _self_

name: cpg_feedback
