# The Bittle study on the measured model (issue 12; docs/results/bittle.md): Petoi-sized amplitudes (trF swings the
# shoulders over ~57 deg and lifts the knees up to ~50 deg: hip_range up to 0.5 rad, knee_range up to 0.9) and
# clock rates the slower servo and the BiBoard's ramp can follow (cpg.omega_scale 6: 1.5-3 Hz). 81 cells.
name: bittle
axes:
  cpg:
    omega_stance: [3.0, 4.0, 5.0]
    omega_swing: [3.0, 4.5, 6.0]
  mapping:
    hip_range: [0.15, 0.3, 0.5]
    knee_range: [0.15, 0.45, 0.9]
