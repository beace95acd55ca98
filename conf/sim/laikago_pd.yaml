# Physics and fall rules for the Laikago on an explicit PD motor model (robot/motor=unitree picks this file): the
# paper's (conf/sim/laikago.yaml) at a quarter of its step, the same 60 Hz control. The PD's stability bound for
# the gains and the joints' inertia is checked before the first trial; docs/results/laikago-motors.md: the choice.
dt: 0.0010416666666666667  # s = 1/960
control_every: 16          # physics steps per control step: 60 Hz control
gravity: 9.81              # m/s^2
ground_friction: 1.0       # lateral friction of the plane
solver_iterations: 50      # PyBullet's default
fall:
  h_min_frac: 0.6          # fall if the base is below 0.6 H (peers use about 0.58 of standing height)
  roll_max_rad: 0.55       # the paper's gamma_max: 31.5 deg, the usual body-up < 0.85 rule
  pitch_max_rad: 0.55
  body_contact: true       # fall if a body link (robot.body_links) touches the ground
