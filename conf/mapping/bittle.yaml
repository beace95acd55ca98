# Joint mapping for the Bittle model, in the model's (= the firmware's) joint angles, rad:
# base at the firmware's `balance` posture (+30 deg, +30 deg); the knee lifts the foot by turning negative.
hip_base: 0.5235987755982988
hip_range: 0.2      # +-11 deg (+-13 deg on the coupled orbit)
knee_base: 0.5235987755982988
knee_range: 0.2     # the foot lifts by turning the knee up to 13 deg negative of balance
