"""The modified Hopf oscillator's equations (paper, (1)-(3)) for the four legs at once, in plain numpy: the source
that :mod:`cpg.kernels` compiles and :meth:`cpg.network.HopfNetwork.derivative` evaluates."""

import numpy as np


def hopf_derivative(x, y, alpha, beta, b, mu, w_stance, w_swing, gK):
    """Right-hand side of equations (1)-(3) for all legs at once.

    ``w_stance``/``w_swing`` in rad/s (already scaled); ``gK`` is gamma times the coupling matrix, so that
    row i holds gamma*k_ij. Returns (dx/dt, dy/dt), arrays of shape (4,), 1/s.
    """
    m = mu - (x * x + y * y)
    omega = w_stance / (1.0 + np.exp(-b * y)) + w_swing / (1.0 + np.exp(b * y))
    dx = alpha * m * x - omega * y
    dy = beta * m * y + omega * x + (gK * y).sum(axis=1)
    return dx, dy
