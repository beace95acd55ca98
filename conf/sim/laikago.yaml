# Physics and fall rules for the Laikago.
dt: 0.004166666666666667   # s = 1/240, PyBullet's default step
control_every: 4           # physics steps per control step: 60 Hz control
gravity: 9.81              # m/s^2
ground_friction: 1.0       # lateral friction of the plane
solver_iterations: 50      # PyBullet's default
fall:
  h_min_frac: 0.6          # fall if the base is below 0.6 H (peers use about 0.58 of standing height)
  roll_max_rad: 0.55       # the paper's gamma_max: 31.5 deg, the usual body-up < 0.85 rule
  pitch_max_rad: 0.55
  body_contact: true       # fall if a body link (robot.body_links) touches the ground
