# Unitree Laikago as shipped in pybullet_data: the paper's simulated robot (25.6 kg).
# z-up file with forward +x; loads upright with an identity orientation.
# The motor model is its own group: robot/motor=urdf (the paper's, default) | unitree (conf/robot/motor/).
defaults:
  - motor: urdf

name: laikago
urdf: laikago/laikago_toes_zup.urdf
urdf_root: pybullet_data

# The paper's legs -> the URDF's: LF = FL, RF = FR, LH = RL, RH = RR. In URDF space +hip swings the toe
# backward and up and -knee flexes the leg on all four legs, so the paper's mapping applies unchanged
# (sign +1, offset 0): hip = 0.3 + 0.25 x, knee = -0.8 - max(0, y) are URDF angles, as the paper writes them.
legs:
  LF: {hip: FL_upper_leg_2_hip_motor_joint, knee: FL_lower_leg_2_upper_leg_joint, foot_links: [toeFL, FL_lower_leg],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  RF: {hip: FR_upper_leg_2_hip_motor_joint, knee: FR_lower_leg_2_upper_leg_joint, foot_links: [toeFR, FR_lower_leg],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  LH: {hip: RL_upper_leg_2_hip_motor_joint, knee: RL_lower_leg_2_upper_leg_joint, foot_links: [toeRL, RL_lower_leg],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}
  RH: {hip: RR_upper_leg_2_hip_motor_joint, knee: RR_lower_leg_2_upper_leg_joint, foot_links: [toeRR, RR_lower_leg],
      hip_sign: 1, hip_offset: 0.0, knee_sign: 1, knee_offset: 0.0}

# The paper drives 8 joints; abduction is held at 0 under position control (never left free).
fixed_joints:
  FL_hip_motor_2_chassis_joint: 0.0
  FR_hip_motor_2_chassis_joint: 0.0
  RL_hip_motor_2_chassis_joint: 0.0
  RR_hip_motor_2_chassis_joint: 0.0

# Spawn and settle in Table I's rest pose (the CPG at x = y = 0), so that the CPG starts without a jump.
standing_pose: {hip: 0.3, knee: -0.8}
spawn_height_m: 0.46
nominal_height_m: 0.445      # H: base height after settling in standing_pose (measured, tests/test_trial.py)

body_length:
  link: chassis
  axis: x
  definition: chassis collision box length along x (measured from the model, ~0.58 m)

body_links: [chassis]        # the chassis touching the ground is a fall

board: null                  # no firmware between the commands and the motors

self_collision: false        # the paper's model; self-collision costs 1.5-2x stepping time
foot_friction: null          # the URDF's (toes: lateral 1.0, spinning 0.1, stiffness 3e4 N/m, damping 1e3)
foot_spinning_friction: null
foot_stiffness: null
foot_damping: null
foot_sensors: true           # the paper's simulated robot: contacts read from the simulation (Unitree's legged
                             # robots carry foot force sensors; a closed-loop study on hardware must check its own)
firmware: null
delivery: null               # no board: the targets go to the motors each control step (robot.delivery)

motors: [urdf, unitree]      # the motor models this robot defines (robot/motor=<name>)

# The real Laikago's joints, the yardstick of every row whatever motor model ran (sweep/trial/motor.py).
# Source: Unitree's description, unitreerobotics/unitree_ros robots/laikago_description/xacro/const.xacro (torque,
# velocity and angle limits) and leg.xacro (axes: abduction about +x, thigh and calf about +y; right legs' abduction
# range mirrored). Unitree's zero is the leg straight down; pybullet_data's zero is not. Mapping to this URDF's
# angles, from its link geometry (tests/test_motor.py measures it): hip = Unitree thigh - 0.5989 rad (at hip 0 the
# thigh is pitched 0.5989 rad, toe backward); knee = Unitree calf + 0.5112 rad (at knee 0 the shank is flexed
# -0.5112 rad from the thigh's line); the signs agree (+hip and +thigh swing the toe backward, -knee and -calf
# bring it forward); abduction: +URDF is outward on every leg, as Unitree's left legs (-50..60 deg, outward 60).
# No torque-speed curve is published: a straight line from the peak torque at standstill to 0 at the velocity
# limit (corner_speed_rad_s 0), the conservative reading of the two figures.
envelope:
  source: unitree_ros robots/laikago_description/xacro/const.xacro and leg.xacro (Unitree)
  abduction:                 # const.xacro "hip": 18.954 N*m, 27 rad/s, -50..60 deg
    peak_torque_nm: 18.954
    no_load_speed_rad_s: 27.0
    corner_speed_rad_s: 0.0
    range_rad: [-0.8726646259971648, 1.0471975511965976]
  hip:                       # const.xacro "thigh": 40 N*m, 12.794 rad/s, -30..225 deg (less 0.5989 rad)
    peak_torque_nm: 40.0
    no_load_speed_rad_s: 12.794
    corner_speed_rad_s: 0.0
    range_rad: [-1.1224987755982989, 3.328039767833797]
  knee:                      # const.xacro "calf": 40 N*m, 12.794 rad/s, -159..-35 deg (plus 0.5112 rad)
    peak_torque_nm: 40.0
    no_load_speed_rad_s: 12.794
    corner_speed_rad_s: 0.0
    range_rad: [-2.2638789333733486, -0.09966518598114831]

# A trial is feasible if none of these shares of its run's samples is exceeded (null: not checked);
# infeasible_cause names the one whose allowance ran out first.
feasibility:
  envelope_exceeded_max: 0.005   # joint samples above the torque-speed line or past the no-load speed
  range_exceeded_max: 0.005      # joint samples outside the joint range
  friction_cone_max: null        # stance contact samples at the friction limit: reported, not a limit
  flight_max: null               # time with no foot down: reported, not a limit
