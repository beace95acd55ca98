# Physics and fall rules for the 0.27 kg Bittle: a small robot needs a smaller step (README: dt study).
dt: 0.001                  # s
control_every: 20          # 50 Hz control: the serial replay's default rate
gravity: 9.81
ground_friction: 1.0
solver_iterations: 50
fall:
  h_min_frac: 0.6
  roll_max_rad: 0.55
  pitch_max_rad: 0.55
  body_contact: true
