# Physics and fall rules for the 0.27 kg Bittle: a small robot needs a smaller step (docs/results/bittle.md, step size).
dt: 0.001                  # s
control_every: 20          # 50 Hz control: the serial replay's default rate
gravity: 9.81
# The floor, as its friction with the feet (PyBullet multiplies the plane's by the feet's robot.foot_friction, 1.0):
# fabric mat 0.44, smooth plastic 0.16 (bittlejuice, a Bittle's feet measured on each; 0.142-0.182 for plastic);
# 1.0 was a guess. Fabric by default: the grippier measured floor, where a gait that walks is worth replaying;
# sim.ground_friction=0.16 is the slippery one (docs/results/bittle.md: Petoi's skills walk on both).
ground_friction: 0.44
solver_iterations: 50
fall:
  h_min_frac: 0.35     # x H = 30 mm: just above the belly touching (body box half-height 22.5 mm); Petoi's crawl crF
                       # carries the shoulders ~35 mm up by design (0.6, 52 mm, called every crawl a fall)
  roll_max_rad: 0.55
  pitch_max_rad: 0.55
  body_contact: true
