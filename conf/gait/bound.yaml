# Bound ("bounce" in Figure 3(c)): front legs in phase, hind legs in phase, front and hind half a cycle apart.
# Rows and columns in leg order LF, RF, LH, RH; k_ij is the influence of oscillator j on oscillator i.
name: bound
coupling:
  - [ 0,  1, -1, -1]
  - [ 1,  0, -1, -1]
  - [-1, -1,  0,  1]
  - [-1, -1,  1,  0]
