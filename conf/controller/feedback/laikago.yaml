# The Laikago's gains for controller=cpg_feedback and cpg_imu (conf/controller/cpg_feedback.yaml picks this file
# by robot): chosen in docs/results/closed-loop.md.
contact_gain: 0.0        # 0..1 (needs robot.foot_sensors: true). Off as shipped: on the Laikago 0.6 raises the fast
                         # trot's duty factor only 0.23 -> 0.25 and costs 7 % of its speed with the roll-rate term;
                         # 1 with a wide window caps the speed (docs/results/closed-loop.md)
contact_window: 0.1      # share of sqrt(mu) in |y| at the end of a half-cycle where a leg may wait
heading_via: knee_offset # knee_offset (rad of knee offset per rad) | hip_amplitude (relative amplitude per rad)
heading_gain: 0.0        # off on the Laikago: see docs/results/closed-loop.md
heading_limit: 0.1       # the largest correction: rad of knee offset, or share of the hip amplitude
attitude_gain: 0.0       # rad of knee offset per rad of roll or pitch (> 0 straightens the low side, < 0 bends it);
                         # off: neither sign raised the Laikago's push survival over 40 seeds (docs/results/closed-loop.md)
roll_rate_gain: 0.15     # s: rad of knee offset per rad/s of roll rate (> 0 extends the legs of the side going down):
                         # the Laikago's fast trot survives the suite's pushes in 53 of 60 trials (open loop 42) at
                         # 99 % of its speed (docs/results/closed-loop.md)
pitch_rate_gain: 0.0     # s; 0.15 with the roll term lost side-push survival (8 of 20)
attitude_limit: 0.2      # rad: the largest attitude correction of a knee (angle and rate terms together)
imu_rate_hz: 50.0        # Hz; the Bittle's stock firmware streams attitude at about 5 Hz, patched at ~250 Hz
imu_noise_rad: 0.002     # rad, standard deviation of roll/pitch/yaw noise
