# The Laikago's robustness suite (python -m analysis.robust, make robust): each condition is a set of overrides on
# the tested config, whose perturb group starts from conf/perturb/none.yaml; every condition runs `seeds` seeds, and
# a seed starts from the same state in every condition. Levels from published practice, scaled to the 25.6 kg,
# 0.58 m Laikago:
# - Tan et al. 2018, "Sim-to-Real: Learning Agile Locomotion For Quadruped Robots" (RSS), Table I (the Minitaur's
#   randomisation): mass 80-120 %, motor strength 80-120 %, latency 0-40 ms, contact friction 0.5-1.25.
# - PyBullet's Minitaur randomiser (pybullet_envs/minitaur/envs/env_randomizers/minitaur_env_randomizer.py): base and
#   leg masses +-20 %, leg friction 0.8-1.5.
# - legged_gym (Rudin et al. 2022, legged_gym/envs/base/legged_robot_config.py and utils/terrain.py): friction
#   0.5-1.25, pushes of up to 1 m/s horizontal velocity every 15 s, random terrain +-0.05 m on 0.2 m cells,
#   discrete obstacles, slopes.
# Here: friction 0.5 and 1.25 (the floor's; the toes' is 1.0); mass x0.8, x1.2 (every link) and a +50 % payload on
# the base; motor strength x0.8; latency 0-40 ms as whole 1/240 s steps (21 and 42 ms); sideways pushes of
# 0.5 and 1.0 m/s (12.8 and 25.6 N*s) and a 1.0 m/s push backwards, at 3 s (after the gait has settled);
# bumps +-0.05 m 0.3 m wide (legged_gym's cells scaled by the body, 0.58 / 0.4 m); boxes up to 0.04 m of side
# 0.15-0.3 m (a foot meets their edges); a 5 deg slope up and down.
robot: laikago
seeds: 10
conditions:
  nominal: {}
  friction_0.5: {perturb.ground_friction: 0.5}
  friction_1.25: {perturb.ground_friction: 1.25}
  mass_x0.8: {perturb.mass_scale: 0.8}
  mass_x1.2: {perturb.mass_scale: 1.2}
  payload_50pct: {perturb.added_mass_frac: 0.5}
  motor_x0.8: {perturb.motor_strength: 0.8}
  latency_21ms: {perturb.latency_s: 0.020833333333333332}
  latency_42ms: {perturb.latency_s: 0.041666666666666664}
  push_side_0.5: {perturb.push_dv: [0.0, 0.5, 0.0], perturb.push_at_s: 3.0}
  push_side_1.0: {perturb.push_dv: [0.0, 1.0, 0.0], perturb.push_at_s: 3.0}
  push_back_1.0: {perturb.push_dv: [-1.0, 0.0, 0.0], perturb.push_at_s: 3.0}
  bumps_0.05: {perturb.terrain: bumps, perturb.terrain_amplitude_m: 0.05, perturb.terrain_feature_m: 0.3}
  boxes_0.04: {perturb.terrain: boxes, perturb.terrain_amplitude_m: 0.04, perturb.terrain_feature_m: 0.3}
  slope_up_5: {perturb.slope_deg: 5.0}
  slope_down_5: {perturb.slope_deg: -5.0}
