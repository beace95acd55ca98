# Joint mapping of Table I, equations (4)-(5), in rad:
#   hip  = hip_base  + hip_range  * x
#   knee = knee_base - knee_range * max(0, y)
hip_base: 0.3
hip_range: 0.25
knee_base: -0.8
knee_range: 1.0
