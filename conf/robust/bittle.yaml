# The Bittle's robustness suite (python -m analysis.robust, make robust): each condition is a set of overrides on the
# tested config, whose perturb group starts from conf/perturb/none.yaml; every condition runs `seeds` seeds, and a
# seed starts from the same state in every condition. Levels from the randomiser of a published Bittle sim-to-real
# project, bittlejuice (mike-grayhat/bittlejuice, sim/mj_vec_env.py and measurements/; shared/notes/robots.md):
# foot friction 0.05-0.55 (bare plastic on smooth plastic measured 0.156, on a fabric mat 0.44); pushes of
# +-0.10 m/s horizontal (+-0.05 vertical) every 4-8 s; heightfields with a correlation length near the body length;
# slopes up to 10 deg (here <= 4); base mass +0-40 g; centre of mass +-12 mm (battery placement, 9.6 mm measured);
# dead time: command to joint motion 22 ms patched, more on stock firmware (here 20-40 ms in all: the model's own
# 20 ms plus 0 or 20 ms). The floor's friction is the coefficient itself: the model's feet have 1.0.
robot: bittle
seeds: 10
conditions:
  nominal: {}
  friction_0.05: {perturb.ground_friction: 0.05}
  friction_0.156: {perturb.ground_friction: 0.156}
  friction_0.55: {perturb.ground_friction: 0.55}
  push_side_0.1: {perturb.push_dv: [0.0, 0.1, 0.0], perturb.push_at_s: 3.0, perturb.push_every_s: 4.0}
  push_fwd_0.1: {perturb.push_dv: [0.1, 0.0, 0.05], perturb.push_at_s: 3.0, perturb.push_every_s: 4.0}
  push_back_0.1: {perturb.push_dv: [-0.1, 0.0, 0.0], perturb.push_at_s: 3.0, perturb.push_every_s: 4.0}
  bumps_8mm: {perturb.terrain: bumps, perturb.terrain_amplitude_m: 0.008, perturb.terrain_feature_m: 0.1}
  slope_up_4: {perturb.slope_deg: 4.0}
  slope_down_4: {perturb.slope_deg: -4.0}
  payload_40g: {perturb.added_mass_kg: 0.04}
  com_fwd_12mm: {perturb.com_offset_m: [0.012, 0.0, 0.0]}
  com_back_12mm: {perturb.com_offset_m: [-0.012, 0.0, 0.0]}
  com_side_12mm: {perturb.com_offset_m: [0.0, 0.012, 0.0]}
  latency_40ms: {perturb.latency_s: 0.02}
