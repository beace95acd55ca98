# The paper's grid with the mapping gains as two more axes (6 x 6 x 3 x 3 = 324 cells).
name: gains
axes:
  cpg:
    omega_stance: "2.0:4.5:0.5"   # start:stop:step, stop included
    omega_swing: "2.0:4.5:0.5"   # start:stop:step, stop included
  mapping:
    hip_range: [0.15, 0.25, 0.35]
    knee_range: [0.6, 1.0, 1.4]
