# controller=cpg_feedback for a robot without foot sensors (the Bittle): heading and attitude from the IMU only.
# Gains: the README's recommendation for the Bittle (its comparison, "Closed-loop CPG").
name: cpg_feedback
contact_gain: 0.0        # no foot contact sensors on a Bittle
contact_window: 0.3
heading_gain: 6.0        # 1/rad. On the model before the measured servo and board (harness 3) 6-12 held the heading
                         # to 0.04-0.15 rad; on the measured model it halves the speed (README, "Closed-loop CPG")
heading_limit: 0.5
attitude_gain: 0.0       # rad/rad
imu_rate_hz: 50.0        # Hz: the control rate; the stock firmware's 5 Hz stream is slower (README)
imu_noise_rad: 0.002     # rad
