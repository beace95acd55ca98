# @package perturb.randomize
# Domain randomisation of the Laikago (randomize=laikago): every trial draws each key uniformly from its range, from
# the trial's seed, on top of the perturb group. The ranges span the levels of its robustness suite
# (conf/robust/laikago.yaml says where they come from), all at once.
ground_friction: [0.5, 1.25]
mass_scale: [0.8, 1.2]
added_mass_frac: [0.0, 0.5]
motor_strength: [0.8, 1.0]
latency_s: [0.0, 0.042]                           # rounded to whole physics steps
push_dv: [[-1.0, 1.0], [-1.0, 1.0], [0.0, 0.0]]   # m/s forward, left, up
push_at_s: [2.0, 8.0]
slope_deg: [-5.0, 5.0]
terrain_amplitude_m: [0.0, 0.05]                  # bumps, 0.3 m wide
terrain_feature_m: [0.3, 0.3]
