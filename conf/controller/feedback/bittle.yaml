# The Bittle's gains for controller=cpg_feedback and cpg_imu (conf/controller/cpg_feedback.yaml picks this file
# by robot): a robot without foot sensors, heading and attitude from the IMU; chosen in
# docs/results/closed-loop.md.
contact_gain: 0.0        # no foot contact sensors on a Bittle
contact_window: 0.3
heading_via: knee_offset # the left knees lengthen and the right shorten the legs as the robot turns left
heading_gain: 1.0        # rad of knee offset per rad of heading: |heading change| <= 0.09 rad in 10 s over 10 seeds
                         # on the measured Bittle at full speed; 1.5 and more let it oscillate (docs/results/closed-loop.md)
heading_limit: 0.1       # rad: at most 6 deg of knee offset (0.1 rad turns the model ~0.9 rad in 10 s)
attitude_gain: 0.0       # rad/rad
roll_rate_gain: 0.0      # s (see controller=cpg_feedback); the Bittle model survives the suite's pushes without it
pitch_rate_gain: 0.0     # s
attitude_limit: 0.2      # rad
imu_rate_hz: 50.0        # Hz: the control rate; the stock firmware's 5 Hz stream is slower (docs/results/closed-loop.md)
imu_noise_rad: 0.002     # rad
