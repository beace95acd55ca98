# The paper's grid with the mapping gains as two more axes (6 x 6 x 3 x 3 = 324 cells).
name: gains
axes:
  cpg:
    omega_stance: {start: 2.0, stop: 4.5, step: 0.5}
    omega_swing: {start: 2.0, stop: 4.5, step: 0.5}
  mapping:
    hip_range: [0.15, 0.25, 0.35]
    knee_range: [0.6, 1.0, 1.4]
