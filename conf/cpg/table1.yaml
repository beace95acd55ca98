# The oscillator network of Table I. omega_stance and omega_swing are the paper's grid values; the
# frequencies in equation (3) are omega_* * omega_scale rad/s (Table I's eff_req = 6).
alpha: 20.0
beta: 20.0
b: 100.0
gamma: 5.0
mu: 1.0
omega_stance: 4.0
omega_swing: 2.0
omega_scale: 6.0
ramp_s: 0.0          # s; amplitude ramp-in from zero (the paper's suggested improvement); 0 = off
normalize: false     # divide x, y by sqrt(mu) before the mapping (the paper's other suggestion); off
dt: 0.0033333333333333335   # s = 1/300: fixed integration step (see cpg/network.py for the measurement)
integrator: rk4      # rk4 | euler
init_scale: 0.1      # initial x_i, y_i drawn uniformly in [-init_scale, init_scale] from the trial's seed
