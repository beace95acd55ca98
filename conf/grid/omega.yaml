# The paper's grid (Figure 6): omega_stance x omega_swing, 2.0 to 4.5 in steps of 0.5 (36 cells),
# everything else at Table I's values.
name: omega
axes:
  cpg:
    omega_stance: "2.0:4.5:0.5"   # start:stop:step, stop included
    omega_swing: "2.0:4.5:0.5"   # start:stop:step, stop included
