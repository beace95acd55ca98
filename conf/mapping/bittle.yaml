# Joint mapping for the Bittle model, in the model's (= the firmware's) joint angles, rad:
# base at the firmware's `balance` posture (+30 deg, +30 deg); the knee lifts the foot by turning negative.
hip_base: 0.5235987755982988
hip_range: 0.15     # rad: +-8.6 deg (+-9.8 deg on the coupled orbit)
knee_base: 0.5235987755982988
knee_range: 0.15    # rad: the knee turns up to 9.8 deg below balance to lift the foot
# Chosen from a scan of (hip_range, knee_range) on the model (README, Bittle): larger swings, or a knee lift
# smaller than the hip swing (the foot drags), made a quarter to most trials roll over.
