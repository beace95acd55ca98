# controller=cpg_feedback from the IMU only: heading and attitude, no foot contact (a robot without foot sensors,
# such as the Bittle). The gains are the robot's own (conf/controller/feedback/<robot>.yaml), contact off.
defaults:
  - feedback@_here_: ${robot}
  - _self_

name: cpg_feedback
contact_gain: 0.0        # no foot contact
