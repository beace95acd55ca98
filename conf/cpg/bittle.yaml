# Table I's network with a faster clock for the 0.27 kg Bittle (robot=bittle selects it; cpg=table1 restores 6).
# Gait frequencies of similar bodies scale with sqrt(g / leg length): 0.4 m (Laikago) to 0.094 m (Bittle) is
# x2.1, i.e. omega_scale ~12. A scan of omega_scale 6, 9, 12 on the model (docs/results/bittle.md) kept most cells up at
# 9 and few at 6 (the paper's value, with which the model rolls over within a second in most cells).
alpha: 20.0
beta: 20.0
b: 100.0
gamma: 5.0
mu: 1.0
omega_stance: 3.0    # grid units: the best stable cell of grid=bittle on the measured model (docs/results/bittle.md)
omega_swing: 4.5
omega_scale: 6.0      # rad/s per grid unit: 9 on the stiff servo before issue 12; 6 on the measured one (docs/results/bittle.md)
ramp_s: 2.0          # s; amplitude ramp-in from zero: the replay's default (--ramp 2), so sim and robot start alike
normalize: false     # divide x, y by sqrt(mu) before the mapping (the paper's other suggestion); off
dt: 0.0033333333333333335   # s = 1/300: fixed integration step (see cpg/network.py for the measurement)
integrator: rk4      # rk4 | euler
init_scale: 0.1      # initial x_i, y_i drawn uniformly in [-init_scale, init_scale] from the trial's seed
