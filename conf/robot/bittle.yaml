# Petoi Bittle: the paper's physical robot, modelled for this project (sweep/trial/robots/bittle/bittle.urdf).
# Sources: Petoi's dimension drawing and OpenCat firmware (see the URDF's header for every number).
# Joint convention: the model's joint angles ARE the OpenCat firmware's angles for joints 8-15, in rad:
#   zero = thigh straight down and shank pointing forward (horizontal); +shoulder swings the foot backward;
#   +knee turns the shank the same way, towards pointing down. balance = +30 deg on all eight joints.
# So replay converts by units alone (rad -> whole degrees); the firmware mirrors the right side itself.
defaults:
  - motor: servo             # robot/motor=servo (conf/robot/motor/servo.yaml), the only model it defines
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

# The firmware board. A streamed gait (robot.delivery=stream): each command is an L frame, eased in passes of 2 deg,
# one frame in flight (opencat/motion.py). biboard: the Bittle X that bittlejuice measured; 8 ms a pass from
# the source (OpenCatEsp32 src/motion.h). nyboard: pass time not in the source (opencat.motion.NYBOARD_PASS_S,
# an estimate; set pass_s). immediate: patched firmware, frames written at once.
# A skill played on the board (robot.delivery=skill, and controller=skill): no easing inside the gait; BiBoard one
# frame a loop, then delay(3 + runDelay) ms; NyBoard one joint a loop pass, 12 passes a frame (opencat/gait.py).
board:
  name: biboard
  pass_s: null               # s per pass of an L move; null = the board's figure in opencat/motion.py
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

motors: [servo]              # the motor models this robot defines (robot/motor=<name>)

# The P1S servo's joints (both groups alike), the yardstick of every row. Torque: P1S stall torque 3 kg*cm =
# 0.29 N*m at its rated voltage (Petoi's spec, a second-hand copy). Speed: the P1S datasheet's no-load 0.07 s per
# 60 deg = 14.96 rad/s. No curve is published: a straight line between them. Range: the servo's travel, about
# 270 deg of 500-2500 us pulses, centred on the calibrated zero (+-135 deg).
envelope:
  source: Petoi P1S servo specification (stall torque, no-load speed, travel)
  abduction: null            # no abduction joints
  hip:
    peak_torque_nm: 0.29
    no_load_speed_rad_s: 14.96
    corner_speed_rad_s: 0.0
    range_rad: [-2.356194490192345, 2.356194490192345]
  knee:
    peak_torque_nm: 0.29
    no_load_speed_rad_s: 14.96
    corner_speed_rad_s: 0.0
    range_rad: [-2.356194490192345, 2.356194490192345]

feasibility:
  envelope_exceeded_max: 0.005   # joint samples above the torque-speed line or past the no-load speed
  range_exceeded_max: 0.005      # joint samples outside the joint range
  friction_cone_max: null        # stance contact samples at the friction limit: reported, not a limit
  flight_max: null               # time with no foot down: reported, not a limit
