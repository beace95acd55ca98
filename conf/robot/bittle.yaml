# Petoi Bittle: the paper's physical robot, modelled for this project (sweep/robots/bittle/bittle.urdf).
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

motor:
  force_nm: 0.2              # N*m servo torque limit. NOT an official figure: published models assume 0.18-0.29
  time_constant_s: 0.0033333333333333335   # s (kp 0.3 at 1 ms): stiff, the speed limit below dominates big moves
  velocity_gain: 1.0
  max_speed_rad_s: 14.96     # P1S/P1L no-load speed about 0.07 s per 60 deg = 857 deg/s
  latency_s: 0.02            # command to motion: one 50 Hz serial tick
  resolution_rad: 0.017453292519943295   # whole degrees: the serial protocol carries integers

self_collision: false
foot_friction: 1.0           # rubber feet (the paper's custom rubber shoes)
# Torsional friction of a foot, m: about the friction coefficient times the radius of the contact patch
# (~3-5 mm on a rubber foot). With 0 (PyBullet's default for a URDF link) the point feet twist freely; 0.005
# doubled the cells that stayed up in a scan of 0, 0.002, 0.005 (README, Bittle).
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
