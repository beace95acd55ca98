# Petoi Bittle: the paper's physical robot, modelled for this project (sweep/trial/robots/bittle/bittle.urdf).
# Sources: Petoi's dimension drawing and OpenCat firmware (see the URDF's header for every number).
# Joint convention: the model's joint angles ARE the OpenCat firmware's angles for joints 8-15, in rad:
#   zero = thigh straight down and shank pointing forward (horizontal); +shoulder swings the foot backward;
#   +knee turns the shank the same way, towards pointing down. balance = +30 deg on all eight joints.
# So replay converts by units alone (rad -> whole degrees); the firmware mirrors the right side itself.
defaults:
  - override /sim@_global_.sim: bittle
  - override /mapping@_global_.mapping: bittle
  - override /cpg@_global_.cpg: bittle

name: bittle
urdf: bittle/bittle.urdf
urdf_root: project

legs:
  LF: {hip: LF_shoulder, knee: LF_knee, foot_links: [LF_foot, LF_shank],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  RF: {hip: RF_shoulder, knee: RF_knee, foot_links: [RF_foot, RF_shank],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  LH: {hip: LH_shoulder, knee: LH_knee, foot_links: [LH_foot, LH_shank],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  RH: {hip: RH_shoulder, knee: RH_knee, foot_links: [RH_foot, RH_shank],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
fixed_joints: {}

standing_pose: {hip: 0.5235987755982988, knee: 0.5235987755982988}   # firmware `balance`: +30 deg, +30 deg
spawn_height_m: 0.095
nominal_height_m: 0.087      # H: body (shoulder-axis) height standing in `balance`; the real robot: about 0.090

body_length:
  link: body
  axis: x
  definition: Bittle body box length along x (overall body length, 0.20 m)

body_links: [body]

# The servo (P1S / P1L) behind the actuator seam: whole degrees, dead time, first-order lag, slew and torque
# limits. Defaults from measurements on a Bittle X (bittlejuice: measurements/reference, CAVEATS.md, the
# constants of sim/mj_vec_env.py); each with the range it could plausibly take. Servo ALONE: the firmware's
# ramp is the `board` below, so it is not counted twice (docs/results/bittle.md: "The servo and the board").
motor:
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

# The firmware board. A streamed gait (robot.delivery=stream): each command is an L frame, eased in passes of 2 deg,
# one frame in flight (sweep/trial/firmware.py). biboard: the Bittle X that bittlejuice measured; 8 ms a pass from
# the source (OpenCatEsp32 src/motion.h). nyboard: pass time not in the source (sweep.trial.firmware.NYBOARD_PASS_S,
# an estimate; set pass_s). immediate: patched firmware, frames written at once.
# A skill played on the board (robot.delivery=skill, and controller=skill): no easing inside the gait; BiBoard one
# frame a loop, then delay(3 + runDelay) ms; NyBoard one joint a loop pass, 12 passes a frame (sweep/trial/onboard.py).
board:
  name: biboard
  pass_s: null               # s per pass of an L move; null = the board's figure in sweep/trial/firmware.py
  loop_ms: null              # BiBoard, ms of the loop per gait frame besides the delay; null = 1 (range 0-5)
  skill_pass_ms: null        # NyBoard, ms of one loop pass while a gait plays; null = 2.5 (range 1-6)
  run_delay_ms: 8.0          # BiBoard runDelay (OpenCatEsp32 src/OpenCat.h delayMid); `.`/`,` move it in 0..20
  balance: false             # the firmware's gyro balance (adjust()) while a skill plays; see docs/results/bittle.md
  # s of motor.latency_s (20 ms) that is the host's USB link one way, which a skill the board plays skips: the
  # BiBoard's echo round trip, 15-20 ms for a small move (bittlejuice), less its one-pass move (8 ms) and the wire
  # (2 ms), halved: 2.5-5 ms. The rest, 16 ms, is the servo's own (PWM period, dead band) and applies to a skill.
  link_latency_s: 0.004

# How the gait reaches the board: stream (L frames from the host) | skill (a table the board plays, uploaded with K);
# null = the controller's own way: controller=skill plays on the board, the CPGs are streamed.
delivery: null

self_collision: false
foot_friction: 1.0           # x the floor's sim.ground_friction (conf/sim/bittle.yaml) = the contact's friction
# Torsional friction of a foot, m: about the friction coefficient times the radius of the contact patch
# (~3-5 mm on a rubber foot). With 0 (PyBullet's default for a URDF link) the point feet twist freely; 0.005
# doubled the cells that stayed up in a scan of 0, 0.002, 0.005 (docs/results/bittle.md).
foot_spinning_friction: 0.005
foot_stiffness: null         # rigid contacts: the legs' springs are not modelled
foot_damping: null
foot_sensors: false          # the Bittle has no foot contact sensors (Petoi): only its IMU closes a loop
firmware:
  source: >-
    OpenCat firmware (PetoiCamp/OpenCat, OpenCatEsp32): shoulders 8 LF, 9 RF, 10 RB, 11 LB; knees 12 LF,
    13 RF, 14 RB, 15 LB. Whole degrees from the calibrated zero (thigh down, shank forward); a positive shoulder
    swings the foot backward; the right side is mirrored by the firmware. Reference postures: balance +30 on 8-15;
    rest 75 (shoulders), -55 (knees). Firmware clamps: 8-9 -200..80, 10-11 -80..200, knees -80..200.
  legs:
    LF: {hip_index: 8, knee_index: 12}
    RF: {hip_index: 9, knee_index: 13}
    RH: {hip_index: 10, knee_index: 14}
    LH: {hip_index: 11, knee_index: 15}
  hip_sign: 1.0
  knee_sign: 1.0
  hip_offset_deg: 0.0
  knee_offset_deg: 0.0
  # Safe limits for streamed angles, far inside the firmware's: Petoi's stock gaits use about -47..110 deg
  # at the shoulders and -52..54 at the knees; the front shoulders' firmware maximum is 80.
  hip_limits_deg: [-40.0, 70.0]
  knee_limits_deg: [-45.0, 85.0]
  balance_deg: 30.0          # the `balance` posture: +30 deg on joints 8-15 (OpenCat InstinctBittle.h, "balance")
