# Walk, Figure 3(d), as printed in the paper. It is not symmetric (k_31 = -1 but k_13 = +1, k_41 = +1 but
# k_14 = -1): what it really produces is measured in the phase table of docs/results/cpg-rhythm.md, not assumed from the name.
# Rows and columns in leg order LF, RF, LH, RH; k_ij is the influence of oscillator j on oscillator i.
name: walk
coupling:
  - [ 0, -1,  1, -1]
  - [-1,  0, -1,  1]
  - [-1,  1,  0, -1]
  - [ 1, -1, -1,  0]
