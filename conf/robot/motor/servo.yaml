# The Bittle's servo model: the engine's position servo with the P1S/P1L's measured lag, slew, dead time.
# The servo (P1S / P1L) behind the actuator seam: whole degrees, dead time, first-order lag, slew and torque
# limits. Defaults from measurements on a Bittle X (bittlejuice: measurements/reference, CAVEATS.md, the
# constants of sim/mj_vec_env.py); each with the range it could plausibly take. Servo ALONE: the firmware's
# ramp is robot.board (conf/robot/bittle.yaml), so it is not counted twice (docs/results/bittle.md: "The servo and the board").
# N*m torque limit: P1S stall torque 3 kg*cm = 0.29 N*m (spec); bittlejuice's model 0.18 (x 0.85-1.0).
# Range 0.15-0.29. 0.25: below stall, as a servo at the battery's sagging voltage.
force_nm: 0.25
# s, first-order lag: 0.033 identified from the IMU with the servo driven at 50 Hz (bittlejuice); their
# simulation randomises 0.020-0.090; a single step through the stock firmware's ramp gave 0.084 (ramp included).
time_constant_s: 0.033
velocity_gain: 1.0
# rad/s servo speed limit, servo alone: 8.73 = 500 deg/s. Range 2.4-15: the stock-firmware slew 110-166 deg/s
# (median 137, bittlejuice) bounds servo + firmware ramp, so the servo alone is faster; the P1S datasheet's
# no-load 0.07 s/60 deg = 857 deg/s (15 rad/s) is the top. 500: a loaded servo, and the slowest that keeps a
# 30 deg step on patched firmware near the measured 33 ms lag (python -m sweep.step_response step --board immediate).
max_speed_rad_s: 8.73
# s, dead time command -> joint motion: 22 ms measured on patched firmware (bittlejuice; their link round
# trip 15-20 ms): 20 ms here plus the frame's 1.6 ms on the wire (the board model). Range 0.015-0.030.
latency_s: 0.02
resolution_rad: 0.017453292519943295   # whole degrees: the serial protocol and the firmware carry integers
name: servo
law: position
# The engine's servo force limited every physics step to robot.envelope's torque-speed line at each joint's speed
# (the P1S: 0.29 N*m at stall falling to 0 at 857 deg/s). On: the engine's servo otherwise delivers its full
# force_nm at any speed, which the P1S cannot (docs/results/bittle.md, "Servo slew and the torque-speed line").
envelope_clip: true
pd: null
