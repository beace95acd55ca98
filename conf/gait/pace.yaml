# Pace, Figure 3(b): lateral pairs (LF+LH, RF+RH) in phase, left and right half a cycle apart.
# Rows and columns in leg order LF, RF, LH, RH; k_ij is the influence of oscillator j on oscillator i.
name: pace
coupling:
  - [ 0, -1,  1, -1]
  - [-1,  0, -1,  1]
  - [ 1, -1,  0, -1]
  - [-1,  1, -1,  0]
