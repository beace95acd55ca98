# @package perturb.randomize
# The Bittle's servo and floor as ranges (randomize=bittle_envelope): every trial draws its servo slew (the servo
# alone, 250-857 deg/s as rad/s) and its floor's friction (0.3-0.6) uniformly, from the trial's seed;
# conf/robust/bittle_envelope.yaml says where the ranges come from.
max_speed_rad_s: [4.363, 14.96]
ground_friction: [0.3, 0.6]
