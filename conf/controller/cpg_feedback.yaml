# The paper's CPG closed through the robot's senses (sweep/controllers/feedback_cpg.py; README, "Closed-loop CPG"):
# foot contacts hold an oscillator at a transition until its event (Righetti & Ijspeert, ICRA 2008), the IMU's
# heading and attitude correct the mapping. Every gain at 0 is the open-loop CPG, bit for bit. The network is the
# `cpg`, `gait` and `mapping` groups, as for controller=cpg. Gains: the README's recommendation (its comparison).
name: cpg_feedback
contact_gain: 0.6        # 0..1: 1 holds a waiting leg (needs robot.foot_sensors: true); 1 with a wide window
                         # made the Laikago fall in most trials (README)
contact_window: 0.1      # share of sqrt(mu) in |y| at the end of a half-cycle where a leg may wait
heading_gain: 0.0        # 1/rad; on the Laikago's compliant servo heading correction made more trials fall (README)
heading_limit: 0.5       # at most +-50 % amplitude change
attitude_gain: 0.0       # rad of knee offset per rad of roll or pitch (off: see the README's comparison)
imu_rate_hz: 50.0        # Hz; the Bittle's stock firmware streams attitude at about 5 Hz, patched at ~250 Hz
imu_noise_rad: 0.002     # rad, standard deviation of roll/pitch/yaw noise
