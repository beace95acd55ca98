# Joint mapping for the Bittle model, in the model's (= the firmware's) joint angles, rad:
# base at the firmware's `balance` posture (+30 deg, +30 deg); the knee lifts the foot by turning negative.
hip_base: 0.5235987755982988
hip_range: 0.3      # rad: +-17 deg
knee_base: 0.5235987755982988
knee_range: 0.15    # rad: the knee turns up to 9 deg below balance to lift the foot
# The best stable cell of grid=bittle on the measured model (issue 12; docs/results/bittle.md: 0.715 BL/s over 5
# seeds); swings of 0.5 rad or knee lifts of 0.9 rad, Petoi-sized, roll the open-loop CPG over.
