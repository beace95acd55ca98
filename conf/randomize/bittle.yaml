# @package perturb.randomize
# Domain randomisation of the Bittle (randomize=bittle): every trial draws each key uniformly from its range, from
# the trial's seed, on top of the perturb group. The ranges are the bittlejuice randomiser's where the model has the
# parameter (conf/robust/bittle.yaml says where they come from), all at once.
ground_friction: [0.05, 0.55]
added_mass_kg: [0.0, 0.04]
com_offset_m: [[-0.012, 0.012], [-0.012, 0.012], [0.0, 0.0]]
motor_strength: [0.85, 1.0]
latency_s: [0.0, 0.02]                            # on top of the model's 20 ms; whole physics steps
push_dv: [[-0.1, 0.1], [-0.1, 0.1], [-0.05, 0.05]]
push_at_s: [2.0, 6.0]
push_every_s: [4.0, 8.0]
slope_deg: [-4.0, 4.0]
terrain_amplitude_m: [0.0, 0.008]                 # bumps about a body length wide
terrain_feature_m: [0.1, 0.1]
