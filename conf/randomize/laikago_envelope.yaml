# @package perturb.randomize
# The Laikago's foot friction as a range (randomize=laikago_envelope): every trial draws the floor's friction
# uniformly in 0.6-1.0 (the toes' is 1.0), from the trial's seed; conf/robust/laikago_envelope.yaml says why.
ground_friction: [0.6, 1.0]
