# Trot, Figure 3(a): diagonal pairs (LF+RH, RF+LH) in phase, the pairs half a cycle apart.
# Rows and columns in leg order LF, RF, LH, RH; k_ij is the influence of oscillator j on oscillator i.
name: trot
coupling:
  - [ 0, -1, -1,  1]
  - [-1,  0,  1, -1]
  - [-1,  1,  0, -1]
  - [ 1, -1, -1,  0]
