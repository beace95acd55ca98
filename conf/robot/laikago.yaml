# Unitree Laikago as shipped in pybullet_data: the paper's simulated robot (25.6 kg).
# z-up file with forward +x; loads upright with an identity orientation.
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

motor:
  force_nm: 100.0            # the URDF's effort limit for every joint
  # Actuator time constant, s (the engine's gain kp = sim.dt / time_constant_s). PyBullet's default kp 0.1 at
  # 1/240 s is tau = 0.0417 s: with it most trials of grid=omega roll over; this compliant servo walks. The
  # measured comparison is in docs/results/laikago.md.
  time_constant_s: 0.08333333333333333
  velocity_gain: 1.0         # PyBullet's default
  max_speed_rad_s: null
  latency_s: 0.0
  resolution_rad: 0.0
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
